#include "sim/analytic.h"

#include <algorithm>
#include <cmath>
#include <limits>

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

std::optional<AnalyticHit> IntersectCone(const ConeShape& c, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                                         double t_min, double t_max) {
  // The side: |w|^2 - s^2 = r(s)^2 with w = o + t d - base, s = w . axis,
  // r(s) = radius + k s, k = (top_radius - radius) / height: a quadratic in t.
  const Eigen::Vector3d& a = c.axis;
  const double k = (c.top_radius - c.radius) / c.height;
  const Eigen::Vector3d W = o - c.base;
  const double S = W.dot(a), D = d.dot(a), R0 = c.radius + k * S;
  const double qa = d.squaredNorm() - D * D - k * k * D * D;
  const double qb = 2 * (W.dot(d) - S * D - k * D * R0);
  const double qc = W.squaredNorm() - S * S - R0 * R0;
  std::optional<AnalyticHit> best;
  auto side = [&](double t) {
    const double s = S + t * D;
    return s >= 0 && s <= c.height && c.radius + k * s >= 0;
  };
  std::optional<double> t;
  // (a < 0 for a ray steeper than the side: the same roots with the signs turned.)
  if (std::abs(qa) > 1e-300) t = qa > 0 ? QuadraticRoot(qa, qb, qc, t_min, t_max, side) : QuadraticRoot(-qa, -qb, -qc, t_min, t_max, side);
  else if (std::abs(qb) > 1e-300) {  // a ray parallel to the side: one root
    const double tt = -qc / qb;
    if (tt > t_min && tt < t_max && side(tt)) t = tt;
  }
  if (t) {
    const Eigen::Vector3d w = W + *t * d;
    const double s = w.dot(a);
    const Eigen::Vector3d radial = w - s * a;
    best = AnalyticHit{*t, (radial.normalized() * 1.0 - k * a).normalized()};
  }
  // The discs.
  if (std::abs(D) > 1e-15)
    for (const auto& [s, r] : {std::pair{0.0, c.radius}, {c.height, c.top_radius}}) {
      if (!(r > 0)) continue;
      const double tt = (s - S) / D;
      if (tt <= t_min || tt >= t_max) continue;
      const Eigen::Vector3d p = W + tt * d;
      if ((p - p.dot(a) * a).squaredNorm() <= r * r) KeepNearest(best, AnalyticHit{tt, s == 0.0 ? Eigen::Vector3d(-a) : a});
    }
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

Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                       const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + (d1 / (d1 - d3)) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double den = va + vb + vc;
  if (!(std::abs(den) > 0)) return a;  // degenerate: a point or a segment's end
  return a + ab * (vb / den) + ac * (vc / den);
}

namespace {

double DistanceToSegment(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

}  // namespace

double DistanceToShape(const Shape& shape, const Eigen::Vector3d& p) {
  if (const auto* s = std::get_if<SphereShape>(&shape)) return std::abs((p - s->center).norm() - s->radius);
  if (const auto* c = std::get_if<CylinderShape>(&shape)) {
    const Eigen::Vector3d axis = c->axis.normalized();
    const Eigen::Vector3d q = p - c->base;
    const double h = q.dot(axis), rho = (q - h * axis).norm();
    const double dh = h < 0 ? -h : h > c->height ? h - c->height : 0.0;  // beyond a disc's plane
    if (dh > 0) return rho <= c->radius ? dh : std::hypot(rho - c->radius, dh);
    if (rho >= c->radius) return rho - c->radius;
    return std::min({c->radius - rho, h, c->height - h});  // inside: the wall or a disc
  }
  if (const auto* k = std::get_if<CapsuleShape>(&shape)) return std::abs(DistanceToSegment(p, k->p0, k->p1) - k->radius);
  if (const auto* c = std::get_if<ConeShape>(&shape)) {
    // In the meridian half-plane (rho, h): the profile's three edges (base disc, side, top disc).
    const Eigen::Vector3d axis = c->axis.normalized(), q = p - c->base;
    const double h = q.dot(axis), rho = (q - h * axis).norm();
    const Eigen::Vector3d x(rho, h, 0);
    const Eigen::Vector3d a0(0, 0, 0), a1(c->radius, 0, 0), a2(c->top_radius, c->height, 0), a3(0, c->height, 0);
    double best = std::min(DistanceToSegment(x, a0, a1), DistanceToSegment(x, a1, a2));
    if (c->top_radius > 0) best = std::min(best, DistanceToSegment(x, a2, a3));
    return best;
  }
  if (const auto* b = std::get_if<BoxShape>(&shape)) {
    const Eigen::Vector3d q = (b->rotation.transpose() * (p - b->center)).cwiseAbs() - 0.5 * b->size;
    const double outside = q.cwiseMax(0.0).norm();
    return outside > 0 ? outside : -q.maxCoeff();
  }
  double best = std::numeric_limits<double>::infinity();
  if (const auto* m = std::get_if<MeshShape>(&shape)) {
    for (const Eigen::Vector3i& t : m->triangles)
      best = std::min(best, (p - ClosestPointOnTriangle(p, m->vertices[t[0]], m->vertices[t[1]], m->vertices[t[2]])).norm());
  } else if (const auto* poly = std::get_if<PolygonShape>(&shape)) {
    for (const Eigen::Vector3i& t : TriangulatePolygon(poly->vertices))
      best = std::min(best, (p - ClosestPointOnTriangle(p, poly->vertices[t[0]], poly->vertices[t[1]], poly->vertices[t[2]])).norm());
  }
  return best;
}

MeshDistance::MeshDistance(const std::vector<Eigen::Vector3d>& vertices, const std::vector<Eigen::Vector3i>& triangles)
    : vertices_(&vertices), triangles_(&triangles) {
  if (triangles.empty()) return;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const Eigen::Vector3i& t : triangles)
    for (int c = 0; c < 3; ++c) lo = lo.cwiseMin(vertices[t[c]]), hi = hi.cwiseMax(vertices[t[c]]);
  const Eigen::Vector3d extent = (hi - lo).cwiseMax(1e-9);
  // About one triangle a cell, never more than 2^21 cells.
  const double n = static_cast<double>(std::min<size_t>(triangles.size(), size_t{1} << 21));
  cell_ = std::max(std::cbrt(extent.prod() / n), extent.maxCoeff() / 128.0);
  origin_ = lo;
  for (int a = 0; a < 3; ++a) dims_[a] = std::max(1, static_cast<int>(std::ceil(extent[a] / cell_)));
  auto index = [&](const Eigen::Vector3d& q, int a) {
    return std::clamp(static_cast<int>(std::floor((q[a] - origin_[a]) / cell_)), 0, dims_[a] - 1);
  };
  const size_t cells = static_cast<size_t>(dims_.x()) * dims_.y() * dims_.z();
  std::vector<uint32_t> count(cells + 1, 0);
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 1) {
      start_.assign(cells + 1, 0);
      for (size_t c = 0; c < cells; ++c) start_[c + 1] = start_[c] + count[c];
      items_.resize(start_[cells]);
      std::fill(count.begin(), count.end(), 0);
    }
    for (size_t t = 0; t < triangles.size(); ++t) {
      Eigen::Vector3d tlo = vertices[triangles[t][0]], thi = tlo;
      for (int c = 1; c < 3; ++c) tlo = tlo.cwiseMin(vertices[triangles[t][c]]), thi = thi.cwiseMax(vertices[triangles[t][c]]);
      for (int z = index(tlo, 2); z <= index(thi, 2); ++z)
        for (int y = index(tlo, 1); y <= index(thi, 1); ++y)
          for (int x = index(tlo, 0); x <= index(thi, 0); ++x) {
            const size_t c = (static_cast<size_t>(z) * dims_.y() + y) * dims_.x() + x;
            if (pass == 1) items_[start_[c] + count[c]] = static_cast<uint32_t>(t);
            ++count[c];
          }
    }
  }
}

double MeshDistance::operator()(const Eigen::Vector3d& p) const {
  double best = std::numeric_limits<double>::infinity();
  if (start_.empty()) return best;
  // The point's cell, or the nearest cell of the grid: for a point outside,
  // its projection q onto the grid's box is no farther from any point of
  // the box than p is, so the shells' bounds hold for it too.
  Eigen::Vector3i c;
  for (int a = 0; a < 3; ++a) c[a] = std::clamp(static_cast<int>(std::floor((p[a] - origin_[a]) / cell_)), 0, dims_[a] - 1);
  const int max_r = dims_.maxCoeff();
  for (int r = 0; r <= max_r; ++r) {
    // Cells r steps away (Chebyshev) are at least (r - 1) cells from the
    // point's: once the best is within that, no farther shell can beat it.
    if (best <= (r - 1) * cell_) break;
    for (int z = c.z() - r; z <= c.z() + r; ++z) {
      if (z < 0 || z >= dims_.z()) continue;
      for (int y = c.y() - r; y <= c.y() + r; ++y) {
        if (y < 0 || y >= dims_.y()) continue;
        const bool face = std::abs(z - c.z()) == r || std::abs(y - c.y()) == r;
        for (int x = c.x() - r; x <= c.x() + r; x += (face || r == 0) ? 1 : 2 * r) {
          if (x < 0 || x >= dims_.x()) continue;
          const size_t cell = (static_cast<size_t>(z) * dims_.y() + y) * dims_.x() + x;
          for (uint32_t k = start_[cell]; k < start_[cell + 1]; ++k) {
            const Eigen::Vector3i& t = (*triangles_)[items_[k]];
            best = std::min(best, (p - ClosestPointOnTriangle(p, (*vertices_)[t[0]], (*vertices_)[t[1]], (*vertices_)[t[2]])).norm());
          }
        }
      }
    }
  }
  return best;
}

}  // namespace envrecon::sim
