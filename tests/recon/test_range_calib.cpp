#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <random>

#include "recon/data/cloud.h"
#include "recon/data/dataset.h"
#include "recon/base/error.h"
#include "recon/calib/range_calib.h"
#include "sim/scene_io.h"
#include "sim/simulate.h"
#include "sim/target.h"
#include "tests/support/test_support.h"

namespace envrecon {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// A bias that varies with range: what the fit must recover.
double TrueBias(double r) { return 0.004 + 0.01 * std::sin(r / 1.3); }

// Views of a wall at known distances, beams every 0.5 deg, the scanner
// turned by a known yaw, ranges with the bias and 5 mm of seeded noise;
// returns beyond max_valid are dropped as a device drops them.
std::vector<RangeTargetView> Views(uint64_t seed, double max_valid = 1e300, std::vector<double>* yaws = nullptr) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.005);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<RangeTargetView> views;
  for (double d = 0.5; d <= 8.0 + 1e-9; d *= 1.12) {  // overlapping: a view spans d to 1.155 d
    RangeTargetView v;
    v.distance_m = d;
    const double yaw = 2 * kDeg * u(rng);
    if (yaws) yaws->push_back(yaw);
    for (int line = 0; line < 10; ++line)
      for (int j = -180; j <= 180; ++j) {
        const double a = 0.5 * j * kDeg;
        const double c = std::cos(a - yaw);
        if (c < 0.3) continue;  // far beside the wall: nothing within the window anyway
        const double truth = d / c;
        const double r = truth + TrueBias(truth) + noise(rng);
        if (r > max_valid) continue;
        v.angle_rad.push_back(a);
        v.range_m.push_back(r);
      }
    views.push_back(std::move(v));
  }
  return views;
}

TEST(RangeCalibration, RecoversARangeDependentBiasAndEachViewsYaw) {
  std::vector<double> yaws;
  const RangeCalibration rc = FitRangeCorrection(Views(5, 1e300, &yaws));
  ASSERT_EQ(rc.view_yaw_rad.size(), yaws.size());
  for (size_t v = 0; v < yaws.size(); ++v) EXPECT_NEAR(rc.view_yaw_rad[v], yaws[v], 0.2 * kDeg) << v;  // 5 mm noise over 0.3 m at 0.5 m: 0.05 deg, 1 sigma
  double worst = 0, ss = 0;
  int n = 0;
  for (double r = 0.55; r <= 9.0; r += 0.01) {
    const double e = rc.correction.Bias(r) - TrueBias(r);
    worst = std::max(worst, std::abs(e)), ss += e * e, ++n;
  }
  EXPECT_LT(std::sqrt(ss / n), 0.0008);
  EXPECT_LT(worst, 0.0025);
  EXPECT_NEAR(rc.rms_m, 0.005, 0.0005);  // what is left is the noise
  EXPECT_LT(rc.rejected, rc.samples / 500);
  // Corrected, a measured range is the true one within the fit's error.
  EXPECT_NEAR(rc.correction.Correct(3.0 + TrueBias(3.0)), 3.0, 0.0025);
}

// Near the largest valid range only the returns with negative noise are
// reported: left in, they pull the fit down there; the truncation margin
// keeps the fit true.
TEST(RangeCalibration, LeavesOutTheReturnsTruncatedAtTheLargestValidRange) {
  const double max_valid = 8.182;
  const std::vector<RangeTargetView> views = Views(6, max_valid);
  RangeCalibOptions o;
  const double naive = FitRangeCorrection(views, o).correction.Bias(8.15) - TrueBias(8.15);
  o.max_valid_range_m = max_valid;
  const RangeCalibration rc = FitRangeCorrection(views, o);
  const double kept = rc.correction.Bias(8.15) - TrueBias(8.15);
  EXPECT_LT(naive, -0.001);
  EXPECT_LT(std::abs(kept), 0.5 * std::abs(naive));
  EXPECT_LT(std::abs(kept), 0.001);
  EXPECT_LT(rc.covered_max_m, max_valid - 0.01);
}

TEST(RangeCalibration, RefusesTooFewViewsBadRangesAndEmptyViews) {
  std::vector<RangeTargetView> views = Views(7);
  auto message = [](const std::vector<RangeTargetView>& v) {
    try {
      FitRangeCorrection(v);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message({views[0]}).find("two distances"), std::string::npos);
  std::vector<RangeTargetView> bad = views;
  bad[3].range_m[17] = std::nan("");
  EXPECT_NE(message(bad).find("view 3 (0.70"), std::string::npos) << message(bad);
  EXPECT_NE(message(bad).find("beam 17"), std::string::npos);
  bad = views;
  bad[2].angle_rad.resize(5), bad[2].range_m.resize(5);
  EXPECT_NE(message(bad).find("view 2"), std::string::npos) << message(bad);
  bad = views;
  bad[1].distance_m = -1;
  EXPECT_NE(message(bad).find("distance must be positive"), std::string::npos);
  RangeCalibOptions o;
  o.max_valid_range_m = 0.4;  // every beam beyond it
  EXPECT_THROW(FitRangeCorrection(views, o), InputError);
  // Distances that do not belong to their scans: a bias of metres is no correction.
  bad = views;
  bad[0].distance_m = 3.0;
  EXPECT_NE(message(bad).find("do the views' distances match"), std::string::npos) << message(bad);
}

TEST(RangeCorrection, InterpolatesBetweenKnotsAndHoldsBeyondThem) {
  RangeCorrection c;
  c.range_m = {1, 2, 4};
  c.bias_m = {0.01, -0.01, 0.03};
  EXPECT_DOUBLE_EQ(c.Bias(0.2), 0.01);
  EXPECT_DOUBLE_EQ(c.Bias(1.5), 0.0);
  EXPECT_DOUBLE_EQ(c.Bias(3.0), 0.01);
  EXPECT_DOUBLE_EQ(c.Bias(9.0), 0.03);
  EXPECT_DOUBLE_EQ(c.Correct(3.0), 2.99);
  EXPECT_NO_THROW(c.Check());
  RangeCorrection bad = c;
  bad.range_m = {1, 1, 4};
  EXPECT_THROW(bad.Check(), OptionError);
  bad = c;
  bad.bias_m[1] = 0.7;
  EXPECT_THROW(bad.Check(), OptionError);
  bad = c;
  bad.bias_m.pop_back();
  EXPECT_THROW(bad.Check(), OptionError);
  EXPECT_DOUBLE_EQ(RangeCorrection{}.Correct(5.0), 5.0);
}

// The simulated procedure on the default device: the fitted curve is the
// device's systematic error (sim/laser.h) within a millimetre or two.
TEST(RangeCalibration, TheSimulatedWallCalibrationFindsTheDevicesSystematicError) {
  sim::LaserOptions laser;
  for (uint64_t seed : {1u, 2u, 3u}) {
    const RangeCalibration rc = sim::CalibrateSimulatedRange(laser, seed);
    const double phase = sim::SystematicPhase(seed);
    double worst = 0, ss = 0;
    int n = 0;
    for (double r = rc.covered_min_m; r <= rc.covered_max_m; r += 0.01) {
      const double e = rc.correction.Bias(r) - sim::SystematicError(laser, r, phase);
      worst = std::max(worst, std::abs(e)), ss += e * e, ++n;
    }
    EXPECT_LT(std::sqrt(ss / n), 0.0012) << seed;
    EXPECT_LT(worst, 0.004) << seed;
    EXPECT_GT(rc.covered_max_m, 8.0);
    EXPECT_LT(rc.covered_min_m, 0.55);
  }
}

// The rig's calibration travels with the dataset and moves each point along
// its ray by the bias at its range.
TEST(RangeCalibration, TheDatasetCarriesItAndAssemblyAppliesIt) {
  sim::SimOptions o;
  o.tilt.steps = 4;
  o.camera.enabled = false;
  const sim::Scene scene = sim::ParseScene(std::string(sim::EmbeddedCartifCorridor()), "cartif_corridor.yaml", ".");
  Dataset ds = sim::Simulate(scene, o, 3).dataset;
  const Cloud plain = AssembleCloud(ds);
  ds.rig.scanner.range_correction.range_m = {0.0, 10.0};
  ds.rig.scanner.range_correction.bias_m = {0.0, 0.1};  // 1 cm a metre
  test::TempDir tmp;
  WriteDataset(ds, tmp.path());
  const Dataset back = ReadDataset(tmp.path());
  EXPECT_EQ(back.rig.scanner.range_correction.range_m, ds.rig.scanner.range_correction.range_m);
  EXPECT_EQ(back.rig.scanner.range_correction.bias_m, ds.rig.scanner.range_correction.bias_m);
  // A manifest whose correction is not one is refused, naming it.
  {
    test::TempDir bad;
    Dataset wrong = ds;
    WriteDataset(wrong, bad.path());
    std::string m = test::ReadFile(bad / "manifest.json");
    const size_t at = m.find("\"bias_m\"");
    ASSERT_NE(at, std::string::npos);
    const size_t open = m.find('[', at), close = m.find(']', at);
    m = m.substr(0, open) + "[0.0, 0.7]" + m.substr(close + 1);
    test::WriteFile(bad / "manifest.json", m);
    try {
      ReadDataset(bad.path());
      ADD_FAILURE() << "a bias of 0.7 m was accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("range_correction"), std::string::npos) << e.what();
    }
  }
  const Cloud corrected = AssembleCloud(back);
  ASSERT_EQ(corrected.size(), plain.size());
  ASSERT_GT(plain.size(), 100u);
  for (size_t i = 0; i < plain.size(); i += 37) {
    const double r = (plain.points[i] - plain.Viewpoint(i)).norm();
    EXPECT_NEAR((corrected.points[i] - corrected.Viewpoint(i)).norm(), r * 0.99, 1e-9);
  }
}

}  // namespace
}  // namespace envrecon
