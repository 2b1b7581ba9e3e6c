#include "eval/evaluate.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <set>

#include "eval/figures.h"
#include "recon/base/error.h"
#include "recon/base/json_io.h"
#include "recon/data/dataset.h"
#include "recon/io/image_io.h"
#include "recon/io/recon_files.h"
#include "sim/scene_io.h"
#include "recon/data/cloud.h"

namespace envrecon::eval {
using nlohmann::json;

namespace {

constexpr double kDegPerRad = 180.0 / std::numbers::pi;

}  // namespace

HooverScore ScoreLabelledPoints(const GroundTruth& gt, const std::vector<int32_t>& truth,
                                const std::vector<Eigen::Vector3d>& true_points,
                                const std::vector<Eigen::Vector3d>& points, const std::vector<int32_t>& labels,
                                const std::vector<Plane>& planes, const std::vector<Eigen::Vector3d>* viewpoints,
                                const std::string& where) {
  if (labels.size() != truth.size() || points.size() != truth.size() || true_points.size() != truth.size())
    throw InputError(where + ": has " + std::to_string(points.size()) + " points with " + std::to_string(labels.size()) +
                     " plane labels, the ground truth " + std::to_string(truth.size()) + " returns");
  for (int32_t l : labels)
    if (l < -1 || l >= static_cast<int32_t>(planes.size()))
      throw InputError(where + ": plane label " + std::to_string(l) + " names no plane (there are " +
                       std::to_string(planes.size()) + ")");
  HooverScore score = ScoreSegmentation(gt, truth, points, labels, planes);
  if (viewpoints && viewpoints->size() != points.size())
    throw InputError(where + ": has " + std::to_string(points.size()) + " points, the cloud " +
                     std::to_string(viewpoints->size()) + " viewpoints");
  ScoreDimensions(score, gt, truth, true_points, ModelPoints(points, labels, planes, viewpoints), labels);
  return score;
}

HooverScore ScoreReconstruction(const GroundTruth& gt, const std::vector<int32_t>& truth,
                                const std::vector<Eigen::Vector3d>& true_points, const Reconstruction& r,
                                const std::vector<Eigen::Vector3d>* viewpoints) {
  return ScoreLabelledPoints(gt, truth, true_points, r.cloud.points, r.segmentation.label, r.segmentation.planes, viewpoints,
                             "the reconstruction");
}

HooverScore ScoreReconstruction(const GroundTruth& gt, const std::vector<int32_t>& truth,
                                const std::vector<Eigen::Vector3d>& true_points, const ReconFolder& f,
                                const std::vector<Eigen::Vector3d>* viewpoints) {
  return ScoreLabelledPoints(gt, truth, true_points, f.points, f.labels, f.Planes(), viewpoints,
                             (f.dir / "labels.ply").string());
}

HooverScore ScoreDatasetPlanes(const Dataset& ds, const ReconFolder& folder) {
  if (!ds.truth) throw InputError("the dataset has no ground truth: evaluate needs a simulated (or emulated) dataset");
  if (ds.truth->stations.size() != ds.stations.size())
    throw InputError("the dataset's ground truth has " + std::to_string(ds.truth->stations.size()) + " stations, the dataset " +
                     std::to_string(ds.stations.size()));
  Dataset truly_posed = ds;
  for (size_t s = 0; s < ds.stations.size(); ++s) truly_posed.stations[s].world_from_robot = ds.truth->stations[s].world_from_robot;
  const Cloud cloud = AssembleCloud(truly_posed);
  const std::vector<Eigen::Vector3d> viewpoints = cloud.ViewpointPerPoint();
  return ScoreReconstruction(*ds.truth, TruthSurfaces(ds), TruthPoints(truly_posed, cloud), folder, &viewpoints);
}

PoseError PoseDifference(const Eigen::Isometry3d& estimate, const Eigen::Isometry3d& truth) {
  return {(estimate.translation() - truth.translation()).norm(),
          Eigen::AngleAxisd(estimate.linear().transpose() * truth.linear()).angle()};
}

PoseScore ScorePoses(const Dataset& ds, const std::vector<StationPose>& registered) {
  if (!ds.truth || ds.truth->stations.size() != ds.stations.size())
    throw InputError("the dataset has no ground truth of its station poses");
  if (!registered.empty() && registered.size() != ds.stations.size())
    throw InputError("registration.json has " + std::to_string(registered.size()) + " stations, the dataset " +
                     std::to_string(ds.stations.size()));
  PoseScore score;
  score.registered = !registered.empty();
  for (size_t s = 0; s < ds.stations.size(); ++s) {
    const Station& st = ds.stations[s];
    if (score.registered && registered[s].name != st.name)
      throw InputError("registration.json: station " + std::to_string(s) + " is " + registered[s].name +
                       ", not the dataset's station " + st.name);
    const Eigen::Isometry3d& truth = ds.truth->stations[s].world_from_robot;
    StationPoseScore e{st.name, st.pose_source, PoseDifference(st.world_from_robot, truth),
                       PoseDifference(score.registered ? registered[s].registered : st.world_from_robot, truth)};
    score.worst_before.translation_m = std::max(score.worst_before.translation_m, e.before.translation_m);
    score.worst_before.rotation_rad = std::max(score.worst_before.rotation_rad, e.before.rotation_rad);
    score.worst_after.translation_m = std::max(score.worst_after.translation_m, e.after.translation_m);
    score.worst_after.rotation_rad = std::max(score.worst_after.rotation_rad, e.after.rotation_rad);
    score.stations.push_back(e);
  }
  return score;
}

std::optional<CameraScore> ScoreCamera(const Dataset& ds) {
  if (!ds.rig.camera || !ds.truth || !ds.truth->camera) return std::nullopt;
  const PinholeCamera& c = ds.rig.camera->camera;
  const PinholeCamera& t = ds.truth->camera->camera;
  return CameraScore{c.fx / t.fx - 1, c.fy / t.fy - 1, c.cx - t.cx, c.cy - t.cy, c.k1 - t.k1, c.k2 - t.k2};
}

ViewOrientationScore ScoreViewOrientations(const Dataset& ds, const ViewsRecord& views) {
  if (!ds.truth) throw InputError("the dataset has no ground truth of its photographs");
  std::vector<const ShotTruth*> truth;
  std::vector<const CameraShot*> shots;
  for (size_t s = 0; s < ds.stations.size() && s < ds.truth->stations.size(); ++s)
    for (size_t k = 0; k < ds.stations[s].shots.size() && k < ds.truth->stations[s].shots.size(); ++k)
      shots.push_back(&ds.stations[s].shots[k]), truth.push_back(&ds.truth->stations[s].shots[k]);
  if (views.views.size() != shots.size())
    throw InputError("views.json has " + std::to_string(views.views.size()) + " views, the dataset's truth " +
                     std::to_string(shots.size()) + " photographs");
  ViewOrientationScore v;
  v.views = shots.size();
  v.pairs_tried = views.pairs_tried, v.pairs_used = views.pairs_used, v.views_refined = views.views_refined;
  double sse[2] = {0, 0}, worst[2] = {0, 0};
  for (size_t i = 0; i < shots.size(); ++i) {
    if (views.views[i].file != shots[i]->file)
      throw InputError("views.json: view " + std::to_string(i) + " is " + views.views[i].file + ", not the dataset's photograph " +
                       shots[i]->file);
    const Eigen::Isometry3d est[2] = {views.views[i].start, views.views[i].used};
    for (int k = 0; k < 2; ++k) {
      const double r = Eigen::AngleAxisd(est[k].linear().transpose() * truth[i]->world_from_camera.linear()).angle() * kDegPerRad;
      sse[k] += r * r, worst[k] = std::max(worst[k], r);
    }
  }
  const double n = static_cast<double>(std::max<size_t>(1, shots.size()));
  v.rms_before_deg = std::sqrt(sse[0] / n), v.max_before_deg = worst[0];
  v.rms_after_deg = std::sqrt(sse[1] / n), v.max_after_deg = worst[1];
  return v;
}

void EvaluateOptions::Check() const {
  if (!(mosaic_start_error_px >= 0 && mosaic_start_error_px <= 100))
    throw OptionError("evaluate: the mosaics' start error must be in [0, 100] px");
}

Evaluation Evaluate(const Dataset& ds, const ReconFolder& folder, const std::vector<PlaneTexture>& textures,
                    const sim::Scene* scene, const ImageSource& images, const EvaluateOptions& o) {
  o.Check();
  if (!textures.empty() && !scene) throw InputError("the textures are scored against the scene's, and no scene was given");
  size_t shots = 0;
  for (const Station& st : ds.stations) shots += st.shots.size();
  const bool mosaics = ds.rig.camera && ds.truth && ds.truth->camera && shots > 1;
  if (mosaics && !images) throw InputError("the mosaics are scored on the dataset's photographs, and none were given");
  Evaluation e;
  e.planes = ScoreDatasetPlanes(ds, folder);
  e.poses = ScorePoses(ds, folder.stations);
  e.camera = ScoreCamera(ds);
  if (folder.views) e.view_orientations = ScoreViewOrientations(ds, *folder.views);
  if (mosaics) {
    e.mosaic = ScoreMosaics(ds, images, o.mosaic_start_error_px, o.seed, 0, true);
    e.mosaic_8_parameter = ScoreMosaics(ds, images, o.mosaic_start_error_px, o.seed, 0, false);
  }
  if (!textures.empty()) e.texture = ScoreTextures(*scene, *ds.truth, e.planes, textures);
  // The spherical mosaics' settings, as the reconstruction wrote them, through the round trip.
  const std::filesystem::path objects_file = folder.dir / "objects.json";
  if (ds.rig.camera && images && !folder.dir.empty() && std::filesystem::exists(objects_file)) {
    const json oj = ReadJsonFile(objects_file);
    const JsonIn in(oj, objects_file.string());
    if (in.Has("spheres") && in["spheres"].Size() > 0) {
      const JsonIn s0 = in["spheres"].At(0);
      SphereMosaicOptions so;
      so.radius_px = s0["radius_px"].Num();
      so.theta_step = s0["dtheta_rad"].Num() * so.radius_px, so.phi_step = s0["dphi_rad"].Num() * so.radius_px;
      const std::string station = s0["station"].Str();
      // The station's photographs, posed as the texturing used them (views.json) or as the dataset gives them.
      std::vector<std::pair<std::string, Eigen::Isometry3d>> shots_of;
      for (const Station& st : ds.stations)
        if (st.name == station)
          for (const CameraShot& c : st.shots) {
            Eigen::Isometry3d pose = WorldFromCamera(ds.rig, st, c);
            if (folder.views)
              for (const ViewPose& vp : folder.views->views)
                if (vp.file == c.file) pose = vp.used;
            shots_of.emplace_back(c.file, pose);
          }
      SphereRoundTrip sum;
      int n = 0;
      for (size_t k = 0; k < shots_of.size(); k += std::max<size_t>(1, shots_of.size() / 4)) {
        const Image8 img = images(shots_of[k].first);
        const SphereRoundTrip t = SphereResampling({&img, ds.rig.camera->camera, shots_of[k].second, shots_of[k].first}, so);
        sum.radius_px = t.radius_px, sum.radius_over_image = t.radius_over_image, sum.theta_step = t.theta_step, sum.phi_step = t.phi_step;
        sum.pixels += t.pixels, sum.rms += t.rms, sum.psnr_db += t.psnr_db, ++n;
      }
      if (n) {
        sum.rms /= n, sum.psnr_db /= n;
        e.sphere = sum;
      }
    }
  }
  // The free-form objects' meshes against the true surfaces.
  if (o.object_meshes && scene && !folder.objects.empty()) {
    ObjectMeshScoreOptions so;
    so.seed = o.seed;
    e.object_meshes = ScoreObjectMeshes(*scene, ds, folder, so);
  }
  // The free-form objects' textures, rendered against the truth.
  if (o.object_textures && scene && ds.rig.camera && !folder.objects.empty())
    e.object_textures = ScoreObjectTextures(ds, folder, *scene, e.texture ? e.texture->scale : 1.0, &images);
  return e;
}

json ToJson(const HooverScore& h) {
  json matches = json::array();
  for (const auto& m : h.matches)
    matches.push_back({{"true_plane", m.true_plane}, {"plane", m.est_plane}, {"true_points", m.true_points},
                       {"points", m.est_points}, {"overlap", m.overlap}, {"normal_error_deg", m.normal_error_rad * kDegPerRad},
                       {"offset_error_m", m.offset_error_m}, {"dimensions_measured", m.dimensions_measured},
                       {"dimension_error_m", m.dimension_error_m}});
  const double on = static_cast<double>(std::max<long long>(1, h.on_true_planes));
  const double ff = static_cast<double>(std::max<long long>(1, h.free_form));
  return {{"tolerance", h.tolerance}, {"min_true_points", h.min_true_points},
          {"true_planes_scored", h.true_regions}, {"planes_found", h.est_regions},
          {"correct", h.correct}, {"over_segmented", h.over}, {"under_segmented", h.under},
          {"missed", h.missed}, {"noise", h.noise}, {"missed_planes", h.missed_planes},
          {"located_fraction", h.located_fraction()},
          {"mean_normal_error_deg", h.mean_normal_error_rad * kDegPerRad},
          {"max_normal_error_deg", h.max_normal_error_rad * kDegPerRad},
          {"mean_offset_error_m", h.mean_offset_error_m}, {"max_offset_error_m", h.max_offset_error_m},
          {"mean_dimension_error_m", h.mean_dimension_error_m}, {"max_dimension_error_m", h.max_dimension_error_m},
          {"returns", h.returns}, {"discarded", h.discarded},
          {"discarded_fraction", static_cast<double>(h.discarded) / std::max<long long>(1, h.returns)},
          {"returns_on_true_planes", h.on_true_planes},
          {"on_plane_discarded_fraction", h.on_true_planes_discarded / on},
          {"free_form_returns", h.free_form}, {"free_form_on_planes_fraction", h.free_form_on_planes / ff},
          {"correct_detections", matches}};
}

json ToJson(const PoseScore& p) {
  auto error = [](const PoseError& e) { return json{{"translation_error_m", e.translation_m}, {"rotation_error_deg", e.rotation_rad * kDegPerRad}}; };
  json stations = json::array();
  for (const StationPoseScore& s : p.stations)
    stations.push_back({{"name", s.name}, {"pose_source", ToString(s.pose_source)}, {"before", error(s.before)}, {"after", error(s.after)}});
  return {{"registered", p.registered},
          {"max_translation_error_before_m", p.worst_before.translation_m},
          {"max_rotation_error_before_deg", p.worst_before.rotation_rad * kDegPerRad},
          {"max_translation_error_after_m", p.worst_after.translation_m},
          {"max_rotation_error_after_deg", p.worst_after.rotation_rad * kDegPerRad},
          {"stations", stations}};
}

json ToJson(const CameraScore& c) {
  return {{"fx_relative_error", c.fx_relative}, {"fy_relative_error", c.fy_relative}, {"cx_error_px", c.cx_px},
          {"cy_error_px", c.cy_px}, {"k1_error", c.k1}, {"k2_error", c.k2}};
}

json ToJson(const ViewOrientationScore& v) {
  return {{"what", "each photograph's orientation against the true camera's: as the poses give it (before) and as the mosaic "
                   "alignment refined it for the texturing (after)"},
          {"views", v.views}, {"pairs_tried", v.pairs_tried}, {"pairs_used", v.pairs_used}, {"views_refined", v.views_refined},
          {"rms_error_before_deg", v.rms_before_deg}, {"max_error_before_deg", v.max_before_deg},
          {"rms_error_after_deg", v.rms_after_deg}, {"max_error_after_deg", v.max_after_deg}};
}

json ToJson(const MosaicScore& m, bool rotation_model) {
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

json ToJson(const TextureScore& t) {
  json planes = json::array();
  for (const auto& p : t.planes)
    planes.push_back({{"plane", p.plane}, {"true_plane", p.true_plane}, {"true_textured", p.true_textured},
                      {"texels", p.texels}, {"psnr_db", p.psnr_db}, {"ssim", p.ssim}});
  return {{"brightness_scale", t.scale}, {"textured_texels", t.texels}, {"psnr_db", t.psnr_db}, {"ssim", t.ssim},
          {"planes", planes}};
}

json ToJson(const Evaluation& e) {
  json m = {{"planes", ToJson(e.planes)}, {"poses", ToJson(e.poses)}};
  if (e.camera) m["camera_calibration"] = ToJson(*e.camera);
  if (e.view_orientations) m["view_orientations"] = ToJson(*e.view_orientations);
  if (e.mosaic) m["mosaic"] = ToJson(*e.mosaic, true);
  if (e.mosaic_8_parameter) m["mosaic_8_parameter"] = ToJson(*e.mosaic_8_parameter, false);
  if (e.texture) m["texture"] = ToJson(*e.texture);
  if (e.sphere)
    m["sphere"] = {{"radius_px", e.sphere->radius_px}, {"radius_over_image", e.sphere->radius_over_image},
                   {"theta_step", e.sphere->theta_step}, {"phi_step", e.sphere->phi_step},
                   {"round_trip_psnr_db", e.sphere->psnr_db}, {"round_trip_rms", e.sphere->rms}, {"round_trip_pixels", e.sphere->pixels}};
  if (!e.object_meshes.empty()) m["objects"]["meshes"] = ToJson(e.object_meshes);
  if (!e.object_textures.empty()) {
    m["objects"]["textures"] = ToJson(e.object_textures);
    AddObjectTextureMeans(e.object_textures, m["sphere"]);
  }
  return m;
}

json ToJson(const std::vector<ObjectView>& views) {
  json a = json::array();
  for (const ObjectView& v : views) {
    a.push_back({{"object", v.object}, {"view", v.view}, {"angle_deg", v.angle_deg}, {"pixels", v.pixels}, {"coverage", v.coverage},
                 {"scored_pixels", v.scored_pixels}, {"scored", v.Scored()}, {"psnr_db", v.psnr_db}, {"ssim", v.ssim},
                 {"psnr_all_pixels_db", v.psnr_all_db}, {"ssim_all_pixels", v.ssim_all}, {"planes_only_psnr_db", v.planes_only_psnr_db},
                 {"planes_only_ssim", v.planes_only_ssim}});
    if (std::isfinite(v.photo_psnr_db)) a.back()["photo_psnr_db"] = v.photo_psnr_db, a.back()["photo_ssim"] = v.photo_ssim;
  }
  return a;
}

ObjectTextureMeans MeanOfObjectViews(const std::vector<ObjectView>& views) {
  ObjectTextureMeans m;
  if (views.empty()) return m;
  // Over the views the model's objects cover (ObjectView::Scored): elsewhere there is no texture to score.
  for (const ObjectView& v : views)
    if (v.Scored()) m.psnr_db += v.psnr_db, m.ssim += v.ssim, ++m.views;
  if (m.views) m.psnr_db /= static_cast<double>(m.views), m.ssim /= static_cast<double>(m.views);
  return m;
}

void AddObjectTextureMeans(const std::vector<ObjectView>& views, json& sphere) {
  if (views.empty()) return;
  const ObjectTextureMeans m = MeanOfObjectViews(views);
  sphere["objects_texture_psnr_db"] = m.psnr_db;
  sphere["objects_texture_ssim"] = m.ssim;
  sphere["objects_texture_views"] = m.views;
}

Evaluation EvaluateFolders(const std::filesystem::path& dataset, const std::filesystem::path& recon_dir, bool allow_partial) {
  const Dataset ds = ReadDataset(dataset);
  for (const Station& st : ds.stations)
    if (st.acquiring && !allow_partial)
      throw InputError(dataset.string() + ": station " + st.name + " is incomplete (its acquisition stopped after " +
                       std::to_string(st.lines.size()) + " lines): `envrecon acquire --resume` completes it, or --allow-partial "
                       "scores what it has");
  if (!ds.truth)
    throw InputError(dataset.string() + ": the dataset has no ground truth: evaluate needs a simulated (or emulated) dataset");
  const ReconFolder folder = ReadReconstruction(recon_dir);
  const std::vector<PlaneTexture> textures = ReadTextures(folder);
  // The true scene: for the planes' textures, and for the free-form objects'.
  std::optional<sim::Scene> scene;
  if (!textures.empty() || !folder.objects.empty()) scene = sim::LoadScene(dataset / ds.truth->scene_file);
  return Evaluate(ds, folder, textures, scene ? &*scene : nullptr, [&](const std::string& f) { return ReadImage8(dataset / f); });
}

}  // namespace envrecon::eval
