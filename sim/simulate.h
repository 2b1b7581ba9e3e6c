// Simulated acquisition: the tilting virtual SICK scanning a scene from each
// station, written as a dataset with ground truth.
#pragma once

#include <cstdint>
#include <numbers>
#include <string>

#include "recon/data/dataset.h"
#include "recon/base/log.h"
#include "sim/laser.h"
#include "sim/odometry.h"
#include "sim/robot.h"
#include "sim/scene.h"
#include "sim/tilt.h"
#include "sim/webcam.h"

#include <map>

namespace envrecon::sim {

// Where the tilt axis and the scanner sit on the robot.
struct MountOptions {
  Eigen::Vector3d tilt_position_m{0.0, 0.0, 0.5};    // tilt axis origin in the robot frame
  Eigen::Vector3d tilt_axis{0.0, 1.0, 0.0};          // unit; +y pitches the scan plane down
  Eigen::Vector3d scanner_offset_m{0.0, 0.0, 0.06};  // scanner origin in the tilt frame
  void Check() const;
  TiltInfo Tilt(double step_rad) const;
};

// The webcam on its pan-tilt unit: after each sweep, with the scanner's
// tilt at rest, a grid of pan x tilt shots (the paper's unit turns the
// camera over 180 deg of tilt; ours pans a full turn).
struct CameraOptions {
  bool enabled = true;
  PinholeCamera camera{500.0, 500.0, 319.5, 239.5, -0.10, 0.02, 640, 480};  // a webcam of about 65 deg across
  Eigen::Vector3d ptu_position_m{0.0, 0.0, 0.12};  // pan-tilt base in the scanner frame
  double scanner_tilt_rad = 0.0;                   // the scanner's tilt while the shots are taken
  double pan_start_rad = -165.0 * std::numbers::pi / 180.0;
  double pan_step_rad = 30.0 * std::numbers::pi / 180.0;
  int pans = 12;
  double tilt_start_rad = -40.0 * std::numbers::pi / 180.0;
  double tilt_step_rad = 40.0 * std::numbers::pi / 180.0;
  int tilts = 3;
  double shot_interval_s = 0.5;  // between shots (the unit's move and settle)
  // Exposure: each shot's gain is gain_mean x exp(N(0, gain_log_sigma)),
  // so neighbouring frames differ in brightness and blending has work to do.
  double gain_mean = 0.85;
  double gain_log_sigma = 0.12;
  // Where the camera really points: each shot off the angles the unit
  // reports by N(0, pointing_error_rad) in pan and in tilt (backlash, mount
  // play, a unit whose zero has slipped), seeded per shot. The dataset keeps
  // the reported angles, the truth the real pose. 0: the unit is exact.
  double pointing_error_rad = 0.0;
  WebcamNoise noise;
  int supersample = 2;
  // The rig's camera is calibrated, not known: `envrecon simulate` and
  // `run` photograph the chessboard target (sim/target.h) this many times
  // and give the dataset the calibrated intrinsics (the truth keeps the
  // true ones). 0: the rig gets the true camera.
  int calibration_views = 20;
  void Check() const;
  PanTiltInfo PanTilt() const;
};

struct SimOptions {
  LaserOptions laser;
  TiltOptions tilt;
  MountOptions mount;
  CameraOptions camera;
  // The poses the dataset gives the pipeline: the true ones, or wheel
  // odometry's estimate (the truth keeps the true ones).
  OdometryOptions odometry;
  // The robot in MuJoCo (sim/robot.h): the tilt's dynamics, and the drive
  // from station to station (the stations' true poses are where it stops;
  // with odometry enabled the dataset gets its wheel odometry).
  RobotOptions robot;
  int threads = 0;        // 0: all cores
  void Check() const;     // throws OptionError
};

struct SimStats {
  long long beams = 0, returns = 0, no_hit = 0, weak = 0, grazing = 0, too_close = 0, over_range = 0,
            random_dropouts = 0, mixed = 0;
  long long rays = 0;           // sub-rays cast
  double cast_cpu_s = 0;        // ray casting, summed over threads
  double cast_wall_s = 0;       // ray casting, wall clock (the slowest thread)
  double tilt_wall_s = 0;       // the tilt's motion (and the robot's drive), sequential
  double total_wall_s = 0;      // the whole simulation
  int threads = 1;
  // Adds another tally's counts and times (cast_wall_s excepted: the caller takes the slowest thread).
  void Add(const SimStats& o);
};

struct SimResult {
  Dataset dataset;
  SimStats stats;
  std::map<std::string, Image8> images;  // by CameraShot::file
  double render_wall_s = 0;              // the webcam's frames, rendering and exposure
};

// The phase of the virtual device's systematic range error for a run's seed
// (one device per seed: the batch simulator and the emulators agree).
double SystematicPhase(uint64_t seed);
// The seeds of a station's sweep (its tilt encoder) and of line `line`'s
// range noise: an emulated scanner asked for that line draws the same noise.
uint64_t StationSeed(uint64_t seed, size_t station);
uint64_t LineSeed(uint64_t seed, size_t station, size_t line);
// A photograph's exposure gain and sensor-noise seed, as the batch simulator
// draws them for shot (tilt_index, pan_index) of station `station`.
double ShotGain(const CameraOptions& options, uint64_t seed, size_t station, int tilt_index, int pan_index);
uint64_t ShotNoiseSeed(uint64_t seed, size_t station, int tilt_index, int pan_index);
// The shot's pointing error (pan, tilt), rad: CameraOptions::pointing_error_rad.
Eigen::Vector2d ShotPointingError(const CameraOptions& options, uint64_t seed, size_t station, int tilt_index, int pan_index);

// The true tilt and surfaces of scan lines measured at rest at their
// tilt_measured_start_rad from the robot at world_from_robot: the noise-free
// cast of `laser`'s beams (for datasets acquired from emulated devices).
StationTruth TruthOfLines(const Scene& scene, const Rig& rig, const LaserOptions& laser,
                          const Eigen::Isometry3d& world_from_robot, const std::vector<ScanLine>& lines);

// Simulates one sweep per scene station. The ground truth's scene_file is
// left for the caller, who copies the scene next to the dataset.
SimResult Simulate(const Scene& scene, const SimOptions& options, uint64_t seed, const ProgressFn& progress = {});

}  // namespace envrecon::sim
