#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>

#include "eval/segmentation_metrics.h"
#include "recon/io/cloud_io.h"
#include "recon/base/error.h"
#include "recon/pipeline.h"
#include "sim/simulate.h"
#include "tests/support/foreign_clouds.h"
#include "tests/support/test_support.h"

namespace envrecon {
namespace {

using test::LzfCompress;

// An organised PCD of a sweep's grid (NaN where the beam returned nothing).
std::string ToPcd(const Cloud& c, const std::string& data) {
  const Grid& g = c.grids.at(0);
  std::vector<Eigen::Vector3d> grid(static_cast<size_t>(g.rows) * g.cols, Eigen::Vector3d::Constant(std::nan("")));
  for (size_t k = 0; k < grid.size(); ++k)
    if (g.cell[k] >= 0) grid[k] = c.points[g.cell[k]];
  return test::PcdOfGrid(g.rows, g.cols, grid, data);
}

struct Room {
  Dataset ds;
  Cloud cloud;
};

// A floor, a left wall and a front wall at x = `front`, swept from `station`.
Room ScanRoom(double front = 5, const std::string& station = "[0, 0, 0]") {
  const std::string f = std::to_string(front);
  const std::string yaml =
      "envrecon_scene: 1\nname: room\nmaterials:\n  - {name: m, reflectivity: 0.6}\nobjects:\n"
      "  - {type: polygon, name: floor, material: m, vertices: [[-1, -2, 0], [" + f + ", -2, 0], [" + f + ", 2, 0], [-1, 2, 0]]}\n"
      "  - {type: polygon, name: left, material: m, vertices: [[-1, 2, 0], [" + f + ", 2, 0], [" + f + ", 2, 2.5], [-1, 2, 2.5]]}\n"
      "  - {type: polygon, name: front, material: m, vertices: [[" + f + ", -2, 0], [" + f + ", -2, 2.5], [" + f + ", 2, 2.5], [" + f +
      ", 2, 0]]}\n"
      "stations:\n  - {name: s0, position: " + station + "}\n";
  sim::SimOptions o;
  o.tilt.steps = 300;
  o.tilt.step_rad = 0.3 * std::numbers::pi / 180;
  o.laser.systematic_amplitude_m = 0;
  o.camera.enabled = false;  // geometry only: no photographs
  Room r;
  r.ds = sim::Simulate(test::SceneFromYaml(yaml), o, 3).dataset;
  r.cloud = AssembleCloud(r.ds);
  return r;
}

TEST(CloudIo, LzfRoundTripsWithLiteralsAndReferences) {
  std::string data;
  for (int i = 0; i < 5000; ++i) data.push_back(static_cast<char>(i % 300 < 17 ? i * 31 : 'a' + (i / 300) % 3));
  const std::string z = LzfCompress(data);
  int references = 0;  // walk the stream: control bytes of 32 and up are back references
  for (size_t ip = 0; ip < z.size();) {
    const unsigned ctrl = static_cast<unsigned char>(z[ip]);
    if (ctrl < 32) ip += ctrl + 2;
    else ++references, ip += (ctrl >> 5) == 7 ? 3 : 2;
  }
  EXPECT_GT(references, 10);
  EXPECT_LT(z.size(), data.size() / 4);
  EXPECT_EQ(LzfDecompress(z, data.size(), "t", 0), data);
  EXPECT_THROW(LzfDecompress(z, data.size() + 1, "t", 0), InputError);
  std::string bad = z;
  bad[0] = static_cast<char>(0xE0);  // a reference before any output
  EXPECT_THROW(LzfDecompress(bad, data.size(), "t", 0), InputError);
}

TEST(CloudIo, OrganisedPcdInEveryEncodingReadsBackTheSweep) {
  const Room room = ScanRoom();
  for (const char* data : {"ascii", "binary", "binary_compressed"}) {
    const Cloud c = ParsePcd(ToPcd(room.cloud, data), std::string("room_") + data + ".pcd");
    ASSERT_EQ(c.size(), room.cloud.size()) << data;
    ASSERT_TRUE(c.organised()) << data;
    EXPECT_EQ(c.grids[0].rows, room.cloud.grids[0].rows);
    EXPECT_EQ(c.grids[0].cols, room.cloud.grids[0].cols);
    for (size_t i = 0; i < c.size(); i += 97) EXPECT_LT((c.points[i] - room.cloud.points[i]).norm(), 2e-5) << data;
    // Angular steps estimated from the points: 0.5 deg between beams; between
    // rows the tilt step (0.3 deg) times |cos beam angle|, so the typical one is smaller.
    constexpr double kDeg = std::numbers::pi / 180;
    EXPECT_NEAR(c.grids[0].col_step_rad, 0.5 * kDeg, 0.1 * kDeg) << data;
    EXPECT_GT(c.grids[0].row_step_rad, 0.05 * kDeg) << data;
    EXPECT_LT(c.grids[0].row_step_rad, 0.35 * kDeg) << data;
  }
}

TEST(CloudIo, AnOrganisedPcdReconstructsToTheRoomsPlanes) {
  const Room room = ScanRoom();
  const Cloud c = ParsePcd(ToPcd(room.cloud, "binary_compressed"), "room.pcd");
  const Reconstruction r = ReconstructCloud(c, ReconOptions{});
  const eval::HooverScore h = eval::ScoreSegmentation(*room.ds.truth, TruthSurfaces(room.ds), c.points,
                                                      r.segmentation.label, r.segmentation.planes);
  EXPECT_EQ(h.true_regions, 3);
  EXPECT_EQ(h.correct, 3) << "over " << h.over << " under " << h.under << " missed " << h.missed << " noise " << h.noise
                          << " discarded " << h.discarded << " of " << h.returns;
}

// A sweep's grid as a binary PLY (float x y z, int scan beam), each point
// less `shift`.
std::string SweepPly(const Cloud& c, const Eigen::Vector3d& shift) {
  std::string out = "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(c.size()) +
                    "\nproperty float x\nproperty float y\nproperty float z\nproperty int scan\nproperty int beam\nend_header\n";
  for (size_t i = 0; i < c.size(); ++i) {
    const Eigen::Vector3f p = (c.points[i] - shift).cast<float>();
    const int32_t rc[2] = {c.row[i], c.col[i]};
    out.append(reinterpret_cast<const char*>(p.data()), 12);
    out.append(reinterpret_cast<const char*>(rc), 8);
  }
  return out;
}

// A PLY carries no viewpoint. A sweep written in a world frame, its sensor
// 1.5 m off the origin and 0.55 m above the floor the origin lies on, is seen
// from where its own scan lines meet, not from the origin (from which the
// floor lies edge-on): within 3 cm of the mean of the scan lines' origins
// (9 mm measured; the scanner sits 6 cm above its tilt axis, so the scan
// planes do not all meet in one point), and in its own frame at the origin;
// the room's planes come out alike.
TEST(CloudIo, APlySweepIsSeenFromWhereItsScanLinesMeet) {
  const Room room = ScanRoom(6, "[1.5, 0.4, 0]");
  const Dataset& ds = room.ds;
  const Cloud& truth = room.cloud;
  Eigen::Vector3d sensor = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < truth.size(); ++i) sensor += truth.Viewpoint(i);
  sensor /= static_cast<double>(truth.size());
  ASSERT_GT(sensor.norm(), 1.0);
  test::TempDir tmp;
  for (const Eigen::Vector3d& shift : {Eigen::Vector3d::Zero().eval(), sensor}) {
    test::WriteFile(tmp / "sweep.ply", SweepPly(truth, shift));
    const Cloud c = ReadCloudFile(tmp / "sweep.ply");
    ASSERT_TRUE(c.organised());
    ASSERT_EQ(c.viewpoints.size(), 1u);
    EXPECT_LT((c.viewpoints[0] - (sensor - shift)).norm(), 0.03) << c.viewpoints[0].transpose() << " against " << (sensor - shift).transpose();
    const Reconstruction r = ReconstructCloud(c, ReconOptions{});
    std::vector<Eigen::Vector3d> moved = truth.points;
    for (Eigen::Vector3d& p : moved) p -= shift;
    const eval::HooverScore h = eval::ScoreSegmentation(*ds.truth, TruthSurfaces(ds), moved, r.segmentation.label, r.segmentation.planes);
    EXPECT_EQ(h.correct, 3) << "shifted by " << shift.transpose() << ": over " << h.over << " under " << h.under << " missed "
                            << h.missed << " noise " << h.noise;
  }
}

// An organised PCD's VIEWPOINT left at the format's default (the origin,
// here on the floor 0.55 m under the sensor) is taken from where the grid's
// lines meet; a VIEWPOINT given otherwise is kept as given.
TEST(CloudIo, AnOrganisedPcdWithTheDefaultViewpointIsSeenFromItsGrid) {
  const Room room = ScanRoom();
  Eigen::Vector3d sensor = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < room.cloud.size(); ++i) sensor += room.cloud.Viewpoint(i);
  sensor /= static_cast<double>(room.cloud.size());
  ASSERT_GT(sensor.z(), 0.4);
  const Grid& g = room.cloud.grids.at(0);
  std::vector<Eigen::Vector3d> grid(static_cast<size_t>(g.rows) * g.cols, Eigen::Vector3d::Constant(std::nan("")));
  for (size_t k = 0; k < grid.size(); ++k)
    if (g.cell[k] >= 0) grid[k] = room.cloud.points[g.cell[k]];
  const Cloud found = ParsePcd(test::PcdOfGrid(g.rows, g.cols, grid, "binary"), "default.pcd");
  ASSERT_EQ(found.viewpoints.size(), 1u);
  EXPECT_LT((found.viewpoints[0] - sensor).norm(), 0.03) << found.viewpoints[0].transpose();
  const Eigen::Vector3d given(0.25, -0.5, 1.0);
  const Cloud kept = ParsePcd(test::PcdOfGrid(g.rows, g.cols, grid, "binary", given), "given.pcd");
  ASSERT_EQ(kept.viewpoints.size(), 1u);
  EXPECT_LT((kept.viewpoints[0] - given).norm(), 1e-6);
}

// Grids that are not a scanner's give no viewpoint: rows that are parallel
// slices at different heights (their planes never meet), every line of one
// flat wall (each a straight line: no plane), too few points.
TEST(CloudIo, AGridThatIsNotAScannersGivesNoViewpoint) {
  const int rows = 40, cols = 60;
  std::vector<Eigen::Vector3d> slices, wall;
  std::vector<int32_t> cell(rows * cols);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      cell[r * cols + c] = r * cols + c;
      slices.emplace_back(std::cos(c * 0.1) * (2 + r % 3), std::sin(c * 0.1) * (2 + c % 5), 0.05 * r);
      wall.emplace_back(3.0, 0.05 * c, 0.05 * r);
    }
  EXPECT_FALSE(EstimateGridViewpoint(slices, rows, cols, cell, Eigen::Vector3d::Zero()).has_value());
  EXPECT_FALSE(EstimateGridViewpoint(wall, rows, cols, cell, Eigen::Vector3d::Zero()).has_value());
  EXPECT_FALSE(EstimateGridViewpoint(wall, 2, 2, std::vector<int32_t>{0, 1, 2, 3}, Eigen::Vector3d::Zero()).has_value());
  EXPECT_FALSE(EstimateGridViewpoint(wall, rows, cols, std::vector<int32_t>(5, 0), Eigen::Vector3d::Zero()).has_value());
}

// Two vertices cannot ask for a grid of ten million cells (40 MB): refused,
// naming the file and the grid; the same two in a small grid read.
TEST(CloudIo, APlyGridFarLargerThanItsPointsIsRefused) {
  const std::string head =
      "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
      "property int scan\nproperty int beam\nend_header\n0 0 1 0 0\n";
  test::ExpectInputError([&] { ParsePlyCloud(head + "0 1 1 99999 99\n", "big.ply"); }, "big.ply: scan x beam grid too large (100000 x 100 for 2 points)");
  const Cloud small = ParsePlyCloud(head + "0 1 1 1 1\n", "small.ply");
  EXPECT_EQ(small.size(), 2u);
}

void ExpectCloudError(const std::string& text, const std::string& where) {
  test::ExpectInputError([&] { ParsePcd(text, "bad.pcd"); }, where);
}

TEST(CloudIo, MalformedPcdAndXyzNameTheLineOrByte) {
  ExpectCloudError("VERSION 0.7\nFIELDS x y\nSIZE 4 4\nTYPE F F\nWIDTH 1\nDATA ascii\n1 2\n", "bad.pcd:6: FIELDS must include x, y and z");
  ExpectCloudError("VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n", "one entry per field");
  ExpectCloudError("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 1\nDATA ascii\n1 2 3\n", "file ends after 1 of 2 points");
  ExpectCloudError("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nDATA binary\n" + std::string(20, '\0'),
                   "binary data ends after 1 of 2 points (truncated)");
  ExpectCloudError("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nDATA binary_compressed\n" + std::string("\x05\0\0\0\x0c\0\0\0", 8) + "\x01",
                   "compressed data truncated");
  ExpectCloudError("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nDATA zip\n", "unknown DATA 'zip'");
  // A header that claims far more points than the file holds fails before allocating them.
  ExpectCloudError("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 4000000000\nDATA ascii\n1 2 3\n", "cannot fit");
  ExpectCloudError("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 4000000000\nDATA binary\n", "(truncated)");
  test::ExpectInputError([] { ParseXyz("1 2 3\n4 5\n", "bad.xyz"); }, "bad.xyz:2:");
  test::ExpectInputError([] { ParseXyz("1 2 3\n4 five 6\n", "bad.xyz"); }, "bad.xyz:2:");
  const Cloud xyz = ParseXyz("# x y z intensity\n1 2 3 0.5\n4 5 6 0.7\n", "ok.xyz");
  ASSERT_EQ(xyz.size(), 2u);
  EXPECT_EQ(xyz.points[1], Eigen::Vector3d(4, 5, 6));
  EXPECT_FALSE(xyz.organised());
}

// One rule for points that are not finite, in every reader: left out and
// counted (docs/dataset.md); the file is not refused for them.
TEST(CloudIo, PointsThatAreNotFiniteAreLeftOutAndCountedInEveryFormat) {
  test::TempDir tmp;
  test::WriteFile(tmp / "c.ply", "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
                                 "end_header\n0 0 0\n1 0 0\nnan 1 0\n0 1 inf\n");
  const Cloud ply = ReadCloudFile(tmp / "c.ply");
  EXPECT_EQ(ply.size(), 2u);
  EXPECT_EQ(ply.non_finite_skipped, 2u);
  EXPECT_EQ(ply.points[1], Eigen::Vector3d(1, 0, 0));
  const Cloud xyz = ParseXyz("1 2 3\nnan 2 3\n4 5 6\n-inf 0 0\n", "c.xyz");
  EXPECT_EQ(xyz.size(), 2u);
  EXPECT_EQ(xyz.non_finite_skipped, 2u);
  const Cloud pcd = ParsePcd("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 3\nHEIGHT 1\nDATA ascii\n1 2 3\nnan nan nan\n4 5 6\n", "c.pcd");
  EXPECT_EQ(pcd.size(), 2u);
  EXPECT_EQ(pcd.non_finite_skipped, 1u);
  // A file of nothing but such points has nothing to reconstruct.
  test::ExpectInputError([] { ParseXyz("nan nan nan\n", "n.xyz"); }, "n.xyz: no points (1 not finite)");
  // The message of a word that is no number at all has no doubled separators.
  test::WriteFile(tmp / "w.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
                                 "end_header\n0 zero 0\n");
  try {
    ReadCloudFile(tmp / "w.ply");
    ADD_FAILURE();
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("w.ply:8: expected y (a number), found 'zero'"), std::string::npos) << m;
    EXPECT_EQ(m.find(": :"), std::string::npos) << m;
  }
}

}  // namespace
}  // namespace envrecon
