#include "recon/plane.h"

#include <Eigen/Eigenvalues>
#include <cmath>

namespace envrecon {

void PlaneSums::Add(const Eigen::Vector3d& p) {
  if (n == 0) origin = p;
  const Eigen::Vector3d q = p - origin;
  s += q;
  ss.noalias() += q * q.transpose();
  ++n;
}

void PlaneSums::Merge(const PlaneSums& o) {
  if (o.n == 0) return;
  if (n == 0) {
    *this = o;
    return;
  }
  // Re-express the other's sums about our origin: q' = q + (o.origin - origin).
  const Eigen::Vector3d t = o.origin - origin;
  const double m = static_cast<double>(o.n);
  s += o.s + m * t;
  ss += o.ss + o.s * t.transpose() + t * o.s.transpose() + m * t * t.transpose();
  n += o.n;
}

Plane FitPlane(const PlaneSums& sums, const Eigen::Vector3d& orient_toward) {
  Plane p;
  p.count = sums.n;
  if (sums.n < 3) return p;
  const double n = static_cast<double>(sums.n);
  const Eigen::Vector3d mean = sums.s / n;
  // Eq. (3): the scatter about the mean.
  const Eigen::Matrix3d scatter = sums.ss / n - mean * mean.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  p.normal = eig.eigenvectors().col(0).normalized();
  p.centroid = sums.origin + mean;
  if (p.normal.dot(orient_toward - p.centroid) < 0) p.normal = -p.normal;
  p.d = p.normal.dot(p.centroid);
  p.eigenvalues = eig.eigenvalues().cwiseMax(0.0);
  p.rms_m = std::sqrt(p.eigenvalues[0]);
  return p;
}

Plane FitPlane(const std::vector<Eigen::Vector3d>& points, const std::vector<int>& indices,
               const Eigen::Vector3d& orient_toward) {
  PlaneSums s;
  for (int i : indices) s.Add(points[i]);
  return FitPlane(s, orient_toward);
}

}  // namespace envrecon
