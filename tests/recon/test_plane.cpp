// Planes fitted under a range sensor's noise model (recon/geometry/plane.h): points
// noisy along their rays, seen at grazing incidence, against the analytic
// plane they were sampled from.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <numeric>
#include <random>

#include "eval/segmentation_metrics.h"
#include "recon/geometry/plane.h"

namespace envrecon {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::min(1.0, std::abs(a.normalized().dot(b.normalized())))) / kDeg;
}

// A floor strip z = 0.9 (a window sill) 0.25 m deep, 2 m wide, seen from a
// viewpoint 0.6 m above it and 4 m away: incidence about 82 deg. Each point
// is displaced along its ray by Gaussian range noise of `sigma`.
struct GrazingStrip {
  Eigen::Vector3d view{0.0, 0.0, 1.5};
  Plane truth;
  std::vector<Eigen::Vector3d> points, true_points, views;
  std::vector<int32_t> members;
  GrazingStrip(double sigma, uint64_t seed) {
    truth.normal = Eigen::Vector3d::UnitZ();
    truth.d = 0.9;
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> noise(0.0, sigma);
    for (double x = -1.0; x <= 1.0; x += 0.01)
      for (double y = 4.0; y <= 4.25; y += 0.0125) {
        const Eigen::Vector3d p(x, y, 0.9), u = (p - view).normalized();
        true_points.push_back(p);
        points.push_back(p + noise(rng) * u);
        views.push_back(view);
      }
    members.resize(points.size());
    std::iota(members.begin(), members.end(), 0);
  }
  Plane Orthogonal() const {
    PlaneSums s;
    for (const auto& p : points) s.Add(p);
    return FitPlane(s, view);
  }
};

// A point removed from the sums leaves the sums of the others (about the
// first point's origin), so their fit is the others' plane: z = 1.
TEST(PlaneSums, APointRemovedLeavesTheOthersSums) {
  const std::vector<Eigen::Vector3d> p = {{0, 0, 1}, {2, 0, 1}, {0, 3, 1}, {1, 1, 4}, {2, 2, 1}};
  PlaneSums all, others;
  for (const Eigen::Vector3d& q : p) all.Add(q);
  for (size_t k = 0; k < p.size(); ++k)
    if (k != 3) others.Add(p[k]);
  all.Remove(p[3]);
  EXPECT_EQ(all.n, 4);
  EXPECT_TRUE(all.s.isApprox(others.s, 1e-12));
  EXPECT_TRUE(all.ss.isApprox(others.ss, 1e-12));
  const Plane fit = FitPlane(all, Eigen::Vector3d(0, 0, 10));
  EXPECT_NEAR(std::abs(fit.normal.z()), 1.0, 1e-12);
  EXPECT_NEAR(fit.d * fit.normal.z(), 1.0, 1e-12);
}

TEST(PlaneAlongRays, OrthogonalLeastSquaresIsBiasedByRangeNoiseAtGrazingIncidenceTheRayFitIsNot) {
  // 5 cm of range noise: a depth camera's at 4 m and 80 deg (Fankhauser et al. 2015).
  const GrazingStrip s(0.05, 3);
  const Plane ortho = s.Orthogonal();
  const Plane ray = FitPlaneAlongRays(ortho, s.points, s.views, s.members, 0.0);
  std::printf("normal error: orthogonal %.3f deg, along rays %.3f deg; offset %.1f / %.1f mm\n",
              AngleDeg(ortho.normal, s.truth.normal), AngleDeg(ray.normal, s.truth.normal),
              1e3 * std::abs(ortho.d - 0.9), 1e3 * std::abs(ray.d - 0.9));
  EXPECT_GT(AngleDeg(ortho.normal, s.truth.normal), 2.0);  // the bias the ray fit removes
  EXPECT_LT(AngleDeg(ray.normal, s.truth.normal), 0.1);
  EXPECT_NEAR(ray.d, 0.9, 0.003);
  EXPECT_GT(ray.normal.z(), 0.0);  // oriented as the start
}

TEST(PlaneAlongRays, NoiseFreePointsGiveTheTruePlaneFromATiltedStart) {
  const GrazingStrip s(0.0, 1);
  Plane start = s.Orthogonal();
  start.normal = Eigen::AngleAxisd(3 * kDeg, Eigen::Vector3d::UnitX()) * start.normal;
  const Plane ray = FitPlaneAlongRays(start, s.points, s.views, s.members, 0.0);
  EXPECT_LT(AngleDeg(ray.normal, s.truth.normal), 1e-6);
  EXPECT_NEAR(ray.d, 0.9, 1e-8);
}

TEST(PlaneAlongRays, TooFewPointsLeaveTheStartAsItIs) {
  const GrazingStrip s(0.01, 2);
  const Plane start = s.Orthogonal();
  const Plane ray = FitPlaneAlongRays(start, s.points, s.views, {0, 1}, 0.0);
  EXPECT_EQ(ray.normal, start.normal);
  EXPECT_EQ(ray.d, start.d);
}

TEST(PlaneAlongRays, OntoPlaneMovesAPointAlongItsRayToThePlane) {
  // A point 30 cm too far along its ray lands back on its true position.
  const GrazingStrip s(0.0, 1);
  const Eigen::Vector3d truth = s.true_points[100], u = (truth - s.view).normalized();
  const Eigen::Vector3d measured = truth + 0.3 * u;
  EXPECT_LT((OntoPlane(s.truth, measured, &s.view) - truth).norm(), 1e-12);
  // Without a viewpoint: the orthogonal foot, off by the ray's in-plane part.
  const Eigen::Vector3d foot = OntoPlane(s.truth, measured);
  EXPECT_NEAR(s.truth.Distance(foot), 0.0, 1e-12);
  EXPECT_GT((foot - truth).norm(), 0.25);
  // A ray within min_cos of the plane falls back to the orthogonal foot.
  const Eigen::Vector3d far_view(0.0, -100.0, 0.95);
  EXPECT_LT((OntoPlane(s.truth, truth + Eigen::Vector3d(0, 0, 0.01), &far_view) - truth).norm(), 1e-12);
}

TEST(PlaneAlongRays, ModelPointsPutLabelledPointsOnTheirPlaneAlongTheirRays) {
  const GrazingStrip s(0.0, 1);
  const Eigen::Vector3d u = (s.true_points[7] - s.view).normalized();
  const std::vector<Eigen::Vector3d> pts = {s.true_points[7] + 0.2 * u, Eigen::Vector3d(5, 5, 5)};
  const std::vector<Eigen::Vector3d> views = {s.view, s.view};
  const auto m = eval::ModelPoints(pts, {0, -1}, {s.truth}, &views);
  EXPECT_LT((m[0] - s.true_points[7]).norm(), 1e-12);
  EXPECT_EQ(m[1], pts[1]);  // discarded: where it was
  EXPECT_THROW(eval::ModelPoints(pts, {1, -1}, {s.truth}, &views), std::invalid_argument);
  EXPECT_THROW(eval::ModelPoints(pts, {0}, {s.truth}), std::invalid_argument);
}

}  // namespace
}  // namespace envrecon
