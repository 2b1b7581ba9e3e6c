// Free-form objects triangulated on the sphere of their station
// (recon/geometry/object_mesh.h) on clouds whose surfaces are known: a
// sphere's patch gives a mesh of its measured points facing the station,
// two surfaces one behind the other are not joined, and the bad cases
// (collinear directions, no viewpoints, points around the sphere's pole)
// are skipped with their reason or meshed without harm.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "recon/base/error.h"
#include "recon/geometry/object_mesh.h"

namespace envrecon {
namespace {

// An organised cloud of one station at the origin: rows x cols directions
// (elevation, azimuth) from `el0`, `az0` in `step` rad, each at range(el, az).
template <typename Range>
Cloud ScanGrid(int rows, int cols, double el0, double az0, double step, Range range) {
  Cloud c;
  envrecon::Grid g;
  g.rows = rows, g.cols = cols, g.row_step_rad = g.col_step_rad = step;
  g.cell.assign(static_cast<size_t>(rows) * cols, -1);
  for (int r = 0; r < rows; ++r)
    for (int k = 0; k < cols; ++k) {
      const double el = el0 + r * step, az = az0 + k * step, d = range(el, az);
      if (!(d > 0)) continue;
      g.cell[static_cast<size_t>(r) * cols + k] = static_cast<int32_t>(c.points.size());
      c.points.push_back(d * Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)));
      c.grid_id.push_back(0), c.row.push_back(r), c.col.push_back(k);
    }
  c.SetOneViewpoint(Eigen::Vector3d::Zero());
  c.grids.push_back(std::move(g));
  c.viewpoint_measured = true;
  return c;
}

ObjectClusters AllOneObject(const Cloud& c) {
  ObjectClusters o;
  o.objects.emplace_back();
  for (size_t i = 0; i < c.size(); ++i) o.objects[0].points.push_back(static_cast<int32_t>(i));
  return o;
}

TEST(ObjectMesh, ASpheresPatchIsAMeshOfItsMeasuredPointsFacingTheStation) {
  // A ball of radius 0.3 m centred 2 m ahead: the ray's first hit.
  const Eigen::Vector3d centre(2, 0, 0);
  const double radius = 0.3;
  const Cloud c = ScanGrid(40, 40, -0.15, -0.15, 0.0075, [&](double el, double az) {
    const Eigen::Vector3d d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
    const double b = d.dot(centre), disc = b * b - centre.squaredNorm() + radius * radius;
    return disc > 0 ? b - std::sqrt(disc) : -1.0;
  });
  ASSERT_GT(c.size(), 900u);
  const std::vector<ObjectMesh> meshes = MeshObjects(c, AllOneObject(c), ObjectMeshOptions{});
  ASSERT_EQ(meshes.size(), 1u);
  const ObjectMesh& m = meshes[0];
  EXPECT_TRUE(m.skipped.empty()) << m.skipped;
  EXPECT_EQ(m.stations, std::vector<int>{0});
  // Nearly every point is a vertex, the triangles about two per grid cell.
  EXPECT_GT(m.vertices.size(), c.size() * 95 / 100);
  EXPECT_GT(m.triangles.size(), c.size() * 17 / 10);
  for (const Eigen::Vector3i& t : m.triangles) {
    const Eigen::Vector3d a = c.points[m.vertices[t[0]]], b = c.points[m.vertices[t[1]]], d = c.points[m.vertices[t[2]]];
    const Eigen::Vector3d n = (b - a).cross(d - a);
    EXPECT_LT(n.dot((a + b + d) / 3.0), 0.0);  // counter-clockwise from the station: the normal towards it
    // The vertices lie on the ball; no edge is longer than a gap.
    EXPECT_NEAR((a - centre).norm(), radius, 1e-9);
    EXPECT_LE((b - a).norm(), std::max(0.04, 0.025 * std::min(a.norm(), b.norm())));
  }
}

TEST(ObjectMesh, TwoSurfacesOneBehindTheOtherAreNotJoined) {
  // Left half at 1 m, right half at 2 m: the triangles across the step are left out.
  const Cloud c = ScanGrid(20, 20, -0.05, -0.05, 0.005, [](double, double az) { return az < 0 ? 1.0 : 2.0; });
  const ObjectMesh m = MeshObjects(c, AllOneObject(c), ObjectMeshOptions{})[0];
  ASSERT_TRUE(m.skipped.empty());
  EXPECT_GT(m.dropped_depth, 0);
  for (const Eigen::Vector3i& t : m.triangles) {
    const double r0 = c.points[m.vertices[t[0]]].norm(), r1 = c.points[m.vertices[t[1]]].norm(), r2 = c.points[m.vertices[t[2]]].norm();
    EXPECT_NEAR(r0, r1, 1e-9);
    EXPECT_NEAR(r0, r2, 1e-9);
  }
}

// Two posts 2 m ahead, 4 columns wide each, with 2 columns between them
// through which the beams reach a wall `behind` m farther (0: no echo
// there). Only the posts are the object; the triangles across the gap
// would be no longer than its edges allow (3 steps of 5 mrad at 2 m).
struct Posts {
  Cloud cloud;
  ObjectClusters object;
  bool OnLeft(int32_t i) const { return cloud.col[i] < 4; }
};
Posts TwoPosts(double behind) {
  Posts p;
  p.cloud = ScanGrid(20, 10, -0.05, -0.025, 0.005, [&](double, double az) {
    const int k = static_cast<int>(std::lround((az + 0.025) / 0.005));
    if (k == 4 || k == 5) return behind > 0 ? 2.0 + behind : -1.0;
    return 2.0 / std::cos(az);  // a flat front at x = 2
  });
  p.object.objects.emplace_back();
  for (size_t i = 0; i < p.cloud.size(); ++i)
    if (p.cloud.col[i] != 4 && p.cloud.col[i] != 5) p.object.objects[0].points.push_back(static_cast<int32_t>(i));
  return p;
}

int TrianglesAcross(const Posts& p, const ObjectMesh& m) {
  int across = 0;
  for (const Eigen::Vector3i& t : m.triangles) {
    const int left = p.OnLeft(m.vertices[t[0]]) + p.OnLeft(m.vertices[t[1]]) + p.OnLeft(m.vertices[t[2]]);
    across += left == 1 || left == 2;
  }
  return across;
}

TEST(ObjectMesh, ATriangleABeamPassedThroughIsLeftOut) {
  const Posts seen = TwoPosts(0.3);
  ObjectMeshOptions o;
  const ObjectMesh m = MeshObjects(seen.cloud, seen.object, o)[0];
  ASSERT_TRUE(m.skipped.empty()) << m.skipped;
  // Both posts are meshed, nothing joins them: the wall's returns in the
  // gap lie 0.3 m beyond every triangle across it.
  EXPECT_EQ(TrianglesAcross(seen, m), 0);
  EXPECT_GT(m.dropped_see_through, 0);
  EXPECT_GT(m.triangles.size(), 2u * 2 * 19 * 3 * 9 / 10);  // about 2 a cell of each post's 19 x 3
  // Without the test, the same triangles close the gap.
  o.see_through_m = 0;
  const ObjectMesh closed = MeshObjects(seen.cloud, seen.object, o)[0];
  EXPECT_GT(TrianglesAcross(seen, closed), 19);
  EXPECT_EQ(closed.dropped_see_through, 0);
  // No echo in the gap is no proof of free space: the gap is closed.
  const Posts unseen = TwoPosts(0);
  EXPECT_GT(TrianglesAcross(unseen, MeshObjects(unseen.cloud, unseen.object, ObjectMeshOptions{})[0]), 19);
  // A return in the gap within see_through_m of the triangles (a dent of 3 cm) does not open it.
  const Posts dent = TwoPosts(0.03);
  EXPECT_GT(TrianglesAcross(dent, MeshObjects(dent.cloud, dent.object, ObjectMeshOptions{})[0]), 19);
  o.see_through_m = -1;
  EXPECT_THROW(MeshObjects(seen.cloud, seen.object, o), OptionError);
}

// A standing cylinder (radius 0.1 m, axis at (2, 0), z in [-0.3, 0.3])
// swept from `origin` on a grid of directions about the one to its axis,
// `step` rad apart; the points appended to `c` as grid `grid`.
void SweepCylinder(Cloud& c, int grid, const Eigen::Vector3d& origin, double step) {
  const Eigen::Vector2d axis(2, 0);
  const double radius = 0.1;
  const Eigen::Vector2d to = axis - origin.head<2>();
  const double az0 = std::atan2(to.y(), to.x()), dist = to.norm();
  const int n = static_cast<int>(0.4 / dist / step);
  envrecon::Grid g;
  g.rows = g.cols = 2 * n + 1, g.row_step_rad = g.col_step_rad = step;
  g.cell.assign(static_cast<size_t>(g.rows) * g.cols, -1);
  c.viewpoints.push_back(origin);
  for (int r = -n; r <= n; ++r)
    for (int k = -n; k <= n; ++k) {
      const double el = r * step, az = az0 + k * step;
      const Eigen::Vector3d d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
      // |o + t d - axis|^2 = radius^2 in the horizontal plane: the nearer root.
      const Eigen::Vector2d o = origin.head<2>() - axis, dh = d.head<2>();
      const double a = dh.squaredNorm(), b = o.dot(dh), disc = b * b - a * (o.squaredNorm() - radius * radius);
      if (disc <= 0) continue;
      const double t = (-b - std::sqrt(disc)) / a;
      const Eigen::Vector3d p = origin + t * d;
      if (std::abs(p.z()) > 0.3) continue;
      g.cell[static_cast<size_t>(r + n) * g.cols + (k + n)] = static_cast<int32_t>(c.points.size());
      c.points.push_back(p);
      c.grid_id.push_back(grid), c.row.push_back(r + n), c.col.push_back(k + n);
      c.viewpoint_of.push_back(static_cast<int32_t>(c.viewpoints.size() - 1));
    }
  c.grids.push_back(std::move(g));
}

// Two stations see a cylinder from 60 deg apart, both 2 m from its axis:
// each part of it is kept from the station that samples it finer (cosine
// over range) by object_mesh.finer_sampling (1.5), else from the one with
// the most returns (station 0). At 227.5 deg about the axis station 1
// sees the surface with a cosine of 0.97, station 0 with 0.65, 1.5 times
// less: station 0 keeps what lies before, station 1 what lies beyond,
// with no gap between.
TEST(ObjectMesh, EachPartOfASurfaceIsKeptFromTheStationThatSeesItBest) {
  Cloud c;
  c.viewpoint_measured = true;
  SweepCylinder(c, 0, Eigen::Vector3d(0, 0, 0), 0.002);                                        // sees angles 90-270 deg about the axis
  const double a1 = 240 * 3.14159265358979 / 180;
  SweepCylinder(c, 1, Eigen::Vector3d(2 + 2 * std::cos(a1), 2 * std::sin(a1), 0), 0.003);  // sees 150-330 deg
  ASSERT_TRUE(c.HasViewpoints());
  const ObjectMesh m = MeshObjects(c, AllOneObject(c), ObjectMeshOptions{})[0];
  ASSERT_TRUE(m.skipped.empty()) << m.skipped;
  EXPECT_EQ(m.stations, (std::vector<int>{0, 1}));
  EXPECT_GT(m.dropped_covered, 0);
  // Each triangle's angle about the axis, by station.
  int first = 0, second = 0, misplaced = 0;
  double first_max = 0, second_min = 360;
  for (size_t t = 0; t < m.triangles.size(); ++t) {
    Eigen::Vector3d x = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) x += c.points[m.vertices[m.triangles[t][k]]] / 3.0;
    const double deg = std::fmod(std::atan2(x.y(), x.x() - 2) * 180 / 3.14159265358979 + 360, 360);
    // (Along the rims each adds the strip beyond the other's last row.)
    const bool rim = std::abs(x.z()) > 0.29;
    if (m.triangle_station[t] == 0) {
      ++first;
      if (!rim) first_max = std::max(first_max, deg), misplaced += deg > 231;
    } else {
      ++second;
      if (!rim) second_min = std::min(second_min, deg), misplaced += deg < 224;
    }
  }
  EXPECT_EQ(misplaced, 0);
  EXPECT_GT(first_max, 224);
  EXPECT_LT(first_max, 231);
  EXPECT_GT(second_min, 224);
  EXPECT_LT(second_min, first_max + 3);  // no gap between them (a triangle is 4-6 mm wide, 2.3-3.4 deg)
  // Station 0 keeps 90-227 deg, station 1 227-330 deg: both a good part.
  EXPECT_GT(first, 1000);
  EXPECT_GT(second, 200);
  std::printf("first %d to %.1f deg, second %d from %.1f deg\n", first, first_max, second, second_min);
}

TEST(ObjectMesh, PointsAroundTheSpheresPoleAreMeshed) {
  // A ceiling patch straight above the station: directions all round the zenith.
  Cloud c;
  envrecon::Grid g;
  g.rows = 30, g.cols = 30, g.cell.assign(900, -1);
  for (int r = 0; r < 30; ++r)
    for (int k = 0; k < 30; ++k) {
      g.cell[r * 30 + k] = static_cast<int32_t>(c.points.size());
      c.points.emplace_back(-0.15 + 0.01 * k, -0.15 + 0.01 * r, 2.5);
      c.grid_id.push_back(0), c.row.push_back(r), c.col.push_back(k);
    }
  c.SetOneViewpoint(Eigen::Vector3d::Zero());
  c.grids.push_back(g);
  const ObjectMesh m = MeshObjects(c, AllOneObject(c), ObjectMeshOptions{})[0];
  EXPECT_TRUE(m.skipped.empty()) << m.skipped;
  EXPECT_EQ(m.vertices.size(), 900u);
  EXPECT_EQ(m.triangles.size(), 2u * 29 * 29);  // a regular grid's Delaunay triangulation
}

TEST(ObjectMesh, CollinearDirectionsAndMissingViewpointsAreSkippedWithTheirReason) {
  // One scan line: every direction on one great circle.
  const Cloud line = ScanGrid(1, 80, 0.0, -0.2, 0.005, [](double, double) { return 2.0; });
  const ObjectMesh m = MeshObjects(line, AllOneObject(line), ObjectMeshOptions{})[0];
  EXPECT_TRUE(m.triangles.empty());
  EXPECT_NE(m.skipped.find("collinear"), std::string::npos) << m.skipped;
  Cloud blind = ScanGrid(10, 10, 0, 0, 0.005, [](double, double) { return 2.0; });
  blind.viewpoints.clear(), blind.viewpoint_of.clear();
  const ObjectMesh b = MeshObjects(blind, AllOneObject(blind), ObjectMeshOptions{})[0];
  EXPECT_TRUE(b.triangles.empty());
  EXPECT_NE(b.skipped.find("viewpoint"), std::string::npos) << b.skipped;
  ObjectMeshOptions bad;
  bad.max_edge_m = std::nan("");
  EXPECT_THROW(MeshObjects(blind, AllOneObject(blind), bad), OptionError);
}

}  // namespace
}  // namespace envrecon
