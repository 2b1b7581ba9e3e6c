// simulate, reconstruct, evaluate, run, scene: the library's calls, their
// summary lines and run.json.
#include "app/commands.h"

#include <unistd.h>

#include <cstdio>
#include <memory>
#include <numbers>

#include "eval/settings.h"
#include "eval/evaluate.h"
#include "eval/folder_report.h"
#include "eval/experiment.h"
#include "recon/base/error.h"
#include "recon/base/json_io.h"
#include "recon/base/version.h"
#include "recon/io/recon_files.h"
#include "recon/io/scan3dtk.h"
#include "recon/io/bag.h"
#include "recon/pipeline.h"
#include "sim/furniture.h"
#include "sim/scene_generate.h"
#include "sim/scene_io.h"
#include "sim/simulate_dataset.h"

namespace envrecon::app {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string Pct(double num, double den) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f%%", den > 0 ? 100.0 * num / den : 0.0);
  return buf;
}

// run.json's provenance: the command, when, the inputs, the effective
// configuration of `scope` and the versions.
json Provenance(const std::string& command, const CommonArgs& args, const Options& options, unsigned scope) {
  json run = {{"command", command}, {"utc", UtcNow()}};
  if (scope & kSimulation) {
    run["seed"] = args.seed;
    run["scene"] = args.input.empty() ? std::string("(embedded) cartif_corridor") : args.input;
  } else {
    run["input"] = args.input;
  }
  if (args.allow_partial) run["allow_partial"] = true;
  if (args.frames_3dtk) run["frames_3dtk"] = true;
  run["config_file"] = args.config_file;
  run["settings"] = args.settings;
  run["config"] = EffectiveConfig(options, scope);
  run["versions"] = sim::Versions();
  return run;
}

// An imported dataset goes into a new or empty folder only: never mixed
// with other files. Checked before anything is read.
void CheckNewDatasetDir(const fs::path& out) {
  if (fs::exists(out) && !(fs::is_directory(out) && fs::is_empty(out)))
    throw InputError(out.string() + ": exists and is not an empty directory; the dataset needs a new one");
}

// What a simulation adds to run.json.
void AddSimulation(json& run, const sim::SimulationRun& s) {
  run["simulation"] = sim::ToJson(s.result.stats);
  run["photographs"] = {{"frames", s.result.images.size()}, {"render_wall_s", s.result.render_wall_s}};
  run["dataset_write_s"] = s.write_s;
  if (!s.camera_calibration.is_null()) run["camera_calibration"] = s.camera_calibration;
  if (!s.range_calibration.is_null()) run["range_calibration"] = s.range_calibration;
}

}  // namespace

std::string RunJsonText(const json& run) { return run.dump(2, ' ', false, json::error_handler_t::replace) + "\n"; }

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

Options BuildOptions(const CommonArgs& args, unsigned scope) {
  Options o;
  if (!args.config_file.empty()) ApplyConfigFile(o, args.config_file, scope);
  for (const std::string& s : args.settings) ApplySetting(o, s, scope);
  return o;
}

int RunSimulate(const CommonArgs& args) {
  const sim::Scene scene = sim::LoadSceneOrEmbedded(args.input);
  const Options options = BuildOptions(args, kSimulation);
  CheckOptions(options, kSimulation);
  PrepareOutputDir(args.out);
  const sim::SimulationRun s = sim::SimulateDataset(scene, options.sim, args.seed, args.out,
                                                    std::string("envrecon ") + Version() + " simulate", MakeProgress(args.quiet));
  json run = Provenance("simulate", args, options, kSimulation);
  AddSimulation(run, s);
  WriteFileAtomic(args.out / "run.json", RunJsonText(run));
  const sim::SimStats& st = s.result.stats;
  std::printf("wrote %s: %zu stations, %lld beams, %s returns; ray casting %.3f s (%.1f M rays/s per core)\n",
              args.out.string().c_str(), s.result.dataset.stations.size(), st.beams, Pct(double(st.returns), double(st.beams)).c_str(),
              st.cast_wall_s, st.cast_cpu_s > 0 ? st.rays / st.cast_cpu_s / 1e6 : 0.0);
  return 0;
}

int RunReconstruct(const CommonArgs& args) {
  Options options = BuildOptions(args, kReconstruction);
  options.recon.allow_partial = args.allow_partial;
  options.recon.frames_3dtk = args.frames_3dtk;
  CheckOptions(options, kReconstruction);
  CheckOutputDir(args.out);
  const Reconstruction r = Reconstruct(args.input, options.recon);
  if (!r.success) throw InputError("reconstruction failed: " + r.message);
  PrepareOutputDir(args.out);
  WriteReconstruction(r, args.out, options.recon.threads);
  WriteFileAtomic(args.out / "run.json", RunJsonText(Provenance("reconstruct", args, options, kReconstruction)));
  for (const auto& [name, lines] : r.partial_stations)
    std::fprintf(stderr, "envrecon: station %s is incomplete (%zu lines): reconstructed as it is (--allow-partial)\n", name.c_str(), lines);
  if (r.cloud.non_finite_skipped > 0)
    std::fprintf(stderr, "envrecon: %zu points of %s were not finite (NaN, inf): left out\n", r.cloud.non_finite_skipped,
                 args.input.c_str());
  const SegmentStats& s = r.segmentation.stats;
  size_t regions = 0;
  for (const auto& pr : r.regions) regions += pr.regions.size();
  std::printf("wrote %s: %lld points, planes %lld initial -> %lld vicinity -> %lld occupation (+%lld among the "
              "discarded) -> %lld final (%zu regions), %lld discarded (%s); normals %.3f s, grouping %.3f s, regions %.3f s\n",
              args.out.string().c_str(), s.points, s.initial_planes, s.vicinity_planes, s.occupation_planes,
              s.residual_planes, s.final_planes, regions, s.final_discarded, Pct(double(s.final_discarded), double(s.points)).c_str(),
              r.times.normals_s, r.times.segment_s, r.times.regions_s);
  return 0;
}

int RunExport3dtk(const std::string& dataset_dir, const fs::path& out, bool quiet) {
  const Dataset ds = ReadDataset(dataset_dir);
  const std::vector<Scan3dtk> scans = ScansFromDataset(ds);
  Write3dtkDirectory(out, scans);
  if (quiet) return 0;
  size_t points = 0;
  for (const Scan3dtk& s : scans) points += s.points.size();
  std::printf("wrote %s: %zu scans, %zu points, in 3DTK's frames (left-handed, cm)\n", out.string().c_str(), scans.size(),
              points);
  for (size_t k = 0; k < scans.size(); ++k)
    std::printf("  %s: station %s\n", Scan3dtkFileName(scans[k].number, "").c_str(), ds.stations[k].name.c_str());
  return 0;
}

int RunImport3dtk(const std::string& scan_dir, const std::string& rig_file, const fs::path& out, bool frames, bool quiet) {
  CheckNewDatasetDir(out);
  const Rig rig = ReadRigJson(rig_file);
  const std::vector<Scan3dtk> scans = Read3dtkDirectory(scan_dir, {.frames = frames});
  Import3dtkReport report;
  Dataset ds = DatasetFrom3dtk(scans, rig, &report);
  ds.created_by = std::string("envrecon ") + Version() + " import 3dtk";
  WriteDataset(ds, out);
  const json run = {{"command", "import 3dtk"}, {"utc", UtcNow()},         {"input", scan_dir},
                    {"rig", rig_file},         {"frames", frames},        {"points", report.points},
                    {"no_range_points", report.no_range},
                    {"max_beam_offset_rad", report.max_beam_offset_rad}, {"versions", sim::Versions()}};
  WriteFileAtomic(out / "run.json", RunJsonText(run));
  if (quiet) return 0;
  size_t lines = 0;
  for (const Station& st : ds.stations) lines += st.lines.size();
  std::printf("wrote %s: %zu stations, %zu scan lines, %zu points on the rig's grid (largest offset from a beam %.4f deg)",
              out.string().c_str(), ds.stations.size(), lines, report.points, report.max_beam_offset_rad * 180 / std::numbers::pi);
  if (report.no_range) std::printf(", %zu points at the origin left out", report.no_range);
  std::printf("\n");
  return 0;
}

int RunExportBag(const std::string& dataset_dir, const fs::path& out, const BagExportOptions& options, bool quiet) {
  const Dataset ds = ReadDataset(dataset_dir);
  ExportBag(ds, out, options);
  if (quiet) return 0;
  size_t lines = 0;
  for (const Station& st : ds.stations) lines += st.lines.size();
  std::printf("wrote %s: %zu stations, %zu LaserScans on %s, the tilt as %s on %s and as tf %s <- %s, stations as tf %s <- %s\n",
              out.string().c_str(), ds.stations.size(), lines, options.scan_topic.c_str(), options.tilt_joint.c_str(),
              options.joint_topic.c_str(), options.base_frame.c_str(), options.tilt_frame.c_str(), options.fixed_frame.c_str(),
              options.base_frame.c_str());
  return 0;
}

int RunImportBag(const ImportBagArgs& a) {
  CheckNewDatasetDir(a.out);
  BagImportOptions o = a.options;
  if (!a.rig_file.empty()) o.rig = ReadRigJson(a.rig_file);
  BagImportReport report;
  Dataset ds = ImportBag(a.bag, o, &report);
  ds.created_by = std::string("envrecon ") + Version() + " import bag";
  WriteDataset(ds, a.out);
  const json run = {{"command", "import bag"},
                    {"utc", UtcNow()},
                    {"input", a.bag},
                    {"scan_topic", o.scan_topic},
                    {"tilt_joint", o.tilt_joint},
                    {"tilt_frame", o.tilt_frame},
                    {"base_frame", o.base_frame},
                    {"fixed_frame", o.fixed_frame},
                    {"rig", a.rig_file},
                    {"station_gap_s", o.station_gap_s},
                    {"scans", report.scans},
                    {"lines", report.lines},
                    {"skipped_no_tilt", report.skipped_no_tilt},
                    {"skipped_no_pose", report.skipped_no_pose},
                    {"skipped_moving", report.skipped_moving},
                    {"reordered", report.reordered},
                    {"first_skip", report.first_skip_reason},
                    {"versions", sim::Versions()}};
  WriteFileAtomic(a.out / "run.json", RunJsonText(run));
  const size_t skipped = report.skipped_no_tilt + report.skipped_no_pose + report.skipped_moving;
  if (skipped) std::fprintf(stderr, "envrecon: %zu of %zu scans left out; the first: %s\n", skipped, report.scans, report.first_skip_reason.c_str());
  if (report.reordered) std::fprintf(stderr, "envrecon: %s: the scans were not in stamp order in the bag; taken in stamp order\n", a.bag.c_str());
  if (!a.quiet)
    std::printf("wrote %s: %zu stations, %zu scan lines of %zu scans (%d beams, %s)\n", a.out.string().c_str(), ds.stations.size(),
                report.lines, report.scans, ds.rig.scanner.Beams(), ToString(ds.rig.scanner.units).c_str());
  return 0;
}

int RunReport(const std::string& recon_dir, const std::string& dataset, const fs::path& out, bool quiet) {
  const eval::FolderReportResult r = eval::WriteFolderReport(recon_dir, dataset, out);
  if (!quiet)
    std::printf("report: %s and %s with %zu pictures (%s)\n", r.markdown.string().c_str(), r.html.string().c_str(), r.pictures,
                r.scored ? "scored against the ground truth" : "no ground truth: not scored");
  return 0;
}

int RunEvaluate(const std::string& dataset, const std::string& recon_dir, const fs::path& out, bool quiet, bool allow_partial) {
  const eval::Evaluation e = eval::EvaluateFolders(dataset, recon_dir, allow_partial);
  fs::create_directories(out);
  WriteFileAtomic(out / "metrics.json", eval::ToJson(e).dump(2) + "\n");
  if (quiet) return 0;
  if (e.texture && e.texture->texels == 0) std::printf("textures: the scene has no textured true planes the model's textures cover: not scored\n");
  else if (e.texture)
    std::printf("textures: PSNR %.2f dB, SSIM %.3f over %lld texels of textured true planes\n", e.texture->psnr_db,
                e.texture->ssim, e.texture->texels);
  if (!e.object_meshes.empty()) {
    int floored = 0, met = 0;
    for (const ObjectMeshScore& s : e.object_meshes)
      if (s.Floored()) ++floored, met += s.MeetsFloors();
    std::printf("free-form objects' meshes: %zu true objects reached; of the %d seen by 500 or more returns from one station, %d have "
                "F at least 0.75 at 1 cm and 0.90 at 2 cm (metrics.json objects.meshes)\n",
                e.object_meshes.size(), floored, met);
  }
  if (!e.object_textures.empty()) {
    const eval::ObjectTextureMeans m = eval::MeanOfObjectViews(e.object_textures);
    std::printf("free-form objects' textures: PSNR %.2f dB, SSIM %.3f, the mean over the %d of %zu views from the stations' photographs "
                "that show the model's objects\n",
                m.psnr_db, m.ssim, m.views, e.object_textures.size());
  }
  const eval::HooverScore& h = e.planes;
  std::printf("wrote %s: %d of %d true planes correct (T = %.1f), %d over, %d under, %d missed, %d noise\n",
              (out / "metrics.json").string().c_str(), h.correct, h.true_regions, h.tolerance, h.over, h.under, h.missed,
              h.noise);
  return 0;
}

int RunExperiment(const CommonArgs& args) {
  const sim::Scene scene = sim::LoadSceneOrEmbedded(args.input);
  eval::ExperimentOptions o;
  const Options options = BuildOptions(args, kSimulation | kReconstruction);
  CheckOptions(options, kSimulation | kReconstruction);
  o.sim = options.sim, o.recon = options.recon, o.seed = args.seed;
  PrepareOutputDir(args.out);
  eval::ExperimentHooks hooks;
  hooks.progress = MakeProgress(args.quiet);
  // run.json as soon as the dataset is there: the folder is ours from then on.
  hooks.dataset_written = [&](const sim::SimulationRun& s) {
    json run = Provenance("run", args, options, kSimulation | kReconstruction);
    AddSimulation(run, s);
    WriteFileAtomic(args.out / "run.json", RunJsonText(run));
  };
  eval::RunExperiment(scene, o, args.out, hooks);
  std::printf("results: %s (report.md, metrics.json, run.json; dataset manifest.json)\n", args.out.string().c_str());
  return 0;
}

int RunSceneGenerate(const sim::CorridorSpec& spec, uint64_t seed, const fs::path& out, bool quiet) {
  const sim::Scene scene = sim::GenerateCorridor(spec, seed);
  const std::string yaml = "# generated by envrecon scene generate --seed " + std::to_string(seed) + "\n" + sim::SceneToYaml(scene);
  if (!out.parent_path().empty()) fs::create_directories(out.parent_path());
  // The furniture's OBJ files beside it; then check that what we wrote reads back before we claim it.
  const std::vector<std::string> meshes = sim::WriteFurnitureFiles(scene, out.parent_path());
  sim::ParseScene(yaml, out.string(), out.parent_path());
  WriteFileAtomic(out, yaml);
  const GroundTruth gt = sim::SceneGroundTruth(scene);
  if (quiet) return 0;
  std::printf("wrote %s: %zu objects, %zu surfaces, %zu planes, %zu stations\n", out.string().c_str(), scene.objects.size(),
              gt.surfaces.size(), gt.planes.size(), scene.stations.size());
  for (const std::string& m : meshes) std::printf("  mesh %s\n", (out.parent_path() / m).string().c_str());
  return 0;
}

int RunSceneCheck(const std::string& path, bool quiet) {
  const sim::Scene scene = sim::LoadSceneOrEmbedded(path);
  const GroundTruth gt = sim::SceneGroundTruth(scene);
  if (quiet) return 0;
  std::printf("%s: scene '%s', %zu materials, %zu objects, %zu surfaces, %zu planes, %zu stations\n",
              path.empty() ? "(embedded)" : path.c_str(), scene.name.c_str(), scene.materials.size(), scene.objects.size(),
              gt.surfaces.size(), gt.planes.size(), scene.stations.size());
  for (const PlaneTruth& p : gt.planes)
    std::printf("  plane %2d %-20s n=(%+.3f %+.3f %+.3f) d=%+.3f m, %zu piece(s)\n", p.id, p.name.c_str(), p.normal.x(),
                p.normal.y(), p.normal.z(), p.d, p.polygons.size());
  return 0;
}

std::string VersionString() { return VersionLine() + ", Embree " + sim::Versions()["embree"].get<std::string>(); }

}  // namespace envrecon::app
