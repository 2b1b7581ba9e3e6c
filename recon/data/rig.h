// The acquisition rig: a 2D scanner on a tilt platform on a robot.
//
// Frames (REP-103: x forward, y left, z up). The chain for one beam is
//   world_from_scanner = world_from_robot * robot_from_tilt
//                        * Rotation(tilt_axis_in_tilt, tilt angle) * tilt_from_scanner
// where the tilt axis passes through the origin of the tilt frame. In the
// scanner frame the scan plane is z = 0 and beam angle a points along
// (cos a, sin a, 0): a = 0 straight ahead, positive to the left.
#pragma once

#include <Eigen/Geometry>
#include <numbers>
#include <string>

#include <optional>
#include <vector>

#include "recon/data/camera.h"
#include "recon/data/range_word.h"

namespace envrecon {

// A scanner's range calibration (recon/calib/range_calib.h fits one): the bias,
// measured minus true range, at knots of measured range; linear between
// knots, constant beyond the ends. Empty: ranges are used as measured.
struct RangeCorrection {
  std::vector<double> range_m;  // strictly increasing
  std::vector<double> bias_m;   // one per knot, |bias| < 0.5 m
  bool empty() const { return range_m.empty(); }
  double Bias(double measured_m) const;
  double Correct(double measured_m) const { return measured_m - Bias(measured_m); }
  void Check() const;  // throws OptionError
};

struct ScannerInfo {
  std::string model = "LMS200";
  double fov_rad = std::numbers::pi;             // 180 deg
  double resolution_rad = 0.5 * std::numbers::pi / 180.0;  // 0.5 deg
  RangeUnits units = RangeUnits::kMillimetre;
  // Mirror revolution period: 75 Hz, 13.33 ms (LMS2xx datasheet).
  double revolution_period_s = 1.0 / 75.0;
  // Revolutions whose interlaced partial scans make one full scan line
  // (LMS2xx: 1 at 1 deg, 2 at 0.5 deg, 4 at 0.25 deg).
  int interlace = 2;
  RangeCorrection range_correction;  // none by default

  int Beams() const;                  // fov / resolution + 1
  double StartAngle() const;          // -fov / 2 (rightmost beam, index 0)
  double BeamAngle(int beam) const;   // StartAngle() + beam * resolution
  // Time of beam `beam` after the line's timestamp (first beam of its first
  // revolution). Interlaced scans take beam j in revolution (j mod interlace);
  // within a revolution the mirror turns 360 deg per period.
  double BeamTimeOffset(int beam) const;
  double LineDuration() const;        // interlace * revolution period
  // An LMS2xx (model "LMS..."): its fields of view, resolutions and
  // interlacing only. Any other model is a scanner of any field of view (up
  // to 360 deg) in whole steps of its resolution (a ROS LaserScan's).
  bool IsLms2xx() const;
  // Throws OptionError for a field of view, resolution or interlace the scanner cannot have.
  void Check() const;
};

struct TiltInfo {
  Eigen::Vector3d axis_in_tilt = Eigen::Vector3d::UnitY();  // unit axis, tilt frame
  Eigen::Isometry3d robot_from_tilt = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d tilt_from_scanner = Eigen::Isometry3d::Identity();
  double step_rad = 0.09 * std::numbers::pi / 180.0;  // stepper step (the paper: 0.09 deg)
  void Check() const;
};

struct Rig {
  ScannerInfo scanner;
  TiltInfo tilt;
  std::optional<PanTiltInfo> camera;  // the webcam on its pan-tilt unit, when the rig has one
  void Check() const {
    scanner.Check();
    tilt.Check();
    if (camera) camera->Check();
  }
};

// robot_from_scanner at tilt angle `tilt_rad`.
Eigen::Isometry3d RobotFromScanner(const TiltInfo& tilt, double tilt_rad);

// Unit direction of beam angle `angle_rad` in the scanner frame.
inline Eigen::Vector3d BeamDirectionInScanner(double angle_rad) {
  return {std::cos(angle_rad), std::sin(angle_rad), 0.0};
}

// Builds an isometry from a translation and a yaw-pitch-roll (radians, z-y-x intrinsic).
Eigen::Isometry3d MakePose(const Eigen::Vector3d& translation, double yaw, double pitch = 0.0, double roll = 0.0);

}  // namespace envrecon
