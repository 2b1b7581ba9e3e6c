// The webcam: OpenCV's pinhole model with radial distortion (docs/camera.md)
// on a pan-tilt unit mounted on the scanner.
//
// Camera (optical) frame: x right, y down, z forward, as OpenCV's. A
// camera-frame point X projects to x = X/Z, y = Y/Z, r^2 = x^2 + y^2,
//   x' = x (1 + k1 r^2 + k2 r^4), y' likewise, u = fx x' + cx, v = fy y' + cy,
// pixel (0, 0) the centre of the top-left pixel.
//
// Pan-tilt unit: its base frame (REP-103, x forward, y left, z up) sits at
// scanner_from_ptu in the scanner frame; the head turns by pan about the
// base z axis, then by tilt about the panned y axis, positive tilt looking up:
//   scanner_from_camera = scanner_from_ptu * Rz(pan) * Ry(-tilt) * head_from_camera.
#pragma once

#include <Eigen/Geometry>

namespace envrecon {

struct PinholeCamera {
  double fx = 0, fy = 0, cx = 0, cy = 0;  // pixels
  double k1 = 0, k2 = 0;                  // radial distortion of normalised coordinates
  int width = 0, height = 0;
  // The camera-frame point's pixel; false behind the camera.
  bool Project(const Eigen::Vector3d& camera_point, Eigen::Vector2d& pixel) const;
  // Normalised undistorted (x, y) to distorted (x', y'), and back (fixed
  // point iteration, exact to 1e-12 within the image for |k1 r^2| < 0.5).
  Eigen::Vector2d Distort(const Eigen::Vector2d& undistorted) const;
  Eigen::Vector2d Undistort(const Eigen::Vector2d& distorted) const;
  // The ray of a pixel in the camera frame, (x, y, 1) with (x, y) undistorted.
  Eigen::Vector3d Ray(const Eigen::Vector2d& pixel) const;
  void Check() const;  // throws OptionError: positive focal lengths and size, finite values
};

struct PanTiltInfo {
  PinholeCamera camera;
  Eigen::Isometry3d scanner_from_ptu = Eigen::Isometry3d::Identity();
  // At pan = tilt = 0 the camera looks along the base's x axis.
  Eigen::Isometry3d head_from_camera = DefaultHeadFromCamera();
  static Eigen::Isometry3d DefaultHeadFromCamera();  // optical z -> x, x -> -y, y -> -z
  void Check() const;
};

Eigen::Isometry3d ScannerFromCamera(const PanTiltInfo& ptu, double pan_rad, double tilt_rad);

}  // namespace envrecon
