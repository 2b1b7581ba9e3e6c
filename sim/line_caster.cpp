#include "sim/line_caster.h"

#include <chrono>

namespace envrecon::sim {

LineCaster::LineCaster(const RayCaster& caster, const ScannerInfo& scanner, const TiltInfo& tilt, const LaserOptions& laser,
                       double systematic_phase)
    : caster_(caster), scanner_(scanner), tilt_(tilt), laser_(laser), phase_(systematic_phase), beams_(scanner.Beams()),
      pattern_(SubRayPattern(laser)) {
  n_sub_ = static_cast<int>(pattern_.size());
  const size_t n = static_cast<size_t>(beams_ * n_sub_);
  org_.resize(3 * n), dir_.resize(3 * n), dirs_world_.resize(n), hits_.resize(n);
}

double LineCaster::Cast(const Eigen::Isometry3d& world_from_robot, const std::vector<double>& beam_tilt, std::mt19937_64& rng,
                        LineMeasurement& out) {
  for (int j = 0; j < beams_; ++j) {
    const Eigen::Isometry3d world_from_scanner = world_from_robot * RobotFromScanner(tilt_, beam_tilt[j]);
    const double a = scanner_.BeamAngle(j);
    const Eigen::Matrix3d beam_rot = world_from_scanner.linear() * Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Vector3d origin = world_from_scanner.translation();
    for (int m = 0; m < n_sub_; ++m) {
      const size_t idx = static_cast<size_t>(j * n_sub_ + m);
      const Eigen::Vector3d d = beam_rot * pattern_[m];
      dirs_world_[idx] = d;
      for (int c = 0; c < 3; ++c) {
        org_[3 * idx + c] = static_cast<float>(origin[c]);
        dir_[3 * idx + c] = static_cast<float>(d[c]);
      }
    }
  }
  const auto c0 = std::chrono::steady_clock::now();
  caster_.CastMany(org_.data(), dir_.data(), hits_.size(), 100.0, hits_.data());
  const double cast_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - c0).count();
  out.raw.resize(static_cast<size_t>(beams_));
  out.beams.resize(static_cast<size_t>(beams_));
  for (int j = 0; j < beams_; ++j) {
    const size_t base = static_cast<size_t>(j * n_sub_);
    out.beams[j] = MeasureBeam(&hits_[base], &dirs_world_[base], n_sub_, laser_, phase_, rng);
    out.raw[j] = out.beams[j].raw;
  }
  return cast_s;
}

}  // namespace envrecon::sim
