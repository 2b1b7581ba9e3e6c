// Simulated acquisition: the tilting virtual SICK scanning a scene from each
// station, written as a dataset with ground truth.
#pragma once

#include <cstdint>
#include <string>

#include "recon/dataset.h"
#include "recon/log.h"
#include "sim/laser.h"
#include "sim/scene.h"
#include "sim/tilt.h"

namespace envrecon::sim {

// Where the tilt axis and the scanner sit on the robot.
struct MountOptions {
  Eigen::Vector3d tilt_position_m{0.0, 0.0, 0.5};    // tilt axis origin in the robot frame
  Eigen::Vector3d tilt_axis{0.0, 1.0, 0.0};          // unit; +y pitches the scan plane down
  Eigen::Vector3d scanner_offset_m{0.0, 0.0, 0.06};  // scanner origin in the tilt frame
  void Check() const;
  TiltInfo Tilt(double step_rad) const;
};

struct SimOptions {
  LaserOptions laser;
  TiltOptions tilt;
  MountOptions mount;
  int threads = 0;        // 0: all cores
  void Check() const;     // throws OptionError
};

struct SimStats {
  long long beams = 0, returns = 0, no_hit = 0, weak = 0, grazing = 0, too_close = 0, over_range = 0,
            random_dropouts = 0, mixed = 0;
  long long rays = 0;           // sub-rays cast
  double cast_cpu_s = 0;        // ray casting, summed over threads
  double cast_wall_s = 0;       // ray casting, wall clock (the slowest thread)
  double total_wall_s = 0;      // the whole simulation
  int threads = 1;
  // Adds another tally's counts and times (cast_wall_s excepted: the caller takes the slowest thread).
  void Add(const SimStats& o);
};

struct SimResult {
  Dataset dataset;
  SimStats stats;
};

// Simulates one sweep per scene station. The ground truth's scene_file is
// left for the caller, who copies the scene next to the dataset.
SimResult Simulate(const Scene& scene, const SimOptions& options, uint64_t seed, const ProgressFn& progress = {});

}  // namespace envrecon::sim
