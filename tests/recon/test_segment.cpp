#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <functional>
#include <numbers>
#include <random>

#include "eval/segmentation_metrics.h"
#include "recon/data/cloud.h"
#include "recon/io/cloud_io.h"
#include "recon/base/error.h"
#include "recon/geometry/regions.h"
#include "recon/pipeline.h"
#include "recon/io/vrml.h"
#include "sim/range_sensors.h"
#include "sim/scene_io.h"
#include "sim/simulate.h"
#include "tests/support/foreign_clouds.h"
#include "tests/support/test_support.h"

namespace envrecon {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// A simulated sweep of an inline scene, as the pipeline sees it.
struct Scanned {
  Dataset ds;
  Cloud cloud;
  std::vector<int32_t> truth;
};

Scanned Scan(const std::string& yaml, double noise_m, int steps = 400, uint64_t seed = 1,
             RangeUnits units = RangeUnits::kMillimetre) {
  sim::SimOptions o;
  o.laser.noise_sigma_m = noise_m;
  o.laser.units = units;
  o.laser.systematic_amplitude_m = 0;
  o.tilt.steps = steps;
  o.tilt.step_rad = 90.0 * kDeg / steps;
  o.camera.enabled = false;  // geometry only: no photographs
  Scanned s;
  s.ds = sim::Simulate(test::SceneFromYaml(yaml), o, seed).dataset;
  s.cloud = AssembleCloud(s.ds);
  s.truth = TruthSurfaces(s.ds);
  return s;
}

// A scene swept with the options given, as the pipeline sees it.
Scanned Sweep(const sim::Scene& scene, const sim::SimOptions& o, uint64_t seed) {
  Scanned s;
  s.ds = sim::Simulate(scene, o, seed).dataset;
  s.cloud = AssembleCloud(s.ds);
  s.truth = TruthSurfaces(s.ds);
  return s;
}

const std::string kBoxRoom =
    "envrecon_scene: 1\nname: room\nmaterials:\n  - {name: m, reflectivity: 0.6}\nobjects:\n"
    "  - {type: polygon, name: floor, material: m, vertices: [[-1, -2, 0], [5, -2, 0], [5, 2, 0], [-1, 2, 0]]}\n"
    "  - {type: polygon, name: ceiling, material: m, vertices: [[-1, -2, 2.5], [-1, 2, 2.5], [5, 2, 2.5], [5, -2, 2.5]]}\n"
    "  - {type: polygon, name: left, material: m, vertices: [[-1, 2, 0], [5, 2, 0], [5, 2, 2.5], [-1, 2, 2.5]]}\n"
    "  - {type: polygon, name: right, material: m, vertices: [[-1, -2, 0], [-1, -2, 2.5], [5, -2, 2.5], [5, -2, 0]]}\n"
    "  - {type: polygon, name: front, material: m, vertices: [[5, -2, 0], [5, -2, 2.5], [5, 2, 2.5], [5, 2, 0]]}\n"
    "stations:\n  - {name: s0, position: [0, 0, 0]}\n";

TEST(Normals, OnANoiseFreeRoomTheyAreTheWallNormalsFacingTheSensor) {
  const Scanned s = Scan(kBoxRoom, 0.0);
  const Normals n = ComputeNormals(s.cloud, NormalOptions{}, 2);
  const std::vector<Eigen::Vector3d> truth_normal = {{0, 0, 1}, {0, 0, -1}, {0, -1, 0}, {0, 1, 0}, {-1, 0, 0}};
  // No noise, but 1 mm range quantisation (about 0.3 mm rms): a fraction of
  // a degree on points at least 10 cm from the room's edges (nearer, the
  // box may reach the next wall).
  auto interior = [](const Eigen::Vector3d& p) {
    const double lo[3] = {-1, -2, 0}, hi[3] = {5, 2, 2.5};
    int near_faces = 0;
    for (int a = 0; a < 3; ++a) near_faces += (p[a] - lo[a] < 0.1) + (hi[a] - p[a] < 0.1);
    return near_faces <= 1;  // on its own face only
  };
  long checked = 0, over_1deg = 0;
  double sum = 0;
  for (size_t i = 0; i < s.cloud.size(); ++i) {
    if (!n.valid[i] || s.truth[i] < 0 || !interior(s.cloud.points[i])) continue;
    const double err = std::acos(std::min(1.0, double(n.normal[i].cast<double>().dot(truth_normal[s.truth[i]]))));
    sum += err;
    over_1deg += err > 1 * kDeg;
    ++checked;
  }
  EXPECT_GT(checked, 0.8 * s.cloud.size());
  EXPECT_LT(sum / checked, 0.1 * kDeg);
  EXPECT_LT(over_1deg, 0.01 * checked);
  for (size_t i = 0; i < s.cloud.size(); ++i) {
    if (n.valid[i]) {
      EXPECT_NEAR(n.normal[i].norm(), 1.0f, 1e-5f);
    }
  }
}

// The eigenvalues are kept only when asked for; then the three ascend, the
// flatness is their ratio lambda3 / lambda2, and the smallest is the range
// noise along the normal: with 5 mm of noise its median lies between 0.2
// and 1 times 25 mm2 (the noise's component along the normal is sigma cos
// of the incidence, and the box that fits flattest is kept), and far above
// a noise-free scan's (1 mm quantisation only). The normals themselves are
// the same either way.
// The range noise estimated from the cloud (EstimateRangeNoise) is the
// simulated one: the noise and the range words' quantisation step q
// together, sqrt(sigma^2 + q^2 / 12), within 5%. It judges the boxes
// (Normals::noise_judged) only where it exceeds shift_rms_m (6 mm): not
// under an LMS200's 5 mm, but in cm mode. A noise given is used as given.
TEST(Normals, TheRangeNoiseIsEstimatedFromTheCloudAndJudgesTheBoxesWhereItExceedsTheCreaseTests) {
  struct Case {
    double sigma_m;
    RangeUnits units;
    bool judged;
  };
  for (const Case& c : {Case{0.005, RangeUnits::kMillimetre, false}, Case{0.01, RangeUnits::kCentimetre, true},
                        Case{0.02, RangeUnits::kMillimetre, true}}) {
    const Scanned s = Scan(kBoxRoom, c.sigma_m, 400, 3, c.units);
    const double q = c.units == RangeUnits::kCentimetre ? 0.01 : 0.001;
    const double expected = std::sqrt(c.sigma_m * c.sigma_m + q * q / 12.0);
    const double estimate = EstimateRangeNoise(s.cloud, NormalOptions{});
    std::printf("range noise %.2f mm (%s): estimated %.3f mm, expected %.3f mm\n", 1e3 * c.sigma_m,
                ToString(c.units).c_str(), 1e3 * estimate, 1e3 * expected);
    EXPECT_NEAR(estimate, expected, 0.05 * expected) << c.sigma_m;
    const Normals n = ComputeNormals(s.cloud, NormalOptions{}, 2);
    EXPECT_NEAR(n.range_noise_m, expected, 0.05 * expected);
    EXPECT_EQ(n.noise_judged, c.judged) << c.sigma_m;
  }
  const Scanned s = Scan(kBoxRoom, 0.01, 100, 3, RangeUnits::kCentimetre);
  NormalOptions given;
  given.range_noise_m = 0.004;
  const Normals n = ComputeNormals(s.cloud, given, 2);
  EXPECT_EQ(n.range_noise_m, 0.004);
  EXPECT_FALSE(n.noise_judged);
  given.range_noise_m = 0;
  EXPECT_FALSE(ComputeNormals(s.cloud, given, 2).noise_judged);
  // No organised grid: nothing to estimate it from.
  Cloud loose = s.cloud;
  loose.grids.clear(), loose.grid_id.assign(loose.size(), -1), loose.row.clear(), loose.col.clear();
  EXPECT_EQ(EstimateRangeNoise(loose, NormalOptions{}), 0.0);
}

// A sweep of the box room in cm mode (1 cm steps, 1 cm of noise) at the
// reference rig's 0.09 deg tilt steps: the share of the walls' returns
// whose normal lies more than 8 deg (the growth's angle) off their wall,
// and the same near the tilt axis (beams within 10 deg of it, the side
// walls at normal incidence), where the rows converge. There the boxes
// reached past the sweep's first and last rows and were cut to a third,
// and under noise the refits and the flattest shifted box fitted the
// noise: with the boxes moved inside the grid and judged by the noise, at
// most half as many normals are that far off as without.
TEST(Normals, UnderCentimetreNoiseTheNormalsNearTheTiltAxisStayOnTheirWall) {
  const Scanned s = Scan(kBoxRoom, 0.01, 1000, 5, RangeUnits::kCentimetre);
  const std::vector<Eigen::Vector3d> truth_normal = {{0, 0, 1}, {0, 0, -1}, {0, -1, 0}, {0, 1, 0}, {-1, 0, 0}};
  auto off = [&](const NormalOptions& o, bool near_axis) {
    const Normals n = ComputeNormals(s.cloud, o, 2);
    long all = 0, far = 0;
    for (size_t i = 0; i < s.cloud.size(); ++i) {
      if (s.truth[i] < 0) continue;
      const Eigen::Vector3d ray = (s.cloud.points[i] - s.cloud.Viewpoint(i)).normalized();
      if (near_axis && std::abs(ray.y()) < std::cos(10 * kDeg)) continue;
      ++all;
      far += !n.valid[i] || std::abs(n.normal[i].cast<double>().dot(truth_normal[s.truth[i]])) < std::cos(8 * kDeg);
    }
    return static_cast<double>(far) / static_cast<double>(std::max(1L, all));
  };
  NormalOptions before;
  before.inside_boxes = false, before.range_noise_m = 0;
  for (bool near_axis : {false, true}) {
    const double now = off(NormalOptions{}, near_axis), then = off(before, near_axis);
    std::printf("near the axis %d: %.4f of the normals 8 deg off (%.4f without)\n", near_axis, now, then);
    EXPECT_LT(now, 0.5 * then) << near_axis;
  }
}

// A cloud built by hand with its grid but without its viewpoints (or with
// too few) is refused with the reason, not read past its end.
TEST(Normals, AnOrganisedCloudWithoutItsViewpointsIsAnError) {
  Scanned s = Scan(kBoxRoom, 0.005, 60);
  Cloud blind = s.cloud;
  blind.viewpoints.clear(), blind.viewpoint_of.clear();
  test::ExpectInputError([&] { ComputeNormals(blind, NormalOptions{}); }, "an organised cloud needs its points' viewpoints");
  Cloud short_of = s.cloud;
  short_of.viewpoint_of.pop_back();
  test::ExpectInputError([&] { ComputeNormals(short_of, NormalOptions{}); },
                         std::to_string(short_of.size() - 1) + " viewpoints for " + std::to_string(short_of.size()) + " points");
}

TEST(Normals, EigenvaluesAreKeptOnlyWhenAskedForAndAreTheNoiseOnAPlane) {
  auto median_smallest = [](double noise_m) {
    const Scanned s = Scan(kBoxRoom, noise_m);
    const Normals plain = ComputeNormals(s.cloud, NormalOptions{}, 2);
    EXPECT_TRUE(plain.eigenvalues.empty());
    NormalOptions o;
    o.eigenvalues = true;
    const Normals with = ComputeNormals(s.cloud, o, 2);
    EXPECT_EQ(with.eigenvalues.size(), s.cloud.size());
    std::vector<double> smallest;
    for (size_t i = 0; i < s.cloud.size() && i < with.eigenvalues.size(); ++i) {
      EXPECT_EQ(with.valid[i], plain.valid[i]);
      if (!with.valid[i]) continue;
      EXPECT_EQ(with.normal[i], plain.normal[i]);
      const Eigen::Vector3f& l = with.eigenvalues[i];
      EXPECT_LE(l[0], l[1]);
      EXPECT_LE(l[1], l[2]);
      if (l[1] > 0) {
        EXPECT_NEAR(with.flatness[i], l[0] / l[1], 1e-6f * std::max(1.0f, with.flatness[i]));
      }
      smallest.push_back(l[0]);
    }
    EXPECT_GT(smallest.size(), 0.8 * s.cloud.size());
    if (smallest.empty()) return 0.0;
    std::nth_element(smallest.begin(), smallest.begin() + static_cast<long>(smallest.size() / 2), smallest.end());
    return smallest[smallest.size() / 2];
  };
  const double noisy = median_smallest(0.005), clean = median_smallest(0.0);
  EXPECT_GT(noisy, 0.2 * 25e-6);
  EXPECT_LT(noisy, 1.0 * 25e-6);
  EXPECT_GT(noisy, 20 * clean);
}

// The boxes' eigen-solver (SolveCovariance: Newton's method for the
// smallest eigenvalue, the closed form or Eigen's solver where that does not
// settle) against covariances built from known eigenvalues in random
// orientations: a plane's box (the smallest far below the others, at the
// scale of a 5 cm box: 1e-3 m^2), a crease's (the smallest 2% of the
// next), a line's, a blob's (all three alike) and a box that is all one
// point (zero).
TEST(Normals, TheBoxEigenSolverFindsKnownEigenvaluesAndTheSmallestOnesAxis) {
  std::mt19937 rng(5);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const std::vector<Eigen::Vector3d> spectra = {
      {2.5e-8, 4e-4, 1e-3}, {1e-5, 5e-4, 1e-3},  {2e-5, 1e-3, 1e-3}, {1e-12, 1e-7, 1e-3},
      {3e-4, 6e-4, 1e-3},   {1e-3, 1e-3, 1e-3},  {0, 0, 0},          {0, 2e-4, 1e-3}};
  for (const Eigen::Vector3d& lambda : spectra)
    for (int k = 0; k < 200; ++k) {
      const Eigen::Quaterniond q(gauss(rng), gauss(rng), gauss(rng), gauss(rng));
      const Eigen::Matrix3d r = q.normalized().toRotationMatrix();
      const Eigen::Matrix3d cov = r * lambda.asDiagonal() * r.transpose();
      const CovarianceEigen e = SolveCovariance(cov);
      const double scale = std::max(lambda.sum(), 1e-300);
      ASSERT_NEAR(e.vector.norm(), 1.0, 1e-12);
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(e.values[i], lambda[i], 1e-10 * scale) << lambda.transpose() << " " << i;
      // The smallest one's axis, where the two smallest are apart (else any
      // axis of their plane is one).
      if (lambda[1] - lambda[0] > 1e-3 * scale) {
        EXPECT_GT(std::abs(e.vector.dot(r.col(0))), std::cos(1e-6)) << lambda.transpose();
      }
      EXPECT_LT((cov * e.vector - e.values[0] * e.vector).norm(), 1e-9 * scale + 1e-300) << lambda.transpose();
    }
}

// The columns of the fitted rows between every 4th (NormalOptions::
// column_copy_max_rad, here 4 deg; off by default): on a wall a point
// between two columns that fitted the wall takes their mean normal, as
// accurate as its own box (here more: 1.27 against 1.51 deg); on a
// cylinder of 0.25 m radius 2 m off, whose normals turn by 4 deg from one
// 0.5 deg column to the next, almost no point does: its normals are those
// every column fitted gives, bit for bit. The setting is checked.
TEST(Normals, ColumnsOfAWallTakeTheirNeighboursNormalButACylindersFitTheirOwn) {
  const std::string yaml =
      "envrecon_scene: 1\nname: t\nmaterials:\n  - {name: m, reflectivity: 0.6}\nobjects:\n"
      "  - {type: polygon, name: wall, material: m, vertices: [[3, -3, -1], [3, 3, -1], [3, 3, 2], [3, -3, 2]]}\n"
      "  - {type: cylinder, name: c, material: m, base: [2, 0, -1], radius: 0.25, height: 3}\n"
      "stations:\n  - {name: s0, position: [0, 0, 0]}\n";
  const Scanned s = Scan(yaml, 0.005, 1000);
  NormalOptions copy;
  copy.column_copy_max_rad = 4 * kDeg;
  const Normals copied = ComputeNormals(s.cloud, copy, 2), fitted = ComputeNormals(s.cloud, NormalOptions{}, 2);
  long wall = 0, wall_changed = 0, cylinder = 0, cylinder_changed = 0;
  double err_copied = 0, err_fitted = 0, worst_cylinder = 0;
  for (size_t i = 0; i < s.cloud.size(); ++i) {
    const Eigen::Vector3d& p = s.cloud.points[i];
    const bool changed = copied.valid[i] != fitted.valid[i] || copied.normal[i] != fitted.normal[i];
    if (std::abs(std::hypot(p.x() - 2, p.y()) - 0.25) < 0.03 && p.z() > -0.9 && p.z() < 1.9) {
      // Its face seen within 60 deg of the rays: at its silhouette the
      // boxes reach the wall behind.
      const Eigen::Vector3d radial = Eigen::Vector3d(p.x() - 2, p.y(), 0).normalized();
      if (radial.dot(-p.normalized()) < 0.5) continue;
      ++cylinder;
      cylinder_changed += changed;
      if (changed && copied.valid[i] && fitted.valid[i])
        worst_cylinder = std::max(worst_cylinder, std::acos(std::min(1.0, double(copied.normal[i].dot(fitted.normal[i])))));
    } else if (std::abs(p.x() - 3) < 0.03 && std::abs(p.y()) < 2.8 && p.z() > -0.9 && p.z() < 1.9 && copied.valid[i] &&
               fitted.valid[i]) {
      ++wall;
      wall_changed += changed;
      err_copied += std::acos(std::min(1.0, std::abs(double(copied.normal[i].x()))));
      err_fitted += std::acos(std::min(1.0, std::abs(double(fitted.normal[i].x()))));
    }
  }
  ASSERT_GT(cylinder, 5000);
  ASSERT_GT(wall, 50000);
  // Where the noise (about 1.4 deg on one box here) makes the two agree
  // within the 4 deg allowed, a point of the cylinder may take their mean:
  // rarely, and within about the turn between columns of its own.
  EXPECT_LT(cylinder_changed, 0.01 * cylinder);
  EXPECT_LT(worst_cylinder, 6 * kDeg);
  EXPECT_GT(wall_changed, 0.5 * wall);
  EXPECT_LT(err_copied, 1.05 * err_fitted);
  EXPECT_LT(err_copied / wall, 2.0 * kDeg);
  std::printf("cyl %ld/%ld worst %.2f wall %ld/%ld err %.3f %.3f\n", cylinder_changed, cylinder, worst_cylinder / kDeg, wall_changed, wall, err_copied / wall / kDeg, err_fitted / wall / kDeg);
  NormalOptions bad;
  bad.column_copy_max_rad = -0.1;
  EXPECT_THROW(ComputeNormals(s.cloud, bad), OptionError);
  bad.column_copy_max_rad = std::numbers::pi / 2;
  EXPECT_THROW(ComputeNormals(s.cloud, bad), OptionError);
}

TEST(Normals, UnorganisedCloudsUseTheKdTreeAndAgree) {
  Scanned s = Scan(kBoxRoom, 0.0, 200);
  Cloud flat;
  flat.points = s.cloud.points;
  flat.viewpoints = s.cloud.viewpoints, flat.viewpoint_of = s.cloud.viewpoint_of;
  const Normals n = ComputeNormals(flat, NormalOptions{}, 2);
  long good = 0, valid = 0;
  const std::vector<Eigen::Vector3d> truth_normal = {{0, 0, 1}, {0, 0, -1}, {0, -1, 0}, {0, 1, 0}, {-1, 0, 0}};
  for (size_t i = 0; i < flat.size(); ++i) {
    if (!n.valid[i] || s.truth[i] < 0) continue;
    ++valid;
    good += n.normal[i].cast<double>().dot(truth_normal[s.truth[i]]) > std::cos(2 * kDeg);
  }
  EXPECT_GT(valid, 0.9 * flat.size());
  EXPECT_GT(good, 0.9 * valid);
}

TEST(Segment, ABoxRoomBecomesItsFivePlanesWithTheRightParameters) {
  const Scanned s = Scan(kBoxRoom, 0.005);
  const Reconstruction r = ReconstructCloud(s.cloud, ReconOptions{});
  ASSERT_TRUE(r.segmentation.success);
  const GroundTruth& gt = *s.ds.truth;
  const eval::HooverScore h = eval::ScoreSegmentation(gt, s.truth, s.cloud.points, r.segmentation.label, r.segmentation.planes);
  EXPECT_EQ(h.true_regions, 5);
  EXPECT_EQ(h.correct, 5);
  EXPECT_EQ(h.noise, 0);
  EXPECT_LT(h.mean_normal_error_rad, 0.1 * kDeg);
  EXPECT_LT(h.mean_offset_error_m, 0.002);
  EXPECT_LT(double(h.discarded) / h.returns, 0.03);
  EXPECT_EQ(r.segmentation.stats.final_planes, 5);
  // Table I bookkeeping: the stages only ever drop planes.
  const SegmentStats& st = r.segmentation.stats;
  EXPECT_GE(st.initial_planes, st.vicinity_planes);
  EXPECT_GE(st.vicinity_planes, st.occupation_planes);
  EXPECT_EQ(st.occupation_planes, st.final_planes);
  EXPECT_LE(st.final_discarded, st.initial_discarded);
}

// Rows far denser than the range noise (issue 20, deliverable 5): the box
// room swept at 0.0018 deg tilt steps (the 50,000-step sweep's), 3000 of
// them, 1 deg beams over 100 deg. A region's first points are then a few
// rows of three columns, 0.1 mm apart one way and spread 5 mm along the
// rays by the noise: their least-squares plane contains the ray, with a
// small standard error. Refitted to it, the regions stopped at their eighth
// point: 99.97% of this sweep was discarded after the growth (the search
// among the discarded points then found the walls from their points), 36%
// of the corridor's at 50,000 steps. Refitted only within the growth
// angle, the walls grow whole: 0.14% discarded.
TEST(Segment, RowsDenserThanTheRangeNoiseStillGrowWholeWalls) {
  sim::SimOptions so;
  so.laser.noise_sigma_m = 0.005, so.laser.systematic_amplitude_m = 0;
  so.laser.fov_rad = 100 * kDeg, so.laser.resolution_rad = 1.0 * kDeg;
  so.tilt.steps = 3000, so.tilt.step_rad = 0.0018 * kDeg, so.tilt.start_rad = -4 * kDeg;
  so.camera.enabled = false;
  const Scanned s = Sweep(test::SceneFromYaml(kBoxRoom), so, 2);
  const Dataset& ds = s.ds;
  const Cloud& cloud = s.cloud;
  const std::vector<int32_t>& truth = s.truth;
  auto run = [&](bool within) {
    ReconOptions o;
    o.segment.refit_within_grow_angle = within;
    const Reconstruction r = ReconstructCloud(cloud, o);
    EXPECT_TRUE(r.segmentation.success);
    const double initial = static_cast<double>(r.segmentation.stats.initial_discarded) / static_cast<double>(cloud.size());
    const eval::HooverScore h = eval::ScoreSegmentation(*ds.truth, truth, cloud.points, r.segmentation.label, r.segmentation.planes);
    std::printf("refit within the growth angle %d: %zu points, %.2f%% discarded after the growth, %lld initial planes, "
                "%d of %d planes correct, %d noise\n", within, cloud.size(), 100 * initial, r.segmentation.stats.initial_planes,
                h.correct, h.true_regions, h.noise);
    return std::make_pair(initial, h);
  };
  const auto [now, h] = run(true);
  const double then = run(false).first;
  EXPECT_LT(now, 0.03);
  EXPECT_GT(then, 0.2);
  EXPECT_EQ(h.correct, h.true_regions);
  EXPECT_EQ(h.noise, 0);
}

// The reference corridor from both stations at 1 deg beams over 100 deg:
// the second door's far jamb shares a crease with the door's panel behind
// it, and a plane grown on the panel took in part of the jamb there and
// tilted 11 deg toward it, holding those points (the jamb kept 79.7% of
// its returns, under Hoover's 80%: missed). Refitted between the boundary
// passes (segment.boundary_refit_max_area_m2), the panel's plane turns
// back and lets them go.
TEST(Segment, ASmallPlaneTiltedAcrossACreaseLetsTheOtherFacesPointsGo) {
  sim::SimOptions so;
  so.laser.fov_rad = 100 * kDeg, so.laser.resolution_rad = 1.0 * kDeg;
  so.tilt.steps = 1000, so.tilt.step_rad = 0.09 * kDeg, so.tilt.settle_s = 0;
  so.camera.enabled = false;
  const Scanned s = Sweep(sim::ParseScene(sim::EmbeddedCartifCorridor(), "cartif_corridor.yaml", "."), so, 1);
  auto score = [&](double refit_area) {
    ReconOptions o;
    o.segment.boundary_refit_max_area_m2 = refit_area;
    const Reconstruction r = ReconstructCloud(s.cloud, o);
    EXPECT_TRUE(r.segmentation.success);
    const eval::HooverScore h = eval::ScoreSegmentation(*s.ds.truth, s.truth, s.cloud.points, r.segmentation.label, r.segmentation.planes);
    std::printf("refit up to %.2f m2: %d of %d planes correct, %d over, %d missed, %d noise\n", refit_area, h.correct, h.true_regions,
                h.over, h.missed, h.noise);
    return h;
  };
  const eval::HooverScore refitted = score(SegmentOptions{}.boundary_refit_max_area_m2), plain = score(0);
  EXPECT_EQ(refitted.correct, refitted.true_regions);
  EXPECT_EQ(refitted.over, 0);
  EXPECT_LE(refitted.noise, 1);
  EXPECT_LT(plain.correct, plain.true_regions);
}

// The planes' regions are shared among the workers: the same regions, ring
// for ring, on 1, 2 and 3 threads. Each of the five is a part of its wall
// (the floor and ceiling 6 x 4 m, the side walls 6 x 2.5 m, the front 4 x
// 2.5 m: at most 24 m2), over 5 m2 of it seen (10-18 m2 here).
// With a task beside them (the pipeline's objects), that task runs once.
TEST(Regions, TheSameOnOneTwoAndThreeThreads) {
  const Scanned s = Scan(kBoxRoom, 0.005);
  const Reconstruction r = ReconstructCloud(s.cloud, ReconOptions{});
  ASSERT_EQ(r.segmentation.planes.size(), 5u);
  const std::vector<PlaneRegions> one = ExtractRegions(r.cloud, r.segmentation.label, r.segmentation.planes, RegionOptions{}, 1);
  for (int threads : {2, 3, -2, -3}) {
    std::atomic<int> beside_runs{0};
    const std::function<void()> beside = [&] { ++beside_runs; };
    const std::vector<PlaneRegions> many = ExtractRegions(r.cloud, r.segmentation.label, r.segmentation.planes, RegionOptions{},
                                                          std::abs(threads), threads < 0 ? beside : std::function<void()>());
    EXPECT_EQ(beside_runs.load(), threads < 0 ? 1 : 0);
    ASSERT_EQ(many.size(), one.size());
    for (size_t p = 0; p < one.size(); ++p) {
      EXPECT_EQ(many[p].area_m2, one[p].area_m2) << threads << " threads, plane " << p;
      EXPECT_EQ(many[p].edge_limit_m, one[p].edge_limit_m);
      ASSERT_EQ(many[p].regions.size(), one[p].regions.size());
      for (size_t k = 0; k < one[p].regions.size(); ++k) {
        EXPECT_EQ(many[p].regions[k].outer, one[p].regions[k].outer);
        EXPECT_EQ(many[p].regions[k].holes, one[p].regions[k].holes);
        EXPECT_EQ(many[p].regions[k].mesh_triangles, one[p].regions[k].mesh_triangles);
      }
    }
  }
  double total = 0;
  for (const PlaneRegions& pr : one) {
    EXPECT_GT(pr.area_m2, 5.0);
    EXPECT_LT(pr.area_m2, 24.0);
    total += pr.area_m2;
  }
  EXPECT_GT(total, 40.0);
}

// The scan's one true plane found, and nothing else: the free-form
// returns (over a thousand) stay off planes.
void ExpectOnlyThePlane(const Scanned& s) {
  const Reconstruction r = ReconstructCloud(s.cloud, ReconOptions{});
  const eval::HooverScore h =
      eval::ScoreSegmentation(*s.ds.truth, s.truth, s.cloud.points, r.segmentation.label, r.segmentation.planes);
  EXPECT_EQ(h.correct, 1);
  EXPECT_EQ(r.segmentation.planes.size(), 1u);
  EXPECT_GT(h.free_form, 1000);
  EXPECT_LT(double(h.free_form_on_planes) / h.free_form, 0.02);
}

TEST(Segment, TwoCoplanarPiecesAreOnePlaneAndACylinderIsNone) {
  const std::string yaml =
      "envrecon_scene: 1\nname: t\nmaterials:\n  - {name: m, reflectivity: 0.6}\nobjects:\n"
      "  - {type: polygon, name: a, material: m, vertices: [[3, -3, -1], [3, -0.6, -1], [3, -0.6, 2], [3, -3, 2]]}\n"
      "  - {type: polygon, name: b, material: m, vertices: [[3, 0.6, -1], [3, 3, -1], [3, 3, 2], [3, 0.6, 2]]}\n"
      "  - {type: cylinder, name: c, material: m, base: [2, 0, -1], radius: 0.25, height: 3}\n"
      "stations:\n  - {name: s0, position: [0, 0, 0]}\n";
  const Scanned s = Scan(yaml, 0.005);
  ASSERT_EQ(s.ds.truth->planes.size(), 1u);  // the two pieces share the plane x = 3
  ExpectOnlyThePlane(s);
}

// A depth camera's view of the office (its noise seed given), read back
// from a binary PCD, with each return's true surface.
struct OfficeView {
  GroundTruth gt;
  Cloud cloud;
  std::vector<int32_t> truth;
  int Plane(const std::string& name) const {
    for (const auto& p : gt.planes)
      if (p.name == name) return p.id;
    return -1;
  }
  eval::HooverScore Score(const Reconstruction& r) const {
    return eval::ScoreSegmentation(gt, truth, cloud.points, r.segmentation.label, r.segmentation.planes);
  }
};

OfficeView ViewOfTheOffice(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, uint64_t noise_seed) {
  const sim::Scene scene = sim::LoadScene(std::string(ENVRECON_SOURCE_DIR) + "/scenes/office_room.yaml");
  OfficeView v;
  v.gt = sim::SceneGroundTruth(scene);
  const sim::RangeImage img = sim::RenderDepthCamera(scene, test::LookAt(eye, target), {}, noise_seed);
  test::TempDir tmp;
  test::WriteFile(tmp / "view.pcd", test::PcdOfGrid(img.rows, img.cols, img.points, "binary", eye));
  v.cloud = ReadCloudFile(tmp / "view.pcd");
  for (size_t k = 0; k < img.points.size(); ++k)
    if (img.points[k].allFinite()) v.truth.push_back(img.surface[k]);
  return v;
}

// A depth camera's view of the office whose right border cuts the window's
// west reveal (facing the camera at 36 deg, 2.7 m off) to a sliver 0 to 12
// pixels wide: 1286 returns, a true plane by the 300-return rule. Its
// centred boxes reach onto the north wall and the glass; boxes at half the
// strides find the sliver's own plane, and across its few centimetres the
// crease-tilted normals turn by less than a curved surface's would. Without
// the half boxes (and the growth's refits allowed to turn beyond its angle)
// it is lost. Where every turn counts as curvature, the
// plane grown on it is dropped, and the search among the discarded points
// finds it again from its points alone; without that search it is lost.
TEST(Segment, ASliverCutByTheImageBorderIsStillAPlane) {
  const OfficeView v = ViewOfTheOffice({4.2, 3.0, 1.5}, {1.2, 3.0, 1.0}, 109);
  ASSERT_EQ(v.truth.size(), v.cloud.size());
  const int reveal = v.Plane("window_reveal_w");
  ASSERT_GE(reveal, 0);
  auto found = [&](const ReconOptions& o) {
    const eval::HooverScore h = v.Score(ReconstructCloud(v.cloud, o));
    EXPECT_EQ(h.free_form_on_planes, 0);
    for (const auto& m : h.matches)
      if (m.true_plane == reveal) {
        EXPECT_LT(m.normal_error_rad, 1.0 * kDeg);
        return true;
      }
    return false;
  };
  EXPECT_TRUE(found(ReconOptions{}));
  ReconOptions full_boxes_only, any_turn_curved;
  full_boxes_only.normals.half_boxes = false;
  any_turn_curved.segment.min_curved_turn_rad = 0;
  // Since the growth refits a region only within its growth angle
  // (SegmentOptions::refit_within_grow_angle), the full boxes alone find it
  // too; with the refits allowed to turn farther, they do not.
  EXPECT_TRUE(found(full_boxes_only));
  full_boxes_only.segment.refit_within_grow_angle = false;
  EXPECT_FALSE(found(full_boxes_only));
  EXPECT_TRUE(found(any_turn_curved));
  any_turn_curved.segment.residual_iterations = 0;
  EXPECT_FALSE(found(any_turn_curved));
}

// The window's sill, head and reveals seen from across the office (4.1 m,
// the camera 1.5 m high in the middle of the south wall): the sill and the
// head 3 to 4 pixel rows at 82 deg incidence, under 5 cm of depth noise
// along the rays, the reveals 8 pixels wide at 76 deg. Every normal box on
// them reaches the wall or the glass, and no region grows on three of the
// four. The planes found first take the wall and the glass; what is left
// there is the strips, and the search among the discarded points finds
// each from its points (RANSAC, then least squares), while the office's
// clutter (a bin, a lamp's globe, 2351 returns) stays off planes.
TEST(Segment, StripsSeenAtGrazingIncidenceAreFoundAmongTheDiscardedPoints) {
  const OfficeView v = ViewOfTheOffice({3.0, 0.4, 1.5}, {3.0, 4.5, 1.0}, 104);
  ASSERT_EQ(v.truth.size(), v.cloud.size());
  // The window's head lies in the door lintel's plane (the plane's name is
  // its first surface's).
  const std::vector<std::string> strips = {"door_lintel", "window_sill", "window_reveal_w", "window_reveal_e"};
  auto strips_found = [&](const ReconOptions& o, eval::HooverScore& h) {
    h = v.Score(ReconstructCloud(v.cloud, o));
    int found = 0;
    for (const std::string& name : strips)
      for (const auto& m : h.matches)
        if (m.true_plane == v.Plane(name)) {
          ++found;
          EXPECT_LT(m.normal_error_rad, 2.0 * kDeg) << name;
          EXPECT_LT(m.offset_error_m, 0.01) << name;
        }
    return found;
  };
  eval::HooverScore h;
  EXPECT_EQ(strips_found(ReconOptions{}, h), 4);
  EXPECT_EQ(h.correct, h.true_regions) << h.correct << " of " << h.true_regions;
  ASSERT_GT(h.free_form, 2000);
  EXPECT_EQ(h.free_form_on_planes, 0);
  // Another seed for the hypotheses' draws: the same strips.
  ReconOptions reseeded;
  reseeded.segment.residual_seed = 7;
  EXPECT_EQ(strips_found(reseeded, h), 4);
  EXPECT_EQ(h.free_form_on_planes, 0);
  ReconOptions growth_only;
  growth_only.segment.residual_iterations = 0;
  EXPECT_LE(strips_found(growth_only, h), 1);
}

TEST(Segment, TheSearchAmongTheDiscardedPointsRefusesBadOptions) {
  auto refused = [](auto set) {
    SegmentOptions o;
    set(o);
    try {
      o.Check();
    } catch (const OptionError& e) {
      return std::string(e.what()).find("segment.residual_") != std::string::npos;
    }
    return false;
  };
  EXPECT_TRUE(refused([](SegmentOptions& o) { o.residual_iterations = -1; }));
  EXPECT_TRUE(refused([](SegmentOptions& o) { o.residual_failures = 0; }));
  EXPECT_TRUE(refused([](SegmentOptions& o) { o.residual_link_m = 0; }));
  EXPECT_TRUE(refused([](SegmentOptions& o) { o.residual_link_m = std::nan(""); }));
  EXPECT_TRUE(refused([](SegmentOptions& o) { o.residual_seed = -3; }));
  EXPECT_FALSE(refused([](SegmentOptions& o) { o.residual_iterations = 0; }));  // 0: no search
}

// A plane through a sphere is not a plane: the office's lamp globe (20 cm
// radius) from 2.6 m, beside the wall. Its returns are left over when the
// planes have been grown, and the points within 2.5 cm of a plane cut
// through it form a band along an arc, within the merge's 1.5 cm rms of
// that plane. The quadric of their distances over the plane shows the
// bend; a quadratic along each in-plane axis alone does not (with that
// test instead, 480 of the globe's returns went onto a plane).
TEST(Segment, ABandCutFromASphereIsNotAPlane) {
  const OfficeView v = ViewOfTheOffice({0.4, 0.4, 1.5}, {3.0, 2.25, 1.0}, 100);
  ASSERT_EQ(v.truth.size(), v.cloud.size());
  const Reconstruction r = ReconstructCloud(v.cloud, ReconOptions{});
  const eval::HooverScore h = v.Score(r);
  EXPECT_EQ(h.correct, h.true_regions);
  int globe = -1;
  for (const auto& s : v.gt.surfaces)
    if (s.name == "lamp_globe") globe = s.id;
  ASSERT_GE(globe, 0);
  long long returns = 0, on_planes = 0;
  for (size_t i = 0; i < v.truth.size(); ++i)
    if (v.truth[i] == globe) ++returns, on_planes += r.segmentation.label[i] >= 0;
  EXPECT_GT(returns, 2500);
  EXPECT_LT(on_planes, 10);
  EXPECT_LT(static_cast<double>(h.free_form_on_planes) / h.free_form, 0.002);
}

// A cylinder narrower than the normal boxes (the corridor's 9 cm fire
// extinguisher, 1.4 m from the scanner): the boxes smooth its normals so
// they turn by only a few degrees across a facet, which would pass for the
// strip of a plane; the points' own bow from the facet's plane (2 to 14 mm
// across 4 to 10 cm) marks it curved, and nothing of it becomes a plane.
TEST(Segment, ACylinderNarrowerThanTheNormalBoxesIsNone) {
  const std::string yaml =
      "envrecon_scene: 1\nname: t\nmaterials:\n  - {name: m, reflectivity: 0.6}\nobjects:\n"
      "  - {type: polygon, name: wall, material: m, vertices: [[3, -2, -1], [3, 2, -1], [3, 2, 1.5], [3, -2, 1.5]]}\n"
      "  - {type: cylinder, name: c, material: m, base: [1.4, 0.3, -0.6], radius: 0.09, height: 0.5}\n"
      "stations:\n  - {name: s0, position: [0, 0, 0]}\n";
  const Scanned s = Scan(yaml, 0.005, 1000);  // the paper's 0.09 deg steps
  ExpectOnlyThePlane(s);
}

// A wall seen whole from one station, and a strip of it (three scan lines
// 3.5 mm apart, 3 mm of noise: as wide as it is thick) from another: the
// strip's own plane turns freely about its line, and no cell of the first
// station's grid is beside it. It is a piece of the wall all the same, and
// joins it.
TEST(Segment, AStripSeenFromTheOtherStationJoinsThePlaneItLiesOn) {
  Cloud c;
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.003);
  auto add_grid = [&](int rows, int cols, const Eigen::Vector3d& origin, double row_m, double col_m,
                      const Eigen::Vector3d& eye) {
    Grid g;
    g.rows = rows, g.cols = cols;
    g.cell.assign(static_cast<size_t>(rows) * cols, -1);
    const double range = (origin - eye).norm();
    g.row_step_rad = row_m / range, g.col_step_rad = col_m / range;
    const auto v = static_cast<int32_t>(c.viewpoints.size());
    c.viewpoints.push_back(eye);
    for (int r = 0; r < rows; ++r)
      for (int k = 0; k < cols; ++k) {
        g.cell[static_cast<size_t>(r) * cols + k] = static_cast<int32_t>(c.points.size());
        c.points.push_back(origin + Eigen::Vector3d(k * col_m, r * row_m, noise(rng)));
        c.viewpoint_of.push_back(v);
        c.grid_id.push_back(static_cast<int32_t>(c.grids.size())), c.row.push_back(r), c.col.push_back(k);
      }
    c.grids.push_back(std::move(g));
  };
  add_grid(100, 100, {0, 0, 0}, 0.01, 0.01, {0.5, 0.5, 1.0});
  const size_t wall = c.size();
  add_grid(3, 80, {0.1, 0.4, 0}, 0.0035, 0.01, {0.5, -1.0, 0.6});
  c.viewpoint_measured = true;
  const Segmentation s = SegmentPlanes(c, ComputeNormals(c, NormalOptions{}), SegmentOptions{});
  ASSERT_TRUE(s.success) << s.message;
  ASSERT_EQ(s.planes.size(), 1u);
  EXPECT_GT(std::abs(s.planes[0].normal.z()), std::cos(0.5 * kDeg));
  size_t on_wall = 0;
  for (size_t i = wall; i < c.size(); ++i) on_wall += s.label[i] == 0;
  EXPECT_GE(on_wall, (c.size() - wall) * 9 / 10) << on_wall << " of " << c.size() - wall;
}

// One station's grid: a wall, and past a gap of half a metre three more
// scan lines 3.5 mm apart on the same plane, with 2.5 mm of noise: a strip
// as wide as it is thick. Its normals (given here, all alike) grow it as a
// region of its own, whose least-squares plane turns freely about its line
// (tilted beyond the merge angle). It lies on the wall, and joins it.
TEST(Segment, AGrownStripJoinsThePlaneItLiesOn) {
  Cloud c;
  std::mt19937 rng(9);
  std::normal_distribution<double> noise(0.0, 0.0025);
  Grid g;
  g.rows = 100, g.cols = 100;
  g.cell.assign(100 * 100, -1);
  g.row_step_rad = g.col_step_rad = 0.01;
  Normals n;
  for (int r = 0; r < 100; ++r)
    for (int k = 0; k < 100; ++k) {
      const bool strip = r >= 97;
      g.cell[static_cast<size_t>(r) * 100 + k] = static_cast<int32_t>(c.points.size());
      c.points.emplace_back(0.01 * k, strip ? 1.5 + 0.0035 * (r - 97) : 0.01 * r, noise(rng));
      c.grid_id.push_back(0), c.row.push_back(r), c.col.push_back(k);
      n.normal.push_back(strip ? Eigen::Vector3f(0, std::sin(0.7f), std::cos(0.7f)) : Eigen::Vector3f::UnitZ());
      n.flatness.push_back(0.01f);
      n.valid.push_back(1);
    }
  c.grids.push_back(std::move(g));
  c.SetOneViewpoint({0.5, 0.5, 1.0});
  c.viewpoint_measured = true;
  const Segmentation s = SegmentPlanes(c, n, SegmentOptions{});
  ASSERT_TRUE(s.success) << s.message;
  EXPECT_EQ(s.stats.vicinity_planes, 2);  // the strip did not merge by vicinity
  ASSERT_EQ(s.planes.size(), 1u);
  EXPECT_GT(std::abs(s.planes[0].normal.z()), std::cos(0.5 * kDeg));
  size_t on_wall = 0;
  for (size_t i = 9700; i < c.size(); ++i) on_wall += s.label[i] == 0;
  EXPECT_GE(on_wall, 270u) << on_wall << " of 300";
}

// After the final stage a plane under occupation's limits, or narrower than
// segment.min_width_m, is dropped: hand-made planes whose widths, counts and
// areas are known.
TEST(Segment, ThePlanesTheFinalStageLeavesTooSmallOrTooNarrowAreDropped) {
  Segmentation seg;
  std::vector<Eigen::Vector3d> points;
  // `area`: the covered area occupation measures (10 cm cells; a strip counts every cell it crosses).
  auto add = [&](int label, double width, double length, int n, double z, double area) {
    std::vector<int> idx;
    for (int k = 0; k < n; ++k) {
      // A uniform lattice over width x length at height z (a floor-like piece).
      const int cols = std::max(1, static_cast<int>(std::lround(std::sqrt(n * width / length))));
      const int rows = (n + cols - 1) / cols;
      const double x = (k % cols + 0.5) * width / cols, y = (k / cols + 0.5) * length / rows;
      idx.push_back(static_cast<int>(points.size()));
      points.emplace_back(x, y, z);
      seg.label.push_back(label);
    }
    seg.planes.push_back(FitPlane(points, idx, Eigen::Vector3d(0, 0, 10)));
    seg.area_m2.push_back(area);
  };
  add(0, 1.0, 2.0, 2000, 0.0, 2.0);     // a floor: kept
  add(1, 0.027, 0.44, 400, 1.0, 0.11);  // a sliver 2.7 cm wide across 11 cells (the 50,000-step corridor's): dropped
  add(2, 0.2, 0.2, 400, 2.0, 0.04);     // 0.04 m2: dropped by the area
  add(3, 0.3, 0.5, 60, 3.0, 0.15);      // 60 points: dropped by the count
  add(4, 0.06, 1.0, 400, 4.0, 0.2);     // a jamb 6 cm wide: kept
  for (size_t p = 0; p < seg.planes.size(); ++p) seg.planes[p].count = std::count(seg.label.begin(), seg.label.end(), static_cast<int32_t>(p));
  // The widths as the rule measures them: sqrt(12 lambda2) of a uniform lattice.
  EXPECT_NEAR(std::sqrt(12 * seg.planes[1].eigenvalues[1]), 0.027, 0.003);
  EXPECT_NEAR(std::sqrt(12 * seg.planes[4].eigenvalues[1]), 0.06, 0.003);
  seg.stats.final_planes = 5;
  SegmentOptions o;
  Segmentation kept_all = seg;
  SegmentOptions any_width = o;
  any_width.min_width_m = 0;
  EXPECT_EQ(DropUnoccupiedPlanes(kept_all, any_width, points), 2);
  EXPECT_EQ(kept_all.planes.size(), 3u);  // the area and the count still drop theirs
  EXPECT_EQ(kept_all.stats.unoccupied_final_planes, 2);
  EXPECT_EQ(DropUnoccupiedPlanes(seg, o, points), 3);
  EXPECT_EQ(seg.stats.unoccupied_final_planes, 3);
  ASSERT_EQ(seg.planes.size(), 2u);
  EXPECT_NEAR(seg.planes[0].d, 0.0, 1e-9);
  EXPECT_NEAR(std::abs(seg.planes[1].d), 4.0, 1e-9);  // the jamb, renumbered 1
  EXPECT_EQ(std::count(seg.label.begin(), seg.label.end(), 1), 400);
  EXPECT_EQ(std::count(seg.label.begin(), seg.label.end(), -1), 860);
  EXPECT_EQ(seg.stats.final_planes, 2);
  SegmentOptions bad = o;
  bad.min_width_m = -1;
  EXPECT_THROW(bad.Check(), OptionError);
}

// A plane whose points are a strip 2 cm wide and 1 m long (a cylinder's
// side seen edge-on: generated seed 8's, 147 returns), with a fifth as many
// of another object's returns 30 cm off the strip on its plane: the middle
// eigenvalue spreads it some 30 cm, its points' quartiles 2 cm, and it is
// dropped as the sliver it is. A wall 6 cm wide with the same few points
// off it is kept, and so are two strips 2 cm wide 10 cm apart (a face's
// two edges: round seed 7's, in cm mode) and the strip where no width is
// asked for. The labels and the points must agree in number.
TEST(Segment, AStripWithAFewPointsFarOffIsAsNarrowAsTheStrip) {
  auto plane_of = [](double width, bool two_strips = false) {
    Segmentation seg;
    std::vector<Eigen::Vector3d> points;
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<int> idx;
    for (int k = 0; k < 150; ++k) points.emplace_back(u(rng) * width, 0.0, u(rng));  // the strip, x across, z along
    for (int k = 0; k < (two_strips ? 150 : 32); ++k)                                // the other object, or a second strip
      points.emplace_back(two_strips ? 0.1 + u(rng) * width : 0.3 + 0.05 * u(rng), 0.0, two_strips ? u(rng) : 0.9 + 0.3 * u(rng));
    for (size_t k = 0; k < points.size(); ++k) idx.push_back(static_cast<int>(k));
    seg.label.assign(points.size(), 0);
    seg.planes.push_back(FitPlane(points, idx, Eigen::Vector3d(0, -5, 0.5)));
    seg.planes[0].count = static_cast<long long>(points.size());
    seg.area_m2 = {0.1};
    seg.stats.final_planes = 1;
    return std::pair{seg, points};
  };
  SegmentOptions o;
  o.min_plane_points = 100;
  auto [strip, strip_points] = plane_of(0.02);
  EXPECT_GT(std::sqrt(12 * strip.planes[0].eigenvalues[1]), 0.2);  // the eigenvalue alone would keep it
  Segmentation any = strip;
  SegmentOptions any_width = o;
  any_width.min_width_m = 0;
  EXPECT_EQ(DropUnoccupiedPlanes(any, any_width, strip_points), 0);
  EXPECT_EQ(DropUnoccupiedPlanes(strip, o, strip_points), 1);
  EXPECT_TRUE(strip.planes.empty());
  EXPECT_EQ(std::count(strip.label.begin(), strip.label.end(), -1), 182);
  auto [wall, wall_points] = plane_of(0.06);
  EXPECT_EQ(DropUnoccupiedPlanes(wall, o, wall_points), 0);
  auto [edges, edge_points] = plane_of(0.02, true);
  EXPECT_EQ(DropUnoccupiedPlanes(edges, o, edge_points), 0);
  wall_points.pop_back();
  EXPECT_THROW(DropUnoccupiedPlanes(wall, o, wall_points), InputError);
}

TEST(Segment, EmptyAndTinyCloudsFailHonestly) {
  Cloud empty;
  const Normals n = ComputeNormals(empty, NormalOptions{});
  const Segmentation s = SegmentPlanes(empty, n, SegmentOptions{});
  EXPECT_FALSE(s.success);
  EXPECT_FALSE(s.message.empty());
  SegmentOptions bad;
  bad.grow_angle_rad = -1;
  EXPECT_THROW(SegmentPlanes(empty, n, bad), OptionError);
}

// Hoover et al.'s categories on label sets made by hand.
TEST(Hoover, HandMadeLabelSetsScoreAsDefined) {
  GroundTruth gt;
  for (int p = 0; p < 3; ++p) {
    gt.surfaces.push_back({p, "s" + std::to_string(p), true, p, "m"});
    gt.planes.push_back({p, "p" + std::to_string(p), Eigen::Vector3d::UnitZ(), double(p), {p}, {}});
  }
  gt.surfaces.push_back({3, "free", false, -1, "m"});
  // 1000 points on each true plane (z = plane id), 100 free-form points.
  std::vector<int32_t> truth;
  std::vector<Eigen::Vector3d> pts;
  for (int p = 0; p < 3; ++p)
    for (int i = 0; i < 1000; ++i) truth.push_back(p), pts.emplace_back(i * 0.01, 0, p);
  for (int i = 0; i < 100; ++i) truth.push_back(3), pts.emplace_back(0, 1, 0.5);
  std::vector<Plane> planes(4);
  for (int k = 0; k < 4; ++k) planes[k].normal = Eigen::Vector3d::UnitZ();
  planes[0].d = 0.01;                                              // 1 cm above true plane 0
  planes[1].normal = Eigen::Vector3d(std::sin(kDeg), 0, std::cos(kDeg));  // 1 deg off
  // Plane 0 detected (90% overlap), plane 1 split in two halves (over-segmentation),
  // plane 2 missed (its points discarded), free-form points become a noise region.
  std::vector<int32_t> label(truth.size(), -1);
  for (int i = 0; i < 900; ++i) label[i] = 0;
  for (int i = 0; i < 500; ++i) label[1000 + i] = 1;
  for (int i = 500; i < 1000; ++i) label[1000 + i] = 2;
  for (int i = 0; i < 100; ++i) label[3000 + i] = 3;
  const eval::HooverScore h = eval::ScoreSegmentation(gt, truth, pts, label, planes, 0.8, 300);
  EXPECT_EQ(h.true_regions, 3);
  EXPECT_EQ(h.correct, 1);
  EXPECT_EQ(h.over, 1);
  EXPECT_EQ(h.under, 0);
  EXPECT_EQ(h.missed, 1);
  EXPECT_EQ(h.noise, 1);
  ASSERT_EQ(h.matches.size(), 1u);
  EXPECT_NEAR(h.matches[0].offset_error_m, 0.01, 1e-12);
  EXPECT_NEAR(h.matches[0].normal_error_rad, 0.0, 1e-12);
  EXPECT_EQ(h.on_true_planes_discarded, 100 + 1000);
  EXPECT_EQ(h.free_form_on_planes, 100);
  // Merge planes 1 and 2 into one label: under-segmentation.
  for (int i = 0; i < 1000; ++i) label[1000 + i] = 1, label[2000 + i] = 1;
  const eval::HooverScore u = eval::ScoreSegmentation(gt, truth, pts, label, planes, 0.8, 300);
  EXPECT_EQ(u.under, 1);
  EXPECT_EQ(u.correct, 1);
  EXPECT_EQ(u.missed, 0);
}

// Two voxels of 10 cm: centroids, counts, each point's voxel, lookups.
TEST(Voxels, ReduceToVoxelsAveragesEachCellInOrderOfFirstPoint) {
  Cloud c;
  c.points = {{0.01, 0.01, 0.01}, {0.25, 0.05, 0.05}, {0.03, 0.05, 0.09}, {0.29, 0.01, 0.01}};
  c.SetOneViewpoint(Eigen::Vector3d(0, 0, 1));
  c.grid_id.assign(4, -1);
  const VoxelCloud v = ReduceToVoxels(c, 0.1);
  ASSERT_EQ(v.cloud.size(), 2u);
  EXPECT_EQ(v.voxel_of, (std::vector<int32_t>{0, 1, 0, 1}));
  EXPECT_EQ(v.count, (std::vector<int32_t>{2, 2}));
  EXPECT_NEAR((v.cloud.points[0] - Eigen::Vector3d(0.02, 0.03, 0.05)).norm(), 0, 1e-12);
  EXPECT_NEAR((v.cloud.points[1] - Eigen::Vector3d(0.27, 0.03, 0.03)).norm(), 0, 1e-12);
  EXPECT_EQ(v.Find(v.cell[1]), 1);
  EXPECT_EQ(v.Find(v.cell[0] + Eigen::Vector3i(1, 0, 0)), -1);  // the empty cell between
  EXPECT_THROW(ReduceToVoxels(c, 0.0), OptionError);
}

// 5 cm voxels of a cloud seen from (1, 0, 1), and a segmentation of them
// into the planes x = 0 (label 0) and z = 0 (label 1), every voxel unlabelled.
VoxelCloud VoxelsOf(Cloud& c) {
  c.SetOneViewpoint(Eigen::Vector3d(1, 0, 1));
  c.grid_id.assign(c.size(), -1);
  return ReduceToVoxels(c, 0.05);
}
Segmentation TwoPlanes(const VoxelCloud& v) {
  Segmentation vs;
  vs.success = true;
  Plane x0, z0;
  x0.normal = Eigen::Vector3d::UnitX(), x0.d = 0;
  z0.normal = Eigen::Vector3d::UnitZ(), z0.d = 0;
  vs.planes = {x0, z0};
  vs.label.assign(v.cloud.size(), -1);
  return vs;
}

// Carried back, a point takes the nearest plane among its voxel's and the
// neighbours', within the reassignment distance.
TEST(Voxels, CarryToPointsPicksTheNearestPlaneAround) {
  Cloud c;
  // Points near x = 0 (plane 0, x = 0) and near z = 0 (plane 1), 5 cm voxels.
  // Five places, three points each (1 mm apart: one voxel); a plane needs 3 points.
  const std::vector<Eigen::Vector3d> at = {{0.001, 0.02, 0.30}, {0.004, 0.02, 0.26}, {0.06, 0.02, 0.002},
                                           {0.30, 0.02, -0.001}, {0.5, 0.5, 0.5}};
  for (const auto& p : at)
    for (int k = 0; k < 3; ++k) c.points.push_back(p + Eigen::Vector3d(0, 0.001 * k, 0));
  const VoxelCloud v = VoxelsOf(c);
  Segmentation vs = TwoPlanes(v);
  vs.label[v.voxel_of[0]] = 0, vs.label[v.voxel_of[9]] = 1;
  vs.label[v.voxel_of[3]] = 1;  // wrongly on z = 0; its points lie on x = 0, beside place 0's voxel
  vs.label[v.voxel_of[6]] = 1;
  vs.initial_label = vs.label;
  SegmentOptions o;
  const Segmentation s = CarryToPoints(c, v, vs, o);
  ASSERT_TRUE(s.success);
  ASSERT_EQ(s.label.size(), c.size());
  ASSERT_EQ(v.cloud.size(), 5u);
  EXPECT_EQ(s.label[12], -1);  // far from both planes
  EXPECT_EQ(s.label[6], s.label[9]);  // both on z = 0
  EXPECT_EQ(s.label[3], s.label[0]);  // moved to x = 0, the nearer plane around
  EXPECT_NE(s.label[0], s.label[9]);
  EXPECT_GE(s.label[0], 0);
  EXPECT_EQ(s.stats.final_discarded, 3);
  EXPECT_EQ(s.planes.size(), 2u);
}

// At a crease the voxels beside it may all carry the other plane's label
// (their centroids lie between the faces), so a point of this face has none
// of its own plane's voxels around it. Planes spread from their points' labels
// one voxel per pass; a point that fits its plane within the noise stays.
TEST(Voxels, CarriedPlanesSpreadFromTheirPointsToTheCrease) {
  Cloud c;
  // 5 cm voxels; the face x = 0 (z from 0.03 to 0.3) meets the floor z = 0
  // (x from 0.01 to 0.3), both 4 cm deep in y.
  for (double y : {0.01, 0.02, 0.03, 0.04}) {
    for (double z = 0.03; z < 0.3; z += 0.01) c.points.push_back({0.0, y, z});
    for (double x = 0.01; x < 0.3; x += 0.01) c.points.push_back({x, y, 0.0});
  }
  const VoxelCloud v = VoxelsOf(c);
  Segmentation vs = TwoPlanes(v);
  // The face's voxels up to 10 cm high went to the floor's plane.
  for (size_t k = 0; k < v.cloud.size(); ++k) vs.label[k] = v.cell[k].z() >= 2 ? 0 : 1;
  vs.initial_label = vs.label;
  SegmentOptions with, without;
  without.boundary_passes = 0;
  const Segmentation a = CarryToPoints(c, v, vs, with), b = CarryToPoints(c, v, vs, without);
  ASSERT_EQ(a.planes.size(), 2u);
  ASSERT_EQ(b.planes.size(), 2u);
  // Which label is the face's, and how many of its points low down (3 and 4
  // cm above the floor, in the crease's voxel row: none of the face's
  // voxels around them) have it.
  auto low_on_face = [&](const Segmentation& s) {
    const int32_t face = std::abs(s.planes[0].normal.x()) > 0.9 ? 0 : 1;
    int on = 0, low = 0;
    for (size_t i = 0; i < c.size(); ++i)
      if (c.points[i].x() == 0.0 && c.points[i].z() < 0.045) ++low, on += s.label[i] == face;
    EXPECT_EQ(low, 8);
    return on;
  };
  EXPECT_EQ(low_on_face(b), 0);  // carried by voxels alone: on the floor's plane
  EXPECT_EQ(low_on_face(a), 8);  // spread from the points above
  // The floor's points stay on the floor, the one beside the crease
  // included; the face's point 4 cm up, beyond the reassignment distance of
  // the floor's plane that its voxels carry, was discarded, and now joins.
  const int32_t floor = std::abs(a.planes[0].normal.z()) > 0.9 ? 0 : 1;
  for (size_t i = 0; i < c.size(); ++i)
    if (c.points[i].z() == 0.0) {
      EXPECT_EQ(a.label[i], floor) << c.points[i].transpose();
    }
  EXPECT_EQ(b.stats.final_discarded, 4);
  EXPECT_EQ(a.stats.final_discarded, 0);
}

// A door recess 20 cm deep seen by a terrestrial laser scanner 3 m along the
// wall, as an unorganised cloud (a binary PLY): the normals of the jamb's
// voxels reach the wall on one side and the door on the other, so across its
// 20 cm they turn by more than a curved surface's would; its points lie flat
// (no bow), so the jamb is a plane.
TEST(Segment, AJambWhoseNormalsTurnAtItsCreasesIsStillAPlane) {
  const sim::Scene scene = test::SceneFromYaml(
      "envrecon_scene: 1\nname: recess\nmaterials:\n  - {name: m, reflectivity: 0.6}\nobjects:\n"
      "  - {type: polygon, name: floor, material: m, vertices: [[-1, 0, 0], [6, 0, 0], [6, 2.4, 0], [-1, 2.4, 0]]}\n"
      "  - {type: polygon, name: wall, material: m, vertices: [[-1, 0, 0], [-1, 0, 2.6], [6, 0, 2.6], [6, 0, 0], [1.9, 0, 0], "
      "[1.9, 0, 2.1], [1, 0, 2.1], [1, 0, 0]]}\n"
      "  - {type: polygon, name: jamb_a, material: m, vertices: [[1, 0, 0], [1, 0, 2.1], [1, -0.2, 2.1], [1, -0.2, 0]]}\n"
      "  - {type: polygon, name: jamb_b, material: m, vertices: [[1.9, 0, 0], [1.9, -0.2, 0], [1.9, -0.2, 2.1], [1.9, 0, 2.1]]}\n"
      "  - {type: polygon, name: lintel, material: m, vertices: [[1, 0, 2.1], [1.9, 0, 2.1], [1.9, -0.2, 2.1], [1, -0.2, 2.1]]}\n"
      "  - {type: polygon, name: panel, material: m, vertices: [[1, -0.2, 0], [1, -0.2, 2.1], [1.9, -0.2, 2.1], [1.9, -0.2, 0]]}\n"
      "stations:\n  - {name: s0, position: [5, 0.6, 0]}\n");
  const GroundTruth gt = sim::SceneGroundTruth(scene);
  const sim::RangeImage img = sim::ScanSpherical(scene, Eigen::Vector3d(5, 0.6, 1.3), {}, 3);
  std::vector<Eigen::Vector3d> points;
  std::vector<int32_t> truth;
  for (size_t k = 0; k < img.points.size(); ++k)
    if (img.points[k].allFinite()) points.push_back(img.points[k]), truth.push_back(img.surface[k]);
  test::TempDir tmp;
  test::WriteFile(tmp / "scan.ply", test::BinaryPlyOf(points));
  const Cloud cloud = ReadCloudFile(tmp / "scan.ply");
  ASSERT_FALSE(cloud.organised());
  const Reconstruction r = ReconstructCloud(cloud, ReconOptions{});
  const eval::HooverScore h = eval::ScoreSegmentation(gt, truth, points, r.segmentation.label, r.segmentation.planes);
  int jamb = -1;
  for (const auto& p : gt.planes)
    if (p.name == "jamb_a") jamb = p.id;
  ASSERT_GE(jamb, 0);
  bool found = false;
  for (const auto& m : h.matches) found |= m.true_plane == jamb;
  EXPECT_TRUE(found) << "jamb_a missed";
  EXPECT_EQ(h.correct, h.true_regions);
}

// Where two planes meet, the boundary settles at the crease: a box room's
// walls get the points that lie on them.
TEST(Segment, BoundariesSettleAtTheCrease) {
  const Scanned s = Scan(kBoxRoom, 0.005);
  ReconOptions with, without;
  without.segment.boundary_passes = 0;
  const Reconstruction a = ReconstructCloud(s.cloud, with), b = ReconstructCloud(s.cloud, without);
  const GroundTruth& gt = *s.ds.truth;
  const eval::HooverScore ha = eval::ScoreSegmentation(gt, s.truth, s.cloud.points, a.segmentation.label, a.segmentation.planes);
  const eval::HooverScore hb = eval::ScoreSegmentation(gt, s.truth, s.cloud.points, b.segmentation.label, b.segmentation.planes);
  ASSERT_EQ(ha.correct, 5);
  ASSERT_EQ(hb.correct, 5);
  // Points on the wrong plane: fewer with the boundaries settled.
  auto wrong = [&](const eval::HooverScore& h, const std::vector<int32_t>& label) {
    long w = 0;
    for (size_t i = 0; i < label.size(); ++i) {
      if (label[i] < 0 || s.truth[i] < 0) continue;
      bool ok = false;
      for (const auto& m : h.matches) ok |= m.est_plane == label[i] && m.true_plane == gt.surfaces[s.truth[i]].plane_id;
      w += !ok;
    }
    return w;
  };
  const long wa = wrong(ha, a.segmentation.label), wb = wrong(hb, b.segmentation.label);
  EXPECT_LT(wa, wb);
  EXPECT_LT(wa, 0.005 * s.cloud.size());
}

}  // namespace
}  // namespace envrecon

namespace envrecon {
namespace {

// A 2 m x 1 m piece seen whole; the plane's labelled points cover 1.9 m x 1 m:
// dimension error (0.1 + 0) / 2 = 0.05 m. A second piece seen only in part
// is not measured along the axis it was cut on.
TEST(Hoover, DimensionErrorCountsOnlyWhatWasSeenWhole) {
  GroundTruth gt;
  gt.surfaces = {{0, "whole", true, 0, "m"}, {1, "cut", true, 0, "m"}};
  PlaneTruth p{0, "p", Eigen::Vector3d::UnitZ(), 0.0, {0, 1},
               {{{0, 0, 0}, {2, 0, 0}, {2, 1, 0}, {0, 1, 0}}, {{5, 0, 0}, {9, 0, 0}, {9, 1, 0}, {5, 1, 0}}}};
  gt.planes = {p};
  std::vector<int32_t> truth, label;
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i <= 20; ++i)
    for (int j = 0; j <= 10; ++j) {
      truth.push_back(0), pts.emplace_back(0.1 * i, 0.1 * j, 0), label.push_back(i <= 19 ? 0 : -1);
      truth.push_back(1), pts.emplace_back(5 + 0.1 * i, 0.1 * j, 0), label.push_back(0);  // x only up to 7 of 9
    }
  std::vector<Plane> planes(1);
  eval::HooverScore h = eval::ScoreSegmentation(gt, truth, pts, label, planes, 0.8, 10);
  ASSERT_EQ(h.matches.size(), 1u);
  eval::ScoreDimensions(h, gt, truth, pts, pts, label);
  // whole: x 2.0 vs 1.9, y 1.0 vs 1.0; cut: only y (1.0 vs 1.0).
  EXPECT_EQ(h.matches[0].dimensions_measured, 3);
  EXPECT_NEAR(h.matches[0].dimension_error_m, 0.1 / 3, 1e-9);
  EXPECT_NEAR(h.mean_dimension_error_m, 0.1 / 3, 1e-9);
}

}  // namespace
}  // namespace envrecon

namespace envrecon {
namespace {

// A wall at x = 3 with a 1 m x 1 m window (four pieces around it), noisy:
// one plane, one region, one hole of about the window's size; the model file
// is VRML 2.0 with a face set and a line set.
TEST(Regions, ANoisyWallWithAWindowIsOneRegionWithOneHole) {
  const std::string yaml =
      "envrecon_scene: 1\nname: t\nmaterials:\n  - {name: m, reflectivity: 0.6}\nobjects:\n"
      "  - {type: polygon, name: below, material: m, vertices: [[3, -2, -0.6], [3, 2, -0.6], [3, 2, 0], [3, -2, 0]]}\n"
      "  - {type: polygon, name: above, material: m, vertices: [[3, -2, 1], [3, 2, 1], [3, 2, 1.6], [3, -2, 1.6]]}\n"
      "  - {type: polygon, name: left, material: m, vertices: [[3, 0.5, 0], [3, 2, 0], [3, 2, 1], [3, 0.5, 1]]}\n"
      "  - {type: polygon, name: right, material: m, vertices: [[3, -2, 0], [3, -0.5, 0], [3, -0.5, 1], [3, -2, 1]]}\n"
      "stations:\n  - {name: s0, position: [0, 0, 0]}\n";
  const Scanned s = Scan(yaml, 0.005, 500);
  ASSERT_EQ(s.ds.truth->planes.size(), 1u);
  const Reconstruction r = ReconstructCloud(s.cloud, ReconOptions{});
  ASSERT_EQ(r.segmentation.planes.size(), 1u);
  ASSERT_EQ(r.regions.size(), 1u);
  ASSERT_EQ(r.regions[0].regions.size(), 1u);
  const PlaneRegion& reg = r.regions[0].regions[0];
  ASSERT_EQ(reg.holes.size(), 1u);
  // Orientation, seen from the side the normal points to: outer counter-clockwise, holes clockwise.
  auto signed_area = [&](const std::vector<Eigen::Vector3d>& ring) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (size_t k = 0; k < ring.size(); ++k) sum += ring[k].cross(ring[(k + 1) % ring.size()]);
    return 0.5 * sum.dot(r.segmentation.planes[0].normal);
  };
  EXPECT_GT(signed_area(reg.outer), 0.0);
  EXPECT_LT(signed_area(reg.holes[0]), 0.0);
  // The hole's extent: the window, within a few cm of point spacing and simplification.
  double ymin = 1e9, ymax = -1e9, zmin = 1e9, zmax = -1e9;
  for (const auto& v : reg.holes[0]) {
    EXPECT_NEAR(v.x(), 3.0, 0.01);
    ymin = std::min(ymin, v.y()), ymax = std::max(ymax, v.y()), zmin = std::min(zmin, v.z()), zmax = std::max(zmax, v.z());
  }
  EXPECT_NEAR(ymax - ymin, 1.0, 0.08);
  EXPECT_NEAR(zmax - zmin, 1.0, 0.08);
  EXPECT_NEAR(0.5 * (ymin + ymax), 0.0, 0.04);
  EXPECT_NEAR(0.5 * (zmin + zmax), 0.5, 0.04);
  // Region area: the seen wall minus the window, the mesh covers the same.
  double mesh_area = 0;
  for (const auto& t : reg.mesh_triangles)
    mesh_area += 0.5 * (reg.mesh_vertices[t[1]] - reg.mesh_vertices[t[0]]).cross(reg.mesh_vertices[t[2]] - reg.mesh_vertices[t[0]]).norm();
  EXPECT_NEAR(mesh_area, reg.area_m2, 0.05 * reg.area_m2);
  const std::string wrl = ModelToVrml(r.regions);
  EXPECT_EQ(wrl.rfind("#VRML V2.0 utf8\n", 0), 0u);
  EXPECT_NE(wrl.find("IndexedFaceSet"), std::string::npos);
  EXPECT_NE(wrl.find("IndexedLineSet"), std::string::npos);
}

}  // namespace
}  // namespace envrecon
