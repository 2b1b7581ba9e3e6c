#include "sim/analytic.h"

#include <cmath>

namespace envrecon::sim {
namespace {

// Smallest root of a t^2 + b t + c = 0 inside (t_min, t_max), trying both roots.
template <typename Accept>
std::optional<double> QuadraticRoot(double a, double b, double c, double t_min, double t_max, Accept accept) {
  if (a < 1e-300) return std::nullopt;
  const double disc = b * b - 4 * a * c;
  if (disc < 0) return std::nullopt;
  const double sq = std::sqrt(disc);
  // Numerically stable pair of roots.
  const double q = -0.5 * (b + (b >= 0 ? sq : -sq));
  double t0 = q / a, t1 = (q != 0) ? c / q : t0;
  if (t0 > t1) std::swap(t0, t1);
  for (double t : {t0, t1})
    if (t > t_min && t < t_max && accept(t)) return t;
  return std::nullopt;
}

void KeepNearest(std::optional<AnalyticHit>& best, const std::optional<AnalyticHit>& cand) {
  if (cand && (!best || cand->t < best->t)) best = cand;
}

}  // namespace

std::optional<AnalyticHit> IntersectSphere(const SphereShape& s, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                                           double t_min, double t_max) {
  const Eigen::Vector3d w = o - s.center;
  auto t = QuadraticRoot(d.squaredNorm(), 2 * w.dot(d), w.squaredNorm() - s.radius * s.radius, t_min, t_max,
                         [](double) { return true; });
  if (!t) return std::nullopt;
  return AnalyticHit{*t, (o + *t * d - s.center).normalized()};
}

namespace {
// Open tube of a cylinder (no caps): a (unit) axis from base, 0 <= s <= h.
std::optional<AnalyticHit> IntersectTube(const Eigen::Vector3d& base, const Eigen::Vector3d& a, double r, double h,
                                         const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_min, double t_max) {
  const Eigen::Vector3d w = o - base;
  const Eigen::Vector3d dp = d - d.dot(a) * a, wp = w - w.dot(a) * a;
  auto t = QuadraticRoot(dp.squaredNorm(), 2 * wp.dot(dp), wp.squaredNorm() - r * r, t_min, t_max, [&](double tt) {
    const double s = (w + tt * d).dot(a);
    return s >= 0 && s <= h;
  });
  if (!t) return std::nullopt;
  return AnalyticHit{*t, (wp + *t * dp).normalized()};
}
}  // namespace

std::optional<AnalyticHit> IntersectCylinder(const CylinderShape& c, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                                             double t_min, double t_max) {
  std::optional<AnalyticHit> best = IntersectTube(c.base, c.axis, c.radius, c.height, o, d, t_min, t_max);
  const double da = d.dot(c.axis);
  if (std::abs(da) > 1e-15) {
    const Eigen::Vector3d w = o - c.base;
    for (double s : {0.0, c.height}) {
      const double t = (s - w.dot(c.axis)) / da;
      if (t <= t_min || t >= t_max) continue;
      const Eigen::Vector3d p = w + t * d;
      if ((p - p.dot(c.axis) * c.axis).squaredNorm() <= c.radius * c.radius)
        KeepNearest(best, AnalyticHit{t, s == 0.0 ? Eigen::Vector3d(-c.axis) : c.axis});
    }
  }
  return best;
}

std::optional<AnalyticHit> IntersectCapsule(const CapsuleShape& c, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                                            double t_min, double t_max) {
  const Eigen::Vector3d axis = (c.p1 - c.p0).normalized();
  std::optional<AnalyticHit> best = IntersectTube(c.p0, axis, c.radius, (c.p1 - c.p0).norm(), o, d, t_min, t_max);
  KeepNearest(best, IntersectSphere({c.p0, c.radius}, o, d, t_min, t_max));
  KeepNearest(best, IntersectSphere({c.p1, c.radius}, o, d, t_min, t_max));
  return best;
}

std::vector<Eigen::Vector3i> TriangulatePolygon(const std::vector<Eigen::Vector3d>& poly) {
  std::vector<Eigen::Vector3i> tris;
  const int n = static_cast<int>(poly.size());
  if (n < 3) return tris;
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  for (int i = 0; i < n; ++i) normal += poly[i].cross(poly[(i + 1) % n]);
  normal.normalize();
  const Eigen::Vector3d ax = normal.unitOrthogonal(), ay = normal.cross(ax);
  std::vector<Eigen::Vector2d> p(n);
  for (int i = 0; i < n; ++i) p[i] = {ax.dot(poly[i]), ay.dot(poly[i])};
  // With (ax, ay, normal) right-handed the 2D polygon is counter-clockwise.
  auto cross = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
    return (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
  };
  std::vector<int> idx(n);
  for (int i = 0; i < n; ++i) idx[i] = i;
  int guard = 0;
  while (idx.size() > 3 && guard < 10 * n * n) {
    ++guard;
    const int m = static_cast<int>(idx.size());
    bool clipped = false;
    for (int k = 0; k < m; ++k) {
      const int i0 = idx[(k + m - 1) % m], i1 = idx[k], i2 = idx[(k + 1) % m];
      if (cross(p[i0], p[i1], p[i2]) <= 1e-14) continue;  // reflex or degenerate corner
      bool inside = false;
      for (int j : idx) {
        if (j == i0 || j == i1 || j == i2) continue;
        if (cross(p[i0], p[i1], p[j]) >= 0 && cross(p[i1], p[i2], p[j]) >= 0 && cross(p[i2], p[i0], p[j]) >= 0) {
          inside = true;
          break;
        }
      }
      if (inside) continue;
      tris.emplace_back(i0, i1, i2);
      idx.erase(idx.begin() + k);
      clipped = true;
      break;
    }
    if (!clipped) break;  // numerically stuck: fan the rest (only for near-degenerate input)
  }
  for (size_t k = 1; k + 1 < idx.size(); ++k) tris.emplace_back(idx[0], idx[k], idx[k + 1]);
  return tris;
}

}  // namespace envrecon::sim
