// 3DTK scan directories (recon/io/scan3dtk.h): the frame and pose
// conversions against hand-worked answers, the parsers' errors, and the
// round trips dataset -> 3DTK -> cloud and dataset -> 3DTK -> dataset.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <nlohmann/json.hpp>
#include <random>

#include "recon/data/cloud.h"
#include "recon/io/scan3dtk.h"
#include "recon/pipeline.h"
#include "tests/support/test_support.h"

namespace envrecon {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

TEST(Scan3dtk, PointsAreCentimetresInALeftHandedFrameWithYUp) {
  // 3DTK's x is our -y (right), its y our z (up), its z our x (forward).
  size_t non_finite = 0;
  const auto pts = Parse3dtkPoints("2 x 1\n100 200 300\n-50 0 25.5 0.7 12\nnan 1 2\n", "scan000.3d", &non_finite);
  ASSERT_EQ(pts.size(), 2u);
  EXPECT_EQ(non_finite, 1u);
  EXPECT_NEAR((pts[0] - Eigen::Vector3d(3.0, -1.0, 2.0)).norm(), 0, 1e-15);
  EXPECT_NEAR((pts[1] - Eigen::Vector3d(0.255, 0.5, 0.0)).norm(), 0, 1e-15);
  // Without the header, and its last line without a newline.
  EXPECT_EQ(Parse3dtkPoints("1 2 3\n4 5 6", "f").size(), 2u);
}

TEST(Scan3dtk, PosesAreRxRyRzInDegreesAndCentimetres) {
  // 3DTK pose (100, 50, 200) cm turned 90 deg about its y (up): its forward
  // z goes to its right x, so ours: 2 m ahead, 1 m right, 0.5 m up, and a yaw of -90 deg.
  const Eigen::Isometry3d p = Parse3dtkPose("100 50 200\n0 90 0\n", "scan000.pose");
  EXPECT_NEAR((p.translation() - Eigen::Vector3d(2.0, -1.0, 0.5)).norm(), 0, 1e-15);
  const Eigen::Matrix3d yaw = Eigen::AngleAxisd(-90 * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_NEAR((p.linear() - yaw).cwiseAbs().maxCoeff(), 0, 1e-15);
  // Rx(30 deg) in 3DTK takes its up (0, 1, 0) to (0, cos 30, sin 30), up
  // tipped toward its forward z: in ours, up goes to (sin 30, 0, cos 30) and
  // forward to (cos 30, 0, -sin 30), a turn of +30 deg about our y.
  const Eigen::Isometry3d q = Parse3dtkPose("0 0 0 30 0 0", "scan001.pose");
  const Eigen::Matrix3d pitch = Eigen::AngleAxisd(30 * kDeg, Eigen::Vector3d::UnitY()).toRotationMatrix();
  EXPECT_NEAR((q.linear() - pitch).cwiseAbs().maxCoeff(), 0, 1e-15);
  EXPECT_NEAR((q.linear() * Eigen::Vector3d::UnitZ() - Eigen::Vector3d(0.5, 0, std::cos(30 * kDeg))).norm(), 0, 1e-15);
}

TEST(Scan3dtk, PoseRoundTripsWithinANanometreAndANanoradian) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int k = 0; k < 200; ++k) {
    Eigen::Isometry3d a = Eigen::Isometry3d::Identity();
    a.linear() = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
    if (k == 0) a.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(90 * kDeg, Eigen::Vector3d::UnitX()).toRotationMatrix();
    if (k == 1) a.linear() = Eigen::AngleAxisd(-90 * kDeg, Eigen::Vector3d::UnitX()).toRotationMatrix();
    a.translation() = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 50;
    const Eigen::Isometry3d b = Parse3dtkPose(Format3dtkPose(a), "p");
    EXPECT_LT((a.translation() - b.translation()).norm(), 1e-9) << k;
    EXPECT_LT((a.linear() - b.linear()).cwiseAbs().maxCoeff(), 1e-9) << k;
  }
}

TEST(Scan3dtk, FramesGiveTheLastMatrix) {
  // Column-major 4x4 and a type: the second frame translates by (10, 20, 30) cm.
  const std::string frames =
      "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1 2\n"
      "1 0 0 0 0 1 0 0 0 0 1 0 10 20 30 1 1\n";
  const Eigen::Isometry3d f = Parse3dtkFrames(frames, "scan000.frames");
  EXPECT_NEAR((f.translation() - Eigen::Vector3d(0.3, -0.1, 0.2)).norm(), 0, 1e-15);
  EXPECT_NEAR((f.linear() - Eigen::Matrix3d::Identity()).norm(), 0, 1e-15);
  test::ExpectInputError([] { Parse3dtkFrames("2 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1 2\n", "scan003.frames"); },
                         "scan003.frames:1: the last frame is not a rigid motion");
  test::ExpectInputError([] { Parse3dtkFrames("1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n", "scan003.frames"); },
                         "scan003.frames:1: expected the frame's type");
  test::ExpectInputError([] { Parse3dtkFrames("", "scan003.frames"); }, "scan003.frames: no frame");
}

TEST(Scan3dtk, MalformedFilesNameTheFileAndLine) {
  test::ExpectInputError([] { Parse3dtkPoints("1 2 3\n4 five 6\n", "scan004.3d"); },
                         "scan004.3d:2: expected y (cm) (a number), found 'five'");
  test::ExpectInputError([] { Parse3dtkPoints("1 2\n", "scan004.3d"); }, "scan004.3d:1: expected z (cm)");
  test::ExpectInputError([] { Parse3dtkPose("1 2 3\n4 5\n", "scan004.pose"); }, "scan004.pose: expected six numbers");
  test::ExpectInputError([] { Parse3dtkPose("1 2 3\n4 5 6\n7\n", "scan004.pose"); }, "scan004.pose:3: unexpected extra text");
  test::ExpectInputError([] { Parse3dtkPose("1 2 3\n4 5 inf\n", "scan004.pose"); }, "scan004.pose:2: expected rz (deg)");
}

TEST(Scan3dtk, DirectoryErrorsNameTheFile) {
  test::TempDir tmp;
  test::ExpectInputError([&] { Read3dtkDirectory(tmp.path()); }, "no scanNNN.3d files");
  test::WriteFile(tmp / "scan000.3d", "1 2 3\n");
  EXPECT_TRUE(Is3dtkDirectory(tmp.path()));
  test::ExpectInputError([&] { Read3dtkDirectory(tmp.path()); }, "scan000.pose: missing");
  test::WriteFile(tmp / "scan000.pose", "0 0 0\n0 0 0\n");
  test::ExpectInputError([&] { Read3dtkDirectory(tmp.path(), {.frames = true}); }, "scan000.frames: missing");
  EXPECT_EQ(Read3dtkDirectory(tmp.path()).size(), 1u);
  test::WriteFile(tmp / "scan0000.3d", "1 2 3\n");
  test::ExpectInputError([&] { Read3dtkDirectory(tmp.path()); }, "a second file for scan 0");
  std::filesystem::remove(tmp / "scan0000.3d");
  test::WriteFile(tmp / "scan000.3d", "nan 1 1\n");
  test::ExpectInputError([&] { Read3dtkDirectory(tmp.path()); }, "no points in its 1 scans (1 not finite)");
  test::WriteFile(tmp / "manifest.json", "{}");
  EXPECT_FALSE(Is3dtkDirectory(tmp.path()));  // an envrecon dataset, even with a stray scan000.3d
}

// A rig with every offset the geometry has: the tilt frame off the robot's
// origin and turned, the scanner off the tilt axis, a range calibration.
Rig OffsetRig() {
  Rig rig;
  rig.scanner.fov_rad = std::numbers::pi;
  rig.scanner.resolution_rad = 0.5 * kDeg;
  rig.scanner.interlace = 2;
  rig.scanner.range_correction.range_m = {0.5, 3.0, 7.0};
  rig.scanner.range_correction.bias_m = {0.02, 0.005, -0.01};
  rig.tilt.robot_from_tilt = Eigen::Translation3d(0.12, -0.03, 0.45) * Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitZ());
  rig.tilt.tilt_from_scanner = Eigen::Translation3d(0.03, 0.0, 0.06) * Eigen::AngleAxisd(0.01, Eigen::Vector3d::UnitX());
  rig.tilt.step_rad = 0.09 * kDeg;
  return rig;
}

// Two stations of made-up range words: stop-and-go lines and lines taken
// while the tilt moved, no-return codes and flag bits among them.
Dataset MadeUpDataset(const Rig& rig) {
  Dataset ds;
  ds.rig = rig;
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> range(300, 8000), code(0, 9);
  const uint16_t codes[] = {kCodeOverRange, kCodeLowSignal, kCodeNoEcho};
  for (int s = 0; s < 2; ++s) {
    Station st;
    st.name = s ? "far" : "near";
    st.pose_source = PoseSource::kOdometry;
    st.world_from_robot = Eigen::Translation3d(4.0 * s, 0.3 * s, 0.0) * Eigen::AngleAxisd(0.4 * s - 0.1, Eigen::Vector3d::UnitZ());
    for (uint32_t k = 0; k < 60; ++k) {
      ScanLine line;
      line.index = k;
      line.t_s = 0.1 * k;
      line.tilt_measured_start_rad = -0.5 + k * 10 * rig.tilt.step_rad;
      // Every third line taken while the tilt moved by up to 3 steps.
      line.tilt_measured_end_rad = line.tilt_measured_start_rad + (k % 3 == 0 ? (k % 2 ? 3 : -2) * rig.tilt.step_rad : 0.0);
      line.tilt_commanded_rad = line.tilt_measured_start_rad;
      for (int j = 0; j < rig.scanner.Beams(); ++j) {
        const int c = code(rng);
        const uint16_t v = c == 0 ? codes[j % 3] : static_cast<uint16_t>(range(rng));
        line.raw.push_back(EncodeRangeWord(v, c == 1, c == 2, false));
      }
      st.lines.push_back(std::move(line));
    }
    ds.stations.push_back(std::move(st));
  }
  return ds;
}

// The assembled cloud keeps one viewpoint per line taken at rest and one per
// return of a line taken while the tilt moved; each point lies its corrected
// range from its viewpoint, and a resting line's returns share theirs.
TEST(Cloud, ViewpointsAreOnePerRestingLineAndOnePerReturnWhileTheTiltMoves) {
  const Rig rig = OffsetRig();
  const Dataset ds = MadeUpDataset(rig);
  const Cloud cloud = AssembleCloud(ds);
  ASSERT_TRUE(cloud.HasViewpoints());
  size_t expected = 0, i = 0;
  double worst = 0;
  for (const Station& st : ds.stations)
    for (const ScanLine& line : st.lines) {
      const bool moving = line.tilt_measured_end_rad != line.tilt_measured_start_rad;
      int32_t first = -1;
      for (const uint16_t w : line.raw) {
        const DecodedRange r = DecodeRange(w, rig.scanner.units);
        if (!r.valid) continue;
        expected += moving || first < 0;
        if (first < 0) first = cloud.viewpoint_of[i];
        if (!moving) {
          EXPECT_EQ(cloud.viewpoint_of[i], first) << i;
        }
        worst = std::max(worst, std::abs((cloud.points[i] - cloud.Viewpoint(i)).norm() - CorrectedRange(rig.scanner, r.range_m)));
        ++i;
      }
    }
  EXPECT_EQ(i, cloud.size());
  EXPECT_EQ(cloud.viewpoints.size(), expected);
  EXPECT_LT(cloud.viewpoints.size(), cloud.size() / 2);  // the made-up lines: 1 in 3 moves
  EXPECT_LT(worst, 1e-9);
  const std::vector<Eigen::Vector3d> per_point = cloud.ViewpointPerPoint();
  ASSERT_EQ(per_point.size(), cloud.size());
  for (size_t k = 0; k < cloud.size(); k += 97) EXPECT_EQ(per_point[k], cloud.Viewpoint(k));
}

TEST(Scan3dtk, DatasetToScansAndBackToTheScanGridIsExact) {
  const Rig rig = OffsetRig();
  const Dataset ds = MadeUpDataset(rig);
  test::TempDir tmp;
  Write3dtkDirectory(tmp.path(), ScansFromDataset(ds));
  test::ExpectInputError([&] { Write3dtkDirectory(tmp.path(), ScansFromDataset(ds)); }, "scan000.3d: exists; not overwritten");
  const std::vector<Scan3dtk> scans = Read3dtkDirectory(tmp.path());
  ASSERT_EQ(scans.size(), 2u);
  const Cloud truth = AssembleCloud(ds);

  // As a cloud: the same points in the world frame.
  const Cloud cloud = CloudFrom3dtk(scans);
  ASSERT_EQ(cloud.size(), truth.size());
  double worst = 0;
  for (size_t i = 0; i < cloud.size(); ++i) worst = std::max(worst, (cloud.points[i] - truth.points[i]).norm());
  EXPECT_LT(worst, 1e-9);
  EXPECT_FALSE(cloud.organised());

  // Put back on the rig's grid: the same range words, tilts and points.
  Import3dtkReport rep;
  const Dataset back = DatasetFrom3dtk(scans, rig, &rep);
  EXPECT_EQ(rep.points, truth.size());
  EXPECT_LT(rep.max_beam_offset_rad, 1e-9);
  ASSERT_EQ(back.stations.size(), 2u);
  for (size_t s = 0; s < 2; ++s) {
    const Station &a = ds.stations[s], &b = back.stations[s];
    EXPECT_EQ(b.name, s ? "scan001" : "scan000");
    EXPECT_LT((a.world_from_robot.matrix() - b.world_from_robot.matrix()).cwiseAbs().maxCoeff(), 1e-9);
    ASSERT_EQ(b.lines.size(), a.lines.size()) << "station " << s;
    for (size_t k = 0; k < a.lines.size(); ++k) {
      EXPECT_NEAR(b.lines[k].tilt_measured_start_rad, a.lines[k].tilt_measured_start_rad, 1e-9) << s << " " << k;
      EXPECT_NEAR(b.lines[k].tilt_measured_end_rad, a.lines[k].tilt_measured_end_rad, 1e-9) << s << " " << k;
      for (size_t j = 0; j < a.lines[k].raw.size(); ++j) {
        const DecodedRange ra = DecodeRange(a.lines[k].raw[j], rig.scanner.units);
        const DecodedRange rb = DecodeRange(b.lines[k].raw[j], rig.scanner.units);
        ASSERT_EQ(ra.valid, rb.valid) << s << " " << k << " " << j;
        if (ra.valid) ASSERT_EQ(ra.code, rb.code) << s << " " << k << " " << j;
        else ASSERT_EQ(rb.code, kCodeNoEcho);
      }
    }
  }
  const Cloud again = AssembleCloud(back);
  ASSERT_EQ(again.size(), truth.size());
  worst = 0;
  for (size_t i = 0; i < again.size(); ++i) worst = std::max(worst, (again.points[i] - truth.points[i]).norm());
  EXPECT_LT(worst, 1e-6);
}

TEST(Scan3dtk, TheRigComesFromAManifestOrItsRigSectionAlone) {
  const Rig rig = OffsetRig();
  Dataset ds = MadeUpDataset(rig);
  test::TempDir tmp;
  WriteDataset(ds, tmp / "ds");
  const Rig a = ReadRigJson(tmp / "ds" / "manifest.json");
  const nlohmann::json manifest = nlohmann::json::parse(test::ReadFile(tmp / "ds" / "manifest.json"));
  test::WriteFile(tmp / "rig.json", manifest["rig"].dump());
  const Rig b = ReadRigJson(tmp / "rig.json");
  for (const Rig* r : {&a, &b}) {
    EXPECT_EQ(r->scanner.Beams(), rig.scanner.Beams());
    EXPECT_EQ(r->scanner.range_correction.range_m, rig.scanner.range_correction.range_m);
    EXPECT_LT((r->tilt.tilt_from_scanner.matrix() - rig.tilt.tilt_from_scanner.matrix()).cwiseAbs().maxCoeff(), 1e-15);
  }
  nlohmann::json bad = manifest["rig"];
  bad["scanner"]["fov_rad"] = 1.0;
  test::WriteFile(tmp / "bad.json", bad.dump());
  test::ExpectInputError([&] { ReadRigJson(tmp / "bad.json"); }, "bad.json: scanner: scanner field of view must be 180 or 100 deg");
  test::WriteFile(tmp / "list.json", "[1, 2]");
  test::ExpectInputError([&] { ReadRigJson(tmp / "list.json"); }, "expected a JSON object");
}

TEST(Scan3dtk, ARigThatDoesNotMatchTheScansIsRefused) {
  const Rig rig = OffsetRig();
  const std::vector<Scan3dtk> scans = ScansFromDataset(MadeUpDataset(rig));
  Rig coarse = rig;
  coarse.scanner.resolution_rad = 1.0 * kDeg;
  coarse.scanner.interlace = 1;
  test::ExpectInputError([&] { DatasetFrom3dtk(scans, coarse); }, "deg off the rig's nearest beam (resolution 1 deg)");
  Rig narrow = rig;
  narrow.scanner.fov_rad = 100 * kDeg;
  test::ExpectInputError([&] { DatasetFrom3dtk(scans, narrow); }, "scan000.3d: point 0 (");
  // 8 m units cannot hold a point 20 m away.
  std::vector<Scan3dtk> far(1);
  far[0].points = {Eigen::Vector3d(20, 0, 0.45)};
  test::ExpectInputError([&] { DatasetFrom3dtk(far, rig); }, "outside what mm units measure");
}

}  // namespace
}  // namespace envrecon
