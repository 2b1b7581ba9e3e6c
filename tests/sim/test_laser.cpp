#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "sim/simulate.h"
#include "tests/support/test_support.h"

namespace envrecon::sim {
namespace {

using test::OneStation;
using test::SceneFromYaml;
using test::SceneHeader;
using test::WallAt;

constexpr double kDeg = std::numbers::pi / 180.0;

// Options with every error source off: the analytic answer, exactly quantised.
SimOptions Clean() {
  SimOptions o;
  o.laser.noise_sigma_m = 0;
  o.laser.systematic_amplitude_m = 0;
  o.laser.sub_rays = 1;
  o.laser.field_a_m = o.laser.field_b_m = 0;
  o.tilt.steps = 60;
  o.tilt.step_rad = 1.5 * kDeg;
  o.threads = 2;
  o.camera.enabled = false;  // the laser only: no photographs
  return o;
}

// World point of a return, using the true tilt at the beam's time
// (linear within the line, as the kinematic platform moves).
Eigen::Vector3d PointOf(const Dataset& ds, size_t s, size_t k, int j, bool per_beam_tilt = true) {
  const ScanLine& line = ds.stations[s].lines[k];
  const TruthLine& t = ds.truth->stations[s].lines[k];
  const ScannerInfo& sc = ds.rig.scanner;
  const double frac = sc.BeamTimeOffset(j) / sc.BeamTimeOffset(sc.Beams() - 1);
  const double tilt = per_beam_tilt ? t.tilt_true_start_rad + frac * (t.tilt_true_end_rad - t.tilt_true_start_rad)
                                    : t.tilt_true_start_rad;
  const DecodedRange r = DecodeRange(line.raw[j], sc.units);
  const Eigen::Isometry3d w = ds.stations[s].world_from_robot * RobotFromScanner(ds.rig.tilt, tilt);
  return w * (r.range_m * BeamDirectionInScanner(sc.BeamAngle(j)));
}

template <typename F>
void ForEachReturn(const Dataset& ds, F f) {
  for (size_t s = 0; s < ds.stations.size(); ++s)
    for (size_t k = 0; k < ds.stations[s].lines.size(); ++k)
      for (int j = 0; j < ds.rig.scanner.Beams(); ++j)
        if (DecodeRange(ds.stations[s].lines[k].raw[j], ds.rig.scanner.units).valid) f(s, k, j);
}

TEST(Laser, NoiseFreeReturnsLieOnTheWallWithinQuantisation) {
  const Scene scene = SceneFromYaml(SceneHeader() + WallAt(3.0) + OneStation());
  const SimResult r = Simulate(scene, Clean(), 1);
  long n = 0;
  ForEachReturn(r.dataset, [&](size_t s, size_t k, int j) {
    const Eigen::Vector3d p = PointOf(r.dataset, s, k, j);
    const double cos_inc = std::abs((p - Eigen::Vector3d(0, 0, 0.56)).normalized().x());
    // Half a millimetre of range rounding moves the point along the beam.
    EXPECT_NEAR(p.x(), 3.0, 0.0005 * cos_inc + 1e-5);
    EXPECT_EQ(r.dataset.truth->stations[s].lines[k].surface[j], 0);
    ++n;
  });
  EXPECT_GT(n, 5000);
}

TEST(Laser, RangeNoiseHasTheConfiguredMeanAndSigma) {
  const Scene scene = SceneFromYaml(SceneHeader() + WallAt(3.0) + OneStation());
  SimOptions o = Clean();
  o.laser.noise_sigma_m = 0.005;
  for (uint64_t seed : {1u, 2u, 3u}) {
    const SimResult r = Simulate(scene, o, seed);
    double sum = 0, sum_sq = 0;
    long n = 0;
    ForEachReturn(r.dataset, [&](size_t s, size_t k, int j) {
      const double e = DecodeRange(r.dataset.stations[s].lines[k].raw[j], RangeUnits::kMillimetre).range_m -
                       r.dataset.truth->stations[s].lines[k].range_m[j];
      sum += e;
      sum_sq += e * e;
      ++n;
    });
    const double mean = sum / n, sigma = std::sqrt(sum_sq / n - mean * mean);
    const double expected_sigma = std::sqrt(0.005 * 0.005 + 1e-6 / 12);  // noise and 1 mm rounding
    EXPECT_NEAR(mean, 0.0, 4 * expected_sigma / std::sqrt(double(n))) << seed;
    EXPECT_NEAR(sigma, expected_sigma, 0.03 * expected_sigma) << seed;
  }
}

TEST(Laser, SystematicErrorFollowsItsModelAndBound) {
  const Scene scene = SceneFromYaml(SceneHeader() + WallAt(3.0) + OneStation());
  SimOptions o = Clean();
  o.laser.systematic_amplitude_m = 0.015;
  o.laser.systematic_period_m = 2.0;  // short, so a 3-8 m span sweeps most of it
  const SimResult r = Simulate(scene, o, 4);
  double max_abs = 0;
  ForEachReturn(r.dataset, [&](size_t s, size_t k, int j) {
    const double e = DecodeRange(r.dataset.stations[s].lines[k].raw[j], RangeUnits::kMillimetre).range_m -
                     r.dataset.truth->stations[s].lines[k].range_m[j];
    max_abs = std::max(max_abs, std::abs(e));
  });
  EXPECT_LE(max_abs, 0.015 + 0.0005 + 1e-9);
  EXPECT_GT(max_abs, 0.010);  // a 3-8 m range span covers most of the 2 m period
}

TEST(Laser, MixedPixelsAppearAtDepthEdgesAndNowhereOnAFlatWall) {
  SimOptions o = Clean();
  o.laser.sub_rays = 16;
  o.laser.divergence_rad = 0.02;
  const Scene flat = SceneFromYaml(SceneHeader() + WallAt(4.0) + OneStation());
  const SimResult rf = Simulate(flat, o, 1);
  long flat_mixed = 0;
  ForEachReturn(rf.dataset, [&](size_t s, size_t k, int j) {
    flat_mixed += rf.dataset.truth->stations[s].lines[k].mixed[j];
    EXPECT_NEAR(PointOf(rf.dataset, s, k, j).x(), 4.0, 0.003);
  });
  EXPECT_EQ(flat_mixed, 0);

  // A board at x = 2 in front of the wall at x = 4: its edges are depth edges.
  const Scene edge = SceneFromYaml(SceneHeader() + WallAt(4.0) +
                                   "  - {type: box, name: board, material: m, center: [2, 0, 0.56], size: [0.02, 1, 1]}\n" +
                                   OneStation());
  const SimResult re = Simulate(edge, o, 1);
  long between = 0, between_flagged = 0;
  ForEachReturn(re.dataset, [&](size_t s, size_t k, int j) {
    const double x = PointOf(re.dataset, s, k, j).x();
    if (x > 2.03 && x < 3.97) {
      ++between;
      between_flagged += re.dataset.truth->stations[s].lines[k].mixed[j];
    }
  });
  EXPECT_GT(between, 20);
  EXPECT_EQ(between_flagged, between);  // every point between the surfaces is a flagged mixed pixel
}

TEST(Laser, DropoutsFromLowReflectivityGrazingAndMaxRange) {
  SimOptions o = Clean();
  o.laser.units = RangeUnits::kCentimetre;
  o.tilt.steps = 1;
  o.tilt.start_rad = 0;
  o.mount.scanner_offset_m = Eigen::Vector3d::Zero();
  // Low remission far away: below the 10%-at-30 m detection limit.
  auto count_valid = [](const SimResult& r) {
    long n = 0;
    ForEachReturn(r.dataset, [&](size_t, size_t, int) { ++n; });
    return n;
  };
  const SimResult dark = Simulate(SceneFromYaml(SceneHeader(0.02) + WallAt(20.0, "w", 200) + OneStation()), o, 1);
  EXPECT_EQ(count_valid(dark), 0);
  EXPECT_EQ(dark.stats.weak, dark.stats.beams - dark.stats.no_hit);
  EXPECT_EQ(dark.dataset.stations[0].lines[0].raw[180], kCodeLowSignal);
  const SimResult bright = Simulate(SceneFromYaml(SceneHeader(0.5) + WallAt(20.0, "w", 200) + OneStation()), o, 1);
  EXPECT_GT(count_valid(bright), 100);

  // Grazing: with detection made easy, beams beyond 86 deg incidence return nothing.
  SimOptions g = o;
  g.laser.range_at_10pct_m = 1e4;
  g.laser.resolution_rad = 1 * kDeg;
  g.laser.max_incidence_rad = 86 * kDeg;
  const SimResult grazing = Simulate(SceneFromYaml(SceneHeader(1.0) + WallAt(3.0, "w", 2000) + OneStation()), g, 1);
  const ScannerInfo& sc = grazing.dataset.rig.scanner;
  for (int j = 0; j < sc.Beams(); ++j) {
    const double inc = std::abs(sc.BeamAngle(j)) / kDeg;
    const bool valid = DecodeRange(grazing.dataset.stations[0].lines[0].raw[j], sc.units).valid;
    if (inc < 85.5) {
      EXPECT_TRUE(valid) << inc;
    }
    if (inc > 86.5 && inc < 89.5) {
      EXPECT_FALSE(valid) << inc;
    }
  }
  EXPECT_GT(grazing.stats.grazing, 0);

  // mm mode: 8.191 m is the end of the scale.
  SimOptions mm = o;
  mm.laser.units = RangeUnits::kMillimetre;
  const SimResult far = Simulate(SceneFromYaml(SceneHeader() + WallAt(9.0) + OneStation()), mm, 1);
  EXPECT_EQ(far.dataset.stations[0].lines[0].raw[180], kCodeOverRange);
  EXPECT_EQ(count_valid(far), 0);
  const SimResult near = Simulate(SceneFromYaml(SceneHeader() + WallAt(8.0) + OneStation()), mm, 1);
  EXPECT_EQ(near.dataset.stations[0].lines[0].raw[180], 8000);
}

TEST(Laser, FlagBitsMarkTheFieldsAndUnitsQuantise) {
  SimOptions o = Clean();
  o.laser.field_a_m = 2.0;
  o.laser.field_b_m = 3.0;
  const SimResult r = Simulate(SceneFromYaml(SceneHeader() + WallAt(1.5) + OneStation()), o, 1);
  long a = 0, b_only = 0, none = 0;
  ForEachReturn(r.dataset, [&](size_t s, size_t k, int j) {
    const DecodedRange d = DecodeRange(r.dataset.stations[s].lines[k].raw[j], RangeUnits::kMillimetre);
    EXPECT_EQ(d.field_a, d.range_m < 2.0) << d.range_m;
    EXPECT_EQ(d.field_b, d.range_m < 3.0) << d.range_m;
    a += d.field_a;
    b_only += d.field_b && !d.field_a;
    none += !d.field_b;
  });
  EXPECT_GT(a, 0);
  EXPECT_GT(b_only, 0);
  EXPECT_GT(none, 0);

  SimOptions cm = Clean();
  cm.laser.units = RangeUnits::kCentimetre;
  const SimResult rc = Simulate(SceneFromYaml(SceneHeader() + WallAt(3.0) + OneStation()), cm, 1);
  ForEachReturn(rc.dataset, [&](size_t s, size_t k, int j) {
    const double m = DecodeRange(rc.dataset.stations[s].lines[k].raw[j], RangeUnits::kCentimetre).range_m;
    EXPECT_NEAR(m, rc.dataset.truth->stations[s].lines[k].range_m[j], 0.005 + 1e-6);
  });
}

TEST(Tilt, StopAndGoLinesStandStillOnRevolutionBoundaries) {
  SimOptions o = Clean();
  o.tilt.encoder_sigma_rad = 0.01 * kDeg;
  o.tilt.steps = 400;
  o.tilt.step_rad = 0.09 * kDeg;
  const SimResult r = Simulate(SceneFromYaml(SceneHeader() + WallAt(3.0) + OneStation()), o, 9);
  const Dataset& ds = r.dataset;
  const double T = ds.rig.scanner.revolution_period_s;
  double sum_sq = 0;
  for (size_t k = 0; k < ds.stations[0].lines.size(); ++k) {
    const ScanLine& l = ds.stations[0].lines[k];
    const TruthLine& t = ds.truth->stations[0].lines[k];
    EXPECT_NEAR(t.tilt_true_start_rad, o.tilt.start_rad + k * o.tilt.step_rad, 1e-12);
    EXPECT_EQ(t.tilt_true_start_rad, t.tilt_true_end_rad);
    EXPECT_EQ(l.tilt_commanded_rad, o.tilt.start_rad + k * o.tilt.step_rad);
    EXPECT_NEAR(std::remainder(l.t_s, T), 0.0, 1e-9);
    if (k > 0) {
      EXPECT_GE(l.t_s - ds.stations[0].lines[k - 1].t_s, o.tilt.settle_s);
    }
    sum_sq += std::pow(l.tilt_measured_start_rad - t.tilt_true_start_rad, 2) +
              std::pow(l.tilt_measured_end_rad - t.tilt_true_end_rad, 2);
  }
  EXPECT_NEAR(std::sqrt(sum_sq / 800), 0.01 * kDeg, 0.1 * 0.01 * kDeg);
}

TEST(Tilt, AContinuousSweepSkewsEachLine) {
  SimOptions o = Clean();
  o.tilt.mode = TiltMode::kContinuous;
  o.tilt.continuous_rate_rad_s = 60 * kDeg;  // fast, so the skew is large
  o.tilt.steps = 40;
  const SimResult r = Simulate(SceneFromYaml(SceneHeader() + WallAt(3.0) + OneStation()), o, 1);
  const Dataset& ds = r.dataset;
  const double line = ds.rig.scanner.LineDuration();
  for (size_t k = 0; k < ds.stations[0].lines.size(); ++k) {
    const TruthLine& t = ds.truth->stations[0].lines[k];
    const double last = ds.rig.scanner.BeamTimeOffset(ds.rig.scanner.Beams() - 1);
    EXPECT_NEAR(t.tilt_true_end_rad - t.tilt_true_start_rad, 60 * kDeg * last, 1e-9);
    EXPECT_NEAR(ds.stations[0].lines[k].t_s, k * line, 1e-12);
  }
  // Points rebuilt with each beam's own tilt lie on the wall; with the
  // line's start tilt for every beam they do not: the skew is real.
  double worst_per_beam = 0, worst_start = 0;
  ForEachReturn(ds, [&](size_t s, size_t k, int j) {
    worst_per_beam = std::max(worst_per_beam, std::abs(PointOf(ds, s, k, j, true).x() - 3.0));
    worst_start = std::max(worst_start, std::abs(PointOf(ds, s, k, j, false).x() - 3.0));
  });
  EXPECT_LT(worst_per_beam, 0.001);
  EXPECT_GT(worst_start, 0.01);
}

TEST(Simulate, SameSeedSameDataAtAnyThreadCount) {
  const Scene scene = SceneFromYaml(SceneHeader() + WallAt(3.0) + OneStation());
  SimOptions o;
  o.tilt.steps = 50;
  o.threads = 1;
  o.camera.enabled = false;
  const SimResult a = Simulate(scene, o, 42);
  o.threads = 2;
  const SimResult b = Simulate(scene, o, 42);
  const SimResult c = Simulate(scene, o, 43);
  for (size_t k = 0; k < 50; ++k) EXPECT_EQ(a.dataset.stations[0].lines[k].raw, b.dataset.stations[0].lines[k].raw);
  long differ = 0;
  for (size_t k = 0; k < 50; ++k) differ += a.dataset.stations[0].lines[k].raw != c.dataset.stations[0].lines[k].raw;
  EXPECT_GT(differ, 40);
}

}  // namespace
}  // namespace envrecon::sim
