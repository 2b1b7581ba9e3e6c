#include "recon/data/rig.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "recon/base/error.h"

namespace envrecon {
namespace {
constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

bool Near(double a, double b) { return std::abs(a - b) < 1e-9; }
}  // namespace

int ScannerInfo::Beams() const { return static_cast<int>(std::lround(fov_rad / resolution_rad)) + 1; }

double ScannerInfo::StartAngle() const { return -0.5 * fov_rad; }

double ScannerInfo::BeamAngle(int beam) const { return StartAngle() + beam * resolution_rad; }

double ScannerInfo::BeamTimeOffset(int beam) const {
  const int revolution = beam % interlace;
  // The mirror turns at a constant rate: beam j fires when it passes the
  // beam's angle, measured from the line's first beam (index 0).
  const double angle_from_first = beam * resolution_rad;
  return revolution * revolution_period_s + angle_from_first / (2.0 * kPi) * revolution_period_s;
}

double ScannerInfo::LineDuration() const { return interlace * revolution_period_s; }

bool ScannerInfo::IsLms2xx() const { return model.rfind("LMS", 0) == 0; }

void ScannerInfo::Check() const {
  if (!(revolution_period_s > 0.0) || !std::isfinite(revolution_period_s))
    throw OptionError("scanner revolution period must be positive");
  if (!IsLms2xx()) {
    // Another scanner (a ROS LaserScan's): any field of view up to a full
    // turn, divided into whole steps of its resolution.
    if (!(fov_rad > 0) || fov_rad > 2 * kPi + 1e-9)
      throw OptionError("scanner field of view must be in (0, 360] deg, got " + std::to_string(fov_rad / kDeg));
    if (!(resolution_rad > 0) || resolution_rad > fov_rad)
      throw OptionError("scanner resolution must be in (0, fov], got " + std::to_string(resolution_rad / kDeg) + " deg");
    const double steps = fov_rad / resolution_rad;
    if (std::abs(steps - std::round(steps)) > 1e-6 * std::max(1.0, steps) || steps > 100000)
      throw OptionError("scanner field of view must be a whole number of resolution steps (up to 100000), got " +
                        std::to_string(steps));
    if (interlace < 1 || interlace > 4) throw OptionError("scanner interlace must be 1 to 4");
    range_correction.Check();
    return;
  }
  const bool fov180 = Near(fov_rad, 180 * kDeg), fov100 = Near(fov_rad, 100 * kDeg);
  if (!fov180 && !fov100) throw OptionError("scanner field of view must be 180 or 100 deg, got " + std::to_string(fov_rad / kDeg));
  const bool r1 = Near(resolution_rad, 1 * kDeg), r05 = Near(resolution_rad, 0.5 * kDeg),
             r025 = Near(resolution_rad, 0.25 * kDeg);
  if (!r1 && !r05 && !r025)
    throw OptionError("scanner resolution must be 1, 0.5 or 0.25 deg, got " + std::to_string(resolution_rad / kDeg));
  if (r025 && !fov100) throw OptionError("scanner resolution 0.25 deg exists only with the 100 deg field of view");
  const int expected_interlace = r1 ? 1 : (r05 ? 2 : 4);
  if (interlace != expected_interlace)
    throw OptionError("scanner interlace must be " + std::to_string(expected_interlace) + " at this resolution, got " +
                      std::to_string(interlace));
  range_correction.Check();
}

double RangeCorrection::Bias(double r) const {
  if (range_m.empty()) return 0.0;
  if (r <= range_m.front()) return bias_m.front();
  if (r >= range_m.back()) return bias_m.back();
  const size_t k = static_cast<size_t>(std::upper_bound(range_m.begin(), range_m.end(), r) - range_m.begin());
  const double t = (r - range_m[k - 1]) / (range_m[k] - range_m[k - 1]);
  return bias_m[k - 1] + t * (bias_m[k] - bias_m[k - 1]);
}

void RangeCorrection::Check() const {
  if (range_m.size() != bias_m.size())
    throw OptionError("scanner range correction: " + std::to_string(range_m.size()) + " knots but " +
                      std::to_string(bias_m.size()) + " biases");
  for (size_t k = 0; k < range_m.size(); ++k) {
    if (!std::isfinite(range_m[k]) || range_m[k] < 0 || (k > 0 && !(range_m[k] > range_m[k - 1])))
      throw OptionError("scanner range correction: knot " + std::to_string(k) + " (" + std::to_string(range_m[k]) +
                        " m) must be finite, not negative and above the one before");
    if (!std::isfinite(bias_m[k]) || std::abs(bias_m[k]) >= 0.5)
      throw OptionError("scanner range correction: bias " + std::to_string(k) + " (" + std::to_string(bias_m[k]) +
                        " m) must be finite and under 0.5 m");
  }
}

void TiltInfo::Check() const {
  if (!axis_in_tilt.allFinite() || std::abs(axis_in_tilt.norm() - 1.0) > 1e-6)
    throw OptionError("tilt axis must be a unit vector");
  if (!(step_rad > 0.0) || !std::isfinite(step_rad)) throw OptionError("tilt step must be positive");
  if (!robot_from_tilt.matrix().allFinite() || !tilt_from_scanner.matrix().allFinite())
    throw OptionError("tilt transforms must be finite");
}

Eigen::Isometry3d RobotFromScanner(const TiltInfo& tilt, double tilt_rad) {
  Eigen::Isometry3d rot = Eigen::Isometry3d::Identity();
  rot.linear() = Eigen::AngleAxisd(tilt_rad, tilt.axis_in_tilt).toRotationMatrix();
  return tilt.robot_from_tilt * rot * tilt.tilt_from_scanner;
}

Eigen::Isometry3d MakePose(const Eigen::Vector3d& translation, double yaw, double pitch, double roll) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                   Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                      .toRotationMatrix();
  pose.translation() = translation;
  return pose;
}

}  // namespace envrecon
