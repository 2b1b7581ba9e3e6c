#include "app/commands.h"

#include <embree3/rtcore_config.h>
#include <unistd.h>

#include <Eigen/Core>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iostream>
#include <optional>
#include <thread>

#include "app/config.h"
#include "eval/scan_metrics.h"
#include "eval/segmentation_metrics.h"
#include "eval/texture_metrics.h"
#include "eval/mosaic_metrics.h"
#include "recon/cloud.h"
#include "recon/cloud_io.h"
#include "recon/ply.h"
#include "recon/reconstruct.h"
#include "recon/gltf.h"
#include "recon/vrml.h"
#include "recon/error.h"
#include "recon/image_io.h"
#include "recon/json_io.h"
#include "recon/log.h"
#include "recon/text_io.h"
#include "sim/scene_io.h"

#ifndef ENVRECON_VERSION
#define ENVRECON_VERSION "unknown"
#endif


namespace envrecon::app {
namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kRunFile = "run.json";

std::string UtcNow() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

json Versions() {
  return {{"envrecon", ENVRECON_VERSION},
          {"git_commit", GitCommit()},
          {"embree", RTC_VERSION_STRING},
          {"eigen", std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) + "." +
                        std::to_string(EIGEN_MINOR_VERSION)},
          {"nlohmann_json", std::to_string(NLOHMANN_JSON_VERSION_MAJOR) + "." +
                                std::to_string(NLOHMANN_JSON_VERSION_MINOR) + "." +
                                std::to_string(NLOHMANN_JSON_VERSION_PATCH)},
          {"compiler", __VERSION__}};
}

// A folder we may write into: new, empty, or one envrecon wrote before
// (it holds our run.json). Anything else is refused, so no one's files are lost.
void PrepareOutputDir(const fs::path& dir) {
  if (fs::exists(dir)) {
    if (!fs::is_directory(dir)) throw InputError(dir.string() + ": exists and is not a directory");
    const bool empty = fs::is_empty(dir);
    if (!empty && !fs::exists(dir / kRunFile))
      throw InputError(dir.string() + ": folder is not empty and was not written by envrecon; choose another -o");
    if (!empty)
      // Everything an earlier envrecon command wrote here, so nothing stale stays beside new results.
      for (const char* part : {"scans", "images", "ground_truth", "manifest.json", kRunFile, "report.md", "report", "metrics.json",
                               "recon", "labels.ply", "planes.json", "model.wrl", "model.obj", "model.mtl", "model.glb", "textures",
                               "stats.json", "registration.json", "views.json"})
        fs::remove_all(dir / part);
  }
  fs::create_directories(dir);
}

// Copies the scene (and the meshes and textures it names) to ground_truth/scene/.
std::string CopyScene(const sim::Scene& scene, const fs::path& dataset_dir) {
  const fs::path scene_dir = dataset_dir / "ground_truth" / "scene";
  fs::create_directories(scene_dir);
  if (scene.source_file.empty()) {
    const fs::path target = scene_dir / (scene.name + ".yaml");
    std::ofstream(target, std::ios::binary) << sim::EmbeddedCartifCorridor();
    return fs::relative(target, dataset_dir).string();
  }
  const fs::path target = scene_dir / scene.source_file.filename();
  fs::copy_file(scene.source_file, target, fs::copy_options::overwrite_existing);
  for (const std::string& rel : scene.asset_files) {
    const fs::path p(rel);
    if (p.is_absolute() || rel.find("..") != std::string::npos)
      throw InputError(scene.source_file.string() + ": asset '" + rel +
                       "' must be a relative path inside the scene's folder to be copied into the dataset");
    fs::create_directories((scene_dir / p).parent_path());
    fs::copy_file(scene.source_file.parent_path() / p, scene_dir / p, fs::copy_options::overwrite_existing);
  }
  return fs::relative(target, dataset_dir).string();
}

ProgressFn MakeProgress(bool quiet) {
  if (quiet) return {};
  const bool tty = ::isatty(2) != 0;
  auto last = std::make_shared<int>(-1);
  return [tty, last](const std::string& label, long done, long total) {
    const int pct = total > 0 ? static_cast<int>(100 * done / total) : 100;
    if (tty) {
      if (pct == *last) return;
      std::fprintf(stderr, "\r%-24s %3d%% (%ld/%ld lines)%s", label.c_str(), pct, done, total, done >= total ? "\n" : "");
    } else {
      if (pct == *last || (pct / 10 == *last / 10 && done < total)) return;
      std::fprintf(stderr, "%s: %d%% (%ld/%ld lines)\n", label.c_str(), pct, done, total);
    }
    *last = pct;
  };
}

namespace {

constexpr double kDegPerRad = 180.0 / 3.14159265358979323846;

json StatsJson(const sim::SimStats& s) {
  return {{"beams", s.beams}, {"returns", s.returns}, {"no_hit", s.no_hit}, {"weak_echo", s.weak},
          {"grazing", s.grazing}, {"too_close", s.too_close}, {"over_range", s.over_range},
          {"random_dropouts", s.random_dropouts}, {"mixed_returns", s.mixed}, {"rays", s.rays},
          {"threads", s.threads}, {"ray_cast_cpu_s", s.cast_cpu_s}, {"ray_cast_wall_s", s.cast_wall_s},
          {"tilt_wall_s", s.tilt_wall_s},
          {"total_wall_s", s.total_wall_s},
          {"rays_per_s_per_core", s.cast_cpu_s > 0 ? s.rays / s.cast_cpu_s : 0.0}};
}

struct SimOutput {
  sim::SimResult result;
  Options options;
  sim::Scene scene;
  json run;  // run.json so far
};

SimOutput SimulateTo(const CommonArgs& args, const std::string& command, unsigned scope) {
  SimOutput out;
  out.scene = LoadSceneArg(args.input);
  out.options = BuildOptions(args, scope);
  out.options.sim.Check();
  out.options.recon.Check();
  PrepareOutputDir(args.out);
  out.result = sim::Simulate(out.scene, out.options.sim, args.seed, MakeProgress(args.quiet));
  Dataset& ds = out.result.dataset;
  ds.created_by = "envrecon " + std::string(ENVRECON_VERSION) + " " + command;
  ds.truth->scene_file = CopyScene(out.scene, args.out);
  nlohmann::json calibration;
  if (ds.rig.camera && out.options.sim.camera.calibration_views > 0)
    ds.rig.camera->camera = CalibrateSimulatedCamera(out.options.sim.camera, args.seed, calibration);
  nlohmann::json range_calibration;
  if (out.options.sim.laser.range_calibration_distances > 0)
    ds.rig.scanner.range_correction = CalibrateSimulatedRange(out.options.sim.laser, args.seed, range_calibration);
  const auto t0 = std::chrono::steady_clock::now();
  if (!out.result.images.empty()) fs::create_directories(args.out / "images");
  for (const auto& [file, image] : out.result.images) WriteImage(args.out / file, image);
  WriteDataset(ds, args.out);
  const double write_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out.run = {{"command", command},
             {"utc", UtcNow()},
             {"seed", args.seed},
             {"scene", args.input.empty() ? std::string("(embedded) cartif_corridor") : args.input},
             {"config_file", args.config_file},
             {"settings", args.settings},
             {"config", EffectiveConfig(out.options, scope)},
             {"versions", Versions()},
             {"simulation", StatsJson(out.result.stats)},
             {"photographs", {{"frames", out.result.images.size()}, {"render_wall_s", out.result.render_wall_s}}},
             {"dataset_write_s", write_s}};
  if (!calibration.is_null()) out.run["camera_calibration"] = calibration;
  if (!range_calibration.is_null()) out.run["range_calibration"] = range_calibration;
  WriteFileAtomic(args.out / kRunFile, out.run.dump(2) + "\n");
  return out;
}

// What reconstruct writes: labels.ply, planes.json, stats.json.
struct ReconOutput {
  Cloud cloud;
  ReconResult result;
  std::optional<TextureResult> textures;  // when the input had photographs
  std::optional<ViewRefineResult> view_refine;  // ... and their orientations refined (recon/view_refine.h)
  std::optional<Normals> normals;         // computed before the reconstruction (by the registration)
  double assemble_s = 0, write_s = 0, images_read_s = 0, register_s = 0;
};

// The model files: model.wrl (VRML 2.0), model.obj with model.mtl and
// model.glb (glTF 2.0, textures embedded), with each textured plane's
// texture in textures/plane_K.png.
void WriteModel(const ReconOutput& r, const fs::path& out_dir) {
  std::vector<ModelTexture> textures(r.result.regions.size());
  if (r.textures) {
    fs::create_directories(out_dir / "textures");
    for (const PlaneTexture& t : r.textures->planes) {
      if (t.texels_seen == 0) continue;
      const std::string url = "textures/plane_" + std::to_string(t.plane) + ".png";
      WriteImage(out_dir / url, t.Rgba());
      textures[t.plane] = {&t, url};
    }
  }
  WriteVrml(out_dir / "model.wrl", r.result.regions, textures);
  WriteObj(out_dir / "model.obj", r.result.regions, textures);
  WriteGlb(out_dir / "model.glb", r.result.regions, textures);
}

// The dataset's photographs as texture views, posed by the rig from each
// station's pose (the pose the pipeline starts from). The views point into
// the returned images: keep them alive (moving the vector keeps its buffer).
std::vector<Image8> ReadShots(const Dataset& ds, const fs::path& dir, std::vector<TextureView>& views) {
  std::vector<Image8> images;
  for (const Station& st : ds.stations)
    for (const CameraShot& shot : st.shots) images.push_back(ReadImage8(dir / shot.file));
  size_t k = 0;
  for (const Station& st : ds.stations)
    for (const CameraShot& shot : st.shots) {
      const Image8& img = images[k++];
      if (img.width != ds.rig.camera->camera.width || img.height != ds.rig.camera->camera.height)
        throw InputError((dir / shot.file).string() + ": " + std::to_string(img.width) + " x " + std::to_string(img.height) +
                         " pixels, the rig's camera has " + std::to_string(ds.rig.camera->camera.width) + " x " +
                         std::to_string(ds.rig.camera->camera.height));
      views.push_back({&img, ds.rig.camera->camera, WorldFromCamera(ds.rig, st, shot), shot.file});
    }
  return images;
}

json TableI(const Segmentation& seg) {
  const SegmentStats& s = seg.stats;
  const double n = static_cast<double>(std::max<long long>(1, s.points));
  return {{"scene_points", s.points},
          {"initial_planes", s.initial_planes},
          {"initial_discarded", s.initial_discarded},
          {"initial_discarded_fraction", s.initial_discarded / n},
          {"vicinity_planes", s.vicinity_planes},
          {"occupation_planes", s.occupation_planes},
          {"residual_planes", s.residual_planes},
          {"final_planes", s.final_planes},
          {"final_discarded", s.final_discarded},
          {"final_discarded_fraction", s.final_discarded / n}};
}

// Reconstructs r.cloud (already loaded) into out_dir.
void ReconstructCloud(ReconOutput& r, const ReconOptions& options, const fs::path& out_dir,
                      const std::vector<TextureView>& views = {}) {
  using Clock = std::chrono::steady_clock;
  r.result = Reconstruct(r.cloud, options, r.normals ? &*r.normals : nullptr);
  const Segmentation& seg = r.result.segmentation;
  if (!seg.success) throw InputError("reconstruction failed: " + seg.message);
  if (!views.empty()) {
    std::vector<Eigen::Vector3d> occluders;
    for (size_t i = 0; i < seg.label.size(); ++i)
      if (seg.label[i] < 0) occluders.push_back(r.cloud.points[i]);
    if (options.view_refine.enabled) {
      r.view_refine = RefineViewOrientations(views, options.view_refine);
      std::vector<TextureView> refined = views;
      for (size_t i = 0; i < refined.size(); ++i) refined[i].world_from_camera = r.view_refine->world_from_camera[i];
      r.textures = TexturePlanes(seg.planes, r.result.regions, refined, options.texture, occluders);
    } else {
      r.textures = TexturePlanes(seg.planes, r.result.regions, views, options.texture, occluders);
    }
  }
  auto t = Clock::now();
  WriteLabelsPly(out_dir / "labels.ply", r.cloud.points, seg.label);
  auto ring_json = [](const std::vector<Eigen::Vector3d>& ring) {
    json pts = json::array();
    for (const auto& v : ring) pts.push_back({v.x(), v.y(), v.z()});
    return pts;
  };
  std::vector<const PlaneTexture*> texture_of(seg.planes.size(), nullptr);
  if (r.textures)
    for (const PlaneTexture& pt : r.textures->planes)
      if (pt.texels_seen > 0) texture_of[pt.plane] = &pt;
  json planes = json::array();
  for (size_t i = 0; i < seg.planes.size(); ++i) {
    const Plane& p = seg.planes[i];
    json regions = json::array();
    for (const PlaneRegion& reg : r.result.regions[i].regions) {
      json holes = json::array();
      for (const auto& h : reg.holes) holes.push_back(ring_json(h));
      regions.push_back({{"area_m2", reg.area_m2}, {"outer", ring_json(reg.outer)}, {"holes", holes}});
    }
    planes.push_back({{"id", i}, {"normal", {p.normal.x(), p.normal.y(), p.normal.z()}}, {"d", p.d},
                      {"point_count", p.count}, {"area_m2", r.result.regions[i].area_m2}, {"rms_m", p.rms_m},
                      {"centroid", {p.centroid.x(), p.centroid.y(), p.centroid.z()}},
                      {"edge_limit_m", r.result.regions[i].edge_limit_m}, {"regions", regions}});
    if (const PlaneTexture* pt = texture_of[i])
      planes.back()["texture"] = {{"file", "textures/plane_" + std::to_string(i) + ".png"},
                                  {"origin", {pt->origin.x(), pt->origin.y(), pt->origin.z()}},
                                  {"u", {pt->u.x(), pt->u.y(), pt->u.z()}}, {"v", {pt->v.x(), pt->v.y(), pt->v.z()}},
                                  {"pixels_per_m", pt->pixels_per_m}, {"width", pt->rgb.width}, {"height", pt->rgb.height},
                                  {"texels_seen", pt->texels_seen}, {"photometric_offset_m", pt->offset_m}};
  }
  WriteModel(r, out_dir);
  WriteFileAtomic(out_dir / "planes.json",
                  json{{"format", "envrecon-recon-planes"}, {"version", 1}, {"planes", planes}}.dump(1) + "\n");
  r.write_s = std::chrono::duration<double>(Clock::now() - t).count();
  const SegmentStats& s = seg.stats;
  json stats = {{"table_i", TableI(seg)},
                {"times_s",
                 {{"assemble", r.assemble_s}, {"register", r.register_s}, {"normals", r.result.normals_s}, {"grow", s.grow_s},
                  {"vicinity", s.vicinity_s}, {"occupation", s.occupation_s},
                  {"residual", s.residual_s}, {"final", s.final_s},
                  {"regions", r.result.regions_s}, {"write", r.write_s}}}};
  if (r.textures) {
    json planes_tex = json::array();
    for (const PlaneTexture& pt : r.textures->planes)
      planes_tex.push_back({{"plane", pt.plane}, {"width", pt.rgb.width}, {"height", pt.rgb.height},
                            {"pixels_per_m", pt.pixels_per_m}, {"texels_in_regions", pt.texels_in_regions},
                            {"texels_seen", pt.texels_seen}, {"photometric_offset_m", pt.offset_m}});
    stats["texture"] = {{"views", r.textures->gains.size()}, {"gains", r.textures->gains},
                        {"overlap_pairs", r.textures->overlap_pairs}, {"planes", planes_tex}};
    stats["times_s"]["read_images"] = r.images_read_s;
    stats["times_s"]["texture"] = r.textures->seconds;
  }
  if (r.view_refine) {
    // views.json: each photograph's pose as the texturing used it.
    const ViewRefineResult& v = *r.view_refine;
    json views_json = json::array();
    for (size_t i = 0; i < views.size(); ++i)
      views_json.push_back({{"file", views[i].name}, {"start", PoseToJson(views[i].world_from_camera)},
                            {"refined", PoseToJson(v.world_from_camera[i])}, {"correction_deg", v.correction_rad[i] * kDegPerRad}});
    WriteFileAtomic(out_dir / "views.json", json{{"format", "envrecon-recon-views"}, {"version", 1},
                                                 {"pairs_tried", v.pairs_tried}, {"pairs_used", v.pairs_used},
                                                 {"views_refined", v.views_refined}, {"residual_rms_deg", v.residual_rms_rad * kDegPerRad},
                                                 {"refused", v.refused}, {"views", views_json}}.dump(1) + "\n");
    stats["view_refine"] = {{"pairs_tried", v.pairs_tried}, {"pairs_used", v.pairs_used}, {"views_refined", v.views_refined},
                            {"residual_rms_deg", v.residual_rms_rad * kDegPerRad}};
    stats["times_s"]["view_refine"] = v.seconds;
  }
  WriteFileAtomic(out_dir / "stats.json", stats.dump(2) + "\n");
}

// Registers the dataset's stations when the options ask for it (their poses
// are not ground truth): r.cloud is reassembled from the registered poses
// and r.normals turned with it; `ds` gets the poses the model is built on.
// Writes registration.json (start and registered pose, the solver's report).
void RegisterDataset(Dataset& ds, ReconOutput& r, const ReconOptions& options, const fs::path& out_dir) {
  if (!RegistrationWanted(ds, options.registration)) return;
  const auto t = std::chrono::steady_clock::now();
  const int threads = options.threads > 0 ? options.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  Normals normals = ComputeNormals(r.cloud, options.normals, threads);
  const std::vector<RegistrationResult> reg = RegisterStations(r.cloud, normals, options.registration);
  json stations = json::array();
  for (size_t s = 0; s < ds.stations.size(); ++s) {
    Station& st = ds.stations[s];
    const RegistrationResult& x = reg[s];
    const Eigen::Isometry3d start = st.world_from_robot;
    if (x.success) st.world_from_robot = x.correction * start;
    json cov = json::array();
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j) cov.push_back(x.covariance(i, j));
    stations.push_back({{"name", st.name}, {"pose_source", ToString(st.pose_source)}, {"start", PoseToJson(start)},
                        {"registered", PoseToJson(st.world_from_robot)}, {"success", x.success}, {"message", x.message},
                        {"iterations", x.iterations}, {"stages", x.stages}, {"correspondences", x.correspondences},
                        {"overlap", x.overlap}, {"rms_m", x.rms_m}, {"constraint_ratio", x.constraint_ratio},
                        {"covariance_rotation_translation", cov}, {"seconds", x.seconds}});
    if (!x.success) Log(LogLevel::kWarning, "station " + st.name + " not registered (" + x.message + "): its start pose is used");
  }
  r.cloud = AssembleCloud(ds);
  // The normals are the cloud's, turned with each station's correction.
  for (size_t i = 0; i < r.cloud.size(); ++i) {
    const int32_t g = r.cloud.grid_id[i];
    if (g > 0 && reg[static_cast<size_t>(g)].success)
      normals.normal[i] = (reg[static_cast<size_t>(g)].correction.linear().cast<float>() * normals.normal[i]).normalized();
  }
  r.normals = std::move(normals);
  r.register_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  WriteFileAtomic(out_dir / "registration.json",
                  json{{"format", "envrecon-registration"}, {"version", 1}, {"stations", stations}}.dump(2) + "\n");
}

ReconOutput ReconstructTo(const Dataset& ds_in, const fs::path& dataset_dir, const ReconOptions& options, const fs::path& out_dir) {
  ReconOutput r;
  auto t = std::chrono::steady_clock::now();
  r.cloud = AssembleCloud(ds_in);
  r.assemble_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  Dataset registered;
  const bool moved = RegistrationWanted(ds_in, options.registration);
  if (moved) {
    registered = ds_in;
    RegisterDataset(registered, r, options, out_dir);
  }
  const Dataset& ds = moved ? registered : ds_in;
  std::vector<TextureView> views;
  std::vector<Image8> images;
  if (ds.rig.camera) {
    t = std::chrono::steady_clock::now();
    images = ReadShots(ds, dataset_dir, views);
    r.images_read_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  }
  ReconstructCloud(r, options, out_dir, views);
  return r;
}

json ScoreJson(const eval::HooverScore& h) {
  constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;
  json matches = json::array();
  for (const auto& m : h.matches)
    matches.push_back({{"true_plane", m.true_plane}, {"plane", m.est_plane}, {"true_points", m.true_points},
                       {"points", m.est_points}, {"overlap", m.overlap}, {"normal_error_deg", m.normal_error_rad * kRadToDeg},
                       {"offset_error_m", m.offset_error_m}, {"dimensions_measured", m.dimensions_measured},
                       {"dimension_error_m", m.dimension_error_m}});
  const double on = static_cast<double>(std::max<long long>(1, h.on_true_planes));
  const double ff = static_cast<double>(std::max<long long>(1, h.free_form));
  return {{"tolerance", h.tolerance}, {"min_true_points", h.min_true_points},
          {"true_planes_scored", h.true_regions}, {"planes_found", h.est_regions},
          {"correct", h.correct}, {"over_segmented", h.over}, {"under_segmented", h.under},
          {"missed", h.missed}, {"noise", h.noise}, {"missed_planes", h.missed_planes},
          {"located_fraction", h.located_fraction()},
          {"mean_normal_error_deg", h.mean_normal_error_rad * kRadToDeg},
          {"max_normal_error_deg", h.max_normal_error_rad * kRadToDeg},
          {"mean_offset_error_m", h.mean_offset_error_m}, {"max_offset_error_m", h.max_offset_error_m},
          {"mean_dimension_error_m", h.mean_dimension_error_m}, {"max_dimension_error_m", h.max_dimension_error_m},
          {"returns", h.returns}, {"discarded", h.discarded},
          {"discarded_fraction", static_cast<double>(h.discarded) / std::max<long long>(1, h.returns)},
          {"returns_on_true_planes", h.on_true_planes},
          {"on_plane_discarded_fraction", h.on_true_planes_discarded / on},
          {"free_form_returns", h.free_form}, {"free_form_on_planes_fraction", h.free_form_on_planes / ff},
          {"correct_detections", matches}};
}

std::string Pct(double num, double den) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f%%", den > 0 ? 100.0 * num / den : 0.0);
  return buf;
}

std::string Fixed(double v, int digits) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

}  // namespace

sim::Scene LoadSceneArg(const std::string& path) {
  if (path.empty()) return sim::ParseScene(sim::EmbeddedCartifCorridor(), "(embedded) cartif_corridor.yaml", fs::path());
  return sim::LoadScene(path);
}

Options BuildOptions(const CommonArgs& args, unsigned scope) {
  Options o;
  if (!args.config_file.empty()) ApplyConfigFile(o, args.config_file, scope);
  for (const std::string& s : args.settings) ApplySetting(o, s, scope);
  return o;
}

int RunSimulate(const CommonArgs& args) {
  SimOutput out = SimulateTo(args, "simulate", kSimulation);
  const sim::SimStats& s = out.result.stats;
  std::printf("wrote %s: %zu stations, %lld beams, %s returns; ray casting %.3f s (%.1f M rays/s per core)\n",
              args.out.string().c_str(), out.result.dataset.stations.size(), s.beams, Pct(double(s.returns), double(s.beams)).c_str(),
              s.cast_wall_s, s.cast_cpu_s > 0 ? s.rays / s.cast_cpu_s / 1e6 : 0.0);
  return 0;
}

int RunReconstruct(const CommonArgs& args) {
  const Options options = BuildOptions(args, kReconstruction);
  options.recon.Check();
  ReconOutput r;
  if (fs::is_directory(args.input)) {
    const Dataset ds = ReadDataset(args.input);
    PrepareOutputDir(args.out);
    r = ReconstructTo(ds, args.input, options.recon, args.out);
  } else {
    const auto t = std::chrono::steady_clock::now();
    r.cloud = ReadCloudFile(args.input);
    r.assemble_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
    PrepareOutputDir(args.out);
    ReconstructCloud(r, options.recon, args.out);
  }
  const json run = {{"command", "reconstruct"}, {"utc", UtcNow()}, {"input", args.input},
                    {"config_file", args.config_file}, {"settings", args.settings},
                    {"config", EffectiveConfig(options, kReconstruction)}, {"versions", Versions()}};
  WriteFileAtomic(args.out / kRunFile, run.dump(2) + "\n");
  const SegmentStats& s = r.result.segmentation.stats;
  size_t regions = 0;
  for (const auto& pr : r.result.regions) regions += pr.regions.size();
  std::printf("wrote %s: %lld points, planes %lld initial -> %lld vicinity -> %lld occupation (+%lld among the "
              "discarded) -> %lld final (%zu regions), %lld discarded (%s); normals %.3f s, grouping %.3f s, regions %.3f s\n",
              args.out.string().c_str(), s.points, s.initial_planes, s.vicinity_planes, s.occupation_planes,
              s.residual_planes, s.final_planes, regions, s.final_discarded, Pct(double(s.final_discarded), double(s.points)).c_str(),
              r.result.normals_s, r.result.segment_s, r.result.regions_s);
  return 0;
}

eval::HooverScore ScoreReconstruction(const GroundTruth& gt, const std::vector<int32_t>& truth,
                                      const std::vector<Eigen::Vector3d>& true_points, const fs::path& recon_dir,
                                      const std::vector<Eigen::Vector3d>* viewpoints) {
  const PlyPoints labels = ReadPly(recon_dir / "labels.ply");
  if (labels.plane.size() != truth.size() || labels.points.size() != truth.size())
    throw InputError((recon_dir / "labels.ply").string() + ": has " + std::to_string(labels.points.size()) +
                     " points with plane labels, the ground truth " + std::to_string(truth.size()) + " returns");
  const fs::path planes_path = recon_dir / "planes.json";
  const nlohmann::json pj = ReadJsonFile(planes_path);
  JsonIn in(pj, planes_path.string());
  std::vector<Plane> planes;
  for (size_t i = 0; i < in["planes"].Size(); ++i) {
    JsonIn p = in["planes"].At(i);
    Plane pl;
    pl.normal = p["normal"].Vec3();
    pl.d = p["d"].Num();
    planes.push_back(pl);
  }
  for (int32_t l : labels.plane)
    if (l < -1 || l >= static_cast<int32_t>(planes.size()))
      throw InputError((recon_dir / "labels.ply").string() + ": plane label " + std::to_string(l) + " is not in planes.json");
  eval::HooverScore score = eval::ScoreSegmentation(gt, truth, labels.points, labels.plane, planes);
  if (viewpoints && viewpoints->size() != labels.points.size())
    throw InputError((recon_dir / "labels.ply").string() + ": has " + std::to_string(labels.points.size()) +
                     " points, the cloud " + std::to_string(viewpoints->size()) + " viewpoints");
  eval::ScoreDimensions(score, gt, truth, true_points, eval::ModelPoints(labels.points, labels.plane, planes, viewpoints),
                        labels.plane);
  return score;
}

// The textures reconstruct wrote (planes.json's texture entries and their
// RGBA files, alpha the mask).
std::vector<PlaneTexture> ReadTextures(const fs::path& recon_dir) {
  const fs::path planes_path = recon_dir / "planes.json";
  const nlohmann::json pj = ReadJsonFile(planes_path);
  JsonIn in(pj, planes_path.string());
  std::vector<PlaneTexture> out;
  for (size_t i = 0; i < in["planes"].Size(); ++i) {
    JsonIn p = in["planes"].At(i);
    if (!p.Has("texture")) continue;
    JsonIn t = p["texture"];
    PlaneTexture pt;
    pt.plane = static_cast<int>(i);
    pt.origin = t["origin"].Vec3(), pt.u = t["u"].Vec3(), pt.v = t["v"].Vec3();
    pt.pixels_per_m = t["pixels_per_m"].Num();
    if (!(pt.pixels_per_m > 0)) t["pixels_per_m"].Fail("must be positive");
    const std::string file = t["file"].Str();
    const Image8 img = ReadImage8(recon_dir / file);
    if (img.channels != 4 || img.width != t["width"].Int(1, 1 << 16) || img.height != t["height"].Int(1, 1 << 16))
      t["file"].Fail(file + " is not the " + std::to_string(t["width"].Int(1, 1 << 16)) + " x " +
                     std::to_string(t["height"].Int(1, 1 << 16)) + " RGBA texture planes.json describes");
    pt.rgb = ImageF(img.width, img.height, 3);
    pt.mask = Image8(img.width, img.height, 1);
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x) {
        for (int k = 0; k < 3; ++k) pt.rgb.at(x, y, k) = img.at(x, y, k) / 255.0f;
        pt.mask.at(x, y) = img.at(x, y, 3) > 127 ? 255 : 0;
        pt.texels_seen += pt.mask.at(x, y) ? 1 : 0;
      }
    out.push_back(std::move(pt));
  }
  return out;
}

json TextureJson(const eval::TextureScore& t) {
  json planes = json::array();
  for (const auto& p : t.planes)
    planes.push_back({{"plane", p.plane}, {"true_plane", p.true_plane}, {"true_textured", p.true_textured},
                      {"texels", p.texels}, {"psnr_db", p.psnr_db}, {"ssim", p.ssim}});
  return {{"brightness_scale", t.scale}, {"textured_texels", t.texels}, {"psnr_db", t.psnr_db}, {"ssim", t.ssim},
          {"planes", planes}};
}

// Reads what reconstruct wrote and scores it against the dataset's truth.
// The true points are placed from the true station poses, whatever poses
// the dataset gave the pipeline.
eval::HooverScore EvaluateDirs(const Dataset& ds, const fs::path& recon_dir) {
  if (!ds.truth) throw InputError("dataset has no ground truth: evaluate needs a simulated dataset");
  Dataset truly_posed = ds;
  for (size_t s = 0; s < ds.stations.size(); ++s) truly_posed.stations[s].world_from_robot = ds.truth->stations[s].world_from_robot;
  const Cloud cloud = AssembleCloud(truly_posed);
  return ScoreReconstruction(*ds.truth, TruthSurfaces(ds), TruthPoints(truly_posed, cloud), recon_dir, &cloud.viewpoint);
}

// The rig's (calibrated) camera against the true one, where the dataset has both.
json CameraMetrics(const Dataset& ds) {
  if (!ds.rig.camera || !ds.truth || !ds.truth->camera) return nullptr;
  const PinholeCamera& c = ds.rig.camera->camera;
  const PinholeCamera& t = ds.truth->camera->camera;
  return {{"fx_relative_error", c.fx / t.fx - 1}, {"fy_relative_error", c.fy / t.fy - 1}, {"cx_error_px", c.cx - t.cx},
          {"cy_error_px", c.cy - t.cy}, {"k1_error", c.k1 - t.k1}, {"k2_error", c.k2 - t.k2}};
}

json MosaicJson(const eval::MosaicScore& m, bool rotation_model) {
  json pairs = json::array();
  for (const auto& p : m.pairs)
    pairs.push_back({{"a", p.a}, {"b", p.b}, {"converged", p.converged}, {"start_rms_px", p.start_rms_px},
                     {"rms_px", p.rms_px}, {"overlap_px", p.overlap_px}, {"corner_sigma_px", p.corner_sigma_px},
                     {"message", p.message}});
  return {{"what", "neighbouring photographs: 4-point homography (corners up to 3 px off) refined by LM, against the true homography; "
                   "rms_px over the pairs the alignment accepted, all_pairs_rms_px over every pair"},
          {"model", rotation_model ? "camera turn K R K^-1 (3 angles)" : "8-parameter homography (the paper's eq. 10-13)"},
          {"pairs_scored", m.pairs.size()}, {"failed", m.failed}, {"start_rms_px", m.start_rms_px},
          {"rms_px", m.rms_px}, {"all_pairs_rms_px", m.all_rms_px}, {"max_pair_rms_px", m.max_pair_rms_px}, {"pairs", pairs}};
}

// Station pose errors against the truth: the dataset's poses (before) and
// the ones the model was built on (after: registration.json's, where the
// reconstruction registered the stations; else the dataset's).
json PoseMetrics(const Dataset& ds, const fs::path& recon_dir) {
  constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;
  std::vector<Eigen::Isometry3d> after;
  for (const Station& st : ds.stations) after.push_back(st.world_from_robot);
  const fs::path reg_file = recon_dir / "registration.json";
  bool registered = false;
  if (fs::exists(reg_file)) {
    const nlohmann::json doc = ReadJsonFile(reg_file);
    const JsonIn in(doc, reg_file.string());
    const JsonIn sts = in["stations"];
    if (sts.Size() != ds.stations.size())
      sts.Fail("has " + std::to_string(sts.Size()) + " stations, the dataset " + std::to_string(ds.stations.size()));
    for (size_t s = 0; s < sts.Size(); ++s) {
      if (sts.At(s)["name"].Str() != ds.stations[s].name) sts.At(s)["name"].Fail("is not the dataset's station " + ds.stations[s].name);
      after[s] = sts.At(s)["registered"].Pose();
    }
    registered = true;
  }
  json stations = json::array();
  double worst_t[2] = {0, 0}, worst_r[2] = {0, 0};
  for (size_t s = 0; s < ds.stations.size(); ++s) {
    const Eigen::Isometry3d& truth = ds.truth->stations[s].world_from_robot;
    const Eigen::Isometry3d* est[2] = {&ds.stations[s].world_from_robot, &after[s]};
    json e = {{"name", ds.stations[s].name}, {"pose_source", ToString(ds.stations[s].pose_source)}};
    for (int k = 0; k < 2; ++k) {
      const double t = (est[k]->translation() - truth.translation()).norm();
      const double r = Eigen::AngleAxisd(est[k]->linear().transpose() * truth.linear()).angle();
      e[k == 0 ? "before" : "after"] = {{"translation_error_m", t}, {"rotation_error_deg", r * kRadToDeg}};
      worst_t[k] = std::max(worst_t[k], t);
      worst_r[k] = std::max(worst_r[k], r * kRadToDeg);
    }
    stations.push_back(e);
  }
  return {{"registered", registered},
          {"max_translation_error_before_m", worst_t[0]}, {"max_rotation_error_before_deg", worst_r[0]},
          {"max_translation_error_after_m", worst_t[1]}, {"max_rotation_error_after_deg", worst_r[1]},
          {"stations", stations}};
}

// The photographs' orientations against the truth, as the poses gave them
// and as the texturing used them (recon_dir/views.json, written where the
// mosaic alignment refined them); null without views.json.
json ViewOrientationMetrics(const Dataset& ds, const fs::path& recon_dir) {
  const fs::path file = recon_dir / "views.json";
  if (!fs::exists(file) || !ds.truth) return nullptr;
  const nlohmann::json doc = ReadJsonFile(file);
  const JsonIn in(doc, file.string());
  const JsonIn views = in["views"];
  std::vector<const ShotTruth*> truth;
  std::vector<const CameraShot*> shots;
  for (size_t s = 0; s < ds.stations.size() && s < ds.truth->stations.size(); ++s)
    for (size_t k = 0; k < ds.stations[s].shots.size() && k < ds.truth->stations[s].shots.size(); ++k)
      shots.push_back(&ds.stations[s].shots[k]), truth.push_back(&ds.truth->stations[s].shots[k]);
  if (views.Size() != shots.size())
    views.Fail("has " + std::to_string(views.Size()) + " views, the dataset's truth " + std::to_string(shots.size()) + " photographs");
  double sse[2] = {0, 0}, worst[2] = {0, 0};
  for (size_t i = 0; i < shots.size(); ++i) {
    if (views.At(i)["file"].Str() != shots[i]->file) views.At(i)["file"].Fail("is not the dataset's photograph " + shots[i]->file);
    const Eigen::Isometry3d est[2] = {views.At(i)["start"].Pose(), views.At(i)["refined"].Pose()};
    for (int k = 0; k < 2; ++k) {
      const double r = Eigen::AngleAxisd(est[k].linear().transpose() * truth[i]->world_from_camera.linear()).angle() * kDegPerRad;
      sse[k] += r * r, worst[k] = std::max(worst[k], r);
    }
  }
  const double n = static_cast<double>(std::max<size_t>(1, shots.size()));
  return {{"what", "each photograph's orientation against the true camera's: as the poses give it (before) and as the mosaic "
                   "alignment refined it for the texturing (after)"},
          {"views", shots.size()}, {"pairs_tried", in["pairs_tried"].Int(0, 1000000000)}, {"pairs_used", in["pairs_used"].Int(0, 1000000000)},
          {"views_refined", in["views_refined"].Int(0, 1000000000)},
          {"rms_error_before_deg", std::sqrt(sse[0] / n)}, {"max_error_before_deg", worst[0]},
          {"rms_error_after_deg", std::sqrt(sse[1] / n)}, {"max_error_after_deg", worst[1]}};
}

// The report's pictures: each scored texture beside the true one.
void WriteTexturePictures(const eval::TextureScore& score, const std::vector<PlaneTexture>& textures, const fs::path& dir) {
  fs::create_directories(dir);
  for (const auto& p : score.planes) {
    const PlaneTexture* t = nullptr;
    for (const auto& q : textures)
      if (q.plane == p.plane) t = &q;
    if (!t) continue;
    const int w = t->rgb.width, h = t->rgb.height, gap = 8;
    Image8 pic(2 * w + gap, h, 3, 255);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (int k = 0; k < 3; ++k) {
          const bool seen = t->mask.at(x, y) != 0;
          pic.at(x, y, k) = seen ? static_cast<uint8_t>(std::lround(std::clamp(score.scale * t->rgb.at(x, y, k), 0.0, 1.0) * 255)) : 0;
          pic.at(w + gap + x, y, k) = seen ? static_cast<uint8_t>(std::lround(std::clamp(p.truth.at(x, y, k), 0.0f, 1.0f) * 255)) : 0;
        }
    WriteImage(dir / ("plane_" + std::to_string(p.plane) + ".png"), pic);
  }
}

int RunEvaluate(const std::string& dataset, const std::string& recon_dir, const fs::path& out) {
  const Dataset ds = ReadDataset(dataset);
  const eval::HooverScore h = EvaluateDirs(ds, recon_dir);
  fs::create_directories(out);
  json metrics = {{"planes", ScoreJson(h)}, {"poses", PoseMetrics(ds, recon_dir)}};
  if (const json cam = CameraMetrics(ds); !cam.is_null()) metrics["camera_calibration"] = cam;
  if (const json vo = ViewOrientationMetrics(ds, recon_dir); !vo.is_null()) metrics["view_orientations"] = vo;
  if (ds.rig.camera && ds.truth->camera) {
    size_t shots = 0;
    for (const Station& st : ds.stations) shots += st.shots.size();
    if (shots > 1)
      for (const bool rotation : {true, false})
        metrics[rotation ? "mosaic" : "mosaic_8_parameter"] = MosaicJson(
            eval::ScoreMosaics(ds, [&](const std::string& f) { return ReadImage8(fs::path(dataset) / f); }, 3.0, 1, 0, rotation),
            rotation);
  }
  const std::vector<PlaneTexture> textures = ReadTextures(recon_dir);
  if (!textures.empty()) {
    const sim::Scene scene = sim::LoadScene(fs::path(dataset) / ds.truth->scene_file);
    const eval::TextureScore ts = eval::ScoreTextures(scene, *ds.truth, h, textures);
    metrics["texture"] = TextureJson(ts);
    std::printf("textures: PSNR %.2f dB, SSIM %.3f over %lld texels of textured true planes\n", ts.psnr_db, ts.ssim, ts.texels);
  }
  WriteFileAtomic(out / "metrics.json", metrics.dump(2) + "\n");
  std::printf("wrote %s: %d of %d true planes correct (T = %.1f), %d over, %d under, %d missed, %d noise\n",
              (out / "metrics.json").string().c_str(), h.correct, h.true_regions, h.tolerance, h.over, h.under, h.missed,
              h.noise);
  return 0;
}

int RunExperiment(const CommonArgs& args) {
  SimOutput out = SimulateTo(args, "run", kSimulation | kReconstruction);
  const Dataset& ds = out.result.dataset;
  const sim::SimStats& s = out.result.stats;
  const eval::ScanMetrics m = eval::EvaluateScans(ds);
  json metrics = {{"scan",
                   {{"beams", m.beams}, {"returns", m.returns}, {"dropouts", m.dropouts}, {"no_target", m.no_target},
                    {"mixed_returns", m.mixed_returns}, {"flagged_returns", m.flagged_returns},
                    {"range_error_mean_m", m.range_error_mean_m}, {"range_error_sigma_m", m.range_error_sigma_m},
                    {"range_error_max_abs_m", m.range_error_max_abs_m}}},
                  {"simulation", StatsJson(s)}};
  const fs::path recon_dir = args.out / "recon";
  fs::create_directories(recon_dir);
  const ReconOutput rec = ReconstructTo(ds, args.out, out.options.recon, recon_dir);
  const eval::HooverScore score = EvaluateDirs(ds, recon_dir);
  metrics["planes"] = ScoreJson(score);
  metrics["poses"] = PoseMetrics(ds, recon_dir);
  if (const json vo = ViewOrientationMetrics(ds, recon_dir); !vo.is_null()) metrics["view_orientations"] = vo;
  if (out.run.contains("camera_calibration")) {
    metrics["camera_calibration"] = out.run["camera_calibration"];
  } else if (const json cam = CameraMetrics(ds); !cam.is_null()) {
    metrics["camera_calibration"] = cam;
  }
  if (out.run.contains("range_calibration")) metrics["range_calibration"] = out.run["range_calibration"];
  metrics["table_i"] = TableI(rec.result.segmentation);
  std::optional<eval::TextureScore> tex_score;
  if (rec.textures) {
    tex_score = eval::ScoreTextures(out.scene, *ds.truth, score, rec.textures->planes);
    metrics["texture"] = TextureJson(*tex_score);
    WriteTexturePictures(*tex_score, rec.textures->planes, args.out / "report");
  }
  std::optional<eval::MosaicScore> mosaic, mosaic8;
  if (ds.rig.camera && ds.truth->camera && !out.result.images.empty()) {
    mosaic = eval::ScoreMosaics(ds, [&](const std::string& f) { return out.result.images.at(f); }, 3.0, args.seed, 0, true);
    metrics["mosaic"] = MosaicJson(*mosaic, true);
    mosaic8 = eval::ScoreMosaics(ds, [&](const std::string& f) { return out.result.images.at(f); }, 3.0, args.seed, 0, false);
    metrics["mosaic_8_parameter"] = MosaicJson(*mosaic8, false);
  }
  WriteFileAtomic(args.out / "metrics.json", metrics.dump(2) + "\n");
  const GroundTruth& gt = *ds.truth;
  // Returns per true plane, to say which planes the sweep really saw.
  std::vector<long long> per_plane(gt.planes.size(), 0);
  long long free_form = 0;
  for (size_t st = 0; st < ds.stations.size(); ++st)
    for (size_t k = 0; k < ds.stations[st].lines.size(); ++k)
      for (size_t j = 0; j < ds.stations[st].lines[k].raw.size(); ++j) {
        const int sid = gt.stations[st].lines[k].surface[j];
        if (sid < 0 || !DecodeRange(ds.stations[st].lines[k].raw[j], ds.rig.scanner.units).valid) continue;
        if (gt.surfaces[sid].planar) ++per_plane[gt.surfaces[sid].plane_id];
        else ++free_form;
      }
  int seen300 = 0;
  for (long long c : per_plane) seen300 += c >= 300;
  std::string r;
  r += "# envrecon run: " + out.scene.name + "\n\n";
  r += "Seed " + std::to_string(args.seed) + ", envrecon " + ENVRECON_VERSION + " (" + GitCommit() + "), " + UtcNow() +
       ". Effective configuration, seed and versions: `run.json`; numbers: `metrics.json`; dataset: this folder (`manifest.json`).\n\n";
  r += "## Acquisition\n\n";
  r += "| | this run | the paper (section IV) |\n|---|---|---|\n";
  r += "| stations | " + std::to_string(ds.stations.size()) + " (" + Fixed((ds.stations.back().world_from_robot.translation() - ds.stations.front().world_from_robot.translation()).norm(), 2) + " m apart) | 2 (4 m apart) |\n";
  r += "| tilt steps per sweep | " + std::to_string(out.options.sim.tilt.steps) + " x " + Fixed(out.options.sim.tilt.step_rad * 180 / 3.14159265358979323846, 3) + " deg | 1000 x 0.09 deg |\n";
  r += "| beams per line | " + std::to_string(ds.rig.scanner.Beams()) + " (" + Fixed(ds.rig.scanner.fov_rad * 180 / 3.14159265358979323846, 0) + " deg, " + Fixed(ds.rig.scanner.resolution_rad * 180 / 3.14159265358979323846, 2) + " deg, " + ToString(ds.rig.scanner.units) + ") | 180 deg field of view |\n";
  r += "| returns | " + std::to_string(m.returns) + " of " + std::to_string(m.beams) + " beams (" + Pct(double(m.returns), double(m.beams)) + ") | 32400 scene points |\n";
  r += "| true planes in the scene | " + std::to_string(gt.planes.size()) + ", " + std::to_string(seen300) + " with at least 300 returns | 18 planes |\n";
  r += "| returns on free-form objects | " + std::to_string(free_form) + " | (fire extinguisher) |\n\n";
  r += "Beams without a valid range: " + std::to_string(s.no_hit) + " hit nothing, " + std::to_string(s.over_range) +
       " beyond the " + ToString(ds.rig.scanner.units) + "-mode maximum, " + std::to_string(s.weak) + " too weak an echo, " +
       std::to_string(s.grazing) + " grazing, " + std::to_string(s.too_close) + " too close, " + std::to_string(s.random_dropouts) + " random.\n\n";
  r += "## Range accuracy against the ground truth\n\n";
  r += "Over the " + std::to_string(m.returns - m.mixed_returns) + " returns that are not mixed pixels: mean error " +
       Fixed(m.range_error_mean_m * 1000, 2) + " mm, sigma " + Fixed(m.range_error_sigma_m * 1000, 2) + " mm, largest " +
       Fixed(m.range_error_max_abs_m * 1000, 1) + " mm (model: " + Fixed(out.options.sim.laser.noise_sigma_m * 1000, 1) +
       " mm random, up to " + Fixed(out.options.sim.laser.systematic_amplitude_m * 1000, 1) + " mm systematic, " +
       ToString(ds.rig.scanner.units) + " quantisation). " + std::to_string(m.mixed_returns) +
       " returns are mixed pixels at depth edges; " + std::to_string(m.flagged_returns) + " carry field flag bits.\n\n";
  r += "## Timing\n\n";
  r += "Ray casting " + Fixed(s.cast_wall_s, 3) + " s wall on " + std::to_string(s.threads) + " threads for " +
       std::to_string(s.rays) + " rays (" + Fixed(s.cast_cpu_s > 0 ? s.rays / s.cast_cpu_s / 1e6 : 0, 2) +
       " M rays/s per core); whole simulation " + Fixed(s.total_wall_s, 3) + " s.\n\n";
  const SegmentStats& ts = rec.result.segmentation.stats;
  const double pts = static_cast<double>(std::max<long long>(1, ts.points));
  r += "## Planes: the paper's Table I\n\n";
  r += "| stage | parameter | the paper | this run |\n|---|---|---|---|\n";
  r += "| initial | scene points | 32400 | " + std::to_string(ts.points) + " |\n";
  r += "| | initial planes | 56 | " + std::to_string(ts.initial_planes) + " |\n";
  r += "| | discarded points | 6510 (40%) | " + std::to_string(ts.initial_discarded) + " (" + Pct(double(ts.initial_discarded), pts) + ") |\n";
  r += "| simplification | vicinity | 18 planes | " + std::to_string(ts.vicinity_planes) + " planes |\n";
  r += "| | occupation | 15 planes | " + std::to_string(ts.occupation_planes) + " planes |\n";
  r += "| | found among the discarded points (ours) | | " + std::to_string(ts.residual_planes) + " planes |\n";
  r += "| final result | located planes | 14 | " + std::to_string(ts.final_planes) + " |\n";
  r += "| | discarded points | 4120 (25.4%) | " + std::to_string(ts.final_discarded) + " (" + Pct(double(ts.final_discarded), pts) + ") |\n\n";
  constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;
  r += "## Planes against the ground truth (Hoover et al. 1996, T = " + Fixed(score.tolerance, 1) + ")\n\n";
  r += "| | this run | the paper | floor |\n|---|---|---|---|\n";
  r += "| true planes with at least " + std::to_string(score.min_true_points) + " returns | " + std::to_string(score.true_regions) + " | 18 in the scene | |\n";
  r += "| correctly detected | " + std::to_string(score.correct) + " (" + Pct(score.correct, score.true_regions) + ") | about 80% located | at least 95% |\n";
  r += "| over- / under-segmented, missed, noise | " + std::to_string(score.over) + " / " + std::to_string(score.under) + ", " +
       std::to_string(score.missed) + ", " + std::to_string(score.noise) + " | | |\n";
  r += "| mean normal error | " + Fixed(score.mean_normal_error_rad * kRadToDeg, 3) + " deg (max " + Fixed(score.max_normal_error_rad * kRadToDeg, 3) + ") | | at most 0.5 deg |\n";
  r += "| mean offset error | " + Fixed(score.mean_offset_error_m * 1000, 1) + " mm (max " + Fixed(score.max_offset_error_m * 1000, 1) + ") | | at most 10 mm |\n";
  r += "| mean dimension error (true extents of the pieces seen whole) | " + Fixed(score.mean_dimension_error_m * 1000, 1) + " mm (max " + Fixed(score.max_dimension_error_m * 1000, 1) + ") | under 4 cm | at most 20 mm |\n";
  r += "| returns on true planes discarded | " + Pct(double(score.on_true_planes_discarded), double(score.on_true_planes)) + " | | at most 10% |\n";
  r += "| free-form returns put on planes | " + Pct(double(score.free_form_on_planes), double(score.free_form)) + " | | at most 10% |\n\n";
  r += "Reconstruction timing: assembly " + Fixed(rec.assemble_s, 3) + " s, normals " + Fixed(rec.result.normals_s, 3) +
       " s, grouping " + Fixed(rec.result.segment_s, 3) + " s (growing " + Fixed(ts.grow_s, 3) + ", vicinity " + Fixed(ts.vicinity_s, 3) +
       ", occupation " + Fixed(ts.occupation_s, 3) + ", among the discarded " + Fixed(ts.residual_s, 3) + ", final " + Fixed(ts.final_s, 3) + "), regions and contours " +
       Fixed(rec.result.regions_s, 3) + " s, writing " + Fixed(rec.write_s, 3) +
       " s. Outputs: `recon/labels.ply`, `recon/planes.json` (planes with their region polygons), `recon/model.wrl` "
       "(VRML 2.0), `recon/model.obj` (with `model.mtl`), `recon/stats.json`.\n\n";
  if (metrics.contains("range_calibration")) {
    const json& rc = metrics["range_calibration"];
    r += "## Scanner range calibration against the device's true systematic error\n\n";
    r += "Before the sweeps the scanner stood level in front of a flat wall at " + std::to_string(rc["distances_m"].size()) +
         " known distances (0.5 to " + Fixed(rc["distances_m"].back().get<double>(), 1) + " m, " +
         std::to_string(rc["lines_per_distance"].get<int>()) + " scan lines each); the bias (measured minus true range) was fitted as a "
         "piecewise-linear curve of range and the reconstruction corrects every range by it (recon/range_calib.h). "
         "Without it (`--set laser.range_calibration_distances=0`) each station's cloud is stretched about its own origin by the "
         "device's range-dependent error and registration cannot tell that from the distance between stations "
         "(docs/registration.md).\n\n";
    r += "| | this run |\n|---|---|\n";
    r += "| true systematic error, largest | " + Fixed(1000 * rc["true_bias_max_abs_m"].get<double>(), 1) + " mm |\n";
    r += "| fitted curve against it, RMS (largest) | " + Fixed(1000 * rc["bias_error_rms_m"].get<double>(), 2) + " mm (" +
         Fixed(1000 * rc["bias_error_max_abs_m"].get<double>(), 2) + " mm) over " +
         Fixed(rc["covered_range_m"][0].get<double>(), 2) + " to " + Fixed(rc["covered_range_m"][1].get<double>(), 2) + " m |\n";
    r += "| residual of the returns about the curve | " + Fixed(1000 * rc["residual_rms_m"].get<double>(), 2) + " mm RMS over " +
         std::to_string(rc["samples"].get<size_t>()) + " returns |\n\n";
  }
  if (metrics.contains("camera_calibration") && metrics["camera_calibration"].contains("views_used")) {
    const json& cc = metrics["camera_calibration"];
    r += "## Camera calibration against the true camera\n\n";
    r += "The rig's webcam calibrated (Zhang's planar method) from " + std::to_string(cc["views_used"].get<int>()) +
         " rendered photographs of a 9 x 6 chessboard; the texturing uses the calibrated camera.\n\n";
    r += "| | error | floor |\n|---|---|---|\n";
    r += "| fx, fy | " + Fixed(100 * cc["fx_relative_error"].get<double>(), 3) + "%, " + Fixed(100 * cc["fy_relative_error"].get<double>(), 3) +
         "% | within 0.3% |\n";
    r += "| principal point | (" + Fixed(cc["cx_error_px"].get<double>(), 3) + ", " + Fixed(cc["cy_error_px"].get<double>(), 3) +
         ") px | within 1 px |\n";
    r += "| k1, k2 | " + Fixed(cc["k1_error"].get<double>(), 4) + ", " + Fixed(cc["k2_error"].get<double>(), 4) + " | |\n";
    r += "| reprojection RMS | " + Fixed(cc["reprojection_rms_px"].get<double>(), 3) + " px | at most 0.3 px |\n\n";
  }
  if (mosaic && mosaic8) {
    r += "## Mosaic registration against the true homographies\n\n";
    r += "Neighbouring photographs of each tilt row (" + std::to_string(mosaic->pairs.size()) +
         " pairs): a 4-point homography from corners placed up to 3 px off (the paper's manual step), refined by "
         "Levenberg-Marquardt on the luminance error (eq. 11-13), against the homography of the true poses. A pair whose "
         "result is too uncertain (too little texture) is refused.\n\n";
    r += "| model | pairs accepted | RMS, accepted pairs | RMS, every pair | floor |\n|---|---|---|---|---|\n";
    for (const auto* ms : {&*mosaic, &*mosaic8})
      r += std::string(ms == &*mosaic ? "| camera turn K R K^-1, 3 angles" : "| 8-parameter homography (the paper's)") + " | " +
           std::to_string(ms->pairs.size() - static_cast<size_t>(ms->failed)) + " of " + std::to_string(ms->pairs.size()) + " | " +
           Fixed(ms->rms_px, 3) + " px | " + Fixed(ms->all_rms_px, 3) + " px | at most 0.3 px |\n";
    r += "\n";
  }
  if (tex_score) {
    const TextureResult& tr = *rec.textures;
    size_t frames = 0;
    for (const Station& st : ds.stations) frames += st.shots.size();
    r += "## Textures against the true textures\n\n";
    r += std::to_string(frames) + " photographs (" + std::to_string(out.options.sim.camera.camera.width) + " x " +
         std::to_string(out.options.sim.camera.camera.height) + ", " + std::to_string(out.options.sim.camera.pans) + " pans x " +
         std::to_string(out.options.sim.camera.tilts) + " tilts per station), rendered in " + Fixed(out.result.render_wall_s, 2) +
         " s; textures at " + Fixed(out.options.recon.texture.pixels_per_m, 0) + " texels/m, gain-compensated over " +
         std::to_string(tr.overlap_pairs) + " overlapping pairs and blended (eq. 14) in " + Fixed(tr.seconds, 2) +
         " s. One brightness scale for the whole model: " + Fixed(tex_score->scale, 3) + ".\n\n";
    r += "| | this run | floor |\n|---|---|---|\n";
    r += "| PSNR, textured walls, floor and ceiling | " + Fixed(tex_score->psnr_db, 2) + " dB over " + std::to_string(tex_score->texels) + " texels | at least 28 dB |\n";
    r += "| SSIM, the same | " + Fixed(tex_score->ssim, 3) + " | at least 0.85 |\n\n";
    if (metrics.contains("view_orientations")) {
      const json& vo = metrics["view_orientations"];
      r += "Before texturing, the photographs' orientations were refined by aligning neighbouring photographs (the camera-turn "
           "model, " + std::to_string(vo["pairs_used"].get<int>()) + " of " + std::to_string(vo["pairs_tried"].get<int>()) +
           " pairs accepted, " + std::to_string(vo["views_refined"].get<int>()) + " of " + std::to_string(vo["views"].get<size_t>()) +
           " photographs refined): orientation error against the true cameras " + Fixed(vo["rms_error_before_deg"].get<double>(), 3) +
           " deg RMS (worst " + Fixed(vo["max_error_before_deg"].get<double>(), 3) + ") from the poses, " +
           Fixed(vo["rms_error_after_deg"].get<double>(), 3) + " deg RMS (worst " + Fixed(vo["max_error_after_deg"].get<double>(), 3) +
           ") refined (simulated pointing error of the pan-tilt unit: " +
           Fixed(out.options.sim.camera.pointing_error_rad * kDegPerRad, 2) + " deg, 1 sigma).\n\n";
    }
    r += "| plane | true plane | texels | PSNR (dB) | SSIM | recovered (left), true (right) |\n|---|---|---|---|---|---|\n";
    for (const auto& p : tex_score->planes)
      r += "| " + std::to_string(p.plane) + " | " + gt.planes[p.true_plane].name + (p.true_textured ? "" : " (flat colour)") + " | " +
           std::to_string(p.texels) + " | " + Fixed(p.psnr_db, 2) + " | " + Fixed(p.ssim, 3) + " | ![plane " + std::to_string(p.plane) +
           "](report/plane_" + std::to_string(p.plane) + ".png) |\n";
    r += "\nTextured model: `recon/model.wrl` (ImageTexture), `recon/model.obj` (map_Kd), textures in `recon/textures/`.\n\n";
  }
  WriteFileAtomic(args.out / "report.md", r);
  std::printf("results: %s (report.md, metrics.json, run.json; dataset manifest.json)\n", args.out.string().c_str());
  return 0;
}

int RunSceneGenerate(const sim::CorridorSpec& spec, uint64_t seed, const fs::path& out) {
  const sim::Scene scene = sim::GenerateCorridor(spec, seed);
  const std::string yaml = "# generated by envrecon scene generate --seed " + std::to_string(seed) + "\n" + sim::SceneToYaml(scene);
  // Check that what we wrote reads back before we claim it.
  sim::ParseScene(yaml, out.string(), out.parent_path());
  if (!out.parent_path().empty()) fs::create_directories(out.parent_path());
  WriteFileAtomic(out, yaml);
  const GroundTruth gt = sim::SceneGroundTruth(scene);
  std::printf("wrote %s: %zu objects, %zu surfaces, %zu planes, %zu stations\n", out.string().c_str(), scene.objects.size(),
              gt.surfaces.size(), gt.planes.size(), scene.stations.size());
  return 0;
}

int RunSceneCheck(const std::string& path) {
  const sim::Scene scene = LoadSceneArg(path);
  const GroundTruth gt = sim::SceneGroundTruth(scene);
  std::printf("%s: scene '%s', %zu materials, %zu objects, %zu surfaces, %zu planes, %zu stations\n",
              path.empty() ? "(embedded)" : path.c_str(), scene.name.c_str(), scene.materials.size(), scene.objects.size(),
              gt.surfaces.size(), gt.planes.size(), scene.stations.size());
  for (const PlaneTruth& p : gt.planes)
    std::printf("  plane %2d %-20s n=(%+.3f %+.3f %+.3f) d=%+.3f m, %zu piece(s)\n", p.id, p.name.c_str(), p.normal.x(),
                p.normal.y(), p.normal.z(), p.d, p.polygons.size());
  return 0;
}

std::string VersionString() {
  return std::string("envrecon ") + ENVRECON_VERSION + " (" + GitCommit() + "), Embree " + RTC_VERSION_STRING;
}

}  // namespace envrecon::app
