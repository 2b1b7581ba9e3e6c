// Planes in Hessian normal form (the paper's eq. 1): n . x = d, |n| = 1.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "recon/data/cloud.h"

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
  void Add(const Eigen::Vector3d& p) {  // inline: the growth adds every point it takes
    if (n == 0) origin = p;
    const Eigen::Vector3d q = p - origin;
    s += q;
    ss.noalias() += q * q.transpose();
    ++n;
  }
  void Remove(const Eigen::Vector3d& p);  // one that was added (the origin stays)
  void Merge(const PlaneSums& other);
};

// Eq. (2)-(3): the least-squares plane minimises sum (n . x_i - d)^2; n is the
// eigenvector of the smallest eigenvalue of the scatter matrix S - (1/N) s s^T
// and d = n . mean. `orient_toward` picks the sign of n (n . (v - c) > 0).
Plane FitPlane(const PlaneSums& sums, const Eigen::Vector3d& orient_toward);
Plane FitPlane(const std::vector<Eigen::Vector3d>& points, const std::vector<int>& indices,
               const Eigen::Vector3d& orient_toward);

// Where the model puts a point of a plane: a range sensor's error lies along
// its ray, so the point is moved along the ray from `viewpoint` to the plane
// (a depth camera's centimetres of depth noise at grazing incidence would
// otherwise smear the plane's outline by decimetres). Orthogonal projection
// where the ray is within `min_cos` of grazing (cosine of the incidence) or no
// viewpoint is given.
Eigen::Vector3d OntoPlane(const Plane& plane, const Eigen::Vector3d& p, const Eigen::Vector3d* viewpoint = nullptr,
                          double min_cos = 0.1);

// The plane of `members` (indices into `points`) fitted under a range
// sensor's noise model: the range error lies along each point's ray u (from
// its viewpoint), the bearing error across it, so a point's distance from
// the plane has the standard deviation sigma_r sqrt((n.u)^2 + kappa^2
// (1 - (n.u)^2)), kappa = range x `bearing_per_range` (sigma_bearing /
// sigma_range, 1/m). Least squares on plain orthogonal distances is biased
// when the noise is not orthogonal to the plane: a depth camera's
// centimetres of depth noise on a window sill seen at 80 deg tilt its
// fitted normal by 5 deg. Maximum likelihood by Gauss-Newton from `start`,
// Tukey-weighted; a deviation factor below `min_cos` (a ray nearly in the
// plane) is taken as `min_cos`, so no point divides by zero. Returns `start`
// unchanged when fewer than 3 points take part.
Plane FitPlaneAlongRays(const Plane& start, const std::vector<Eigen::Vector3d>& points,
                        const std::vector<Eigen::Vector3d>& viewpoints, const std::vector<int32_t>& members,
                        double bearing_per_range, int iterations = 6, double min_cos = 0.05);
// The same with each point's viewpoint from the cloud (which must have them).
Plane FitPlaneAlongRays(const Plane& start, const Cloud& cloud, const std::vector<int32_t>& members,
                        double bearing_per_range, int iterations = 6, double min_cos = 0.05);

}  // namespace envrecon
