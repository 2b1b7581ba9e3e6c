#include <gtest/gtest.h>

#include <numbers>
#include <random>

#include "recon/data/dataset.h"
#include "recon/base/error.h"
#include "tests/support/test_support.h"

namespace envrecon {
namespace {

using test::ReadFile;
using test::TempDir;
using test::WriteFile;

// A dataset with every field set to seeded random values.
Dataset RandomDataset(uint64_t seed, bool with_truth) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  Dataset ds;
  ds.created_by = "test " + std::to_string(seed);
  ds.rig.scanner.fov_rad = 100 * std::numbers::pi / 180;
  ds.rig.scanner.resolution_rad = 0.25 * std::numbers::pi / 180;
  ds.rig.scanner.interlace = 4;
  ds.rig.scanner.units = RangeUnits::kCentimetre;
  ds.rig.scanner.revolution_period_s = 0.0133 + 1e-5 * u(rng);
  ds.rig.tilt.axis_in_tilt = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
  ds.rig.tilt.robot_from_tilt = MakePose({u(rng), u(rng), u(rng)}, u(rng), u(rng), u(rng));
  ds.rig.tilt.tilt_from_scanner = MakePose({u(rng), u(rng), u(rng)}, u(rng), u(rng), u(rng));
  ds.rig.tilt.step_rad = 0.001 + 1e-4 * u(rng);
  auto random_camera = [&] {
    PanTiltInfo c;
    c.camera = {500 + u(rng), 500 + u(rng), 320 + u(rng), 240 + u(rng), 0.1 * u(rng), 0.01 * u(rng), 640, 480};
    c.scanner_from_ptu = MakePose({u(rng), u(rng), u(rng)}, u(rng), u(rng), u(rng));
    c.head_from_camera = MakePose({u(rng), u(rng), u(rng)}, u(rng), u(rng), u(rng));
    return c;
  };
  ds.rig.camera = random_camera();
  const int beams = ds.rig.scanner.Beams();
  GroundTruth gt;
  gt.scene_file = "ground_truth/scene/x.yaml";
  for (int s = 0; s < 3; ++s) gt.surfaces.push_back({s, "surf" + std::to_string(s), s < 2, s < 2 ? s : -1, "m"});
  for (int p = 0; p < 2; ++p)
    gt.planes.push_back({p, "plane" + std::to_string(p), Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized(), u(rng),
                         {p}, {{{u(rng), u(rng), u(rng)}, {u(rng), u(rng), u(rng)}, {u(rng), u(rng), u(rng)}}}});
  for (int s = 0; s < 2; ++s) {
    Station st;
    st.name = "st_" + std::to_string(s);
    st.world_from_robot = MakePose({10 * u(rng), 10 * u(rng), u(rng)}, 3 * u(rng));
    st.pose_source = s == 0 ? PoseSource::kGroundTruth : PoseSource::kOdometry;
    StationTruth truth;
    truth.world_from_robot = MakePose({u(rng), u(rng), u(rng)}, u(rng));
    double t = 100 * std::abs(u(rng));
    for (uint32_t k = 0; k < 7; ++k) {
      ScanLine line;
      line.index = k;
      line.t_s = t += 0.05 * std::abs(u(rng));
      line.tilt_commanded_rad = u(rng);
      line.tilt_measured_start_rad = u(rng);
      line.tilt_measured_end_rad = u(rng);
      TruthLine tl;
      tl.tilt_true_start_rad = u(rng);
      tl.tilt_true_end_rad = u(rng);
      for (int j = 0; j < beams; ++j) {
        line.raw.push_back(static_cast<uint16_t>(rng() & 0xFFFF));
        tl.surface.push_back(static_cast<int32_t>(rng() % 4) - 1);
        tl.range_m.push_back(static_cast<float>(40 * std::abs(u(rng))));
        tl.mixed.push_back(static_cast<uint8_t>(rng() & 1));
      }
      st.lines.push_back(std::move(line));
      truth.lines.push_back(std::move(tl));
    }
    for (int k = 0; k < 3; ++k) {
      st.shots.push_back({"images/" + st.name + "_" + std::to_string(k) + ".png", t + k, u(rng), u(rng), u(rng)});
      truth.shots.push_back({MakePose({u(rng), u(rng), u(rng)}, u(rng), u(rng), u(rng)), 1 + 0.5 * u(rng)});
    }
    ds.stations.push_back(std::move(st));
    gt.stations.push_back(std::move(truth));
  }
  gt.camera = random_camera();
  if (with_truth) ds.truth = std::move(gt);
  return ds;
}

void ExpectPoseEq(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  EXPECT_LT((a.matrix() - b.matrix()).cwiseAbs().maxCoeff(), 1e-14);
}

void WriteWithScene(const Dataset& ds, const std::filesystem::path& dir) {
  if (ds.truth) WriteFile(dir / ds.truth->scene_file, "scene");
  WriteDataset(ds, dir);
}

TEST(Dataset, RoundTripsEveryField) {
  for (uint64_t seed : {1u, 2u, 3u}) {
    TempDir tmp;
    const Dataset in = RandomDataset(seed, true);
    WriteWithScene(in, tmp.path());
    const Dataset out = ReadDataset(tmp.path());
    EXPECT_EQ(out.format_version, kDatasetFormatVersion);
    EXPECT_EQ(out.created_by, in.created_by);
    EXPECT_EQ(out.rig.scanner.model, in.rig.scanner.model);
    EXPECT_EQ(out.rig.scanner.fov_rad, in.rig.scanner.fov_rad);
    EXPECT_EQ(out.rig.scanner.resolution_rad, in.rig.scanner.resolution_rad);
    EXPECT_EQ(out.rig.scanner.units, in.rig.scanner.units);
    EXPECT_EQ(out.rig.scanner.revolution_period_s, in.rig.scanner.revolution_period_s);
    EXPECT_EQ(out.rig.scanner.interlace, in.rig.scanner.interlace);
    EXPECT_LT((out.rig.tilt.axis_in_tilt - in.rig.tilt.axis_in_tilt).norm(), 1e-15);
    ExpectPoseEq(out.rig.tilt.robot_from_tilt, in.rig.tilt.robot_from_tilt);
    ExpectPoseEq(out.rig.tilt.tilt_from_scanner, in.rig.tilt.tilt_from_scanner);
    EXPECT_EQ(out.rig.tilt.step_rad, in.rig.tilt.step_rad);
    ASSERT_EQ(out.stations.size(), in.stations.size());
    for (size_t s = 0; s < in.stations.size(); ++s) {
      const Station &a = in.stations[s], &b = out.stations[s];
      EXPECT_EQ(a.name, b.name);
      EXPECT_EQ(a.pose_source, b.pose_source);
      ExpectPoseEq(a.world_from_robot, b.world_from_robot);
      ASSERT_EQ(a.lines.size(), b.lines.size());
      for (size_t k = 0; k < a.lines.size(); ++k) {
        EXPECT_EQ(a.lines[k].index, b.lines[k].index);
        EXPECT_EQ(a.lines[k].t_s, b.lines[k].t_s);  // exact: shortest round-trip text
        EXPECT_EQ(a.lines[k].tilt_commanded_rad, b.lines[k].tilt_commanded_rad);
        EXPECT_EQ(a.lines[k].tilt_measured_start_rad, b.lines[k].tilt_measured_start_rad);
        EXPECT_EQ(a.lines[k].tilt_measured_end_rad, b.lines[k].tilt_measured_end_rad);
        EXPECT_EQ(a.lines[k].raw, b.lines[k].raw);
      }
      ASSERT_EQ(a.shots.size(), b.shots.size());
      for (size_t k = 0; k < a.shots.size(); ++k) {
        EXPECT_EQ(a.shots[k].file, b.shots[k].file);
        EXPECT_EQ(a.shots[k].t_s, b.shots[k].t_s);
        EXPECT_EQ(a.shots[k].pan_rad, b.shots[k].pan_rad);
        EXPECT_EQ(a.shots[k].tilt_rad, b.shots[k].tilt_rad);
        EXPECT_EQ(a.shots[k].scanner_tilt_rad, b.shots[k].scanner_tilt_rad);
      }
      const StationTruth &ta = in.truth->stations[s], &tb = out.truth->stations[s];
      ExpectPoseEq(ta.world_from_robot, tb.world_from_robot);
      ASSERT_EQ(ta.shots.size(), tb.shots.size());
      for (size_t k = 0; k < ta.shots.size(); ++k) {
        ExpectPoseEq(ta.shots[k].world_from_camera, tb.shots[k].world_from_camera);
        EXPECT_EQ(ta.shots[k].gain, tb.shots[k].gain);
      }
      for (size_t k = 0; k < ta.lines.size(); ++k) {
        EXPECT_EQ(ta.lines[k].tilt_true_start_rad, tb.lines[k].tilt_true_start_rad);
        EXPECT_EQ(ta.lines[k].tilt_true_end_rad, tb.lines[k].tilt_true_end_rad);
        EXPECT_EQ(ta.lines[k].surface, tb.lines[k].surface);
        EXPECT_EQ(ta.lines[k].range_m, tb.lines[k].range_m);
        EXPECT_EQ(ta.lines[k].mixed, tb.lines[k].mixed);
      }
    }
    const GroundTruth &ga = *in.truth, &gb = *out.truth;
    EXPECT_EQ(ga.scene_file, gb.scene_file);
    for (const auto& [x, y] : {std::pair{&*in.rig.camera, &*out.rig.camera}, std::pair{&*ga.camera, &*gb.camera}}) {
      const PinholeCamera &c = x->camera, &d = y->camera;
      EXPECT_EQ(std::vector<double>({c.fx, c.fy, c.cx, c.cy, c.k1, c.k2}), std::vector<double>({d.fx, d.fy, d.cx, d.cy, d.k1, d.k2}));
      EXPECT_EQ(c.width, d.width);
      EXPECT_EQ(c.height, d.height);
      ExpectPoseEq(x->scanner_from_ptu, y->scanner_from_ptu);
      ExpectPoseEq(x->head_from_camera, y->head_from_camera);
    }
    ASSERT_EQ(ga.surfaces.size(), gb.surfaces.size());
    for (size_t i = 0; i < ga.surfaces.size(); ++i) {
      EXPECT_EQ(ga.surfaces[i].name, gb.surfaces[i].name);
      EXPECT_EQ(ga.surfaces[i].planar, gb.surfaces[i].planar);
      EXPECT_EQ(ga.surfaces[i].plane_id, gb.surfaces[i].plane_id);
      EXPECT_EQ(ga.surfaces[i].material, gb.surfaces[i].material);
    }
    ASSERT_EQ(ga.planes.size(), gb.planes.size());
    for (size_t i = 0; i < ga.planes.size(); ++i) {
      EXPECT_EQ(ga.planes[i].name, gb.planes[i].name);
      EXPECT_EQ(ga.planes[i].normal, gb.planes[i].normal);
      EXPECT_EQ(ga.planes[i].d, gb.planes[i].d);
      EXPECT_EQ(ga.planes[i].surfaces, gb.planes[i].surfaces);
      EXPECT_EQ(ga.planes[i].polygons, gb.planes[i].polygons);
    }
  }
}

TEST(Dataset, WithoutTruthReadsBackWithoutTruth) {
  TempDir tmp;
  WriteWithScene(RandomDataset(7, false), tmp.path());
  EXPECT_FALSE(ReadDataset(tmp.path()).truth.has_value());
}

// Read without its ground truth (as reconstruction reads it), a dataset
// with truth comes back as the same scans, stations and rig, without the
// truth; its truth files are not read at all, so one that is missing stops
// the full read but not this one.
TEST(Dataset, ReadWithoutTheGroundTruthIsTheSameScansWithoutIt) {
  TempDir tmp;
  const Dataset in = RandomDataset(5, true);
  WriteWithScene(in, tmp.path());
  const Dataset full = ReadDataset(tmp.path()), bare = ReadDataset(tmp.path(), {.ground_truth = false});
  ASSERT_TRUE(full.truth.has_value());
  EXPECT_FALSE(bare.truth.has_value());
  ASSERT_EQ(bare.stations.size(), full.stations.size());
  for (size_t s = 0; s < full.stations.size(); ++s) {
    EXPECT_EQ(bare.stations[s].name, full.stations[s].name);
    ExpectPoseEq(bare.stations[s].world_from_robot, full.stations[s].world_from_robot);
    ASSERT_EQ(bare.stations[s].lines.size(), full.stations[s].lines.size());
    for (size_t l = 0; l < full.stations[s].lines.size(); ++l) {
      EXPECT_EQ(bare.stations[s].lines[l].raw, full.stations[s].lines[l].raw);
      EXPECT_EQ(bare.stations[s].lines[l].tilt_measured_start_rad, full.stations[s].lines[l].tilt_measured_start_rad);
    }
    EXPECT_EQ(bare.stations[s].shots.size(), full.stations[s].shots.size());
  }
  EXPECT_EQ(bare.rig.scanner.Beams(), full.rig.scanner.Beams());
  std::filesystem::remove(tmp / "ground_truth/st_1.truth");
  EXPECT_THROW(ReadDataset(tmp.path()), InputError);
  EXPECT_FALSE(ReadDataset(tmp.path(), {.ground_truth = false}).truth.has_value());
}

// Writes a valid dataset, lets `corrupt` damage it, expects an error naming `where`.
void ExpectRejected(const std::function<void(const std::filesystem::path&)>& corrupt, const std::string& where,
                    const std::string& what) {
  TempDir tmp;
  WriteWithScene(RandomDataset(11, true), tmp.path());
  corrupt(tmp.path());
  try {
    ReadDataset(tmp.path());
    ADD_FAILURE() << "accepted a dataset that should fail at " << where;
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(where), std::string::npos) << msg;
    EXPECT_NE(msg.find(what), std::string::npos) << msg;
  }
}

void Replace(const std::filesystem::path& p, const std::string& from, const std::string& to) {
  std::string s = ReadFile(p);
  const size_t at = s.find(from);
  ASSERT_NE(at, std::string::npos) << from;
  s.replace(at, from.size(), to);
  WriteFile(p, s);
}

TEST(Dataset, RejectsATruncatedScanFileNamingTheLine) {
  ExpectRejected(
      [](const std::filesystem::path& d) {
        std::string s = ReadFile(d / "scans/st_0.scan");
        WriteFile(d / "scans/st_0.scan", s.substr(0, s.size() - 500));
      },
      "scans/st_0.scan:9:", "truncated");
}

TEST(Dataset, RejectsInconsistentParts) {
  ExpectRejected([](const auto& d) { Replace(d / "manifest.json", "\"fov_rad\"", "\"fov_radx\""); },
                 "manifest.json: rig.scanner.fov_rad", "missing");
  ExpectRejected([](const auto& d) { Replace(d / "manifest.json", "\"version\": 2", "\"version\": 3"); },
                 "manifest.json: version", "format version 3");
  ExpectRejected([](const auto& d) { Replace(d / "manifest.json", "\"version\": 2", "\"version\": 1"); },
                 "manifest.json: images", "format version 1 has no images");
  ExpectRejected([](const auto& d) { Replace(d / "manifest.json", "images/st_0_1.png", "images/../x.png"); },
                 "manifest.json: images[1].file", "is not images/NAME.png");
  ExpectRejected([](const auto& d) { Replace(d / "manifest.json", "\"station\": \"st_1\"", "\"station\": \"nowhere\""); },
                 "manifest.json: images[3].station", "no station 'nowhere'");
  ExpectRejected([](const auto& d) { Replace(d / "manifest.json", "\"model\": \"opencv_pinhole_radial\"", "\"model\": \"fisheye\""); },
                 "manifest.json: rig.camera.model", "expected");
  ExpectRejected([](const auto& d) { Replace(d / "manifest.json", "\"lines\": 7", "\"lines\": 8"); },
                 "manifest.json: stations[0].lines", "manifest says 8 lines");
  ExpectRejected([](const auto& d) { Replace(d / "manifest.json", "\"beams\": 401", "\"beams\": 400"); },
                 "rig.scanner.beams", "disagrees");
  ExpectRejected([](const auto& d) { Replace(d / "manifest.json", "\"range_units\": \"cm\"", "\"range_units\": \"in\""); },
                 "rig.scanner.range_units", "expected \"mm\" or \"cm\"");
  ExpectRejected([](const auto& d) { Replace(d / "scans/st_1.scan", "\n3 ", "\n4 "); }, "scans/st_1.scan:6:",
                 "out of sequence");
  ExpectRejected([](const auto& d) { Replace(d / "scans/st_1.scan", " 401 ", " 400 "); }, "scans/st_1.scan:3:",
                 "disagrees with the manifest's 401 beams");
  ExpectRejected([](const auto& d) { Replace(d / "scans/st_0.scan", "envrecon-scan 1", "envrecon-scan 9"); },
                 "scans/st_0.scan:1:", "format version 9");
  ExpectRejected([](const auto& d) { std::filesystem::remove(d / "ground_truth/st_1.truth"); },
                 "ground_truth/st_1.truth", "cannot open");
  ExpectRejected([](const auto& d) { Replace(d / "ground_truth/planes.json", "\"plane_id\": 1", "\"plane_id\": 0"); },
                 "planes.json: planes[1].surfaces[0]", "does not name this plane");
  ExpectRejected([](const auto& d) { Replace(d / "manifest.json", "\"translation_m\": [", "\"translation_m\": [\"x\", "); },
                 "rig.tilt.robot_from_tilt.translation_m", "expected 3 numbers");
  ExpectRejected([](const auto& d) { WriteFile(d / "manifest.json", "{\"format\": \"envrecon-dataset\", "); },
                 "manifest.json: byte", "invalid JSON");
}

TEST(Dataset, RejectsARangeWordThatIsNotANumber) {
  ExpectRejected(
      [](const auto& d) {
        std::string s = ReadFile(d / "scans/st_0.scan");
        const size_t line3 = s.find("\n2 ");
        const size_t last_space = s.find('\n', line3 + 1);
        s.insert(last_space, "x");
        WriteFile(d / "scans/st_0.scan", s);
      },
      "scans/st_0.scan:5:", "expected range word");
}

TEST(Dataset, RefusesToWriteAnInconsistentDataset) {
  Dataset ds = RandomDataset(5, true);
  ds.stations[1].lines[2].raw.pop_back();
  TempDir tmp;
  EXPECT_THROW(WriteDataset(ds, tmp.path()), InputError);
  EXPECT_FALSE(std::filesystem::exists(tmp / "manifest.json"));
}

}  // namespace
}  // namespace envrecon

namespace envrecon {
namespace {

// docs/dataset.md's worked example writes a dataset by hand; it must read
// back, and its points (by the documented beam geometry) lie on its wall.
TEST(DatasetDocs, TheHandWrittenExampleReadsBackOntoItsWall) {
  test::TempDir tmp;
  const std::string cmd =
      "python3 " + std::string(ENVRECON_SOURCE_DIR) + "/docs/examples/make_dataset.py " + (tmp / "ds").string();
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const Dataset ds = ReadDataset(tmp / "ds");
  ASSERT_EQ(ds.stations.size(), 1u);
  ASSERT_EQ(ds.stations[0].lines.size(), 3u);
  const ScannerInfo& sc = ds.rig.scanner;
  EXPECT_EQ(sc.Beams(), 101);
  int points = 0;
  for (const ScanLine& line : ds.stations[0].lines) {
    const Eigen::Isometry3d w = ds.stations[0].world_from_robot * RobotFromScanner(ds.rig.tilt, line.tilt_measured_start_rad);
    for (int j = 0; j < sc.Beams(); ++j) {
      const DecodedRange r = DecodeRange(line.raw[j], sc.units);
      ASSERT_TRUE(r.valid);
      const Eigen::Vector3d p = w * (r.range_m * BeamDirectionInScanner(sc.BeamAngle(j)));
      EXPECT_NEAR(p.x(), 2.0, 0.0005 + 1e-9);
      ++points;
    }
  }
  EXPECT_EQ(points, 303);
}

}  // namespace
}  // namespace envrecon
