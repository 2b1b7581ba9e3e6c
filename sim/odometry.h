// Wheel odometry's estimate of the stations' poses: dead reckoning along
// each leg the robot drives between stations, with the errors of a
// differential drive (a wheel-radius scale error makes the distance wrong;
// unequal wheels turn the heading steadily, so the path bends into an arc
// and the position goes off sideways by half the heading error).
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <numbers>
#include <vector>

namespace envrecon::sim {

struct OdometryOptions {
  bool enabled = false;           // false: the dataset carries the true poses
  double distance_error = 0.05;   // fraction of each leg's length (+: odometry overestimates)
  double heading_error_rad = 2.0 * std::numbers::pi / 180.0;  // per leg of 4 m, scaled by the leg's length
  double leg_reference_m = 4.0;   // the length heading_error_rad is given for
  // Random part, drawn per leg from the seed: 1-sigma fractions of the
  // systematic errors above (0: the errors exactly as given).
  double random_fraction = 0.0;
  void Check() const;             // throws OptionError
};

// The estimated pose of each station: the first is taken as known (the map
// origin); each next one is the previous estimate moved by the leg's true
// relative motion with the odometry's errors.
std::vector<Eigen::Isometry3d> OdometryPoses(const std::vector<Eigen::Isometry3d>& world_from_robot_true,
                                             const OdometryOptions& options, uint64_t seed);

}  // namespace envrecon::sim
