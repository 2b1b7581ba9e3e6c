// Tsai calibration against R. Willson's reference data (tests/data/tsai:
// his control points, his calibrated models and his logs, read at run time)
// and against cameras of our own making.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <numbers>
#include <random>
#include <sstream>

#include "recon/base/error.h"
#include "recon/calib/tsai.h"
#include "tests/support/test_support.h"

namespace envrecon {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

std::string Data(const std::string& name) { return test::ReadFile(std::string(ENVRECON_TEST_DATA) + "/tsai/" + name); }

std::vector<ControlPoint> Points(const std::string& name) { return ParseControlPoints(Data(name), name); }

// A model file (cc_cpcc.dat): Ncx Nfx dx dy dpx dpy Cx Cy sx f kappa1 Tx Ty Tz Rx Ry Rz p1 p2.
TsaiCamera Model(const std::string& name) {
  std::istringstream in(Data(name));
  double v[19];
  for (double& x : v) {
    in >> x;
    if (!in) throw std::runtime_error(name + ": expected 19 numbers");
  }
  TsaiCamera c;
  c.sensor = {v[0], v[1], v[2], v[3]};
  c.cx = v[6], c.cy = v[7], c.sx = v[8], c.f = v[9], c.kappa1 = v[10];
  c.T = {v[11], v[12], v[13]};
  c.R = TsaiCamera::FromEuler({v[14], v[15], v[16]});
  return c;
}

// The numbers of the "full optimization" section of a Willson log
// (ccal.log): name = value pairs, and the three error blocks' mean, stddev, max.
struct LogResult {
  std::map<std::string, double> v;
  ErrorStats distorted, undistorted, object;
};
LogResult FullOptimization(const std::string& log_name) {
  const std::string log = Data(log_name);
  const size_t at = log.find("calibration (full optimization)");
  if (at == std::string::npos) throw std::runtime_error(log_name + ": no full optimization section");
  const std::string sec = log.substr(at, log.find("------", at) - at);
  // "name = value" tokens (commas are separators); mean, stddev and max come
  // in three blocks: distorted, undistorted, object space.
  std::string text = sec;
  std::replace(text.begin(), text.end(), ',', ' ');
  std::istringstream in(text);
  std::vector<std::string> w;
  for (std::string t; in >> t;) w.push_back(t);
  LogResult r;
  std::vector<ErrorStats> blocks;
  for (size_t i = 0; i + 2 < w.size(); ++i) {
    if (w[i + 1] != "=") continue;
    char* end = nullptr;
    const double value = std::strtod(w[i + 2].c_str(), &end);
    if (end == w[i + 2].c_str()) continue;
    if (w[i] == "mean") blocks.push_back({value, 0, 0, 0});
    else if (w[i] == "stddev" && !blocks.empty()) blocks.back().stddev = value;
    else if (w[i] == "max" && !blocks.empty()) blocks.back().max = value;
    else if (!r.v.count(w[i])) r.v[w[i]] = value;
  }
  if (blocks.size() != 3) throw std::runtime_error(log_name + ": expected 3 error blocks");
  r.distorted = blocks[0], r.undistorted = blocks[1], r.object = blocks[2];
  return r;
}

void ExpectStats(const ErrorStats& ours, const ErrorStats& log, double tol, const char* what) {
  EXPECT_NEAR(ours.mean, log.mean, tol) << what;
  EXPECT_NEAR(ours.stddev, log.stddev, tol) << what;
  EXPECT_NEAR(ours.max, log.max, tol) << what;
}

TEST(Tsai, ProjectionAndDistortionRoundTrip) {
  TsaiCamera c;
  c.f = 8, c.kappa1 = -2e-3, c.cx = 320, c.cy = 240, c.sx = 1.01;
  c.sensor = {640, 640, 0.0074, 0.0074};
  c.R = TsaiCamera::FromEuler({0.1, -0.2, 0.3});
  c.T = {10, -20, 900};
  EXPECT_NEAR((TsaiCamera::FromEuler(c.EulerRad()) - c.R).norm(), 0, 1e-12);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-200, 200);
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector3d w(u(rng), u(rng), u(rng) * 0.5);
    Eigen::Vector2d fr;
    ASSERT_TRUE(c.Project(w, fr));
    // Back: frame -> distorted sensor -> undistorted (Tsai's eq. 3) must be f x / z.
    const double xd = c.sensor.dpx() * (fr.x() - c.cx) / c.sx, yd = c.sensor.dpy() * (fr.y() - c.cy);
    const double k1 = 1 + c.kappa1 * (xd * xd + yd * yd);
    const Eigen::Vector3d xc = c.R * w + c.T;
    EXPECT_NEAR(xd * k1, c.f * xc.x() / xc.z(), 1e-12);
    EXPECT_NEAR(yd * k1, c.f * xc.y() / xc.z(), 1e-12);
  }
  // The calibration matrix maps a world point to its undistorted pixel.
  c.kappa1 = 0;
  Eigen::Vector2d fr;
  ASSERT_TRUE(c.Project({30, 40, 50}, fr));
  const Eigen::Vector3d h = c.Matrix() * Eigen::Vector4d(30, 40, 50, 1);
  EXPECT_NEAR(h.x() / h.z(), fr.x(), 1e-9);
  EXPECT_NEAR(h.y() / h.z(), fr.y(), 1e-9);
}

// Our camera model and error measures are Willson's: his published models
// on his points give the error statistics of his logs.
TEST(Tsai, WillsonsModelsReproduceTheErrorStatisticsOfHisLogs) {
  for (const auto& [model, points, log] : {std::tuple{"cc_cpcc.dat", "cc_cd.dat", "ccal.log"},
                                            std::tuple{"ncc_cpcc.dat", "ncc_cd.dat", "nccal.log"}}) {
    const TsaiErrors e = CalibrationErrors(Model(model), Points(points));
    const LogResult l = FullOptimization(log);
    ExpectStats(e.distorted_px, l.distorted, 2e-6, model);
    ExpectStats(e.undistorted_px, l.undistorted, 2e-6, model);
    ExpectStats(e.object_mm, l.object, 2e-6, model);
  }
}

// The floors: f within 0.5%, Cx and Cy within 0.5 px, kappa1 within
// 2%, R within 0.05 deg, T within 0.5%, mean distorted error within 10%.
void ExpectNearWillson(const TsaiResult& r, const LogResult& l, bool check_f_and_tz) {
  const TsaiCamera& c = r.camera;
  if (check_f_and_tz) {
    EXPECT_NEAR(c.f, l.v.at("f"), 0.005 * l.v.at("f"));
  }
  EXPECT_NEAR(c.cx, l.v.at("Cx"), 0.5);
  EXPECT_NEAR(c.cy, l.v.at("Cy"), 0.5);
  EXPECT_NEAR(c.kappa1, l.v.at("kappa1"), 0.02 * std::abs(l.v.at("kappa1")));
  const Eigen::Vector3d e = c.EulerRad() / kDeg;
  EXPECT_NEAR(e.x(), l.v.at("Rx"), 0.05);
  EXPECT_NEAR(e.y(), l.v.at("Ry"), 0.05);
  EXPECT_NEAR(e.z(), l.v.at("Rz"), 0.05);
  EXPECT_NEAR(c.T.x(), l.v.at("Tx"), 0.005 * std::abs(l.v.at("Tx")));
  EXPECT_NEAR(c.T.y(), l.v.at("Ty"), 0.005 * std::abs(l.v.at("Ty")));
  if (check_f_and_tz) {
    EXPECT_NEAR(c.T.z(), l.v.at("Tz"), 0.005 * std::abs(l.v.at("Tz")));
  }
  EXPECT_NEAR(r.errors.distorted_px.mean, l.distorted.mean, 0.1 * l.distorted.mean);
}

TEST(Tsai, NonCoplanarCalibrationOfWillsonsDataMeetsTheFloors) {
  const std::vector<ControlPoint> pts = Points("ncc_cd.dat");
  const TsaiResult r = CalibrateTsai(pts, TsaiSensor{}, {258, 204});  // Willson's starting Cx, Cy
  ASSERT_TRUE(r.converged) << r.message;
  EXPECT_FALSE(r.coplanar);
  const LogResult l = FullOptimization("nccal.log");
  ExpectNearWillson(r, l, true);
  EXPECT_NEAR(r.camera.sx, l.v.at("sx"), 1e-4);
}

// Coplanar: f and Tz trade off along a flat valley (Tz / f fixed). Our
// optimum lies lower in it than Willson's published one (his MINPACK run
// stopped early): f is 1% from his, beyond the 0.5% floor, while Tz / f,
// every other parameter and the error statistics match.
TEST(Tsai, CoplanarCalibrationOfWillsonsDataReachesALowerErrorInTheSameValley) {
  const std::vector<ControlPoint> pts = Points("cc_cd.dat");
  const TsaiResult r = CalibrateTsai(pts, TsaiSensor{}, {258, 204});
  ASSERT_TRUE(r.converged) << r.message;
  EXPECT_TRUE(r.coplanar);
  EXPECT_EQ(r.camera.sx, 1.0);
  const LogResult l = FullOptimization("ccal.log");
  ExpectNearWillson(r, l, false);
  EXPECT_NEAR(r.camera.T.z() / r.camera.f, l.v.at("Tz") / l.v.at("f"), 1e-3 * l.v.at("Tz") / l.v.at("f"));
  const TsaiErrors published = CalibrationErrors(Model("cc_cpcc.dat"), pts);
  EXPECT_LT(r.errors.undistorted_px.sse, published.undistorted_px.sse);
  EXPECT_NEAR(r.camera.f, l.v.at("f"), 0.015 * l.v.at("f"));  // 1% here
}

// Willson's own stages (MINPACK lmdif, his tolerances) give his published
// numbers back, coplanar f and Tz included: the floors hold for every
// parameter, and the error statistics are his.
TEST(Tsai, WillsonsStagesReproduceHisPublishedCalibrations) {
  for (const auto& [points, log] : {std::pair{"cc_cd.dat", "ccal.log"}, std::pair{"ncc_cd.dat", "nccal.log"}}) {
    SCOPED_TRACE(points);
    const std::vector<ControlPoint> pts = Points(points);
    const TsaiResult r = CalibrateTsaiWillson(pts, TsaiSensor{}, {258, 204});
    ASSERT_TRUE(r.converged) << r.message;
    const LogResult l = FullOptimization(log);
    ExpectNearWillson(r, l, true);
    EXPECT_NEAR(r.camera.sx, l.v.at("sx"), 1e-4);
    // Beyond the floors: his f to 1e-5 (measured: 2.4e-7 coplanar, 1.4e-8 not).
    EXPECT_NEAR(r.camera.f, l.v.at("f"), 1e-5 * l.v.at("f"));
    EXPECT_NEAR(r.errors.undistorted_px.mean, l.undistorted.mean, 0.02 * l.undistorted.mean);
    EXPECT_NEAR(r.errors.object_mm.mean, l.object.mean, 0.02 * l.object.mean);
    std::printf("%s: f %.6f (published %.6f), Tz %.6f (%.6f), Cx %.4f Cy %.4f, kappa1 %.6e, mean distorted %.6f px (%.6f)\n",
                points, r.camera.f, l.v.at("f"), r.camera.T.z(), l.v.at("Tz"), r.camera.cx, r.camera.cy, r.camera.kappa1,
                r.errors.distorted_px.mean, l.distorted.mean);
  }
}

// Cameras of our own making, with image noise: the truth comes back.
TEST(Tsai, SimulatedTargetsGiveBackTheCamera) {
  TsaiCamera truth;
  truth.sensor = {640, 640, 0.0056, 0.0056};
  truth.f = 6.0, truth.kappa1 = -3e-3, truth.cx = 322.5, truth.cy = 236.0, truth.sx = 1.0;
  truth.R = TsaiCamera::FromEuler({25 * kDeg, -10 * kDeg, 5 * kDeg});
  truth.T = {-60, -40, 600};
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 0.05);  // px
  for (bool coplanar : {true, false}) {
    std::vector<ControlPoint> pts;
    for (int layer = 0; layer < (coplanar ? 1 : 3); ++layer)
      for (int i = 0; i < 12; ++i)
        for (int j = 0; j < 12; ++j) {
          ControlPoint p;
          p.world = {i * 15.0, j * 15.0, layer * 40.0};
          ASSERT_TRUE(truth.Project(p.world, p.frame));
          p.frame += Eigen::Vector2d(noise(rng), noise(rng));
          pts.push_back(p);
        }
    const TsaiResult r = CalibrateTsai(pts, truth.sensor, {320, 240});
    ASSERT_TRUE(r.converged) << r.message;
    // Reprojection error: about the image noise (0.05 px per axis: 0.063 px mean distance).
    EXPECT_LT(r.errors.distorted_px.mean, 0.08) << coplanar;
    if (coplanar) {
      // One view of a plane pins the principal point and f only loosely (the
      // multi-view planar calibration is for that); Tsai's own caveat.
      EXPECT_NEAR(r.camera.f, truth.f, 0.03 * truth.f);
      EXPECT_NEAR(r.camera.cx, truth.cx, 10.0);
      EXPECT_NEAR(r.camera.cy, truth.cy, 10.0);
      continue;
    }
    // The floors for simulated calibration: f within 0.3%, the principal point within 1 px.
    EXPECT_NEAR(r.camera.f, truth.f, 0.003 * truth.f);
    EXPECT_NEAR(r.camera.cx, truth.cx, 1.0);
    EXPECT_NEAR(r.camera.cy, truth.cy, 1.0);
    EXPECT_NEAR(r.camera.kappa1, truth.kappa1, 0.03 * std::abs(truth.kappa1));
    EXPECT_LT((r.camera.R - truth.R).norm(), 0.1 * kDeg);
    EXPECT_LT((r.camera.T - truth.T).norm(), 0.003 * truth.T.norm());
  }
}

TEST(Tsai, BadControlPointsAreRejectedWithTheirPlace) {
  test::ExpectInputError([] { ParseControlPoints("1 2 0 3 4\n1 2 0 x 4\n", "pts.dat"); }, "pts.dat:2");
  test::ExpectInputError([] { ParseControlPoints("1 2 0 3\n", "pts.dat"); }, "pts.dat:1");
  test::ExpectInputError([] { ParseControlPoints("# nothing\n", "pts.dat"); }, "pts.dat");
  std::vector<ControlPoint> few(5);
  EXPECT_THROW(CalibrateTsai(few, TsaiSensor{}, {0, 0}), OptionError);
  std::vector<ControlPoint> same(20);  // all at one place: no camera
  for (auto& p : same) p.world = {1, 2, 0}, p.frame = {10, 10};
  EXPECT_THROW(CalibrateTsai(same, TsaiSensor{}, {0, 0}), OptionError);
}

}  // namespace
}  // namespace envrecon
