#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "sim/analytic.h"
#include "sim/range_sensors.h"
#include "sim/raycaster.h"
#include "tests/support/test_support.h"

namespace envrecon::sim {
namespace {

using test::OneStation;
using test::SceneFromYaml;
using test::SceneHeader;
using test::WallAt;

constexpr double kDeg = std::numbers::pi / 180.0;

TEST(RayCast, PlaneDistanceIsDOverCosineUpToGrazing) {
  const Scene scene = SceneFromYaml(SceneHeader() + WallAt(3.0, "wall", 2000.0) + OneStation());
  const RayCaster caster(scene);
  for (double deg : {0.0, 10.0, 30.0, 45.0, 60.0, 75.0, 85.0, 88.0, 89.0}) {
    const Eigen::Vector3d dir(std::cos(deg * kDeg), std::sin(deg * kDeg), 0.0);
    const RayHit h = caster.Cast(Eigen::Vector3d::Zero(), dir, 1000.0);
    ASSERT_TRUE(h.hit) << deg;
    const double expected = 3.0 / std::cos(deg * kDeg);
    EXPECT_NEAR(h.t, expected, 2e-7 * expected + 1e-6) << deg;  // Embree works in float
    EXPECT_EQ(h.surface, 0);
    EXPECT_NEAR(h.normal.x(), -1.0, 1e-6);  // faces the ray origin
    EXPECT_FLOAT_EQ(h.reflectivity, 0.5f);
  }
  // Parallel to the wall: no hit; away from it: none either.
  EXPECT_FALSE(caster.Cast(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY(), 1000.0).hit);
  EXPECT_FALSE(caster.Cast(Eigen::Vector3d::Zero(), -Eigen::Vector3d::UnitX(), 1000.0).hit);
  EXPECT_FALSE(caster.Cast(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX(), 2.9).hit);  // beyond t_max
}

TEST(RayCast, BoxFacesHaveTheirOwnSurfaceIds) {
  const Scene scene = SceneFromYaml(SceneHeader() +
                                    "  - {type: box, name: b, material: m, center: [5, 0, 0], size: [2, 4, 6], yaw_deg: 0}\n" +
                                    OneStation());
  const RayCaster caster(scene);
  // -x face at x = 4 (surface 0), from inside the +z face at z = 3 (surface 5).
  RayHit h = caster.Cast(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX(), 100.0);
  ASSERT_TRUE(h.hit);
  EXPECT_NEAR(h.t, 4.0, 1e-6);
  EXPECT_EQ(h.surface, 0);
  h = caster.Cast({5, 0, 0}, Eigen::Vector3d::UnitZ(), 100.0);
  ASSERT_TRUE(h.hit);
  EXPECT_NEAR(h.t, 3.0, 1e-6);
  EXPECT_EQ(h.surface, 5);
  // A rotated box: yaw 90 deg swaps its x and y extents.
  const Scene rotated = SceneFromYaml(SceneHeader() +
                                      "  - {type: box, name: b, material: m, center: [5, 0, 0], size: [2, 4, 6], yaw_deg: 90}\n" +
                                      OneStation());
  EXPECT_NEAR(RayCaster(rotated).Cast(Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX(), 100.0).t, 3.0, 1e-6);
}

TEST(RayCast, CylinderDistancesIncludingNearTangentRays) {
  const double D = 4.0, r = 0.25;
  const Scene scene = SceneFromYaml(SceneHeader() +
                                    "  - {type: cylinder, name: c, material: m, base: [4, 0, -1], axis: [0, 0, 1], radius: 0.25, height: 2}\n" +
                                    OneStation());
  const RayCaster caster(scene);
  // A ray along x offset by b from the axis meets the surface at D - sqrt(r^2 - b^2).
  for (double b : {0.0, 0.1, 0.2, 0.24, 0.249, 0.2499}) {
    const RayHit h = caster.Cast({0, b, 0}, Eigen::Vector3d::UnitX(), 100.0);
    ASSERT_TRUE(h.hit) << b;
    EXPECT_NEAR(h.t, D - std::sqrt(r * r - b * b), 1e-5) << b;
    EXPECT_EQ(h.surface, 0);
    EXPECT_NEAR(h.normal.norm(), 1.0, 1e-6);
    EXPECT_NEAR(h.normal.y(), b / r, 1e-4);
  }
  EXPECT_FALSE(caster.Cast({0, 0.2501, 0}, Eigen::Vector3d::UnitX(), 100.0).hit);
  // Above its top cap (z = 1) the ray misses; down the axis it meets the cap.
  EXPECT_FALSE(caster.Cast({0, 0, 1.01}, Eigen::Vector3d::UnitX(), 100.0).hit);
  const RayHit cap = caster.Cast({4, 0.1, 5}, -Eigen::Vector3d::UnitZ(), 100.0);
  ASSERT_TRUE(cap.hit);
  EXPECT_NEAR(cap.t, 4.0, 1e-5);
  EXPECT_NEAR(cap.normal.z(), 1.0, 1e-6);
}

TEST(RayCast, SphereAndCapsuleAnalyticDistances) {
  const Scene scene = SceneFromYaml(SceneHeader() +
                                    "  - {type: sphere, name: s, material: m, center: [3, 0, 0], radius: 0.5}\n"
                                    "  - {type: capsule, name: c, material: m, p0: [0, 5, -1], p1: [0, 5, 1], radius: 0.3}\n" +
                                    OneStation());
  const RayCaster caster(scene);
  RayHit h = caster.Cast({0, 0.3, 0}, Eigen::Vector3d::UnitX(), 100.0);
  ASSERT_TRUE(h.hit);
  EXPECT_NEAR(h.t, 3.0 - std::sqrt(0.25 - 0.09), 1e-5);
  EXPECT_EQ(h.surface, 0);
  h = caster.Cast({0, 0, 0}, Eigen::Vector3d::UnitY(), 100.0);  // the tube
  ASSERT_TRUE(h.hit);
  EXPECT_NEAR(h.t, 4.7, 1e-5);
  EXPECT_EQ(h.surface, 1);
  h = caster.Cast({0, 5, 3}, -Eigen::Vector3d::UnitZ(), 100.0);  // the top hemisphere
  ASSERT_TRUE(h.hit);
  EXPECT_NEAR(h.t, 3.0 - 1.0 - 0.3, 1e-5);
}

// Cones (whole and truncated) from the scene file: analytic distances, and
// seeded random rays whose hits lie on the surface (DistanceToShape 0)
// with an outward unit normal, as a marching check along the ray finds them.
TEST(RayCast, ConesFromTheSceneFileAndRandomRaysOnTheirSurface) {
  const Scene scene = SceneFromYaml(SceneHeader() +
                                    "  - {type: cone, name: k, material: m, base: [3, 0, -1], radius: 0.5, height: 2}\n"
                                    "  - {type: cone, name: t, material: m, base: [0, 4, -1], radius: 0.4, top_radius: 0.2, height: 1}\n" +
                                    OneStation());
  const RayCaster caster(scene);
  RayHit h = caster.Cast({0, 0, 0}, Eigen::Vector3d::UnitX(), 100.0);  // halfway up: radius 0.25
  ASSERT_TRUE(h.hit);
  EXPECT_NEAR(h.t, 3.0 - 0.25, 1e-5);
  EXPECT_EQ(h.surface, 0);
  h = caster.Cast({0, 0, 0}, Eigen::Vector3d::UnitY(), 100.0);  // the truncated one at z = 0: radius 0.2
  ASSERT_TRUE(h.hit);
  EXPECT_NEAR(h.t, 4.0 - 0.2, 1e-5);
  EXPECT_EQ(h.surface, 1);
  h = caster.Cast({0, 4, 3}, -Eigen::Vector3d::UnitZ(), 100.0);  // its top disc
  ASSERT_TRUE(h.hit);
  EXPECT_NEAR(h.t, 3.0, 1e-5);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0, 1);
  for (const ConeShape& c : {ConeShape{{1, 2, 3}, {0, 0, 1}, 0.5, 0.0, 1.2}, ConeShape{{1, 2, 3}, Eigen::Vector3d(1, 1, 0).normalized(), 0.3, 0.6, 0.8}}) {
    int hits = 0;
    const Eigen::Vector3d mid = c.base + 0.5 * c.height * c.axis;
    for (int i = 0; i < 1000; ++i) {
      const Eigen::Vector3d o = mid + 3.0 * Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
      const Eigen::Vector3d d = (mid + 0.5 * Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized() - o).normalized();
      const auto hit = IntersectCone(c, o, d, 0, 100);
      // Marching: the first sample inside the solid (cross-section radius at its height).
      auto inside = [&](const Eigen::Vector3d& p) {
        const double s = (p - c.base).dot(c.axis);
        const double rho = (p - c.base - s * c.axis).norm();
        return s >= 0 && s <= c.height && rho <= c.radius + (c.top_radius - c.radius) * s / c.height;
      };
      double first = -1;
      for (double t = 0; t < 6; t += 1e-4)
        if (inside(o + t * d)) {
          first = t;
          break;
        }
      ASSERT_EQ(hit.has_value(), first >= 0) << i;
      if (!hit) continue;
      ++hits;
      EXPECT_NEAR(hit->t, first, 2e-4) << i;
      EXPECT_LT(DistanceToShape(c, o + hit->t * d), 1e-9) << i;
      EXPECT_NEAR(hit->normal.norm(), 1.0, 1e-12);
      EXPECT_LT(hit->normal.dot(d), 0.0) << i;  // outward: against the incoming ray
    }
    EXPECT_GT(hits, 300);
  }
}

TEST(RayCast, SphereHitsFromRandomRaysLieOnTheSphere) {
  // Seeded random rays from outside a unit sphere: the hit point lies on it.
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0, 1);
  const SphereShape s{{1, 2, 3}, 0.7};
  int hits = 0;
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d o = s.center + 3.0 * Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    const Eigen::Vector3d d = (s.center + 0.8 * Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized() - o).normalized();
    auto h = IntersectSphere(s, o, d, 0, 100);
    if (!h) continue;
    ++hits;
    EXPECT_NEAR(((o + h->t * d) - s.center).norm(), 0.7, 1e-12);
  }
  EXPECT_GT(hits, 400);
}

TEST(Triangulate, ConcavePolygonCoversItsArea) {
  // A "U" (concave, 8 vertices): area 3*3 - 1*2 = 7.
  const std::vector<Eigen::Vector3d> u = {{0, 0, 0}, {3, 0, 0}, {3, 3, 0}, {2, 3, 0},
                                          {2, 1, 0}, {1, 1, 0}, {1, 3, 0}, {0, 3, 0}};
  const auto tris = TriangulatePolygon(u);
  ASSERT_EQ(tris.size(), 6u);
  double area = 0;
  for (const auto& t : tris) area += 0.5 * (u[t[1]] - u[t[0]]).cross(u[t[2]] - u[t[0]]).norm();
  EXPECT_NEAR(area, 7.0, 1e-12);
}


TEST(RangeSensors, ADepthCameraSeesAWallAtItsDepthThroughItsPinhole) {
  // A wall at z = 2 m in front of a camera at the origin looking along +z.
  const Scene scene = test::SceneFromYaml(
      "envrecon_scene: 1\nname: w\nmaterials:\n  - {name: m, reflectivity: 0.5}\nobjects:\n"
      "  - {type: polygon, name: wall, material: m, vertices: [[-5, -5, 2], [5, -5, 2], [5, 5, 2], [-5, 5, 2]]}\n"
      "stations:\n  - {name: s, position: [0, 0, 0]}\n");
  DepthCameraOptions o;
  o.noise_scale = 0;
  const RangeImage img = RenderDepthCamera(scene, Eigen::Isometry3d::Identity(), o, 1);
  ASSERT_EQ(img.rows, 424);
  ASSERT_EQ(img.cols, 512);
  // Every pixel returns: none slips through the edge the quad's two
  // triangles share (the diagonal, which pixels with |u - cx| = |v - cy| hit).
  long missing = 0;
  for (const auto& p : img.points) missing += !p.allFinite();
  EXPECT_EQ(missing, 0);
  const double f = 0.5 * o.width / std::tan(0.5 * o.horizontal_fov_deg * std::numbers::pi / 180);
  for (int r : {0, 211, 423})
    for (int c : {0, 255, 511}) {
      const Eigen::Vector3d& p = img.points[static_cast<size_t>(r) * img.cols + c];
      // Embree's triangles are single precision: 1e-6 m.
      EXPECT_NEAR(p.z(), 2.0, 1e-6);
      EXPECT_NEAR(p.x(), 2.0 * (c - 255.5) / f, 1e-6);  // the pinhole: x / z = (u - cx) / f
      EXPECT_NEAR(p.y(), 2.0 * (r - 211.5) / f, 1e-6);
      EXPECT_EQ(img.surface[static_cast<size_t>(r) * img.cols + c], 0);
    }
  // With noise: depth sigma of the model at 2 m, normal incidence (1.5 - 1 + 1.2 = 1.7 mm).
  o.noise_scale = 1;
  const RangeImage noisy = RenderDepthCamera(scene, Eigen::Isometry3d::Identity(), o, 2);
  double s2 = 0;
  int n = 0;
  for (int r = 200; r < 224; ++r)
    for (int c = 240; c < 272; ++c, ++n) s2 += std::pow(noisy.points[static_cast<size_t>(r) * img.cols + c].z() - 2.0, 2);
  EXPECT_NEAR(std::sqrt(s2 / n), 1.7e-3, 0.2e-3);
}

TEST(RangeSensors, ASphericalScanTurnsOnceAndMeasuresTheRoom) {
  const Scene scene = test::SceneFromYaml(
      "envrecon_scene: 1\nname: w\nmaterials:\n  - {name: m, reflectivity: 0.5}\nobjects:\n"
      "  - {type: box, name: room_box, material: m, center: [0, 0, 0], size: [4, 4, 4]}\n"
      "stations:\n  - {name: s, position: [0, 0, 0]}\n");
  SphericalScanOptions o;
  o.noise_sigma_m = 0;
  const RangeImage img = ScanSpherical(scene, Eigen::Vector3d::Zero(), o, 1);
  EXPECT_EQ(img.cols, 1440);
  EXPECT_EQ(img.rows, 581);  // -60 .. 85 deg in 0.25 deg steps
  long hits = 0;
  for (const auto& p : img.points) {
    if (!p.allFinite()) continue;
    ++hits;
    EXPECT_NEAR(p.cwiseAbs().maxCoeff(), 2.0, 1e-6);  // on the box, from the inside
  }
  EXPECT_EQ(hits, static_cast<long>(img.points.size()));
}

TEST(RangeSensors, OptionsTheyCannotScanWithAreRefused) {
  DepthCameraOptions d;
  d.Check();
  d.width = 0;
  EXPECT_THROW(d.Check(), OptionError);
  d = {}, d.max_range_m = 0.1;  // below the minimum
  EXPECT_THROW(d.Check(), OptionError);
  SphericalScanOptions s;
  s.Check();
  s.azimuth_step_deg = 1e-6;  // 360 million columns
  EXPECT_THROW(s.Check(), OptionError);
  s = {}, s.elevation_max_deg = 95;
  EXPECT_THROW(s.Check(), OptionError);
  const Scene scene = test::SceneFromYaml(test::SceneHeader() + test::WallAt(3) + test::OneStation());
  EXPECT_THROW(ScanSpherical(scene, Eigen::Vector3d::Zero(), s, 1), OptionError);
}

}  // namespace
}  // namespace envrecon::sim
