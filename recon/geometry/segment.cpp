#include "recon/geometry/segment.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <numbers>
#include <numeric>
#include <random>
#include <climits>
#include <cstddef>
#include <limits>
#include <stdexcept>
#include <string>
#include <cstdint>

#include "recon/base/error.h"
#include "recon/base/kdtree.h"

namespace envrecon {
namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Neighbours of a point: the 8 grid cells around it, or its k nearest points.
class Neighbours {
 public:
  Neighbours(const Cloud& cloud, int knn) : cloud_(cloud) {
    if (cloud.organised()) return;
    PointsAdaptor adaptor{cloud.points};
    KdTree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16));
    tree.buildIndex();
    k_ = static_cast<size_t>(knn);
    graph_.resize(cloud.size() * k_);
    std::vector<uint32_t> idx(k_ + 1);
    std::vector<double> d2(k_ + 1);
    for (size_t i = 0; i < cloud.size(); ++i) {
      const size_t found = tree.knnSearch(cloud.points[i].data(), k_ + 1, idx.data(), d2.data());
      size_t w = 0;
      for (size_t f = 0; f < found && w < k_; ++f)
        if (idx[f] != i) graph_[i * k_ + w++] = static_cast<int32_t>(idx[f]);
      for (; w < k_; ++w) graph_[i * k_ + w] = -1;
    }
  }

  // The neighbours; on a grid, `reach` cells either way (1: the 8 around).
  template <typename F>
  void ForEach(size_t i, F f, int reach = 1) const {
    if (!cloud_.organised()) {
      for (size_t k = 0; k < k_; ++k)
        if (graph_[i * k_ + k] >= 0) f(graph_[i * k_ + k]);
      return;
    }
    const Grid& g = cloud_.grids[cloud_.grid_id[i]];
    const int r0 = cloud_.row[i], c0 = cloud_.col[i];
    if (r0 >= reach && r0 < g.rows - reach && c0 >= reach && c0 < g.cols - reach) {
      // Inside the grid: no bounds to test (the same cells in the same order).
      const int32_t* centre = g.cell.data() + static_cast<size_t>(r0) * g.cols + c0;
      if (reach == 1) {  // the 8 around, unrolled (the growth's hot loop)
        const int32_t* up = centre - g.cols;
        const int32_t* down = centre + g.cols;
        for (const int32_t j : {up[-1], up[0], up[1], centre[-1], centre[1], down[-1], down[0], down[1]})
          if (j >= 0) f(j);
        return;
      }
      for (int dr = -reach; dr <= reach; ++dr) {
        const int32_t* row = centre + static_cast<ptrdiff_t>(dr) * g.cols;
        for (int dc = -reach; dc <= reach; ++dc) {
          const int32_t j = row[dc];
          if (j >= 0 && (dr != 0 || dc != 0)) f(j);
        }
      }
      return;
    }
    for (int dr = -reach; dr <= reach; ++dr) {
      const int r = r0 + dr;
      if (r < 0 || r >= g.rows) continue;
      for (int dc = -reach; dc <= reach; ++dc) {
        const int c = c0 + dc;
        if ((dr == 0 && dc == 0) || c < 0 || c >= g.cols) continue;
        const int32_t j = g.At(r, c);
        if (j >= 0) f(j);
      }
    }
  }

 private:
  const Cloud& cloud_;
  size_t k_ = 0;
  std::vector<int32_t> graph_;
};

struct Region {
  PlaneSums sums;
  // Found from its points alone (ResidualPlanes): its point normals are
  // what failed to grow it, so its curvature is measured on the points.
  bool from_points = false;
  Eigen::Vector3d view_sum = Eigen::Vector3d::Zero();
  Plane plane;
  // Its covered area (occupation's cells) when it passed occupation or was
  // found among the discarded points, the sum where planes joined; -1 unknown.
  double area_m2 = -1;
  Eigen::Vector3d View() const { return view_sum / static_cast<double>(std::max<long long>(1, sums.n)); }
};

Eigen::Vector3d ViewOf(const Cloud& c, size_t i) { return c.ViewpointOrOrigin(i); }

// The points' bow from `plane` along the in-plane direction e: across a
// cylinder of radius R they lie u^2 / (2R) off it. A quadratic fit of their
// distances against u gives |c| (1/R = 2c) and its standard error; se -1
// where fewer than 10 points or the fit is singular.
std::pair<double, double> Bow(const Cloud& cloud, const std::vector<int32_t>& members, const Plane& plane,
                              const Eigen::Vector3d& e) {
  if (members.size() < 10) return {0.0, -1.0};
  Eigen::Matrix3d xtx = Eigen::Matrix3d::Zero();
  Eigen::Vector3d xty = Eigen::Vector3d::Zero();
  double yy = 0;
  for (int32_t i : members) {
    const Eigen::Vector3d q = cloud.points[i] - plane.centroid;
    const double u = q.dot(e), y = q.dot(plane.normal);
    const Eigen::Vector3d x(1.0, u, u * u);
    xtx.noalias() += x * x.transpose();
    xty += x * y;
    yy += y * y;
  }
  const Eigen::Matrix3d inv = xtx.inverse();
  if (!inv.allFinite()) return {0.0, -1.0};
  const Eigen::Vector3d coef = inv * xty;
  const double ssr = std::max(0.0, yy - coef.dot(xty));
  return {std::abs(coef[2]), std::sqrt(ssr / (static_cast<double>(members.size()) - 3) * inv(2, 2))};
}

// The points' curvature across a plane in both in-plane directions: a
// quadric y = b0 + b1 u + b2 v + b3 u^2 + b4 u v + b5 v^2 of their distances
// y against in-plane coordinates (u along the points' longest in-plane
// direction, v across it), fitted by least squares (at most 8192 points,
// sampled evenly); its curvatures 2 b3, 2 b5 and b4 (a saddle's), each less three
// standard errors, the largest returned (1/m; 0 where none is significant,
// or fewer than 12 points). Where a plane slices a curved surface (a lamp's
// globe, 2.5 cm either side of a plane through it), the points within reach
// of the plane form a band along an arc whose distances change across it:
// a one-directional bow misses it, the quadric does not.
double PointCurvature(const Cloud& cloud, const std::vector<int32_t>& all_members, const Plane& plane) {
  constexpr size_t kSample = 8192;
  const size_t stride = std::max<size_t>(1, all_members.size() / kSample);
  std::vector<int32_t> members;
  for (size_t k = 0; k < all_members.size(); k += stride) members.push_back(all_members[k]);
  if (members.size() < 12) return 0.0;
  // The in-plane axes: the scatter's two largest directions.
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (int32_t i : members) {
    const Eigen::Vector3d q = cloud.points[i] - plane.centroid;
    scatter.noalias() += q * q.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  const Eigen::Vector3d e1 = eig.eigenvectors().col(2), e2 = plane.normal.cross(e1).normalized();
  // A few points far out in the plane (returns of another surface that
  // joined it a metre or two off) weigh on the quadric like thousands and
  // flatten it (a cylinder's facet of 8,000 returns, 1 / r = 5.4 /m, with
  // 100 floor and wall returns 0.3-2.3 m off measured 0.17 /m): points
  // beyond five robust deviations (1.4826 MAD) of either in-plane
  // coordinate from its median are left out. On a plane's own points,
  // spread evenly over it, the gate lies far beyond its border; three
  // deviations cut the tails of a curved patch's own points too, and the
  // patch, narrower, then passed for flat more often.
  {
    std::vector<double> us, vs;
    us.reserve(members.size()), vs.reserve(members.size());
    for (int32_t i : members) {
      const Eigen::Vector3d q = cloud.points[i] - plane.centroid;
      us.push_back(q.dot(e1)), vs.push_back(q.dot(e2));
    }
    auto median_and_gate = [](std::vector<double> x) {
      const auto mid = x.begin() + static_cast<ptrdiff_t>(x.size() / 2);
      std::nth_element(x.begin(), mid, x.end());
      const double med = *mid;
      for (double& t : x) t = std::abs(t - med);
      std::nth_element(x.begin(), mid, x.end());
      return std::pair{med, 5.0 * 1.4826 * *mid};
    };
    const auto [mu, gu] = median_and_gate(us);
    const auto [mv, gv] = median_and_gate(vs);
    std::vector<int32_t> kept;
    for (size_t k = 0; k < members.size(); ++k)
      if (std::abs(us[k] - mu) <= gu && std::abs(vs[k] - mv) <= gv) kept.push_back(members[k]);
    if (kept.size() >= 12) members.swap(kept);
  }
  using Vector6d = Eigen::Matrix<double, 6, 1>;
  using Matrix6d = Eigen::Matrix<double, 6, 6>;
  Matrix6d xtx = Matrix6d::Zero();
  Vector6d xty = Vector6d::Zero();
  double yy = 0;
  for (int32_t i : members) {
    const Eigen::Vector3d q = cloud.points[i] - plane.centroid;
    const double u = q.dot(e1), v = q.dot(e2), y = q.dot(plane.normal);
    Vector6d x;
    x << 1.0, u, v, u * u, u * v, v * v;
    xtx.noalias() += x * x.transpose();
    xty += x * y;
    yy += y * y;
  }
  const Eigen::LDLT<Matrix6d> ldlt(xtx);
  if (ldlt.info() != Eigen::Success) return 0.0;
  const Matrix6d inv = ldlt.solve(Matrix6d::Identity());
  if (!inv.allFinite()) return 0.0;
  const Vector6d coef = inv * xty;
  const double s2 = std::max(0.0, yy - coef.dot(xty)) / (static_cast<double>(members.size()) - 6);
  double worst = 0;
  for (auto [k, factor] : {std::pair{3, 2.0}, std::pair{5, 2.0}, std::pair{4, 1.0}}) {
    const double se = std::sqrt(std::max(0.0, s2 * inv(k, k)));
    worst = std::max(worst, factor * (std::abs(coef[k]) - 3.0 * se));
  }
  return worst;
}

// The least-squares slope of the normals' component along the in-plane
// direction e against the position u along it (u measured from
// `origin`), over the members with |u - u0| <= half (every member where
// half is 0); with the variance of those u times their count and their
// mean u. Slope and variance 0 where fewer than 3 or they do not spread.
struct NormalSlopeFit {
  double slope = 0, var = 0, mean_u = 0;
};
NormalSlopeFit NormalSlope(const Cloud& cloud, const Normals& nr, const std::vector<int32_t>& members,
                           const Eigen::Vector3d& origin, const Eigen::Vector3d& e, double u0 = 0.0, double half = 0.0) {
  double su = 0, suu = 0, sa = 0, sua = 0, n = 0;
  for (int32_t i : members) {
    const double u = (cloud.points[i] - origin).dot(e);
    if (half > 0 && std::abs(u - u0) > half) continue;
    const double a = nr.normal[i].cast<double>().dot(e);
    su += u, suu += u * u, sa += a, sua += u * a, n += 1;
  }
  NormalSlopeFit f;
  if (n > 0) f.mean_u = su / n;
  const double var = n < 3 ? 0.0 : suu - su * su / n;
  if (var > 0) f.var = var, f.slope = (sua - su * sa / n) / var;
  return f;
}

// How fast the point normals turn across a region (1/m): the slope of each
// in-plane normal component against position along that direction, the
// larger of the two in-plane axes. About 1 / radius on a cylinder, 0 on a
// plane. An axis counts only where the normals turn by at least `min_turn`
// (radians) across the region at that slope (its width taken as that of a
// uniform strip, sqrt(12 var)): on a strip a few centimetres wide (a window
// reveal cut by the image's border) the normals tilted by the creases on
// both sides give a steep slope but no more turn than a plane's normals
// can have; a facet of a cylinder turns by about twice the growth angle.
// Along such an axis the points decide instead: their bow from the plane
// (a quadratic coefficient of the distances against u significantly above
// `quad_min`, 1/m) is a curvature of twice that coefficient. Along an axis
// the normals do turn on, the points must bow too (at least half as much as
// that turn means): a door jamb 20 cm deep, whose normal neighbourhoods
// reach the wall and the door, turns by up to 15 deg and lies flat.
// Points off the plane by more than three robust deviations of the region's
// distances are left out of both (voxel centroids averaged across a crease).
// Only points whose own neighbourhood is flat (seed quality) count: near
// a crease a box straddles the next plane and tilts the normal, which on a
// narrow plane (a door jamb) would look like curvature; a cylinder's facets
// are flat at every point, so they still count there.
double RegionCurvature(const Cloud& cloud, const Normals& nr, const std::vector<int32_t>& all_members,
                       const Plane& plane, float flat, double min_turn, double quad_min) {
  // Normals far from the plane's (beyond 25 deg) are not part of a steady
  // turn but of a box that reached across a crease: they are left out too.
  const float cos_max = static_cast<float>(std::cos(25.0 * std::numbers::pi / 180.0));
  const Eigen::Vector3f pn = plane.normal.cast<float>();
  // A slope is well estimated from a few thousand points: large planes are
  // sampled evenly.
  constexpr size_t kSample = 4096;
  const size_t stride = std::max<size_t>(1, all_members.size() / kSample);
  std::vector<int32_t> members;
  for (size_t k = 0; k < all_members.size(); k += stride) {
    const int32_t i = all_members[k];
    if (nr.flatness[i] <= flat && std::abs(nr.normal[i].dot(pn)) >= cos_max) members.push_back(i);
  }
  // Where few are (under a quarter of the sample: under 1 cm of range
  // noise, few boxes on a cylinder of 0.2 m radius are that flat), all count.
  const size_t sampled = (all_members.size() + stride - 1) / stride;
  if (members.size() < std::max<size_t>(10, sampled / 4)) {
    members.clear();
    for (size_t k = 0; k < all_members.size(); k += stride) members.push_back(all_members[k]);
  }
  // Points far off the plane for its spread (beyond 3 robust standard
  // deviations of the distances, 1.4826 MAD) are not part of a smooth bow:
  // at a crease between an unorganised cloud's planes the voxel centroids
  // average both faces and lie a centimetre or two off either.
  if (!members.empty()) {
    std::vector<double> dist;
    dist.reserve(members.size());
    for (int32_t i : members) dist.push_back(plane.Distance(cloud.points[i]));
    std::vector<double> tmp = dist;
    std::nth_element(tmp.begin(), tmp.begin() + tmp.size() / 2, tmp.end());
    const double med = tmp[tmp.size() / 2];
    for (double& t : tmp) t = std::abs(t - med);
    std::nth_element(tmp.begin(), tmp.begin() + tmp.size() / 2, tmp.end());
    const double gate = 3.0 * 1.4826 * tmp[tmp.size() / 2];
    std::vector<int32_t> kept;
    for (size_t k = 0; k < members.size(); ++k)
      if (std::abs(dist[k] - med) <= gate) kept.push_back(members[k]);
    if (kept.size() >= 10) members.swap(kept);
  }
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (int32_t i : members) {
    const Eigen::Vector3d q = cloud.points[i] - plane.centroid;
    scatter.noalias() += q * q.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  double worst = 0;
  for (int axis : {1, 2}) {
    const Eigen::Vector3d e = eig.eigenvectors().col(axis);
    const NormalSlopeFit whole = NormalSlope(cloud, nr, members, plane.centroid, e);
    const double signed_slope = whole.slope, var = whole.var;
    if (!(var > 0)) continue;
    const double n = static_cast<double>(members.size());
    const double width = std::sqrt(12.0 * var / n);  // of a uniform strip with that variance
    const double slope = std::abs(signed_slope);
    // The points themselves (Bow): their bow from the plane across u.
    const auto [c, se_c] = Bow(cloud, members, plane, e);
    if (slope * width >= min_turn) {
      // The normals turn, but where the points are flat (a bow under a
      // quarter of what that turn means, beyond three standard errors)
      // the turn may be the boxes at a narrow plane's creases (a door
      // jamb 20 cm deep whose neighbourhoods reach the wall on one side
      // and the door on the other), not a curved surface. Where the
      // noise hides the bow (a cylinder 0.2-0.3 m in radius under 1 cm of
      // range noise: the growth kept, at the strip's edges, the points
      // the noise put near the plane), the normals decide: a crease turns
      // them at the strip's edges only, a curved surface evenly, so there
      // the middle half of the strip turns at least 0.75 times as fast as
      // the whole, and the points bow at all (beyond three standard
      // errors: a jamb's lie flat).
      if (se_c >= 0 && c + 3.0 * se_c < 0.25 * slope) {
        const NormalSlopeFit middle = NormalSlope(cloud, nr, members, plane.centroid, e, whole.mean_u, 0.25 * width);
        if (!(middle.var > 0) || middle.slope * signed_slope < 0.75 * slope * slope || c - 3.0 * se_c <= 0) continue;
      }
      worst = std::max(worst, slope);
      continue;
    }
    // Little turn of the normals: a strip of a plane, or a surface curved
    // more tightly than the normal boxes are wide (their normals smoothed
    // flat: a 9 cm fire extinguisher). The points decide: a coefficient
    // more than three standard errors above quad_min is a curvature.
    if (se_c >= 0 && c - 3.0 * se_c > quad_min) worst = std::max(worst, 2.0 * c);
  }
  return worst;
}

// Stage 1: region growing from the flattest seeds.
std::vector<Region> GrowRegions(const Cloud& cloud, const Normals& nr, const Neighbours& nb, const SegmentOptions& o,
                                std::vector<int32_t>& label, long long& curved) {
  const size_t n = cloud.size();
  // Seeds ordered by flatness: a counting sort into buckets is enough.
  constexpr int kBuckets = 64;
  std::vector<std::vector<int32_t>> buckets(kBuckets);
  for (size_t i = 0; i < n; ++i)
    if (nr.valid[i] && nr.flatness[i] < o.seed_max_flatness)
      buckets[std::min(kBuckets - 1, static_cast<int>(nr.flatness[i] / o.seed_max_flatness * kBuckets))].push_back(
          static_cast<int32_t>(i));
  const float cos_grow = static_cast<float>(std::cos(o.grow_angle_rad));
  const double max_normal_se = std::tan(o.grow_angle_rad / 4);
  const double min_refit_cos = o.refit_within_grow_angle ? std::cos(o.grow_angle_rad) : -1.0;
  // Points that may still join a region: a valid, flat enough normal and no
  // label yet (cleared as a point is labelled, so the growth's test reads
  // this one byte a neighbour, not the label too).
  std::vector<uint8_t> open(n);
  for (size_t i = 0; i < n; ++i) open[i] = label[i] == -1 && nr.valid[i] && nr.flatness[i] <= o.grow_max_flatness;
  std::vector<Region> regions;
  // The region's points in the order they joined: its growth's queue
  // (a point joins as it is queued).
  std::vector<int32_t> members;
  members.reserve(n / 4);
  constexpr int32_t kTried = -2;
  for (const auto& bucket : buckets)
    for (int32_t seed : bucket) {
      if (label[seed] != -1) continue;
      const int32_t id = static_cast<int32_t>(regions.size());
      Region r;
      r.plane.normal = nr.normal[seed].cast<double>();
      r.plane.d = r.plane.normal.dot(cloud.points[seed]);
      members.assign(1, seed);
      label[seed] = id, open[seed] = 0;
      r.sums.Add(cloud.points[seed]);
      r.view_sum += ViewOf(cloud, seed);
      long long next_fit = 8;
      // The plane as the tests below read it (in registers, not through r).
      Eigen::Vector3d normal = r.plane.normal;
      Eigen::Vector3f normal_f = normal.cast<float>();
      double d = r.plane.d;
      for (size_t q = 0; q < members.size(); ++q) {
        nb.ForEach(static_cast<size_t>(members[q]), [&](int32_t j) {
          if (!open[j]) return;
          const Eigen::Vector3d& p = cloud.points[j];
          if (std::abs(normal.dot(p) - d) > o.grow_distance_m) return;
          if (std::abs(nr.normal[j].dot(normal_f)) < cos_grow) return;
          label[j] = id, open[j] = 0;
          members.push_back(j);
          r.sums.Add(p);
          r.view_sum += ViewOf(cloud, j);
          if (r.sums.n >= next_fit) {
            // Refit, but keep the seed's normal while the points cannot yet
            // tell it better: the first few neighbours on a grid whose rows
            // are 0.09 deg apart lie nearly on a line, and a plane through a
            // line turns freely about it (the growth would stall in a
            // wrong plane). The normal's standard error is about
            // sqrt(lambda3 / (lambda2 n)).
            // Nor where the fit turns farther than the growth angle from
            // the plane (SegmentOptions::refit_within_grow_angle): its
            // points joined with normals within that angle of it, so such a
            // fit describes their noise, not their surface. A range
            // sensor's noise lies along its rays, and where the
            // samples are spread less than that noise one way (a tilting
            // SICK swept at 50,000 steps has rows 0.0018 deg apart: the
            // first points are three columns of a few rows each), the
            // noise alone makes the second spread, the smallest lies
            // across both the columns and the ray, and the fit is a plane
            // containing the ray, with a small standard error. Refitted to
            // it, the regions of that sweep stopped at their eighth point
            // (1.75 M initial planes where 3 points make one) and 36% of
            // its points were discarded after the growth.
            const Plane fit = FitPlane(r.sums, r.View());
            const double se = std::sqrt(fit.eigenvalues[0] / (fit.eigenvalues[1] * static_cast<double>(fit.count)));
            if (se <= max_normal_se && std::abs(fit.normal.dot(r.plane.normal)) >= min_refit_cos) {
              r.plane = fit;
            } else {
              r.plane.centroid = fit.centroid;
              r.plane.d = r.plane.normal.dot(fit.centroid);
            }
            next_fit = r.sums.n + r.sums.n / 2;
            normal = r.plane.normal, normal_f = normal.cast<float>(), d = r.plane.d;
          }
        });
      }
      if (static_cast<int>(members.size()) < o.min_region_points) {
        for (int32_t m : members) label[m] = kTried;
        continue;
      }
      r.plane = FitPlane(r.sums, r.View());
      if (RegionCurvature(cloud, nr, members, r.plane, static_cast<float>(o.seed_max_flatness), o.min_curved_turn_rad,
                          0.5 * o.max_region_curvature) > o.max_region_curvature) {
        ++curved;
        for (int32_t m : members) label[m] = kTried;
        continue;
      }
      regions.push_back(std::move(r));
    }
  for (auto& l : label)
    if (l == kTried) l = -1;
  return regions;
}

// Stage 2: merge alike planes, largest first; a merge is refitted and must stay flat.
std::vector<int32_t> MergeByVicinity(std::vector<Region>& regions, const SegmentOptions& o, std::vector<Region>& merged) {
  std::vector<int32_t> order(regions.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return regions[a].sums.n > regions[b].sums.n; });
  std::vector<int32_t> map(regions.size(), -1);
  const double cos_merge = std::cos(o.merge_angle_rad);
  for (int32_t r : order) {
    const Region& cand = regions[r];
    int32_t into = -1;
    for (size_t m = 0; m < merged.size() && into < 0; ++m) {
      const Plane& a = merged[m].plane;
      const Plane& b = cand.plane;
      // Unoriented: a viewpoint on or near the plane (a cloud file's
      // default origin on the floor) leaves its side undecided.
      if (std::abs(a.normal.dot(b.normal)) < cos_merge) continue;
      if (std::abs(a.Distance(b.centroid)) > o.merge_offset_m || std::abs(b.Distance(a.centroid)) > o.merge_offset_m)
        continue;
      PlaneSums s = merged[m].sums;
      s.Merge(cand.sums);
      const Eigen::Vector3d view = (merged[m].view_sum + cand.view_sum) / static_cast<double>(s.n);
      const Plane fit = FitPlane(s, view);
      if (fit.rms_m > o.merge_max_rms_m) continue;
      merged[m].sums = s;
      merged[m].from_points = merged[m].from_points || cand.from_points;
      merged[m].view_sum += cand.view_sum;
      merged[m].plane = fit;
      into = static_cast<int32_t>(m);
    }
    if (into < 0) {
      into = static_cast<int32_t>(merged.size());
      merged.push_back(cand);
    }
    map[r] = into;
  }
  return map;
}

// floor(x) as an integer, by truncation and a correction below zero: the
// same value as std::floor, without its library call (x86-64's baseline has
// no rounding instruction). x finite and within int64's range.
int64_t FloorToInt(double x) {
  const int64_t t = static_cast<int64_t>(x);
  return t - static_cast<int64_t>(x < static_cast<double>(t));
}

// Area covered by a plane's points: occupied cells of a grid laid on the plane.
double CoveredArea(const Cloud& cloud, const std::vector<int32_t>& idx, const Plane& p, double cell) {
  if (idx.empty()) return 0.0;
  const Eigen::Vector3d u = p.normal.unitOrthogonal(), v = p.normal.cross(u);
  std::vector<std::pair<int64_t, int64_t>> ab(idx.size());
  int64_t a_lo = INT64_MAX, a_hi = INT64_MIN, b_lo = INT64_MAX, b_hi = INT64_MIN;
  for (size_t k = 0; k < idx.size(); ++k) {
    const Eigen::Vector3d q = cloud.points[idx[k]] - p.centroid;
    const int64_t a = FloorToInt(u.dot(q) / cell), b = FloorToInt(v.dot(q) / cell);
    ab[k] = {a, b};
    a_lo = std::min(a_lo, a), a_hi = std::max(a_hi, a), b_lo = std::min(b_lo, b), b_hi = std::max(b_hi, b);
  }
  size_t occupied = 0;
  const uint64_t wa = static_cast<uint64_t>(a_hi - a_lo) + 1, wb = static_cast<uint64_t>(b_hi - b_lo) + 1;
  if (wa * wb <= (uint64_t{1} << 26)) {  // a bitmap over the bounding box (at most 8 MB)
    std::vector<uint8_t> seen(wa * wb, 0);
    for (const auto& [a, b] : ab) {
      uint8_t& c = seen[static_cast<uint64_t>(a - a_lo) * wb + static_cast<uint64_t>(b - b_lo)];
      occupied += !c;
      c = 1;
    }
  } else {
    std::sort(ab.begin(), ab.end());
    occupied = static_cast<size_t>(std::unique(ab.begin(), ab.end()) - ab.begin());
  }
  return static_cast<double>(occupied) * cell * cell;
}

// CoveredArea of every plane at once, the same cells and the same numbers,
// without lists of each plane's points (at 40 M points those lists cost
// more than the areas): one pass over the labels counts each plane's points
// and bounds its cells, a second marks them in a bitmap per plane. A plane
// with fewer than `min_points` points gets area 0. Its points per plane in
// `count` (where given).
std::vector<double> CoveredAreas(const Cloud& cloud, const std::vector<int32_t>& label, const std::vector<Plane>& planes, double cell,
                                 long long min_points, std::vector<long long>* count_out = nullptr) {
  const size_t np = planes.size();
  std::vector<Eigen::Vector3d> u(np), v(np), centroid(np);
  for (size_t k = 0; k < np; ++k) {
    u[k] = planes[k].normal.unitOrthogonal(), v[k] = planes[k].normal.cross(u[k]), centroid[k] = planes[k].centroid;
  }
  // floor(x / cell) as CoveredArea's: x / cell in double, then FloorToInt.
  auto cell_of = [&](size_t i, int32_t l, int64_t& a, int64_t& b) {
    const Eigen::Vector3d q = cloud.points[i] - centroid[l];
    a = FloorToInt(u[l].dot(q) / cell), b = FloorToInt(v[l].dot(q) / cell);
  };
  // The first pass bounds the in-plane coordinates themselves (the cells'
  // bounds follow: floor(x / cell) is monotonic in x), without a division.
  std::vector<long long> count(np, 0);
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> u_lo(np, inf), u_hi(np, -inf), v_lo(np, inf), v_hi(np, -inf);
  for (size_t i = 0; i < label.size(); ++i) {
    const int32_t l = label[i];
    if (l < 0) continue;
    const Eigen::Vector3d q = cloud.points[i] - centroid[l];
    const double x = u[l].dot(q), y = v[l].dot(q);
    ++count[l];
    u_lo[l] = std::min(u_lo[l], x), u_hi[l] = std::max(u_hi[l], x), v_lo[l] = std::min(v_lo[l], y), v_hi[l] = std::max(v_hi[l], y);
  }
  std::vector<int64_t> a_lo(np, 0), a_hi(np, 0), b_lo(np, 0), b_hi(np, 0);
  for (size_t k = 0; k < np; ++k)
    if (count[k] > 0)
      a_lo[k] = FloorToInt(u_lo[k] / cell), a_hi[k] = FloorToInt(u_hi[k] / cell), b_lo[k] = FloorToInt(v_lo[k] / cell), b_hi[k] = FloorToInt(v_hi[k] / cell);
  // A bitmap over each plane's bounding box of cells where that is at most
  // 64 M cells (CoveredArea's limit); else the plane's cells sorted.
  std::vector<std::vector<uint8_t>> seen(np);
  std::vector<std::vector<std::pair<int64_t, int64_t>>> listed(np);
  std::vector<uint64_t> wb(np, 0);
  std::vector<size_t> occupied(np, 0);
  for (size_t k = 0; k < np; ++k) {
    if (count[k] == 0 || count[k] < min_points) continue;
    const uint64_t wa = static_cast<uint64_t>(a_hi[k] - a_lo[k]) + 1;
    wb[k] = static_cast<uint64_t>(b_hi[k] - b_lo[k]) + 1;
    if (wa * wb[k] <= (uint64_t{1} << 26)) seen[k].assign(wa * wb[k], 0);
    else listed[k].reserve(static_cast<size_t>(count[k]));
  }
  for (size_t i = 0; i < label.size(); ++i) {
    const int32_t l = label[i];
    if (l < 0 || count[l] < min_points) continue;
    int64_t a, b;
    cell_of(i, l, a, b);
    if (!seen[l].empty()) {
      uint8_t& c = seen[l][static_cast<uint64_t>(a - a_lo[l]) * wb[l] + static_cast<uint64_t>(b - b_lo[l])];
      occupied[l] += !c;
      c = 1;
    } else {
      listed[l].emplace_back(a, b);
    }
  }
  std::vector<double> area(np, 0.0);
  for (size_t k = 0; k < np; ++k) {
    if (!listed[k].empty()) {
      std::sort(listed[k].begin(), listed[k].end());
      occupied[k] = static_cast<size_t>(std::unique(listed[k].begin(), listed[k].end()) - listed[k].begin());
    }
    area[k] = static_cast<double>(occupied[k]) * cell * cell;
  }
  if (count_out) *count_out = std::move(count);
  return area;
}

// Final, boundaries: where two planes meet, the growth of the one that got
// there first has taken points of the other (near a crease both fit within
// the growth distance). A point beside another plane's points that lies
// closer to that plane moves to it; the boundary moves at most one
// neighbour per pass, so a few passes settle it at the crease. Each pass
// decides from the labels of the pass before (the result does not depend
// on the visiting order) and revisits only the neighbours of what moved.
void SettleBoundaries(const Cloud& cloud, const Neighbours& nb, const std::vector<Region>& planes,
                      const SegmentOptions& o, std::vector<int32_t>& label) {
  const size_t n = cloud.size();
  // With boundary_refit_max_area_m2, the planes covering at most that area
  // as their points now give them, refitted after every pass: one fitted
  // across a crease (a door's panel and some of its jamb) is tilted toward
  // the other face, and its points there stay closer to it than to their
  // own plane until it turns back. Large planes are not: their fits hardly
  // move, and refitted to the noisier points the final stage spread into
  // them they turn (cm-mode scans).
  std::vector<Plane> fit(planes.size());
  for (size_t k = 0; k < planes.size(); ++k) fit[k] = planes[k].plane;
  std::vector<uint8_t> refitted(planes.size(), 0);
  bool refit = false;
  std::vector<PlaneSums> sums(planes.size());
  if (o.boundary_refit_max_area_m2 > 0) {
    // Their areas as occupation measured them (the final spreading adds a
    // rim), measured here only where unknown.
    std::vector<double> area(planes.size());
    bool unknown = false;
    for (size_t k = 0; k < planes.size(); ++k) area[k] = planes[k].area_m2, unknown |= area[k] < 0;
    if (unknown) {
      const std::vector<double> measured = CoveredAreas(cloud, label, fit, o.occupation_cell_m, 0);
      for (size_t k = 0; k < planes.size(); ++k)
        if (area[k] < 0) area[k] = measured[k];
    }
    for (size_t k = 0; k < planes.size(); ++k) refit |= (refitted[k] = area[k] <= o.boundary_refit_max_area_m2) != 0;
  }
  auto refit_all = [&](const std::vector<uint8_t>* changed) {
    for (size_t k = 0; k < planes.size(); ++k)
      if (refitted[k] && (!changed || (*changed)[k]) && sums[k].n >= 3) fit[k] = FitPlane(sums[k], planes[k].View());
  };
  if (refit) {
    for (size_t i = 0; i < n; ++i)
      if (label[i] >= 0 && refitted[label[i]]) sums[label[i]].Add(cloud.points[i]);
    refit_all(nullptr);
  }
  std::vector<int32_t> pending, next, moved;
  std::vector<int32_t> to;
  std::vector<uint8_t> queued(n, 0);
  pending.reserve(n / 8);
  if (cloud.organised()) {
    // Each grid edge once (right, down and the two diagonals below): both
    // ends of an edge between two planes are on the boundary.
    std::vector<uint8_t> edge(n, 0);
    for (const Grid& g : cloud.grids)
      for (int r = 0; r < g.rows; ++r) {
        const int32_t* row = g.cell.data() + static_cast<size_t>(r) * static_cast<size_t>(g.cols);
        const int32_t* below = r + 1 < g.rows ? row + g.cols : nullptr;
        for (int c = 0; c < g.cols; ++c) {
          const int32_t i = row[c];
          if (i < 0) continue;
          const int32_t a = label[i];
          if (a < 0) continue;
          auto pair = [&](int32_t j) {
            if (j < 0) return;
            const int32_t b = label[j];
            if (b >= 0 && b != a) edge[i] = edge[j] = 1;
          };
          if (c + 1 < g.cols) pair(row[c + 1]);
          if (below) {
            if (c > 0) pair(below[c - 1]);
            pair(below[c]);
            if (c + 1 < g.cols) pair(below[c + 1]);
          }
        }
      }
    for (size_t i = 0; i < n; ++i)
      if (edge[i]) pending.push_back(static_cast<int32_t>(i));
  } else {
    for (size_t i = 0; i < n; ++i) {
      if (label[i] < 0) continue;
      bool edge = false;
      nb.ForEach(i, [&](int32_t j) { edge |= label[j] >= 0 && label[j] != label[i]; });
      if (edge) pending.push_back(static_cast<int32_t>(i));
    }
  }
  for (int pass = 0; pass < o.boundary_passes && !pending.empty(); ++pass) {
    moved.clear();
    to.clear();
    for (int32_t i : pending) {
      const int32_t a = label[i];
      if (a < 0) continue;
      const Eigen::Vector3d& p = cloud.points[i];
      int32_t best = a;
      // Between two refitted planes the point goes by their refits; where
      // either is not refitted, by the fits the planes came with (a large
      // wall does not take a jamb's crease because the jamb's refit turned).
      double chosen = std::numeric_limits<double>::infinity();
      nb.ForEach(static_cast<size_t>(i), [&](int32_t j) {
        const int32_t b = label[j];
        if (b < 0 || b == a || b == best) return;
        const bool both = refitted[a] && refitted[b];
        const double da = std::abs((both ? fit[a] : planes[a].plane).Distance(p));
        const double db = std::abs((both ? fit[b] : planes[b].plane).Distance(p));
        if (db < da && db <= o.reassign_distance_m && db < chosen) best = b, chosen = db;
      });
      if (best != a) moved.push_back(i), to.push_back(best);
    }
    if (refit) {
      std::vector<uint8_t> changed(planes.size(), 0);
      for (size_t k = 0; k < moved.size(); ++k) {
        const Eigen::Vector3d& p = cloud.points[moved[k]];
        const int32_t from = label[moved[k]];
        if (refitted[from]) sums[from].Remove(p), changed[from] = 1;
        if (refitted[to[k]]) sums[to[k]].Add(p), changed[to[k]] = 1;
      }
      for (size_t k = 0; k < moved.size(); ++k) label[moved[k]] = to[k];
      refit_all(&changed);
    } else {
      for (size_t k = 0; k < moved.size(); ++k) label[moved[k]] = to[k];
    }
    next.clear();
    for (int32_t i : moved)
      nb.ForEach(static_cast<size_t>(i), [&](int32_t j) {
        if (label[j] >= 0 && !queued[j]) queued[j] = 1, next.push_back(j);
      });
    for (int32_t j : next) queued[j] = 0;
    pending.swap(next);
  }
}

// After occupation, the planes among the discarded points, found from the
// points alone. Region growing needs the point normals to agree, and where a
// plane is seen a few pixels wide at grazing incidence (a window's sill,
// lintel and reveals from across a room) every normal box reaches the wall
// or the glass beside it, and a depth camera's noise along its rays (5 cm at
// 82 deg) scatters what is left: no seed grows. The planes found so far
// have taken the wall and the glass, so what is left there is the strip.
// The discarded points are split into pieces linked through the growth
// graph (on a grid, cells up to two apart; neighbours within
// residual_link_m). On each piece, planes are drawn by RANSAC (Fischler and
// Bolles, Comm. ACM 24(6), 1981) from triples of points near one another
// (among the 48 reached first from one), each scored by the points of an
// even sample of at most 1024 within grow_distance_m. The best is refitted
// by least squares on the largest linked part of the points within reach,
// while that part grows, then once more leaving out points beyond three
// robust deviations. The part is kept if it is large enough (points and
// covered area as in stage 3), fits within merge_max_rms_m and does not
// bend (PointCurvature at most max_region_curvature: a bin, a lamp's globe
// is not a plane). Then the next plane of the piece, until
// residual_failures fail in a row. Returns how many were found.
int ResidualPlanes(const Cloud& cloud, const Neighbours& nb, const SegmentOptions& o, std::vector<int32_t>& label,
                   std::vector<Region>& planes, long long& curved) {
  const size_t n = cloud.size();
  // On a grid, pieces link across a cell or two taken by the planes beside
  // them: a strip three rows wide breaks wherever one column went to the wall.
  constexpr int kReach = 2;
  const double link2 = o.residual_link_m * o.residual_link_m;
  auto linked = [&](int32_t a, int32_t b) { return (cloud.points[a] - cloud.points[b]).squaredNorm() <= link2; };
  // The discarded points' own numbers (-1: not discarded), so the work
  // arrays below are as long as they are few.
  std::vector<int32_t> local(n, -1);
  int32_t discarded = 0;
  for (size_t i = 0; i < n; ++i)
    if (label[i] == -1) local[i] = discarded++;
  // Pieces of the discarded points: per point its piece (-2: in one too
  // small for a plane; -1: not reached yet).
  std::vector<int32_t> piece(static_cast<size_t>(discarded), -1);
  std::vector<std::vector<int32_t>> pieces;
  for (size_t i = 0; i < n; ++i) {
    if (local[i] < 0 || piece[local[i]] != -1) continue;
    const int32_t id = static_cast<int32_t>(pieces.size());
    std::vector<int32_t> members(1, static_cast<int32_t>(i));
    piece[local[i]] = id;
    for (size_t q = 0; q < members.size(); ++q)
      nb.ForEach(static_cast<size_t>(members[q]), [&](int32_t j) {
        if (local[j] < 0 || piece[local[j]] != -1 || !linked(members[q], j)) return;
        piece[local[j]] = id;
        members.push_back(j);
      }, kReach);
    if (static_cast<int>(members.size()) >= o.min_plane_points) pieces.push_back(std::move(members));
    else for (int32_t m : members) piece[local[m]] = -2;  // too small: no plane
  }
  int found = 0;
  std::mt19937_64 rng(static_cast<uint64_t>(o.residual_seed));
  auto draw = [&](size_t size) { return static_cast<size_t>(rng() % size); };
  // Per discarded point: still to be explained in its piece, and the last
  // hypothesis or part that visited it.
  std::vector<uint8_t> alive(static_cast<size_t>(discarded), 0);
  std::vector<int32_t> mark(static_cast<size_t>(discarded), -1);
  std::vector<int32_t> near, inliers, part, queue;
  int32_t stamp = 0;
  for (std::vector<int32_t>& members : pieces) {
    for (int32_t m : members) alive[local[m]] = 1;
    int failures = 0;
    while (failures < o.residual_failures) {
      members.erase(std::remove_if(members.begin(), members.end(), [&](int32_t m) { return !alive[local[m]]; }),
                    members.end());
      if (static_cast<int>(members.size()) < o.min_plane_points) break;
      // Hypotheses: a point and two more among the 48 reached first from it
      // through the graph (triples from one surface, mostly).
      Plane best;
      long long best_count = 0;
      // Hypotheses are scored on an even sample of at most 1024 points.
      const size_t sample_step = std::max<size_t>(1, members.size() / 1024);
      // Stopped early once a better plane is unlikely to be drawn: after N
      // draws with N log(1 - w^3) <= log(0.01), w the best plane's share of
      // the sample (Fischler and Bolles' bound; triples drawn near one
      // another are all on one plane more often than w^3, so it errs long).
      const size_t sampled = (members.size() + sample_step - 1) / sample_step;
      long long needed = o.residual_iterations;
      for (long long h = 0; h < needed; ++h) {
        const int32_t a = members[draw(members.size())];
        near.assign(1, a);
        mark[local[a]] = ++stamp;
        for (size_t q = 0; q < near.size() && near.size() < 48; ++q)
          nb.ForEach(static_cast<size_t>(near[q]), [&](int32_t j) {
            const int32_t lj = local[j];
            if (lj < 0 || !alive[lj] || mark[lj] == stamp || near.size() >= 48 || !linked(near[q], j)) return;
            mark[lj] = stamp;
            near.push_back(j);
          });
        if (near.size() < 3) continue;
        const Eigen::Vector3d& pa = cloud.points[a];
        const Eigen::Vector3d ab = cloud.points[near[1 + draw(near.size() - 1)]] - pa;
        const Eigen::Vector3d ac = cloud.points[near[1 + draw(near.size() - 1)]] - pa;
        const Eigen::Vector3d cross = ab.cross(ac);
        // A triple nearly on a line turns the plane freely about it.
        if (!(cross.norm() > 0.1 * ab.norm() * ac.norm())) continue;
        Plane p;
        p.normal = cross.normalized();
        p.d = p.normal.dot(pa);
        long long count = 0;
        for (size_t k = 0; k < members.size(); k += sample_step)
          count += std::abs(p.Distance(cloud.points[members[k]])) <= o.grow_distance_m;
        if (count > best_count) {
          best_count = count, best = p;
          const double w = static_cast<double>(count) / static_cast<double>(sampled);
          const double miss = 1.0 - w * w * w;
          if (miss <= 0) needed = h + 1;
          else if (miss < 1)
            needed = std::min<long long>(
                needed, h + 1 + static_cast<long long>(std::ceil(std::log(0.01) / std::log(miss))));
        }
      }
      if (best_count == 0) break;
      best_count = 0;
      for (int32_t m : members) best_count += std::abs(best.Distance(cloud.points[m])) <= o.grow_distance_m;
      if (best_count < o.min_plane_points) break;
      // Least squares on the largest linked part of the points within reach
      // of the plane, repeated while that part grows: a triple's plane is
      // rough, and on a long narrow strip tilted enough to reach only part
      // of it; each refit reaches a little further along.
      Region r;
      part.clear();
      for (int it = 0; it < 12; ++it) {
        inliers.clear();
        for (int32_t m : members)
          if (std::abs(best.Distance(cloud.points[m])) <= o.grow_distance_m) inliers.push_back(m);
        const int32_t in = ++stamp;
        for (int32_t m : inliers) mark[local[m]] = in;
        const int32_t seen = ++stamp;
        std::vector<int32_t> largest;
        for (int32_t start : inliers) {
          if (mark[local[start]] != in) continue;
          queue.assign(1, start);
          mark[local[start]] = seen;
          for (size_t q = 0; q < queue.size(); ++q)
            nb.ForEach(static_cast<size_t>(queue[q]), [&](int32_t j) {
              if (local[j] < 0 || mark[local[j]] != in || !linked(queue[q], j)) return;
              mark[local[j]] = seen;
              queue.push_back(j);
            }, kReach);
          if (queue.size() > largest.size()) largest.swap(queue);
        }
        if (largest.size() < 3 || (it > 0 && largest.size() <= part.size())) break;
        part.swap(largest);
        r.sums = PlaneSums{}, r.view_sum.setZero();
        for (int32_t m : part) r.sums.Add(cloud.points[m]), r.view_sum += ViewOf(cloud, m);
        best = FitPlane(r.sums, r.View());
      }
      // Then robustly: points beyond three robust deviations (1.4826 MAD) of
      // the part's distances are left out of the fit. A clean strip (3 mm of
      // noise) that took in a few points of the wall beside it, 2 cm off,
      // would otherwise tilt by degrees.
      for (int it = 0; it < 2 && part.size() >= 12; ++it) {
        std::vector<double> dist;
        dist.reserve(part.size());
        for (int32_t m : part) dist.push_back(std::abs(best.Distance(cloud.points[m])));
        std::vector<double> tmp = dist;
        std::nth_element(tmp.begin(), tmp.begin() + tmp.size() / 2, tmp.end());
        const double gate = 3.0 * 1.4826 * tmp[tmp.size() / 2];
        if (!(gate < o.grow_distance_m)) break;
        PlaneSums sums;
        Eigen::Vector3d view = Eigen::Vector3d::Zero();
        for (size_t k = 0; k < part.size(); ++k)
          if (dist[k] <= gate) sums.Add(cloud.points[part[k]]), view += ViewOf(cloud, part[k]);
        if (sums.n < 12) break;
        best = FitPlane(sums, view / static_cast<double>(sums.n));
      }
      bool ok = static_cast<int>(part.size()) >= o.min_plane_points;
      if (ok) {
        r.plane = best;
        ok = FitPlane(r.sums, r.View()).rms_m <= o.merge_max_rms_m;
        if (ok) r.area_m2 = CoveredArea(cloud, part, r.plane, o.occupation_cell_m), ok = r.area_m2 >= o.min_area_m2;
      }
      if (ok) {
        ok = PointCurvature(cloud, part, r.plane) <= o.max_region_curvature;
        if (!ok) ++curved;
      }
      if (!ok) {
        ++failures;
        for (int32_t m : part.empty() ? inliers : part) alive[local[m]] = 0;
        continue;
      }
      failures = 0;
      r.from_points = true;
      const int32_t id = static_cast<int32_t>(planes.size());
      for (int32_t m : part) label[m] = id, alive[local[m]] = 0;
      planes.push_back(std::move(r));
      ++found;
    }
    for (int32_t m : members) alive[local[m]] = 0;
  }
  return found;
}

}  // namespace

void SegmentOptions::Check() const {
  auto pos = [](double v, const char* name) {
    if (!(v > 0) || !std::isfinite(v)) throw OptionError(std::string(name) + " must be positive");
  };
  pos(seed_max_flatness, "segment.seed_max_flatness");
  pos(grow_max_flatness, "segment.grow_max_flatness");
  pos(grow_angle_rad, "segment.grow_angle_deg");
  pos(grow_distance_m, "segment.grow_distance_m");
  pos(max_region_curvature, "segment.max_region_curvature");
  if (!(min_curved_turn_rad >= 0) || !(min_curved_turn_rad < std::numbers::pi / 2))
    throw OptionError("segment.min_curved_turn_deg must be in [0, 90)");
  if (!(max_plane_incidence_rad > 0) || !(max_plane_incidence_rad <= std::numbers::pi / 2))
    throw OptionError("segment.max_plane_incidence_deg must be in (0, 90]");
  pos(merge_angle_rad, "segment.merge_angle_deg");
  pos(merge_offset_m, "segment.merge_offset_m");
  pos(merge_max_rms_m, "segment.merge_max_rms_m");
  pos(occupation_cell_m, "segment.occupation_cell_m");
  if (!(min_area_m2 >= 0)) throw OptionError("segment.min_area_m2 must be >= 0");
  if (!(reassign_distance_m >= 0)) throw OptionError("segment.reassign_distance_m must be >= 0");
  if (!(min_width_m >= 0) || !std::isfinite(min_width_m)) throw OptionError("segment.min_width_m must be finite and >= 0");
  if (!(spread_max_step >= 0) || !std::isfinite(spread_max_step)) throw OptionError("segment.spread_max_step must be finite and >= 0");
  if (min_region_points < 3 || min_plane_points < 3) throw OptionError("segment.min_*_points must be at least 3");
  if (knn < 3 || knn > 100) throw OptionError("segment.knn must be in [3, 100]");
  if (!(voxel_m >= 0) || !std::isfinite(voxel_m)) throw OptionError("segment.voxel_m must be >= 0");
  if (boundary_passes < 0 || boundary_passes > 100) throw OptionError("segment.boundary_passes must be in [0, 100]");
  if (!(boundary_refit_max_area_m2 >= 0) || !std::isfinite(boundary_refit_max_area_m2))
    throw OptionError("segment.boundary_refit_max_area_m2 must be finite and >= 0");
  if (residual_iterations < 0 || residual_iterations > 100000)
    throw OptionError("segment.residual_iterations must be in [0, 100000]");
  if (residual_failures < 1 || residual_failures > 100) throw OptionError("segment.residual_failures must be in [1, 100]");
  pos(residual_link_m, "segment.residual_link_m");
  if (residual_seed < 0) throw OptionError("segment.residual_seed must be >= 0");
}

namespace {

// Each plane's points, in point order.
std::vector<std::vector<int32_t>> MembersOf(const std::vector<int32_t>& label, size_t planes) {
  std::vector<std::vector<int32_t>> members(planes);
  for (size_t i = 0; i < label.size(); ++i)
    if (label[i] >= 0) members[label[i]].push_back(static_cast<int32_t>(i));
  return members;
}

// The planes' covered areas (and point counts): through lists of each
// plane's points on clouds of a few million points (the lists are cheaper
// there: each plane's cells are counted with its own data at hand), in two
// passes over the labels above that (the lists cost more than the areas at
// 40 M points). The same areas either way.
std::vector<double> PlaneAreas(const Cloud& cloud, const std::vector<int32_t>& label, const std::vector<Plane>& planes, double cell,
                               long long min_points, std::vector<long long>& count) {
  constexpr size_t kListsUpTo = 4'000'000;
  if (label.size() > kListsUpTo) return CoveredAreas(cloud, label, planes, cell, min_points, &count);
  const std::vector<std::vector<int32_t>> members = MembersOf(label, planes.size());
  std::vector<double> area(planes.size(), 0.0);
  count.assign(planes.size(), 0);
  for (size_t k = 0; k < planes.size(); ++k) {
    count[k] = static_cast<long long>(members[k].size());
    if (count[k] > 0 && count[k] >= min_points) area[k] = CoveredArea(cloud, members[k], planes[k], cell);
  }
  return area;
}

// Stage 3, occupation: planes with too few points, or covering too little
// area, go back to the discarded; the labels follow.
std::vector<Region> Occupation(const Cloud& cloud, const std::vector<Region>& merged, const SegmentOptions& o,
                               std::vector<int32_t>& label) {
  std::vector<Plane> fitted;
  for (const Region& r : merged) fitted.push_back(r.plane);
  std::vector<long long> count;
  const std::vector<double> areas = PlaneAreas(cloud, label, fitted, o.occupation_cell_m, o.min_plane_points, count);
  std::vector<int32_t> keep(merged.size(), -1);
  std::vector<Region> planes;
  for (size_t m = 0; m < merged.size(); ++m) {
    if (count[m] < o.min_plane_points) continue;
    if (areas[m] < o.min_area_m2) continue;
    keep[m] = static_cast<int32_t>(planes.size());
    planes.push_back(merged[m]);
    planes.back().area_m2 = areas[m];
  }
  for (auto& l : label) l = l >= 0 ? keep[l] : -1;
  return planes;
}

// A strip: a plane no wider across than three times its thickness (its
// middle eigenvalue under nine times its smallest). Its points lie nearly
// on a line, and its least-squares plane turns freely about it: a few scan
// lines crossing a door jamb seen at grazing incidence fit planes tilted
// by tens of degrees about their line, whatever the density.
bool IsStrip(const Region& r) {
  const Plane fit = FitPlane(r.sums, r.View());
  return fit.eigenvalues[1] < 9.0 * fit.eigenvalues[0];
}

// Whether the cloud's rays are known well enough for the edge-on test:
// the sensor's own origins, line by line (a dataset, 3DTK scans, a bag:
// more than one viewpoint), not one origin a file gives all its points (a
// PCD's VIEWPOINT, which writers leave at the origin whatever the points'
// frame: a floor through it would look edge-on); and the test on.
bool EdgeOnTestApplies(const Cloud& cloud, double max_incidence_rad) {
  return max_incidence_rad < std::numbers::pi / 2 && cloud.viewpoint_measured && cloud.HasViewpoints() &&
         cloud.viewpoints.size() >= 2;
}

// A plane found among the discarded points, a strip or a plane seen
// edge-on joins the largest
// plane beside it that all but a few of its points (90%) lie within
// grow_distance_m of, if the two still fit one plane: a noisy strip's
// RANSAC or least-squares plane may be tilted beyond the merge angle while
// its points lie on the other's plane. (Not by vicinity: two door jambs on
// opposite walls 2 cm apart would merge through such a piece between them.)
void JoinResidualPlanes(const Cloud& cloud, const Neighbours& nb, const SegmentOptions& o, std::vector<int32_t>& label,
                        std::vector<Region>& planes) {
  std::vector<uint8_t> joins(planes.size(), 0);
  bool any = false;
  // A plane seen edge-on from its mean viewpoint (SeenEdgeOn's test at its
  // centroid) joins too: the returns of a far jamb a few columns wide, the
  // noise spread along their rays, fit a plane through the sensor that
  // DropCurvedPlanes would drop, while they lie on the jamb's plane.
  const bool rays = EdgeOnTestApplies(cloud, o.max_plane_incidence_rad);
  auto edge_on = [&](const Region& r) {
    const Eigen::Vector3d ray = r.plane.centroid - r.View();
    return rays && std::abs(ray.dot(r.plane.normal)) < std::cos(o.max_plane_incidence_rad) * ray.norm();
  };
  for (size_t r = 0; r < planes.size(); ++r)
    any |= (joins[r] = planes[r].from_points || IsStrip(planes[r]) || edge_on(planes[r])) != 0;
  if (!any) return;
  std::vector<std::vector<int32_t>> members = MembersOf(label, planes.size());
  std::vector<int32_t> into(planes.size());
  std::iota(into.begin(), into.end(), 0);
  auto root = [&](int32_t p) {
    while (into[p] != p) p = into[p];
    return p;
  };
  std::vector<Eigen::Vector3d> own;
  // Each plane's bounding box.
  std::vector<Eigen::AlignedBox3d> box(planes.size());
  for (size_t p = 0; p < planes.size(); ++p)
    for (int32_t m : members[p]) box[p].extend(cloud.points[m]);
  for (size_t r = 0; r < planes.size(); ++r) {
    if (!joins[r]) continue;
    // Only a plane beside it: its points within two cells on a grid, or
    // its bounding box within grow_distance_m of this one's. (The second
    // for a strip seen from one station on a face whose plane was grown on
    // the other station's grid: a door jamb at grazing incidence, crossed
    // by a few scan lines that fit planes turned about their line.)
    std::vector<uint8_t> beside(planes.size(), 0);
    for (int32_t m : members[r])
      nb.ForEach(static_cast<size_t>(m), [&](int32_t j) {
        if (label[j] >= 0) beside[root(label[j])] = 1;
      }, 2);
    const Eigen::AlignedBox3d reach(box[r].min() - Eigen::Vector3d::Constant(o.grow_distance_m),
                                    box[r].max() + Eigen::Vector3d::Constant(o.grow_distance_m));
    for (size_t p = 0; p < planes.size(); ++p)
      if (p != r && into[p] == static_cast<int32_t>(p) && reach.intersects(box[p])) beside[p] = 1;
    size_t best = r;
    long long best_count = 0;
    const long long size_r = static_cast<long long>(members[r].size());
    // The corners of this plane's box: a plane that they all lie farther
    // than grow_distance_m from, on one side, has none of its points near.
    auto misses_box = [&](const Plane& plane) {
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (int k = 0; k < 8; ++k) {
        const double d = plane.Distance(box[r].corner(static_cast<Eigen::AlignedBox3d::CornerType>(k)));
        lo = std::min(lo, d), hi = std::max(hi, d);
      }
      return lo > o.grow_distance_m || hi < -o.grow_distance_m;
    };
    // Its points in one array, read in order once per candidate (which of
    // them a count stops at changes no choice below).
    own.clear();
    for (int32_t m : members[r]) own.push_back(cloud.points[m]);
    // The largest plane beside it that 90% of its points lie near; where
    // none, the one most of them lie near (for the test the other way
    // round). Each count stops once its answer is known.
    const long long need = static_cast<long long>(0.9 * static_cast<double>(size_r));
    std::vector<size_t> candidates;
    for (size_t p = 0; p < planes.size(); ++p)
      if (p != r && into[p] == static_cast<int32_t>(p) && beside[p] && !misses_box(planes[p].plane)) candidates.push_back(p);
    std::stable_sort(candidates.begin(), candidates.end(),
                     [&](size_t a, size_t b) { return members[a].size() > members[b].size(); });
    for (size_t p : candidates) {
      long long count = 0, missed = 0;
      for (size_t k = 0; k < own.size() && count < need && (size_r - missed > best_count || size_r - missed >= need); ++k) {
        if (std::abs(planes[p].plane.Distance(own[k])) <= o.grow_distance_m) ++count;
        else ++missed;
      }
      if (count > best_count || count >= need) best_count = count, best = p;
      if (count >= need) break;
    }
    if (best == r) continue;
    // ... or the other way round: a plane grown on the strip took in a
    // few points of the wall and the glass at its creases and tilted.
    // Counted only where the first test failed, and only until its answer
    // is known (the other plane may be a wall of millions of points, and
    // the strips on it hundreds: counted whole each time, this was most of
    // the grouping of a 40 M point sweep).
    if (best_count < need) {
      const std::vector<int32_t>& other = members[best];
      const long long need_back = static_cast<long long>(0.9 * static_cast<double>(other.size()));
      const long long may_miss = static_cast<long long>(other.size()) - need_back;  // more misses than this: back < need_back
      long long back = 0, missed = 0;
      for (size_t k = 0; k < other.size() && back < need_back && missed <= may_miss; ++k) {
        if (std::abs(planes[r].plane.Distance(cloud.points[other[k]])) <= o.grow_distance_m) ++back;
        else ++missed;
      }
      if (back < need_back) continue;
    }
    PlaneSums sums = planes[best].sums;
    sums.Merge(planes[r].sums);
    const Eigen::Vector3d view = (planes[best].view_sum + planes[r].view_sum) / static_cast<double>(sums.n);
    const Plane fit = FitPlane(sums, view);
    if (fit.rms_m > o.merge_max_rms_m) continue;
    const bool dominated = planes[r].sums.n > planes[best].sums.n;
    planes[best].sums = sums;
    planes[best].view_sum += planes[r].view_sum;
    planes[best].plane = fit;
    planes[best].area_m2 = planes[best].area_m2 >= 0 && planes[r].area_m2 >= 0 ? planes[best].area_m2 + planes[r].area_m2 : -1;
    // Where the piece is larger than the plane it joins, the plane's
    // curvature is then measured on the points: the normals are what
    // failed to grow most of it. Where the plane grew the larger part, its
    // normals still speak for it: a door jamb that grew to 7,000 returns
    // and took in 2,400 more of its crease with the door panel measured
    // 0.67 /m on the points (the crease), 0 on the normals.
    if (dominated) planes[best].from_points = true;
    for (int32_t m : members[r]) members[best].push_back(m);
    box[best].extend(box[r]);
    members[r].clear();
    into[r] = static_cast<int32_t>(best);
  }
  // Chains (a plane merged into one merged later) end at a plane kept.
  for (size_t p = 0; p < planes.size(); ++p) into[p] = root(static_cast<int32_t>(p));
  std::vector<int32_t> compact(planes.size(), -1);
  std::vector<Region> kept;
  for (size_t p = 0; p < planes.size(); ++p)
    if (into[p] == static_cast<int32_t>(p)) {
      compact[p] = static_cast<int32_t>(kept.size());
      kept.push_back(std::move(planes[p]));
    }
  for (auto& l : label)
    if (l >= 0) l = compact[into[l]];
  planes = std::move(kept);
}

// Final stage, first step: discarded points beside a plane and close to it
// join it, spreading breadth first from the planes' points. Only points
// labelled `open` may join (-1: the discarded ones).
void SpreadIntoDiscarded(const Cloud& cloud, const Neighbours& nb, const std::vector<Region>& planes, const SegmentOptions& o,
                         std::vector<int32_t>& label, int32_t open = -1) {
  const size_t n = cloud.size();
  std::vector<int32_t> frontier;
  if (cloud.organised()) {
    // The grid neighbourhood is symmetric: only planes' points beside a
    // discarded point can spread (the same points in the same order as
    // scanning them all, at a fraction of the cost).
    std::vector<uint8_t> in(n, 0);
    for (size_t i = 0; i < n; ++i)
      if (label[i] == open)
        nb.ForEach(i, [&](int32_t j) {
          if (label[j] >= 0) in[j] = 1;
        });
    for (size_t i = 0; i < n; ++i)
      if (in[i]) frontier.push_back(static_cast<int32_t>(i));
  } else {
    for (size_t i = 0; i < n; ++i)
      if (label[i] >= 0) frontier.push_back(static_cast<int32_t>(i));
  }
  // On a grid whose angular steps are known, a step to a neighbour cell
  // that is far longer than the plane's own spacing there is a jump across
  // a depth discontinuity: a post in front of a wall, a plant pot before a
  // pillar's face that its plane, extended, passes through. The points
  // there lie on the plane's extension, not on its surface, and do not
  // join. The spacing of the plane's samples at a point: range times the
  // grid's diagonal step over the cosine of the incidence (at most 86 deg,
  // where the echoes end), spread_max_step times that allowed; and never
  // less than twice the reassignment distance (the range noise moves the
  // points too).
  const bool gapped = o.spread_max_step > 0 && cloud.organised() && cloud.HasViewpoints();
  const double min_cos = std::cos(86.0 * std::numbers::pi / 180.0);
  auto max_step2 = [&](int32_t from, const Plane& plane) {
    const Grid& g = cloud.grids[static_cast<size_t>(cloud.grid_id[from])];
    const double step = std::hypot(g.row_step_rad, g.col_step_rad);
    if (!(step > 0)) return std::numeric_limits<double>::infinity();
    const Eigen::Vector3d ray = cloud.points[from] - cloud.Viewpoint(static_cast<size_t>(from));
    const double range = ray.norm();
    const double cosine = range > 0 ? std::abs(ray.dot(plane.normal)) / range : 1.0;
    const double s = std::max(o.spread_max_step * range * step / std::max(cosine, min_cos), 2.0 * o.reassign_distance_m);
    return s * s;
  };
  for (size_t q = 0; q < frontier.size(); ++q) {
    const int32_t from = frontier[q];
    const Plane& plane = planes[label[from]].plane;
    const double reach2 = gapped ? max_step2(from, plane) : std::numeric_limits<double>::infinity();
    nb.ForEach(static_cast<size_t>(from), [&](int32_t j) {
      if (label[j] != open || std::abs(plane.Distance(cloud.points[j])) > o.reassign_distance_m) return;
      if ((cloud.points[j] - cloud.points[from]).squaredNorm() > reach2) return;
      label[j] = label[from];
      frontier.push_back(j);
    });
  }
}

// Whether the plane's points were seen edge-on: the median of
// |cos(incidence)| over them (an even sample of at most 1024) under
// cos(max_incidence); false where EdgeOnTestApplies does not.
bool SeenEdgeOn(const Cloud& cloud, const std::vector<int32_t>& members, const Plane& plane, double max_incidence_rad) {
  if (!EdgeOnTestApplies(cloud, max_incidence_rad) || members.empty()) return false;
  const size_t stride = std::max<size_t>(1, members.size() / 1024);
  std::vector<double> cosine;
  cosine.reserve(members.size() / stride + 1);
  for (size_t k = 0; k < members.size(); k += stride) {
    const Eigen::Vector3d ray = cloud.points[members[k]] - cloud.Viewpoint(static_cast<size_t>(members[k]));
    const double range = ray.norm();
    if (range > 0) cosine.push_back(std::abs(ray.dot(plane.normal)) / range);
  }
  if (cosine.empty()) return false;
  std::nth_element(cosine.begin(), cosine.begin() + cosine.size() / 2, cosine.end());
  return cosine[cosine.size() / 2] < std::cos(max_incidence_rad);
}

// The pieces of a plane: its points on a grid of `cell` squares laid on
// the plane (coarser where the plane is so large that the grid would pass
// 4 M cells), the occupied cells linked to their eight neighbours, read
// from an even sample of at most 4096 of its points (the pieces that
// matter are hundreds of points at least, a few cells, and a curvature is
// well measured on a few thousand). Per piece its sampled members (every
// `stride`-th); PieceOf tells any point's.
struct PlanePieces {
  Eigen::Vector3d u, v, origin;
  double cell = 0;
  int64_t a0 = 0, b0 = 0, wa = 0, wb = 0;  // the grid's first cell and size
  size_t stride = 1;
  std::vector<int32_t> grid;                // per cell: its piece, -1 empty
  std::vector<std::vector<int32_t>> sampled;  // per piece
  // The piece point p falls in (-1: a cell no sampled point fell in).
  int32_t PieceOf(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d q = p - origin;
    const int64_t a = FloorToInt(u.dot(q) / cell) - a0, b = FloorToInt(v.dot(q) / cell) - b0;
    return a < 0 || b < 0 || a >= wa || b >= wb ? -1 : grid[static_cast<size_t>(a * wb + b)];
  }
};

PlanePieces FindPlanePieces(const Cloud& cloud, const std::vector<int32_t>& members, const Plane& plane, double cell) {
  PlanePieces pp;
  pp.u = plane.normal.unitOrthogonal(), pp.v = plane.normal.cross(pp.u), pp.origin = plane.centroid;
  pp.stride = std::max<size_t>(1, members.size() / 4096);
  // In-plane coordinates of the sample, and their extent.
  std::vector<Eigen::Vector2d> at;
  at.reserve(members.size() / pp.stride + 1);
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (size_t k = 0; k < members.size(); k += pp.stride) {
    const Eigen::Vector3d q = cloud.points[members[k]] - pp.origin;
    at.emplace_back(pp.u.dot(q), pp.v.dot(q));
    lo = lo.cwiseMin(at.back()), hi = hi.cwiseMax(at.back());
  }
  pp.cell = cell;
  if (at.empty()) return pp;
  constexpr double kMaxCells = 4.0e6;
  while (((hi - lo) / pp.cell + Eigen::Vector2d::Constant(2)).prod() > kMaxCells) pp.cell *= 2;
  pp.a0 = static_cast<int64_t>(std::floor(lo.x() / pp.cell)), pp.b0 = static_cast<int64_t>(std::floor(lo.y() / pp.cell));
  pp.wa = static_cast<int64_t>(std::floor(hi.x() / pp.cell)) - pp.a0 + 1;
  pp.wb = static_cast<int64_t>(std::floor(hi.y() / pp.cell)) - pp.b0 + 1;
  constexpr int32_t kOccupied = -2;
  pp.grid.assign(static_cast<size_t>(pp.wa * pp.wb), -1);
  std::vector<int32_t> cell_of(at.size());
  for (size_t k = 0; k < at.size(); ++k) {
    const int64_t a = std::clamp<int64_t>(FloorToInt(at[k].x() / pp.cell) - pp.a0, 0, pp.wa - 1),
                  b = std::clamp<int64_t>(FloorToInt(at[k].y() / pp.cell) - pp.b0, 0, pp.wb - 1);
    cell_of[k] = static_cast<int32_t>(a * pp.wb + b);
    pp.grid[static_cast<size_t>(cell_of[k])] = kOccupied;
  }
  // Connected components of the occupied cells (breadth first).
  std::vector<int32_t> queue;
  int32_t count = 0;
  for (int32_t c0 : cell_of) {
    if (pp.grid[static_cast<size_t>(c0)] != kOccupied) continue;
    pp.grid[static_cast<size_t>(c0)] = count;
    queue.assign(1, c0);
    for (size_t q = 0; q < queue.size(); ++q) {
      const int64_t a = queue[q] / pp.wb, b = queue[q] % pp.wb;
      for (int64_t na = std::max<int64_t>(0, a - 1); na <= std::min(pp.wa - 1, a + 1); ++na)
        for (int64_t nb = std::max<int64_t>(0, b - 1); nb <= std::min(pp.wb - 1, b + 1); ++nb) {
          const size_t c = static_cast<size_t>(na * pp.wb + nb);
          if (pp.grid[c] == kOccupied) pp.grid[c] = count, queue.push_back(static_cast<int32_t>(c));
        }
    }
    ++count;
  }
  pp.sampled.resize(static_cast<size_t>(count));
  if (count > 1)
    for (size_t k = 0; k < at.size(); ++k)
      pp.sampled[static_cast<size_t>(pp.grid[static_cast<size_t>(cell_of[k])])].push_back(members[k * pp.stride]);
  return pp;
}

// The label DropCurvedPlanes gives the points of a plane seen edge-on.
constexpr int32_t kEdgeOn = -3;

// A curved surface can pass as a plane until here: facets too narrow to
// show their curvature (a strip along a cylinder's axis) merge by vicinity,
// and only the points joined since make the turn of the normals
// measurable. Such a plane is dropped, its points discarded, and so is a
// curved piece of a plane (FindPlanePieces); returns how many. A plane seen
// edge-on (SeenEdgeOn) is dropped too, counted in `edge_on`, its points
// labelled kEdgeOn.
long long DropCurvedPlanes(const Cloud& cloud, const Normals& nr, const SegmentOptions& o, std::vector<int32_t>& label,
                           std::vector<Region>& planes, long long& edge_on) {
  const std::vector<std::vector<int32_t>> members = MembersOf(label, planes.size());
  std::vector<int32_t> remap(planes.size(), -1);
  std::vector<Region> flat;
  long long dropped = 0;
  auto curvature_of = [&](const Region& r, const std::vector<int32_t>& idx) {
    return r.from_points ? PointCurvature(cloud, idx, r.plane)
                         : RegionCurvature(cloud, nr, idx, r.plane, static_cast<float>(o.seed_max_flatness),
                                           o.min_curved_turn_rad, 0.5 * o.max_region_curvature);
  };
  for (size_t m = 0; m < planes.size(); ++m) {
    if (curvature_of(planes[m], members[m]) > o.max_region_curvature) {
      ++dropped;
      continue;
    }
    if (SeenEdgeOn(cloud, members[m], planes[m].plane, o.max_plane_incidence_rad)) {
      for (int32_t i : members[m]) label[i] = kEdgeOn;
      ++edge_on;
      continue;
    }
    // Each piece of the plane (its points linked on a grid of
    // occupation_cell_m squares) must be flat as well: a plane measured
    // whole may span a door jamb and, two metres off in its plane, the
    // facets of a cylinder that joined it; across both, a curvature fit
    // sees the gap between them, not the cylinder's bow. A curved piece
    // goes back to the discarded points.
    const PlanePieces pp = FindPlanePieces(cloud, members[m], planes[m].plane, o.occupation_cell_m);
    if (pp.sampled.size() > 1) {
      // Only pieces large enough to show their curvature (three times the
      // points a plane needs: a box's face of 120 points, its normals tilted
      // at both edges, is not to be told from a bend) and 100 of the sample
      // (a fortieth of a large plane: a slope from a few points is noise),
      // measured on an even sample of at most 1024 of each (a curved
      // piece's turn stands out tenfold at that).
      std::vector<uint8_t> curved(pp.sampled.size(), 0);
      bool cut = false;
      std::vector<int32_t> part;
      for (size_t k = 0; k < pp.sampled.size(); ++k) {
        const std::vector<int32_t>& all = pp.sampled[k];
        if (static_cast<double>(all.size() * pp.stride) < 3.0 * o.min_plane_points || all.size() < 100) continue;
        part.clear();
        for (size_t j = 0, step = std::max<size_t>(1, all.size() / 1024); j < all.size(); j += step) part.push_back(all[j]);
        if (curvature_of(planes[m], part) <= o.max_region_curvature) continue;
        curved[k] = 1, cut = true;
        ++dropped;
      }
      if (cut) {
        // Its points go back to the discarded; what is left must be a plane on its own.
        std::vector<int32_t> left;
        for (int32_t i : members[m]) {
          const int32_t k = pp.PieceOf(cloud.points[i]);
          if (k >= 0 && curved[static_cast<size_t>(k)]) label[i] = -1;
          else left.push_back(i);
        }
        if (static_cast<int>(left.size()) < o.min_plane_points || curvature_of(planes[m], left) > o.max_region_curvature) {
          for (int32_t i : left) label[i] = -1;
          continue;
        }
      }
    }
    remap[m] = static_cast<int32_t>(flat.size());
    flat.push_back(std::move(planes[m]));
  }
  for (auto& l : label)
    if (l >= 0) l = remap[l];
  planes = std::move(flat);
  return dropped;
}

// The last step: every plane refitted on its final points and merged once
// more by vicinity (a piece whose first fit was tilted, grown from a narrow
// strip, may only now be seen to lie on its neighbour's plane); the planes
// given ids by decreasing size, with their fits and covered areas.
void FinalPlanes(const Cloud& cloud, const SegmentOptions& o, std::vector<Region>& planes, Segmentation& out) {
  const size_t n = cloud.size();
  for (Region& r : planes) r.sums = PlaneSums{}, r.view_sum.setZero();
  for (size_t i = 0; i < n; ++i)
    if (out.label[i] >= 0) {
      planes[out.label[i]].sums.Add(cloud.points[i]);
      planes[out.label[i]].view_sum += ViewOf(cloud, i);
    }
  for (Region& r : planes) r.plane = FitPlane(r.sums, r.View());
  std::vector<Region> remerged;
  const std::vector<int32_t> final_map = MergeByVicinity(planes, o, remerged);
  for (auto& l : out.label)
    if (l >= 0) l = final_map[l];
  planes = std::move(remerged);
  std::vector<PlaneSums> sums(planes.size());
  std::vector<Eigen::Vector3d> views(planes.size(), Eigen::Vector3d::Zero());
  for (size_t k = 0; k < planes.size(); ++k) sums[k] = planes[k].sums, views[k] = planes[k].view_sum;
  // Ids by decreasing size.
  std::vector<int32_t> order(planes.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return sums[a].n > sums[b].n; });
  std::vector<int32_t> rank(planes.size());
  for (size_t k = 0; k < order.size(); ++k) rank[order[k]] = static_cast<int32_t>(k);
  for (auto& l : out.label)
    if (l >= 0) l = rank[l];
  for (int32_t k : order) out.planes.push_back(FitPlane(sums[k], views[k] / static_cast<double>(std::max<long long>(1, sums[k].n))));
  std::vector<long long> count;
  out.area_m2 = PlaneAreas(cloud, out.label, out.planes, o.occupation_cell_m, 0, count);
}

}  // namespace

// The paper's stages, each with its Table I count and time.
Segmentation SegmentPlanes(const Cloud& cloud, const Normals& nr, const SegmentOptions& o) {
  o.Check();
  Segmentation out;
  const size_t n = cloud.size();
  out.stats.points = static_cast<long long>(n);
  out.label.assign(n, -1);
  if (nr.normal.size() != n) throw std::invalid_argument("SegmentPlanes: normals do not match the cloud");
  if (n < 3) {
    out.message = "the cloud has fewer than 3 points";
    return out;
  }
  // Stage 1: initial planes, grown from the flattest seeds.
  auto t = Clock::now();
  const Neighbours nb(cloud, o.knn);
  std::vector<Region> regions = GrowRegions(cloud, nr, nb, o, out.label, out.stats.curved_regions);
  out.stats.initial_planes = static_cast<long long>(regions.size());
  out.stats.initial_discarded = std::count(out.label.begin(), out.label.end(), -1);
  out.initial_label = out.label;
  out.stats.grow_s = Since(t);

  // Stage 2: vicinity.
  t = Clock::now();
  std::vector<Region> merged;
  const std::vector<int32_t> map = MergeByVicinity(regions, o, merged);
  for (auto& l : out.label)
    if (l >= 0) l = map[l];
  out.stats.vicinity_planes = static_cast<long long>(merged.size());
  out.stats.vicinity_s = Since(t);

  // Stage 3: occupation.
  t = Clock::now();
  std::vector<Region> planes = Occupation(cloud, merged, o, out.label);
  out.stats.occupation_planes = static_cast<long long>(planes.size());
  out.stats.occupation_s = Since(t);

  // Planes among the discarded points, from the points alone (ours).
  t = Clock::now();
  if (o.residual_iterations > 0) {
    out.stats.residual_planes = ResidualPlanes(cloud, nb, o, out.label, planes, out.stats.curved_regions);
  }
  JoinResidualPlanes(cloud, nb, o, out.label, planes);
  out.stats.residual_s = Since(t);

  // Final: the discarded points near a plane join it, boundaries settle,
  // curved planes go, every plane is refitted.
  t = Clock::now();
  if (o.reassign_distance_m > 0) SpreadIntoDiscarded(cloud, nb, planes, o, out.label);
  if (o.boundary_passes > 0 && planes.size() > 1) SettleBoundaries(cloud, nb, planes, o, out.label);
  out.stats.curved_regions += DropCurvedPlanes(cloud, nr, o, out.label, planes, out.stats.edge_on_planes);
  // The points of a plane seen edge-on may be another plane's, taken by
  // the fan at a silhouette or where the scan lines crowd in front of the
  // scanner: they may join the plane beside them (they alone: the
  // others have had their turn).
  if (out.stats.edge_on_planes > 0) {
    if (o.reassign_distance_m > 0) SpreadIntoDiscarded(cloud, nb, planes, o, out.label, kEdgeOn);
    for (auto& l : out.label)
      if (l == kEdgeOn) l = -1;
  }
  FinalPlanes(cloud, o, planes, out);
  // Occupation's limits once more, and the least width: the final moves may leave slivers.
  DropUnoccupiedPlanes(out, o, cloud.points);
  out.stats.final_planes = static_cast<long long>(out.planes.size());
  out.stats.final_discarded = std::count(out.label.begin(), out.label.end(), -1);
  out.stats.final_s = Since(t);
  out.success = true;
  return out;
}

namespace {
uint64_t VoxelKey(const Eigen::Vector3i& c) {
  return (static_cast<uint64_t>(c.x()) << 42) | (static_cast<uint64_t>(c.y()) << 21) | static_cast<uint64_t>(c.z());
}
// Multiplicative (Fibonacci) hashing, Knuth, TAOCP vol. 3, 6.4: the key
// times 2^64 / phi, bits 32 and up taken for the slot (tables of up to 2^32
// slots).
uint64_t SlotOf(uint64_t key, uint64_t mask) { return ((key * 0x9E3779B97F4A7C15ull) >> 32) & mask; }
}  // namespace

int32_t VoxelCloud::Find(const Eigen::Vector3i& c) const {
  constexpr int kAxis = 1 << 21;
  if ((c.array() < 0).any() || (c.array() >= kAxis).any()) return -1;
  if (slots.empty()) return -1;
  const uint64_t key = VoxelKey(c), mask = slots.size() - 1;
  for (uint64_t s = SlotOf(key, mask);; s = (s + 1) & mask) {
    if (slots[s].second < 0) return -1;
    if (slots[s].first == key) return slots[s].second;
  }
}

VoxelCloud ReduceToVoxels(const Cloud& cloud, double voxel_m) {
  if (!(voxel_m > 0)) throw OptionError("ReduceToVoxels: the voxel size must be positive");
  const size_t n = cloud.size();
  VoxelCloud out;
  out.voxel_of.assign(n, -1);
  // Voxel keys, 21 bits per axis (2 million voxels per axis: 63 km at 3 cm).
  std::vector<std::pair<uint64_t, int32_t>> keys(n);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  for (const auto& p : cloud.points) lo = lo.cwiseMin(p);
  constexpr int64_t kAxis = int64_t{1} << 21;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d q = (cloud.points[i] - lo) / voxel_m;
    Eigen::Vector3i c;
    for (int a = 0; a < 3; ++a) {
      const int64_t k = static_cast<int64_t>(std::floor(q[a]));
      if (k < 0 || k >= kAxis) throw InputError("ReduceToVoxels: the cloud spans more than 2^21 voxels of " +
                                                std::to_string(voxel_m) + " m along an axis");
      c[a] = static_cast<int>(k);
    }
    keys[i] = {VoxelKey(c), static_cast<int32_t>(i)};
  }
  std::sort(keys.begin(), keys.end());
  // Voxels numbered in order of their first point, so the result does not
  // depend on the key layout.
  std::vector<std::pair<int32_t, size_t>> first;  // (first point, start in keys)
  for (size_t k = 0; k < n; ++k)
    if (k == 0 || keys[k].first != keys[k - 1].first) first.push_back({keys[k].second, k});
  std::sort(first.begin(), first.end());
  const bool views = !cloud.viewpoint_of.empty();
  out.cloud.viewpoint_measured = cloud.viewpoint_measured;
  for (size_t v = 0; v < first.size(); ++v) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero(), view = Eigen::Vector3d::Zero();
    int32_t count = 0;
    for (size_t k = first[v].second; k < n && keys[k].first == keys[first[v].second].first; ++k) {
      const int32_t i = keys[k].second;
      sum += cloud.points[i];
      if (views) view += cloud.Viewpoint(i);
      out.voxel_of[i] = static_cast<int32_t>(v);
      ++count;
    }
    out.cloud.points.push_back(sum / count);
    if (views) {
      out.cloud.viewpoint_of.push_back(static_cast<int32_t>(out.cloud.viewpoints.size()));
      out.cloud.viewpoints.push_back(view / count);
    }
    out.count.push_back(count);
    const uint64_t key = keys[first[v].second].first;
    out.cell.emplace_back(static_cast<int>(key >> 42), static_cast<int>((key >> 21) & (kAxis - 1)),
                          static_cast<int>(key & (kAxis - 1)));
  }
  size_t size = 16;
  while (size < 2 * out.cell.size()) size *= 2;
  out.slots.assign(size, {0, -1});
  for (size_t v = 0; v < out.cell.size(); ++v) {
    const uint64_t key = VoxelKey(out.cell[v]);
    uint64_t s = SlotOf(key, size - 1);
    while (out.slots[s].second >= 0) s = (s + 1) & (size - 1);
    out.slots[s] = {key, static_cast<int32_t>(v)};
  }
  out.cloud.grid_id.assign(out.cloud.size(), -1);
  return out;
}

namespace {

// Per voxel the 26 around it (-1: empty), looked up once.
std::vector<std::array<int32_t, 26>> VoxelsAround(const VoxelCloud& voxels) {
  std::vector<std::array<int32_t, 26>> around(voxels.cloud.size());
  for (size_t v = 0; v < around.size(); ++v) {
    int k = 0;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz)
          if (dx || dy || dz) around[v][k++] = voxels.Find(voxels.cell[v] + Eigen::Vector3i(dx, dy, dz));
  }
  return around;
}

// Each point takes the nearest of the planes of its voxel and the 26 around
// it, within reassign_distance_m (else it is discarded).
std::vector<int32_t> CarryNearest(const Cloud& cloud, const VoxelCloud& voxels, const Segmentation& vs,
                                  const std::vector<std::array<int32_t, 26>>& around, const SegmentOptions& o) {
  std::vector<std::array<int32_t, 4>> near(voxels.cloud.size());
  for (size_t v = 0; v < near.size(); ++v) {
    auto& c = near[v];
    c.fill(-1);
    int found = 0;
    auto add = [&](int32_t l) {
      if (l < 0) return;
      for (int k = 0; k < found; ++k)
        if (c[k] == l) return;
      if (found < 4) c[found++] = l;
    };
    add(vs.label[v]);
    for (int32_t w : around[v])
      if (w >= 0) add(vs.label[w]);
  }
  std::vector<int32_t> label(cloud.size(), -1);
  for (size_t i = 0; i < cloud.size(); ++i) {
    double best_d = o.reassign_distance_m;
    for (int32_t l : near[voxels.voxel_of[i]]) {
      if (l < 0) break;
      const double d = std::abs(vs.planes[l].Distance(cloud.points[i]));
      if (d <= best_d) best_d = d, label[i] = l;
    }
  }
  return label;
}

// Where two planes meet, the voxels across the crease hold points of both
// faces but carry one label, often the larger plane's for a voxel or two
// (their centroids lie between the faces): a point of the other face there
// may have no voxel of its own plane around it. Planes spread from the
// labels of the points: a point moves to a plane held by points of its
// own or the 26 neighbouring voxels that it lies closer to (a discarded
// one: within reassign_distance_m), one voxel further per pass.
// A point that fits its plane within the noise stays: at an inside corner
// the returns within a millimetre or two of the crease lie as close to
// either plane.
void SpreadAcrossCreases(const Cloud& cloud, const VoxelCloud& voxels, const Segmentation& vs,
                         const std::vector<std::array<int32_t, 26>>& around, const SegmentOptions& o,
                         std::vector<int32_t>& label) {
  const size_t n = cloud.size(), planes = vs.planes.size(), nv = voxels.cloud.size();
  std::vector<double> sq(planes, 0.0), cnt(planes, 0.0);
  for (size_t i = 0; i < n; ++i)
    if (label[i] >= 0) {
      const double d = vs.planes[label[i]].Distance(cloud.points[i]);
      sq[label[i]] += d * d, cnt[label[i]] += 1;
    }
  std::vector<double> stay(planes);
  for (size_t k = 0; k < planes; ++k) stay[k] = 2.0 * std::sqrt(sq[k] / std::max(1.0, cnt[k]));
  std::vector<std::array<int32_t, 4>> held(nv);
  std::vector<std::array<int32_t, 6>> candidates(nv);
  for (int pass = 0; pass < o.boundary_passes; ++pass) {
    for (auto& h : held) h.fill(-1);
    for (size_t i = 0; i < n; ++i) {
      const int32_t l = label[i];
      if (l < 0) continue;
      auto& h = held[voxels.voxel_of[i]];
      for (auto& e : h) {
        if (e == l) break;
        if (e < 0) {
          e = l;
          break;
        }
      }
    }
    for (size_t v = 0; v < nv; ++v) {
      auto& c = candidates[v];
      c.fill(-1);
      int found = 0;
      auto add_all = [&](int32_t w) {
        for (int32_t l : held[w]) {
          if (l < 0) return;
          bool seen = false;
          for (int k = 0; k < found && !seen; ++k) seen = c[k] == l;
          if (!seen && found < 6) c[found++] = l;
        }
      };
      add_all(static_cast<int32_t>(v));
      for (int32_t w : around[v])
        if (w >= 0) add_all(w);
    }
    std::vector<int32_t> next = label;
    size_t moved = 0;
    for (size_t i = 0; i < n; ++i) {
      const int32_t l = label[i];
      double best_d = o.reassign_distance_m;
      if (l >= 0) {
        best_d = std::abs(vs.planes[l].Distance(cloud.points[i]));
        if (best_d <= stay[l]) continue;
      }
      for (int32_t m : candidates[voxels.voxel_of[i]]) {
        if (m < 0) break;
        const double d = std::abs(vs.planes[m].Distance(cloud.points[i]));
        if (d < best_d) best_d = d, next[i] = m;
      }
      moved += next[i] != l;
    }
    label.swap(next);
    if (!moved) break;
  }
}

// The planes refitted on the points they hold, ids by decreasing point
// count as SegmentPlanes gives them; a plane left without points is dropped.
void RefitOnPoints(const Cloud& cloud, size_t planes, const SegmentOptions& o, Segmentation& out) {
  const size_t n = cloud.size();
  std::vector<PlaneSums> sums(planes);
  std::vector<Eigen::Vector3d> views(planes, Eigen::Vector3d::Zero());
  for (size_t i = 0; i < n; ++i) {
    const int32_t l = out.label[i];
    if (l < 0) continue;
    sums[l].Add(cloud.points[i]);
    views[l] += ViewOf(cloud, i);
  }
  std::vector<int32_t> order;
  for (size_t k = 0; k < planes; ++k)
    if (sums[k].n >= 3) order.push_back(static_cast<int32_t>(k));
  std::sort(order.begin(), order.end(), [&](int a, int b) { return sums[a].n > sums[b].n; });
  std::vector<int32_t> rank(planes, -1);
  for (size_t k = 0; k < order.size(); ++k) rank[order[k]] = static_cast<int32_t>(k);
  for (auto& l : out.label)
    if (l >= 0) l = rank[l];
  const std::vector<std::vector<int32_t>> members = MembersOf(out.label, order.size());
  for (size_t k = 0; k < order.size(); ++k) {
    const int32_t m = order[k];
    out.planes.push_back(FitPlane(sums[m], views[m] / static_cast<double>(std::max<long long>(1, sums[m].n))));
    out.area_m2.push_back(CoveredArea(cloud, members[k], out.planes.back(), o.occupation_cell_m));
  }
}

}  // namespace

Segmentation CarryToPoints(const Cloud& cloud, const VoxelCloud& voxels, const Segmentation& vs, const SegmentOptions& o) {
  o.Check();
  if (voxels.voxel_of.size() != cloud.size() || vs.label.size() != voxels.cloud.size())
    throw std::invalid_argument("CarryToPoints: the voxels do not match the cloud or the segmentation");
  Segmentation out;
  out.success = vs.success;
  out.message = vs.message;
  out.stats = vs.stats;
  const size_t n = cloud.size();
  out.stats.points = static_cast<long long>(n);
  out.initial_label.resize(n);
  for (size_t i = 0; i < n; ++i)
    out.initial_label[i] = vs.initial_label.empty() ? -1 : vs.initial_label[voxels.voxel_of[i]];
  out.stats.initial_discarded = std::count(out.initial_label.begin(), out.initial_label.end(), -1);
  out.label.assign(n, -1);
  if (!vs.success) return out;
  const auto t = Clock::now();
  const std::vector<std::array<int32_t, 26>> around = VoxelsAround(voxels);
  out.label = CarryNearest(cloud, voxels, vs, around, o);
  SpreadAcrossCreases(cloud, voxels, vs, around, o, out.label);
  RefitOnPoints(cloud, vs.planes.size(), o, out);
  out.stats.final_planes = static_cast<long long>(out.planes.size());
  out.stats.final_discarded = std::count(out.label.begin(), out.label.end(), -1);
  out.stats.final_s += Since(t);
  return out;
}

// The width of a plane's points across its longest direction, as a uniform
// strip's: sqrt(12) times the root of their middle eigenvalue, or where
// less twice the interquartile range of `members` across the minor axis of
// their core (the half nearest their median, in the plane): a few points
// far off a strip (another surface's returns that lie on its plane) widen
// the first and tilt the whole sample's axes, not the core's.
double PlaneWidth(const Plane& plane, const std::vector<Eigen::Vector3d>& points, const std::vector<int32_t>& members) {
  const double spread = std::sqrt(12.0 * std::max(0.0, plane.eigenvalues[1]));
  if (members.size() < 10) return spread;
  const Eigen::Vector3d e1 = plane.normal.unitOrthogonal(), e2 = plane.normal.cross(e1);
  std::vector<Eigen::Vector2d> q;
  q.reserve(members.size());
  for (int32_t i : members) {
    const Eigen::Vector3d d = points[i] - plane.centroid;
    q.emplace_back(d.dot(e1), d.dot(e2));
  }
  std::vector<double> w(q.size());
  auto median = [&w]() {
    const auto mid = w.begin() + static_cast<ptrdiff_t>(w.size() / 2);
    std::nth_element(w.begin(), mid, w.end());
    return *mid;
  };
  Eigen::Vector2d centre;
  for (int a = 0; a < 2; ++a) {
    for (size_t k = 0; k < q.size(); ++k) w[k] = q[k][a];
    centre[a] = median();
  }
  for (size_t k = 0; k < q.size(); ++k) w[k] = (q[k] - centre).squaredNorm();
  const double core2 = median();
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  double n = 0;
  for (const Eigen::Vector2d& p : q)
    if ((p - centre).squaredNorm() <= core2) scatter += p * p.transpose(), sum += p, n += 1;
  scatter = scatter / n - (sum / n) * (sum / n).transpose();
  const Eigen::Vector2d minor = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(scatter).eigenvectors().col(0);
  // Twice the interquartile range (a uniform strip's width): a fifth of
  // the points off to one side leaves both quartiles on the strip, while
  // two strips of a plane (two edges of a face, each half its returns) have
  // one quartile on each.
  for (size_t k = 0; k < q.size(); ++k) w[k] = q[k].dot(minor);
  const auto q1 = w.begin() + static_cast<ptrdiff_t>(w.size() / 4), q3 = w.begin() + static_cast<ptrdiff_t>(3 * w.size() / 4);
  std::nth_element(w.begin(), q3, w.end());
  const double upper = *q3;
  std::nth_element(w.begin(), q1, q3);
  return std::min(spread, 2.0 * (upper - *q1));
}

long long DropUnoccupiedPlanes(Segmentation& seg, const SegmentOptions& o, const std::vector<Eigen::Vector3d>& points) {
  if (seg.label.size() != points.size())
    throw InputError("dropping planes: " + std::to_string(seg.label.size()) + " labels for " + std::to_string(points.size()) +
                     " points");
  std::vector<long long> count(seg.planes.size(), 0);
  for (int32_t l : seg.label)
    if (l >= 0 && static_cast<size_t>(l) < count.size()) ++count[l];
  std::vector<int> small;
  std::vector<uint8_t> judged(seg.planes.size(), 0);  // by width: those the count and the area keep
  for (size_t p = 0; p < seg.planes.size(); ++p) {
    if (count[p] < o.min_plane_points || (p < seg.area_m2.size() && seg.area_m2[p] < o.min_area_m2))
      small.push_back(static_cast<int>(p));
    else
      judged[p] = 1;
  }
  if (o.min_width_m > 0) {
    // Every k-th member of the planes judged by width, some kSample: their
    // quartiles within some 5% of the range (the rule's 4 cm against a
    // sliver's 2-3), for a tenth of the time 1024 took.
    constexpr long long kSample = 256;
    // A countdown per plane (no division per point).
    std::vector<long long> every(seg.planes.size()), left(seg.planes.size(), 0);
    std::vector<std::vector<int32_t>> sample(seg.planes.size());
    for (size_t p = 0; p < seg.planes.size(); ++p) every[p] = std::max(1LL, count[p] / kSample);
    for (size_t i = 0; i < seg.label.size(); ++i) {
      const int32_t l = seg.label[i];
      if (l < 0 || static_cast<size_t>(l) >= judged.size() || !judged[l] || left[l]-- > 0) continue;
      left[l] = every[l] - 1;
      sample[l].push_back(static_cast<int32_t>(i));
    }
    for (size_t p = 0; p < seg.planes.size(); ++p)
      if (judged[p] && PlaneWidth(seg.planes[p], points, sample[p]) < o.min_width_m) small.push_back(static_cast<int>(p));
  }
  if (!small.empty()) RemovePlanes(seg, small);
  seg.stats.unoccupied_final_planes += static_cast<long long>(small.size());
  return static_cast<long long>(small.size());
}

void RemovePlanes(Segmentation& seg, std::vector<int> ids) {
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  if (ids.empty()) return;
  if (ids.front() < 0 || static_cast<size_t>(ids.back()) >= seg.planes.size())
    throw InputError("removing planes: no plane " + std::to_string(ids.front() < 0 ? ids.front() : ids.back()) + " among " +
                     std::to_string(seg.planes.size()));
  std::vector<int32_t> new_id(seg.planes.size(), -1);
  std::vector<Plane> planes;
  std::vector<double> area;
  size_t next = 0;
  for (size_t p = 0; p < seg.planes.size(); ++p) {
    if (next < ids.size() && ids[next] == static_cast<int>(p)) {
      ++next;
      continue;
    }
    new_id[p] = static_cast<int32_t>(planes.size());
    planes.push_back(seg.planes[p]);
    if (p < seg.area_m2.size()) area.push_back(seg.area_m2[p]);
  }
  long long freed = 0;
  for (int32_t& l : seg.label)
    if (l >= 0 && static_cast<size_t>(l) < new_id.size()) {
      const int32_t n = new_id[l];
      freed += n < 0;
      l = n;
    }
  seg.planes = std::move(planes);
  seg.area_m2 = std::move(area);
  seg.stats.final_planes = static_cast<long long>(seg.planes.size());
  seg.stats.final_discarded += freed;
}

}  // namespace envrecon
