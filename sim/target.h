// A simulated calibration target (the paper's black squares on white, as a
// chessboard with a white margin) photographed by the virtual webcam in
// seeded poses, with the true camera and poses: what `envrecon target`
// writes and `envrecon calibrate --images` is scored against.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "recon/camera.h"
#include "recon/image_io.h"
#include "sim/webcam.h"

namespace envrecon::sim {

struct TargetOptions {
  int cols = 9, rows = 6;          // inner corners (squares: one more each way)
  double square_m = 0.04;
  int views = 20;
  double min_distance_m = 0.45, max_distance_m = 0.8;  // camera to the board's centre
  double max_angle_rad = 45.0 * 3.14159265358979323846 / 180.0;  // view direction off the board's normal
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

}  // namespace envrecon::sim
