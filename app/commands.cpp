#include "app/commands.h"

#include <embree3/rtcore_config.h>
#include <unistd.h>

#include <Eigen/Core>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iostream>

#include "app/config.h"
#include "eval/scan_metrics.h"
#include "recon/error.h"
#include "recon/json_io.h"
#include "recon/text_io.h"
#include "sim/scene_io.h"

#ifndef ENVRECON_VERSION
#define ENVRECON_VERSION "unknown"
#endif
#ifndef ENVRECON_GIT_COMMIT
#define ENVRECON_GIT_COMMIT "unknown"
#endif

namespace envrecon::app {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kRunFile = "run.json";

std::string UtcNow() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

json Versions() {
  return {{"envrecon", ENVRECON_VERSION},
          {"git_commit", ENVRECON_GIT_COMMIT},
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
      for (const char* part : {"scans", "ground_truth", "manifest.json", kRunFile, "report.md"}) fs::remove_all(dir / part);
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

json StatsJson(const sim::SimStats& s) {
  return {{"beams", s.beams}, {"returns", s.returns}, {"no_hit", s.no_hit}, {"weak_echo", s.weak},
          {"grazing", s.grazing}, {"too_close", s.too_close}, {"over_range", s.over_range},
          {"random_dropouts", s.random_dropouts}, {"mixed_returns", s.mixed}, {"rays", s.rays},
          {"threads", s.threads}, {"ray_cast_cpu_s", s.cast_cpu_s}, {"ray_cast_wall_s", s.cast_wall_s},
          {"total_wall_s", s.total_wall_s},
          {"rays_per_s_per_core", s.cast_cpu_s > 0 ? s.rays / s.cast_cpu_s : 0.0}};
}

struct SimOutput {
  sim::SimResult result;
  sim::SimOptions options;
  sim::Scene scene;
};

SimOutput SimulateTo(const CommonSimArgs& args, const std::string& command) {
  SimOutput out;
  out.scene = LoadSceneArg(args.scene);
  out.options = BuildSimOptions(args);
  out.options.Check();
  PrepareOutputDir(args.out);
  out.result = sim::Simulate(out.scene, out.options, args.seed, MakeProgress(args.quiet));
  Dataset& ds = out.result.dataset;
  ds.created_by = "envrecon " + std::string(ENVRECON_VERSION) + " " + command;
  ds.truth->scene_file = CopyScene(out.scene, args.out);
  const auto t0 = std::chrono::steady_clock::now();
  WriteDataset(ds, args.out);
  const double write_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  json run = {{"command", command},
              {"utc", UtcNow()},
              {"seed", args.seed},
              {"scene", args.scene.empty() ? std::string("(embedded) cartif_corridor") : args.scene},
              {"config_file", args.config_file},
              {"settings", args.settings},
              {"config", EffectiveConfig(out.options)},
              {"versions", Versions()},
              {"simulation", StatsJson(out.result.stats)},
              {"dataset_write_s", write_s}};
  WriteFileAtomic(args.out / kRunFile, run.dump(2) + "\n");
  return out;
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

sim::SimOptions BuildSimOptions(const CommonSimArgs& args) {
  sim::SimOptions o;
  if (!args.config_file.empty()) ApplyConfigFile(o, args.config_file);
  for (const std::string& s : args.settings) ApplySetting(o, s);
  return o;
}

int RunSimulate(const CommonSimArgs& args) {
  SimOutput out = SimulateTo(args, "simulate");
  const sim::SimStats& s = out.result.stats;
  std::printf("wrote %s: %zu stations, %lld beams, %s returns; ray casting %.3f s (%.1f M rays/s per core)\n",
              args.out.string().c_str(), out.result.dataset.stations.size(), s.beams, Pct(double(s.returns), double(s.beams)).c_str(),
              s.cast_wall_s, s.cast_cpu_s > 0 ? s.rays / s.cast_cpu_s / 1e6 : 0.0);
  return 0;
}

int RunExperiment(const CommonSimArgs& args) {
  SimOutput out = SimulateTo(args, "run");
  const Dataset& ds = out.result.dataset;
  const sim::SimStats& s = out.result.stats;
  const eval::ScanMetrics m = eval::EvaluateScans(ds);
  json metrics = {{"scan",
                   {{"beams", m.beams}, {"returns", m.returns}, {"dropouts", m.dropouts}, {"no_target", m.no_target},
                    {"mixed_returns", m.mixed_returns}, {"flagged_returns", m.flagged_returns},
                    {"range_error_mean_m", m.range_error_mean_m}, {"range_error_sigma_m", m.range_error_sigma_m},
                    {"range_error_max_abs_m", m.range_error_max_abs_m}}},
                  {"simulation", StatsJson(s)}};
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
  r += "Seed " + std::to_string(args.seed) + ", envrecon " + ENVRECON_VERSION + " (" + ENVRECON_GIT_COMMIT + "), " + UtcNow() +
       ". Effective configuration, seed and versions: `run.json`; numbers: `metrics.json`; dataset: this folder (`manifest.json`).\n\n";
  r += "## Acquisition\n\n";
  r += "| | this run | the paper (section IV) |\n|---|---|---|\n";
  r += "| stations | " + std::to_string(ds.stations.size()) + " (" + Fixed((ds.stations.back().world_from_robot.translation() - ds.stations.front().world_from_robot.translation()).norm(), 2) + " m apart) | 2 (4 m apart) |\n";
  r += "| tilt steps per sweep | " + std::to_string(out.options.tilt.steps) + " x " + Fixed(out.options.tilt.step_rad * 180 / 3.14159265358979323846, 3) + " deg | 1000 x 0.09 deg |\n";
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
       Fixed(m.range_error_max_abs_m * 1000, 1) + " mm (model: " + Fixed(out.options.laser.noise_sigma_m * 1000, 1) +
       " mm random, up to " + Fixed(out.options.laser.systematic_amplitude_m * 1000, 1) + " mm systematic, " +
       ToString(ds.rig.scanner.units) + " quantisation). " + std::to_string(m.mixed_returns) +
       " returns are mixed pixels at depth edges; " + std::to_string(m.flagged_returns) + " carry field flag bits.\n\n";
  r += "## Timing\n\n";
  r += "Ray casting " + Fixed(s.cast_wall_s, 3) + " s wall on " + std::to_string(s.threads) + " threads for " +
       std::to_string(s.rays) + " rays (" + Fixed(s.cast_cpu_s > 0 ? s.rays / s.cast_cpu_s / 1e6 : 0, 2) +
       " M rays/s per core); whole simulation " + Fixed(s.total_wall_s, 3) + " s.\n\n";
  r += "## Not in this run yet\n\nPlane extraction (the paper's Table I), texture and their scores are not part of `envrecon run` in this version; "
       "this report covers the simulated acquisition and its ground truth.\n";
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
  return std::string("envrecon ") + ENVRECON_VERSION + " (" + ENVRECON_GIT_COMMIT + "), Embree " + RTC_VERSION_STRING;
}

}  // namespace envrecon::app
