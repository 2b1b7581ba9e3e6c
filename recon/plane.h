// Planes in Hessian normal form (the paper's eq. 1): n . x = d, |n| = 1.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace envrecon {

struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double d = 0.0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Vector3d eigenvalues = Eigen::Vector3d::Zero();  // of the scatter, ascending
  long long count = 0;
  double rms_m = 0.0;  // root mean square point-to-plane distance
  double Distance(const Eigen::Vector3d& p) const { return normal.dot(p) - d; }
};

// Running sums of points, so planes can be fitted, merged and refitted cheaply.
struct PlaneSums {
  Eigen::Vector3d s = Eigen::Vector3d::Zero();
  Eigen::Matrix3d ss = Eigen::Matrix3d::Zero();
  long long n = 0;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // sums are taken relative to it
  void Add(const Eigen::Vector3d& p);
  void Merge(const PlaneSums& other);
};

// Eq. (2)-(3): the least-squares plane minimises sum (n . x_i - d)^2; n is the
// eigenvector of the smallest eigenvalue of the scatter matrix S - (1/N) s s^T
// and d = n . mean. `orient_toward` picks the sign of n (n . (v - c) > 0).
Plane FitPlane(const PlaneSums& sums, const Eigen::Vector3d& orient_toward);
Plane FitPlane(const std::vector<Eigen::Vector3d>& points, const std::vector<int>& indices,
               const Eigen::Vector3d& orient_toward);

}  // namespace envrecon
