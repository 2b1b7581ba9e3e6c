#include "recon/geometry/plane.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace envrecon {

void PlaneSums::Remove(const Eigen::Vector3d& p) {
  const Eigen::Vector3d q = p - origin;
  s -= q;
  ss.noalias() -= q * q.transpose();
  --n;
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

Eigen::Vector3d OntoPlane(const Plane& plane, const Eigen::Vector3d& p, const Eigen::Vector3d* viewpoint, double min_cos) {
  if (viewpoint) {
    const Eigen::Vector3d ray = p - *viewpoint;
    const double len = ray.norm(), den = plane.normal.dot(ray);
    if (len > 0 && std::abs(den) >= min_cos * len) return *viewpoint + ((plane.d - plane.normal.dot(*viewpoint)) / den) * ray;
  }
  return p - plane.Distance(p) * plane.normal;
}

namespace {

// FitPlaneAlongRays for any store of viewpoints: `view(i)` is point i's.
template <class ViewOf>
Plane FitAlongRays(const Plane& start, const std::vector<Eigen::Vector3d>& points, const ViewOf& view,
                   const std::vector<int32_t>& members, double bearing_per_range, int iterations, double min_cos) {
  Plane plane = start;
  // Work about the centroid so d stays small and well conditioned.
  const Eigen::Vector3d c0 = start.centroid;
  Eigen::Vector3d n = start.normal;
  double d = start.d - n.dot(c0);
  // A point's distance from the plane has the standard deviation
  // sigma_r * s with s^2 = (n.u)^2 + kappa^2 (1 - (n.u)^2), kappa = range x
  // sigma_bearing / sigma_range: range noise along the ray, bearing noise
  // across it. e = (n.q - d) / s is the residual in units of sigma_r.
  struct Ray {
    Eigen::Vector3d q, u;
    double kappa2;
  };
  // Three unknowns: a few thousand points, evenly strided over the members,
  // pin them as well as all (a 0.005 deg normal at 5 mm noise over a metre).
  constexpr size_t kMaxRays = 4096;
  const size_t stride = (members.size() + kMaxRays - 1) / kMaxRays;
  std::vector<Ray> rays;
  rays.reserve(members.size() / std::max<size_t>(1, stride) + 1);
  for (size_t m = 0; m < members.size(); m += std::max<size_t>(1, stride)) {
    const int32_t i = members[m];
    const Eigen::Vector3d v = points[i] - view(i);
    const double range = v.norm();
    if (!(range > 0)) continue;
    const double kappa = range * bearing_per_range;
    rays.push_back({points[i] - c0, v / range, kappa * kappa});
  }
  if (rays.size() < 3) return start;
  std::vector<double> e(rays.size()), s(rays.size()), abse;
  for (int it = 0; it < iterations; ++it) {
    abse.clear();
    for (size_t k = 0; k < rays.size(); ++k) {
      const double c = n.dot(rays[k].u);
      s[k] = std::max(min_cos, std::sqrt(c * c + rays[k].kappa2 * (1.0 - c * c)));
      e[k] = (n.dot(rays[k].q) - d) / s[k];
      if (std::isfinite(e[k])) abse.push_back(std::abs(e[k]));
    }
    if (abse.size() < 3) return start;
    std::nth_element(abse.begin(), abse.begin() + static_cast<long>(abse.size() / 2), abse.end());
    // Tukey's biweight at 4.685 sigma (95% efficiency): mixed pixels at the
    // plane's edges lie far along their rays and must not pull it.
    const double tukey = std::max(1e-6, 4.685 * 1.4826 * abse[abse.size() / 2]);
    // Tangent basis of n; unknowns (a, b, dd): n' = normalise(n + a e1 + b e2), d' = d + dd.
    const Eigen::Vector3d e1 = n.unitOrthogonal(), e2 = n.cross(e1);
    Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
    Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
    for (size_t k = 0; k < rays.size(); ++k) {
      if (!std::isfinite(e[k]) || std::abs(e[k]) >= tukey) continue;
      const Ray& ray = rays[k];
      const double c = n.dot(ray.u);
      // de/dn = q / s - e (ds/dn) / s, ds/dn = (1 - kappa^2) c u / s; de/dd = -1 / s.
      const Eigen::Vector3d dn = (ray.q - e[k] * (1.0 - ray.kappa2) * c / s[k] * ray.u) / s[k];
      const Eigen::Vector3d j(dn.dot(e1), dn.dot(e2), -1.0 / s[k]);
      const double t = 1.0 - (e[k] / tukey) * (e[k] / tukey), w = t * t;
      jtj.noalias() += w * j * j.transpose();
      jtr.noalias() += w * e[k] * j;
    }
    const Eigen::Vector3d step = jtj.ldlt().solve(-jtr);
    if (!step.allFinite()) return start;
    n = (n + step.x() * e1 + step.y() * e2).normalized();
    d += step.z();
    if (step.head<2>().norm() < 1e-7 && std::abs(step.z()) < 1e-7) break;  // 0.00001 deg, 0.1 um
  }
  plane.normal = n;
  plane.d = d + n.dot(c0);
  if (start.normal.dot(n) < 0) plane.normal = -n, plane.d = -plane.d;
  return plane;
}

}  // namespace

Plane FitPlaneAlongRays(const Plane& start, const std::vector<Eigen::Vector3d>& points,
                        const std::vector<Eigen::Vector3d>& viewpoints, const std::vector<int32_t>& members,
                        double bearing_per_range, int iterations, double min_cos) {
  return FitAlongRays(start, points, [&](int32_t i) -> const Eigen::Vector3d& { return viewpoints[i]; }, members,
                      bearing_per_range, iterations, min_cos);
}

Plane FitPlaneAlongRays(const Plane& start, const Cloud& cloud, const std::vector<int32_t>& members,
                        double bearing_per_range, int iterations, double min_cos) {
  if (!cloud.HasViewpoints()) throw std::invalid_argument("FitPlaneAlongRays: the cloud has no viewpoints");
  return FitAlongRays(start, cloud.points, [&](int32_t i) -> const Eigen::Vector3d& { return cloud.Viewpoint(i); },
                      members, bearing_per_range, iterations, min_cos);
}

}  // namespace envrecon
