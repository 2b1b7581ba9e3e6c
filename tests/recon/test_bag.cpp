// ROS 1 bags (recon/io/bag.h), written and read by the real rosbag library:
// a simulated sweep exported and imported back three ways (the tilt from
// JointState with the rig, from tf alone, from the joint with tf's
// geometry) gives the simulator's own points, stations and poses; broken
// bags give clear errors or documented skips.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "recon/data/cloud.h"
#include "recon/io/bag.h"
#include "sim/simulate.h"
#include "tests/support/test_support.h"

namespace envrecon {
namespace {

// A simulated sweep of two stations, with a range calibration as a real
// rig's (a bag holds the ranges as measured; the rig corrects them).
Dataset Sweep() {
  sim::SimOptions o;
  o.tilt.steps = 200;
  o.tilt.step_rad = 0.4 * std::numbers::pi / 180;
  o.camera.enabled = false;
  Dataset ds = sim::Simulate(test::SceneFromYaml(test::kSmallScene), o, 4).dataset;
  ds.rig.scanner.range_correction.range_m = {1.0, 4.0, 8.0};
  ds.rig.scanner.range_correction.bias_m = {0.012, 0.004, -0.006};
  return ds;
}

double WorstPointError(const Cloud& a, const Cloud& b) {
  if (a.size() != b.size()) return 1e9;
  double worst = 0;
  for (size_t i = 0; i < a.size(); ++i) worst = std::max(worst, (a.points[i] - b.points[i]).norm());
  return worst;
}

double PoseError(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.matrix() - b.matrix()).cwiseAbs().maxCoeff();
}

// Lines that saw something (a bag keeps them all: ranges of +inf).
TEST(Bag, SweepRoundTripsThroughABagThreeWays) {
  const Dataset ds = Sweep();
  ASSERT_EQ(ds.stations.size(), 2u);
  test::TempDir tmp;
  const auto bag = tmp / "sweep.bag";
  ExportBag(ds, bag);
  test::ExpectInputError([&] { ExportBag(ds, bag); }, "sweep.bag: exists; not overwritten");
  // The bag's own content, read back by rosbag: one LaserScan a line, two
  // joint samples a line, the tf of each.
  bag::Query q;
  q.joint_name = "tilt_joint";
  const bag::Contents c = ReadBagContents(bag, q);
  EXPECT_EQ(c.scans.size(), 400u);
  EXPECT_EQ(c.joint.size(), 800u);
  EXPECT_EQ(c.scans[0].ranges.size(), 361u);
  EXPECT_EQ(c.scans[0].frame_id, "laser");

  // 1. The joint's angles and the rig (the dataset's manifest): the same dataset.
  BagImportOptions o;
  o.tilt_joint = "tilt_joint";
  o.fixed_frame = "world";
  o.rig = ds.rig;
  BagImportReport rep;
  const Dataset a = ImportBag(bag, o, &rep);
  EXPECT_EQ(rep.lines, 400u);
  EXPECT_FALSE(rep.reordered);
  ASSERT_EQ(a.stations.size(), 2u);
  for (size_t s = 0; s < 2; ++s) {
    const Station &x = ds.stations[s], &y = a.stations[s];
    EXPECT_LT(PoseError(x.world_from_robot, y.world_from_robot), 1e-9);
    EXPECT_EQ(y.pose_source, PoseSource::kOdometry);
    ASSERT_EQ(y.lines.size(), x.lines.size());
    for (size_t k = 0; k < x.lines.size(); ++k) {
      EXPECT_NEAR(y.lines[k].t_s, x.lines[k].t_s, 2e-9);
      EXPECT_NEAR(y.lines[k].tilt_measured_start_rad, x.lines[k].tilt_measured_start_rad, 1e-9);
      EXPECT_NEAR(y.lines[k].tilt_measured_end_rad, x.lines[k].tilt_measured_end_rad, 1e-9);
      for (size_t j = 0; j < x.lines[k].raw.size(); ++j) {
        const DecodedRange rx = DecodeRange(x.lines[k].raw[j], ds.rig.scanner.units);
        const DecodedRange ry = DecodeRange(y.lines[k].raw[j], ds.rig.scanner.units);
        ASSERT_EQ(rx.valid, ry.valid) << s << " " << k << " " << j;
        if (rx.valid) {
          ASSERT_EQ(rx.code, ry.code);
        }
      }
    }
  }
  EXPECT_LT(WorstPointError(AssembleCloud(a), AssembleCloud(ds)), 1e-6);

  // Without the rig there is no range calibration: compare with the sweep's uncorrected points.
  Dataset raw = ds;
  raw.rig.scanner.range_correction = {};
  const Cloud uncorrected = AssembleCloud(raw);

  // 2. The tilt and the geometry from tf alone (the tilt's zero is the first scan's).
  BagImportOptions f;
  f.tilt_frame = "tilt_link";
  f.fixed_frame = "world";
  const Dataset b = ImportBag(bag, f);
  ASSERT_EQ(b.stations.size(), 2u);
  EXPECT_LT(WorstPointError(AssembleCloud(b), uncorrected), 1e-6);
  EXPECT_NEAR(b.rig.tilt.step_rad, ds.rig.tilt.step_rad, 1e-9);
  EXPECT_LT((b.rig.tilt.axis_in_tilt - ds.rig.tilt.axis_in_tilt).norm(), 1e-9);
  EXPECT_EQ(b.rig.scanner.Beams(), ds.rig.scanner.Beams());
  for (size_t s = 0; s < 2; ++s) EXPECT_LT(PoseError(ds.stations[s].world_from_robot, b.stations[s].world_from_robot), 1e-9);

  // 3. The joint's angles, tf's geometry, no fixed frame: stations split at
  // the pause between them, at the identity (reconstruct registers them).
  BagImportOptions j;
  j.tilt_joint = "tilt_joint";
  j.tilt_frame = "tilt_link";
  const Dataset d = ImportBag(bag, j);
  ASSERT_EQ(d.stations.size(), 2u);
  EXPECT_EQ(d.stations[1].pose_source, PoseSource::kManual);
  EXPECT_LT(PoseError(d.stations[1].world_from_robot, Eigen::Isometry3d::Identity()), 1e-15);
  for (size_t s = 0; s < 2; ++s) EXPECT_NEAR(d.stations[s].lines[7].tilt_measured_start_rad, ds.stations[s].lines[7].tilt_measured_start_rad, 1e-9);
  Dataset posed = d;
  for (size_t s = 0; s < 2; ++s) posed.stations[s].world_from_robot = ds.stations[s].world_from_robot;
  EXPECT_LT(WorstPointError(AssembleCloud(posed), uncorrected), 1e-6);
}

// Bags that are not as they should be, made with the same rosbag writer.
TEST(Bag, BrokenBagsGiveClearErrorsOrDocumentedSkips) {
  const Dataset ds = Sweep();
  const bag::Contents good = BagContentsOf(ds);
  bag::Query q;
  q.joint_name = "tilt_joint";
  test::TempDir tmp;
  BagImportOptions o;
  o.tilt_joint = "tilt_joint";
  o.fixed_frame = "world";
  o.rig = ds.rig;
  const Cloud truth = AssembleCloud(ds);

  // Missing tilt messages: the lines without a tilt on both sides within
  // max_tilt_gap_s are left out and counted.
  bag::Contents gap = good;
  const double t0 = gap.scans[50].stamp, t1 = gap.scans[60].stamp;
  std::erase_if(gap.joint, [&](const bag::JointSample& s) { return s.stamp > t0 - 0.3 && s.stamp < t1 + 0.3; });
  WriteBagContents(tmp / "gap.bag", q, gap);
  BagImportReport rep;
  const Dataset g = ImportBag(tmp / "gap.bag", o, &rep);
  EXPECT_GE(rep.skipped_no_tilt, 11u);
  EXPECT_LE(rep.skipped_no_tilt, 17u);
  EXPECT_NE(rep.first_skip_reason.find("gap.bag: /scan message 4"), std::string::npos) << rep.first_skip_reason;
  EXPECT_NE(rep.first_skip_reason.find("no tilt_joint position within 0.5 s"), std::string::npos) << rep.first_skip_reason;
  EXPECT_EQ(g.stations[0].lines.size() + rep.skipped_no_tilt, ds.stations[0].lines.size());
  // No joint states at all.
  bag::Contents none = good;
  none.joint.clear();
  WriteBagContents(tmp / "none.bag", q, none);
  test::ExpectInputError([&] { ImportBag(tmp / "none.bag", o); }, "none.bag: no sensor_msgs/JointState gives joint tilt_joint");

  // Out-of-order stamps (received out of order): taken in stamp order, the same dataset.
  bag::Contents shuffled = good;
  for (size_t i = 0; i + 1 < shuffled.scans.size(); i += 7) {
    shuffled.scans[i].bag_time = shuffled.scans[i + 1].stamp + 1e-3;
    shuffled.scans[i + 1].bag_time = shuffled.scans[i].stamp;
  }
  WriteBagContents(tmp / "shuffled.bag", q, shuffled);
  const Dataset s = ImportBag(tmp / "shuffled.bag", o, &rep);
  EXPECT_TRUE(rep.reordered);
  EXPECT_EQ(rep.lines, 400u) << rep.first_skip_reason;
  ASSERT_EQ(s.stations.size(), 2u);
  EXPECT_LT(WorstPointError(AssembleCloud(s), truth), 1e-6);

  // A changing number of beams.
  bag::Contents beams = good;
  beams.scans[17].ranges.resize(181);
  WriteBagContents(tmp / "beams.bag", q, beams);
  test::ExpectInputError([&] { ImportBag(tmp / "beams.bag", o); },
                         "beams.bag: /scan message 17 (stamp 1002.49");
  test::ExpectInputError([&] { ImportBag(tmp / "beams.bag", o); }, "s): 181 beams, the first scan had 361");

  // Truncated, and not a bag at all.
  const std::string whole = test::ReadFile(tmp / "gap.bag");
  test::WriteFile(tmp / "cut.bag", whole.substr(0, whole.size() / 2));
  test::ExpectInputError([&] { ImportBag(tmp / "cut.bag", o); }, "cut.bag: not a");
  test::WriteFile(tmp / "text.bag", "hello\n");
  test::ExpectInputError([&] { ImportBag(tmp / "text.bag", o); }, "text.bag: not a readable ROS bag");
  // Nothing on the scan topic: the topics it has are named.
  BagImportOptions other = o;
  other.scan_topic = "/base_scan";
  test::ExpectInputError([&] { ImportBag(tmp / "gap.bag", other); },
                         "no sensor_msgs/LaserScan on /base_scan (the bag has: /joint_states (sensor_msgs/JointState), /scan");
  // Another scanner than an LMS2xx (a Hokuyo's 0.36 deg, 270 deg from -135):
  // a scanner of its own angles and beam times; and a rig that does not match it.
  bag::Contents hokuyo = good;
  for (bag::Scan& sc : hokuyo.scans) {
    sc.ranges.resize(751, 5.0f);
    sc.angle_increment = 0.36 * std::numbers::pi / 180;
    sc.angle_min = -135 * std::numbers::pi / 180;
    sc.time_increment = 25e-3 / 1000;  // 25 ms a turn of 1000 steps
  }
  WriteBagContents(tmp / "hokuyo.bag", q, hokuyo);
  BagImportOptions tf_only;
  tf_only.tilt_frame = "tilt_link";
  const Dataset h = ImportBag(tmp / "hokuyo.bag", tf_only);
  const ScannerInfo& hs = h.rig.scanner;
  EXPECT_EQ(hs.model, "LaserScan");
  EXPECT_EQ(hs.Beams(), 751);
  EXPECT_NEAR(hs.fov_rad, 270 * std::numbers::pi / 180, 1e-6);
  EXPECT_NEAR(hs.BeamTimeOffset(750), 750 * 25e-6, 1e-9);  // beam j at j x time_increment
  // Beam 0 points at -135 deg in the bag's laser frame: the scanner frame is turned by -135 + 135 = 0 about z.
  const Eigen::Vector3d beam0 = h.rig.tilt.tilt_from_scanner.linear() * BeamDirectionInScanner(hs.BeamAngle(0));
  const Eigen::Vector3d want = ds.rig.tilt.tilt_from_scanner.linear() *
                               Eigen::Vector3d(std::cos(-135 * std::numbers::pi / 180), std::sin(-135 * std::numbers::pi / 180), 0);
  EXPECT_LT((beam0 - want).norm(), 1e-6);
  test::ExpectInputError([&] { ImportBag(tmp / "hokuyo.bag", o); }, "the rig's scanner has 361 of 0.5 deg");
  // Bytes changed in an uncompressed bag's index (rosbag follows its offsets
  // unchecked and can crash): every one an error naming the bag or a dataset, never a crash of ours.
  BagExportOptions plain;
  plain.compression = "none";
  ExportBag(ds, tmp / "plain.bag", plain);
  const std::string bytes = test::ReadFile(tmp / "plain.bag");
  std::mt19937 rng(11);
  int errors = 0, corrupt = 0;
  for (int k = 0; k < 40; ++k) {
    std::string b = bytes;
    std::uniform_int_distribution<size_t> at(b.size() - b.size() / 8, b.size() - 1);
    b[at(rng)] = static_cast<char>(rng() & 0xFF);
    const auto f = tmp / ("corrupt" + std::to_string(k) + ".bag");
    test::WriteFile(f, b);
    try {
      ImportBag(f, o);
    } catch (const InputError& e) {
      ++errors;
      EXPECT_NE(std::string(e.what()).find(f.filename().string()), std::string::npos) << e.what();
      corrupt += std::string(e.what()).find("a corrupt bag (rosbag") != std::string::npos;
    }
  }
  EXPECT_GT(errors, 0);
  EXPECT_GT(corrupt, 0);  // rosbag crashed on some, in the reading process, not in ours

  // Options that cannot work.
  BagImportOptions neither;
  EXPECT_THROW(ImportBag(tmp / "gap.bag", neither), OptionError);
  BagImportOptions joint_alone;
  joint_alone.tilt_joint = "tilt_joint";
  EXPECT_THROW(ImportBag(tmp / "gap.bag", joint_alone), OptionError);
  // A tilt frame tf does not have.
  BagImportOptions wrong;
  wrong.tilt_frame = "nodding_link";
  test::ExpectInputError([&] { ImportBag(tmp / "gap.bag", wrong); }, "tf gives no nodding_link <- laser");
}

}  // namespace
}  // namespace envrecon
