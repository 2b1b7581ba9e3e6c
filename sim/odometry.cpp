#include "sim/odometry.h"

#include <cmath>
#include <random>

#include "recon/base/error.h"

namespace envrecon::sim {

void OdometryOptions::Check() const {
  for (double v : {distance_error, heading_error_rad, leg_reference_m, random_fraction})
    if (!std::isfinite(v)) throw OptionError("odometry options must be finite");
  if (std::abs(distance_error) >= 0.5) throw OptionError("odometry.distance_error must be within (-0.5, 0.5)");
  if (std::abs(heading_error_rad) > 0.5) throw OptionError("odometry.heading_error_deg must be within [-28.6, 28.6]");
  if (leg_reference_m <= 0) throw OptionError("odometry.leg_reference_m must be positive");
  if (random_fraction < 0 || random_fraction > 10) throw OptionError("odometry.random_fraction must be in [0, 10]");
}

std::vector<Eigen::Isometry3d> OdometryPoses(const std::vector<Eigen::Isometry3d>& truth, const OdometryOptions& o,
                                             uint64_t seed) {
  o.Check();
  std::vector<Eigen::Isometry3d> est;
  if (truth.empty()) return est;
  std::mt19937_64 rng(seed ^ 0x0D0E7A11ull);
  std::normal_distribution<double> gauss(0.0, 1.0);
  est.push_back(truth[0]);
  for (size_t k = 1; k < truth.size(); ++k) {
    // The leg in the frame of the robot where it started.
    const Eigen::Isometry3d leg = truth[k - 1].inverse() * truth[k];
    const double length = leg.translation().head<2>().norm();
    const double scale = o.distance_error * (1.0 + o.random_fraction * gauss(rng));
    const double heading = o.heading_error_rad * (length / o.leg_reference_m) * (1.0 + o.random_fraction * gauss(rng));
    // An arc: the chord turns by half the heading change.
    const Eigen::AngleAxisd half(0.5 * heading, Eigen::Vector3d::UnitZ()), full(heading, Eigen::Vector3d::UnitZ());
    Eigen::Isometry3d odo = Eigen::Isometry3d::Identity();
    odo.translation() = half * (leg.translation() * (1.0 + scale));
    odo.linear() = full.toRotationMatrix() * leg.linear();
    est.push_back(est.back() * odo);
  }
  return est;
}

}  // namespace envrecon::sim
