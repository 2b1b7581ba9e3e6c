// A simulated acquisition written as a dataset folder, as `envrecon
// simulate` and `envrecon run` make it: the rig calibrated first where the
// options ask (sim/calibration.h: the dataset's rig gets the calibrated
// camera and range correction, the truth keeps the true ones), the sweeps
// and photographs of every station, the scene copied beside them.
#pragma once

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "recon/base/log.h"
#include "sim/scene.h"
#include "sim/simulate.h"

namespace envrecon::sim {

struct SimulationRun {
  SimResult result;                   // the dataset as written, its statistics, the photographs in memory
  nlohmann::json camera_calibration;  // the camera's calibration report (null when not calibrated)
  nlohmann::json range_calibration;   // the scanner's (null when not calibrated)
  double write_s = 0;                 // writing the dataset
};

// Simulates `scene` into `dir` (which PrepareOutputDir has readied); the
// dataset's created_by is `created_by`. Throws OptionError for bad options,
// InputError for a scene that cannot be copied.
SimulationRun SimulateDataset(const Scene& scene, const SimOptions& options, uint64_t seed, const std::filesystem::path& dir,
                              const std::string& created_by, const ProgressFn& progress = {});

// The versions of envrecon and its libraries (recon's LibraryVersions and
// Embree's), as run.json gives them.
nlohmann::json Versions();

// The simulation's counts and times, as run.json and metrics.json give them.
nlohmann::json ToJson(const SimStats& stats);

}  // namespace envrecon::sim
