#include <gtest/gtest.h>

#include <cstdio>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "recon/data/cloud.h"
#include "recon/geometry/normals.h"
#include "recon/registration/registration.h"
#include "sim/scene_io.h"
#include "sim/simulate.h"
#include "sim/target.h"

namespace envrecon {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// The paper's corridor from its two stations, a coarse sweep (geometry
// only), with the device's systematic range error or without it.
const Dataset& Corridor(bool systematic) {
  auto make = [](bool sys) {
    sim::SimOptions o;
    o.tilt.steps = 250;
    o.tilt.step_rad = 0.36 * kDeg;
    o.camera.enabled = false;
    if (!sys) o.laser.systematic_amplitude_m = 0;
    const sim::Scene scene = sim::ParseScene(std::string(sim::EmbeddedCartifCorridor()), "cartif_corridor.yaml", ".");
    return sim::Simulate(scene, o, 7).dataset;
  };
  static const Dataset with = make(true), without = make(false);
  return systematic ? with : without;
}

// The same corridor with the default device, its ranges corrected by the
// simulated wall calibration of that device (the dataset's seed, 7).
const Dataset& RangeCalibratedCorridor() {
  static const Dataset ds = [] {
    Dataset d = Corridor(true);
    d.rig.scanner.range_correction = sim::CalibrateSimulatedRange(sim::LaserOptions{}, 7).correction;
    return d;
  }();
  return ds;
}

double RotationErrorRad(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}

struct PoseErrors {
  std::vector<Eigen::Isometry3d> found;
  double worst_t = 0, worst_r = 0, spread_t = 0;
};

// Odometry-sized start errors (5% of the 4 m driven, 2 deg of heading, a
// little pitch and roll) over many seeds, registered on the corridor.
PoseErrors RegisterFromSeededStarts(const Dataset& truth, int seeds) {
  PoseErrors e;
  const Eigen::Isometry3d true_pose = truth.stations[1].world_from_robot;
  for (int seed = 1; seed <= seeds; ++seed) {
    std::mt19937_64 rng(static_cast<uint64_t>(seed));
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    Dataset ds = truth;
    ds.stations[1].pose_source = PoseSource::kOdometry;
    const Eigen::Vector3d dt(0.2 * u(rng), 0.2 * u(rng), 0.02 * u(rng));
    const double yaw = 2.0 * kDeg * (u(rng) > 0 ? 1 : -1), pitch = 0.3 * kDeg * u(rng), roll = 0.3 * kDeg * u(rng);
    const Eigen::Isometry3d start = true_pose * MakePose(dt, yaw, pitch, roll);
    ds.stations[1].world_from_robot = start;
    EXPECT_TRUE(RegistrationWanted(ds, RegistrationOptions{}));
    const Cloud cloud = AssembleCloud(ds);
    const Normals normals = ComputeNormals(cloud, NormalOptions{}, 2);
    const std::vector<RegistrationResult> r = RegisterStations(cloud, normals, RegistrationOptions{});
    EXPECT_EQ(r.size(), 2u);
    if (r.size() != 2) return e;
    EXPECT_TRUE(r[0].success);
    EXPECT_TRUE(r[1].success) << "seed " << seed << ": " << r[1].message;
    const Eigen::Isometry3d got = r[1].correction * start;
    e.worst_t = std::max(e.worst_t, (got.translation() - true_pose.translation()).norm());
    e.worst_r = std::max(e.worst_r, RotationErrorRad(got, true_pose));
    if (!e.found.empty()) e.spread_t = std::max(e.spread_t, (got.translation() - e.found[0].translation()).norm());
    e.found.push_back(got);
    EXPECT_GT(r[1].overlap, 0.3);
    EXPECT_LT(r[1].rms_m, 0.02);
    // The covariance is a real one: positive definite, translation sigmas
    // small but not zero.
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(r[1].covariance);
    EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
    EXPECT_LT(std::sqrt(r[1].covariance(3, 3)), 0.01);
  }
  return e;
}

// A device without systematic range error (random noise, mixed pixels and
// dropouts only): the second station comes back within 1 cm and 0.1 deg.
TEST(Registration, RecoversSeededOdometryErrorsOnTheCorridor) {
  const PoseErrors e = RegisterFromSeededStarts(Corridor(false), 8);
  EXPECT_LT(e.worst_t, 0.01);
  EXPECT_LT(e.worst_r, 0.1 * kDeg);
  RecordProperty("worst_translation_mm", std::to_string(e.worst_t * 1000));
  RecordProperty("worst_rotation_deg", std::to_string(e.worst_r / kDeg));
}

// The default device's systematic range error (up to 15 mm, varying with
// range) bends each station's cloud differently: no rigid pose fits both, so
// the best alignment lies off the true pose by about the error's change
// over the 4 m between stations (docs/registration.md). Every start still
// ends at that same alignment, within the bound the error sets, give or take
// where the iterations stop: the starts' spread was 2.8 mm in the GCC
// release build and 5.3 mm in clang's sanitizer build.
TEST(Registration, ConvergesToOneAlignmentUnderSystematicRangeError) {
  const PoseErrors e = RegisterFromSeededStarts(Corridor(true), 6);
  RecordProperty("spread_translation_mm", std::to_string(e.spread_t * 1000));
  std::printf("spread of the alignments: %.2f mm, worst %.2f mm, %.3f deg\n", e.spread_t * 1000, e.worst_t * 1000, e.worst_r / kDeg);
  EXPECT_LT(e.spread_t, 0.008);
  EXPECT_LT(e.worst_t, 0.03);
  EXPECT_LT(e.worst_r, 0.35 * kDeg);
}

// Calibrated against a flat wall (recon/calib/range_calib.h), the default device's
// stations register within the floor of 1 cm and 0.1 deg again.
TEST(Registration, RecoversSeededOdometryErrorsWithTheRangeCalibratedDefaultDevice) {
  const PoseErrors e = RegisterFromSeededStarts(RangeCalibratedCorridor(), 8);
  EXPECT_LT(e.worst_t, 0.01);
  EXPECT_LT(e.worst_r, 0.1 * kDeg);
  RecordProperty("worst_translation_mm", std::to_string(e.worst_t * 1000));
  RecordProperty("worst_rotation_deg", std::to_string(e.worst_r / kDeg));
}

// Points and normals sampled on planar pieces (origin and two edge vectors).
struct PlanePoints {
  std::mt19937_64 rng;
  std::vector<Eigen::Vector3d> pts;
  std::vector<Eigen::Vector3f> nrm;
  explicit PlanePoints(uint64_t seed) : rng(seed) {}
  void Add(const Eigen::Vector3d& o, const Eigen::Vector3d& a, const Eigen::Vector3d& b, int n) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const Eigen::Vector3f normal = a.cross(b).normalized().cast<float>();
    for (int i = 0; i < n; ++i) pts.push_back(o + u(rng) * a + u(rng) * b), nrm.push_back(normal);
  }
};

// Noise-free points on three walls and a floor of a room, moved by a known
// transform: point-to-plane ICP returns its inverse to machine precision.
TEST(Registration, RecoversAKnownTransformExactlyOnNoiseFreePlanes) {
  PlanePoints pp(3);
  pp.Add({0, 0, 0}, {5, 0, 0}, {0, 4, 0}, 4000);        // floor
  pp.Add({0, 0, 0}, {5, 0, 0}, {0, 0, 2.5}, 4000);      // wall y = 0
  pp.Add({0, 0, 0}, {0, 4, 0}, {0, 0, 2.5}, 4000);      // wall x = 0
  pp.Add({0, 4, 0}, {5, 0, 0}, {0, 0, 2.5}, 4000);      // wall y = 4
  pp.Add({2, 1, 0}, {0.6, 0, 0}, {0, 0, 1.0}, 4000);    // a cabinet's front (y = 1)
  pp.Add({2, 1, 0}, {0, 0.5, 0}, {0, 0, 1.0}, 4000);    // and its side (x = 2)
  const std::vector<Eigen::Vector3d>& pts = pp.pts;
  const std::vector<Eigen::Vector3f>& nrm = pp.nrm;
  const Eigen::Isometry3d move = MakePose({0.15, -0.1, 0.03}, 3 * kDeg, 0.5 * kDeg, -0.4 * kDeg);
  std::vector<Eigen::Vector3d> moved;
  std::vector<Eigen::Vector3f> moved_n;
  for (size_t i = 0; i < pts.size(); ++i) {
    moved.push_back(move * pts[i]);
    moved_n.push_back(move.linear().cast<float>() * nrm[i]);
  }
  RegistrationOptions o;
  o.voxel_m = 0.03;
  const RegistrationResult r = RegisterPointToPlane(moved, moved_n, pts, nrm, o);
  ASSERT_TRUE(r.success) << r.message;
  const Eigen::Isometry3d err = r.correction * move;  // the identity if exact
  EXPECT_LT(err.translation().norm(), 1e-6);
  EXPECT_LT(Eigen::AngleAxisd(err.linear()).angle(), 1e-7);
  EXPECT_LT(r.rms_m, 1e-6);
  // The same alignment, where the start pose is trusted to 5 cm: refused as
  // a wrong match rather than reported as a pose.
  o.max_correction_m = 0.05;
  const RegistrationResult refused = RegisterPointToPlane(moved, moved_n, pts, nrm, o);
  EXPECT_FALSE(refused.success);
  EXPECT_NE(refused.message.find("wrong match"), std::string::npos) << refused.message;
}

// Stations that see different parts of the scene do not register, and say so.
TEST(Registration, ReportsFailureWhenTheOverlapIsTooSmall) {
  const Dataset& ds = Corridor(true);
  const Cloud cloud = AssembleCloud(ds);
  const Normals normals = ComputeNormals(cloud, NormalOptions{}, 2);
  std::vector<Eigen::Vector3d> sp, tp;
  std::vector<Eigen::Vector3f> sn, tn;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f n = normals.valid[i] ? normals.normal[i] : Eigen::Vector3f::Zero();
    const double x = cloud.points[i].x();
    if (cloud.grid_id[i] == 0 && x < 2.0) tp.push_back(cloud.points[i]), tn.push_back(n);
    if (cloud.grid_id[i] == 1 && x > 2.2) sp.push_back(cloud.points[i]), sn.push_back(n);
  }
  ASSERT_GT(sp.size(), 1000u);
  ASSERT_GT(tp.size(), 1000u);
  const RegistrationResult r = RegisterPointToPlane(sp, sn, tp, tn, RegistrationOptions{});
  EXPECT_FALSE(r.success);
  EXPECT_TRUE(r.message.find("overlap") != std::string::npos) << r.message;
}

// A corridor with nothing across it (no end walls, doors or jambs) leaves
// the position along it free: reported as unconstrained, not as a pose.
TEST(Registration, ReportsAnUnconstrainedDirection) {
  PlanePoints pp(5);
  pp.Add({0, -1, 0}, {10, 0, 0}, {0, 2, 0}, 5000);
  pp.Add({0, -1, 0}, {10, 0, 0}, {0, 0, 2.5}, 5000);
  pp.Add({0, 1, 0}, {10, 0, 0}, {0, 0, 2.5}, 5000);
  const std::vector<Eigen::Vector3d>& pts = pp.pts;
  const std::vector<Eigen::Vector3f>& nrm = pp.nrm;
  std::vector<Eigen::Vector3d> moved;
  for (const auto& p : pts) moved.push_back(p + Eigen::Vector3d(0.1, 0.02, 0));
  const RegistrationResult r = RegisterPointToPlane(moved, nrm, pts, nrm, RegistrationOptions{});
  EXPECT_FALSE(r.success);
  EXPECT_TRUE(r.message.find("constrain") != std::string::npos || r.message.find("singular") != std::string::npos)
      << r.message;
}

TEST(Registration, OptionsRejectNonsense) {
  RegistrationOptions o;
  o.mode = "sometimes";
  EXPECT_THROW(o.Check(), OptionError);
  o = {};
  o.max_distance_end_m = 1.0;
  o.max_distance_start_m = 0.5;
  EXPECT_THROW(o.Check(), OptionError);
  o = {};
  o.voxel_m = std::nan("");
  EXPECT_THROW(o.Check(), OptionError);
}

}  // namespace
}  // namespace envrecon
