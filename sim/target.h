// A simulated calibration target (the paper's black squares on white, as a
// chessboard with a white margin) photographed by the virtual webcam in
// seeded poses, with the true camera and poses: what `envrecon target`
// writes and `envrecon calibrate --images` is scored against.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <numbers>
#include <vector>

#include "recon/data/camera.h"
#include "recon/io/image_io.h"
#include "recon/calib/range_calib.h"
#include "sim/laser.h"
#include "sim/simulate.h"
#include "sim/webcam.h"

namespace envrecon::sim {

struct TargetOptions {
  int cols = 9, rows = 6;          // inner corners (squares: one more each way)
  double square_m = 0.04;
  int views = 20;
  double min_distance_m = 0.45, max_distance_m = 0.8;  // camera to the board's centre
  double max_angle_rad = 45.0 * std::numbers::pi / 180.0;  // view direction off the board's normal
  double margin_px = 20;           // every corner this far inside the image
  void Check() const;              // throws OptionError
};

struct TargetViews {
  std::vector<Image8> images;
  std::vector<Eigen::Isometry3d> camera_from_target;  // the target frame: x along cols, y along rows, z into the board
  std::vector<Eigen::Vector3d> corners_in_target;      // row by row (cols per row), z = 0
};

// Renders `options.views` photographs of the target through `camera` with
// the webcam's noise; poses drawn from `seed`, each with all corners in view.
TargetViews RenderTarget(const TargetOptions& options, const PinholeCamera& camera, const WebcamNoise& noise,
                         int supersample, uint64_t seed);

// `envrecon target`: RenderTarget's photographs written into `dir` (created)
// as view_NN.png, with true_camera.yaml (recon/calib/camera_file.h) beside
// them: the true camera, the board and each photograph's pose.
TargetViews WriteTargetPhotographs(const TargetOptions& options, const CameraOptions& camera, uint64_t seed,
                                   const std::filesystem::path& dir);

// The range calibration target: the virtual SICK standing level in front of
// a flat wall (remission 0.5), `lines` scan lines at each distance, its yaw
// off the wall's normal drawn within +-max_yaw_rad; the device's systematic
// error has `systematic_phase` (one device: SystematicPhase of the run's
// seed), the noise is drawn from `seed`. Each view's distance is the true
// one; its beams are the valid returns.
struct RangeTargetOptions {
  std::vector<double> distances_m;  // scanner origin to the wall, along its normal
  int lines = 10;
  double max_yaw_rad = 2.0 * std::numbers::pi / 180.0;
  void Check() const;               // throws OptionError
};

// `count` distances from 0.5 m to `max_m` in equal ratios (count >= 2); 21
// or more from 0.5 to 8 m leave no range between views unseen.
std::vector<double> RangeTargetDistances(int count, double max_m);

// `raw`, if given, gets each view's scan lines as the device's words.
std::vector<RangeTargetView> ScanRangeTarget(const RangeTargetOptions& options, const LaserOptions& laser,
                                             double systematic_phase, uint64_t seed,
                                             std::vector<std::vector<std::vector<uint16_t>>>* raw = nullptr);

// The procedure `simulate` runs: the wall at RangeTargetDistances(
// laser.range_calibration_distances, laser.range_calibration_max_m), scanned
// by the device of the run's `seed` (SystematicPhase(seed)), fitted with the
// device's largest valid range as the truncation limit.
RangeCalibration CalibrateSimulatedRange(const LaserOptions& laser, uint64_t seed);

}  // namespace envrecon::sim
