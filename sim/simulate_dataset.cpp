#include "sim/simulate_dataset.h"

#include <embree3/rtcore_config.h>

#include <chrono>

#include "recon/base/version.h"
#include "recon/io/image_io.h"
#include "sim/calibration.h"
#include "sim/scene_io.h"

namespace envrecon::sim {
namespace fs = std::filesystem;

SimulationRun SimulateDataset(const Scene& scene, const SimOptions& options, uint64_t seed, const fs::path& dir,
                              const std::string& created_by, const ProgressFn& progress) {
  options.Check();
  SimulationRun run;
  run.result = Simulate(scene, options, seed, progress);
  Dataset& ds = run.result.dataset;
  ds.created_by = created_by;
  ds.truth->scene_file = CopySceneInto(scene, dir);
  if (ds.rig.camera && options.camera.calibration_views > 0) {
    SimulatedCameraCalibration c = CalibrateSimulatedCamera(options.camera, seed);
    ds.rig.camera->camera = c.camera;
    run.camera_calibration = std::move(c.report);
  }
  if (options.laser.range_calibration_distances > 0) {
    SimulatedRangeCalibration c = CalibrateAndScoreSimulatedRange(options.laser, seed);
    ds.rig.scanner.range_correction = c.correction;
    run.range_calibration = std::move(c.report);
  }
  const auto t0 = std::chrono::steady_clock::now();
  if (!run.result.images.empty()) fs::create_directories(dir / "images");
  for (const auto& [file, image] : run.result.images) WriteImage(dir / file, image);
  WriteDataset(ds, dir);
  run.write_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return run;
}

nlohmann::json Versions() {
  nlohmann::json v = LibraryVersions();
  v["embree"] = RTC_VERSION_STRING;
  return v;
}

nlohmann::json ToJson(const SimStats& s) {
  return {{"beams", s.beams}, {"returns", s.returns}, {"no_hit", s.no_hit}, {"weak_echo", s.weak},
          {"grazing", s.grazing}, {"too_close", s.too_close}, {"over_range", s.over_range},
          {"random_dropouts", s.random_dropouts}, {"mixed_returns", s.mixed}, {"rays", s.rays},
          {"threads", s.threads}, {"ray_cast_cpu_s", s.cast_cpu_s}, {"ray_cast_wall_s", s.cast_wall_s},
          {"tilt_wall_s", s.tilt_wall_s}, {"total_wall_s", s.total_wall_s},
          {"rays_per_s_per_core", s.cast_cpu_s > 0 ? s.rays / s.cast_cpu_s : 0.0}};
}

}  // namespace envrecon::sim
