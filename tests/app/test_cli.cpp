// End to end through the real envrecon binary.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <limits>
#include <numbers>
#include <sstream>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "eval/settings.h"
#include "recon/data/cloud.h"
#include "recon/data/dataset.h"
#include "recon/base/error.h"
#include "recon/io/image_io.h"
#include "recon/io/ply.h"
#include "recon/calib/planar_calib.h"
#include "recon/calib/tsai.h"
#include "hw/lms2xx.h"
#include "sim/scene_generate.h"
#include "sim/scene_io.h"
#include "sim/simulate.h"
#include "sim/target.h"
#include "tests/support/cli.h"
#include "tests/support/test_support.h"

namespace envrecon {
namespace {

using test::ReadFile;
using test::TempDir;
using test::WriteFile;

using Result = test::CliResult;
using test::RunCli;

using test::kSmallScene;

TEST(Cli, SimulateWritesADatasetThatReadsBackWithItsProvenance) {
  TempDir tmp;
  WriteFile(tmp / "small.yaml", kSmallScene);
  const Result r = RunCli("simulate " + (tmp / "small.yaml").string() + " -o " + (tmp / "ds").string() +
                       " --seed 5 --set tilt.steps=120 --set laser.fov_deg=100 --set camera.enabled=false --quiet");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("wrote"), std::string::npos);
  const Dataset ds = ReadDataset(tmp / "ds");
  ASSERT_EQ(ds.stations.size(), 2u);
  EXPECT_EQ(ds.stations[0].lines.size(), 120u);
  EXPECT_EQ(ds.rig.scanner.Beams(), 201);
  ASSERT_TRUE(ds.truth.has_value());
  EXPECT_EQ(ds.truth->planes.size(), 2u);
  EXPECT_TRUE(std::filesystem::exists(tmp / "ds" / ds.truth->scene_file));
  const auto run = nlohmann::json::parse(ReadFile(tmp / "ds" / "run.json"));
  EXPECT_EQ(run["seed"], 5);
  EXPECT_EQ(run["config"]["tilt.steps"], 120);
  EXPECT_DOUBLE_EQ(run["config"]["laser.fov_deg"].get<double>(), 100.0);
  EXPECT_EQ(run["versions"]["embree"], "3.13.5");
  // Same seed, same bytes.
  ASSERT_EQ(RunCli("simulate " + (tmp / "small.yaml").string() + " -o " + (tmp / "ds2").string() +
                " --seed 5 --set tilt.steps=120 --set laser.fov_deg=100 --set camera.enabled=false --quiet").code, 0);
  EXPECT_EQ(ReadFile(tmp / "ds/scans/a.scan"), ReadFile(tmp / "ds2/scans/a.scan"));
}

TEST(Cli, BadInputGetsOneClearLineAndANonzeroExit) {
  TempDir tmp;
  WriteFile(tmp / "bad.yaml", "envrecon_scene: 1\nname: x\nmaterials: []\nobjects:\n  - {type: box, name: b}\n");
  Result r = RunCli("simulate " + (tmp / "bad.yaml").string() + " -o " + (tmp / "o").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("bad.yaml:5:"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(tmp / "o" / "manifest.json"));

  WriteFile(tmp / "ok.yaml", kSmallScene);
  r = RunCli("simulate " + (tmp / "ok.yaml").string() + " -o " + (tmp / "o").string() + " --set laser.fov_deg=90");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("field of view must be 180 or 100"), std::string::npos) << r.out;
  r = RunCli("simulate " + (tmp / "ok.yaml").string() + " -o " + (tmp / "o").string() + " --set laser.nosuch=1");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("unknown key 'laser.nosuch'"), std::string::npos) << r.out;
  r = RunCli("simulate " + (tmp / "ok.yaml").string() + " -o " + (tmp / "o").string() + " --set tilt.steps=many");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("tilt.steps: expected an integer"), std::string::npos) << r.out;
  r = RunCli("simulate " + (tmp / "missing.yaml").string() + " -o " + (tmp / "o").string());
  EXPECT_EQ(r.code, 1);  // a file that is not there is bad input, named
  EXPECT_NE(r.out.find("missing.yaml"), std::string::npos) << r.out;
  // A value the option structs refuse is named by the key the user typed.
  r = RunCli("simulate " + (tmp / "ok.yaml").string() + " -o " + (tmp / "o").string() + " --set laser.noise_sigma_mm=-1");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("laser.noise_sigma_mm must be"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("laser.noise_sigma_m "), std::string::npos) << r.out;
  r = RunCli("simulate " + (tmp / "ok.yaml").string() + " -o " + (tmp / "o").string() + " --set laser.noise_sigma_mm=1e300");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("beyond any meaningful value"), std::string::npos) << r.out;
  // A negative seed is refused, not taken as 2^64 - 1.
  r = RunCli("simulate " + (tmp / "ok.yaml").string() + " -o " + (tmp / "o").string() + " --seed -1");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("--seed"), std::string::npos) << r.out;
  EXPECT_EQ(RunCli("scene generate --seed -3 -o " + (tmp / "g.yaml").string()).code, 2);
  // An option the parser does not know: 2, with its message (not the parser's own code).
  EXPECT_EQ(RunCli("reconstruct --frobnicate").code, 2);
  // Every command takes -q.
  for (const char* cmd : {"simulate", "reconstruct", "evaluate", "run", "calibrate", "target", "decode", "acquire", "emulate",
                          "scene generate", "scene check"})
    EXPECT_NE(RunCli(std::string(cmd) + " --help").out.find("-q,--quiet"), std::string::npos) << cmd;
  EXPECT_NE(RunCli("--help").out.find("Exit codes: 0 done; 1 bad input"), std::string::npos);

  // A folder with someone else's files is never written into.
  WriteFile(tmp / "theirs" / "notes.txt", "keep me");
  r = RunCli("simulate " + (tmp / "ok.yaml").string() + " -o " + (tmp / "theirs").string() + " --set tilt.steps=5 -q");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("not written by envrecon"), std::string::npos) << r.out;
  EXPECT_EQ(ReadFile(tmp / "theirs" / "notes.txt"), "keep me");

  WriteFile(tmp / "cfg.yaml", "laser:\n  fov_deg: 100\n  typo_key: 3\n");
  r = RunCli("simulate " + (tmp / "ok.yaml").string() + " -o " + (tmp / "o").string() + " --config " + (tmp / "cfg.yaml").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("cfg.yaml:3: unknown setting 'laser.typo_key'"), std::string::npos) << r.out;
  // A key that is a list is refused at its line, not an unexplained YAML exception.
  WriteFile(tmp / "cfg.yaml", "laser:\n  ? [a, b]\n  : 3\n");
  r = RunCli("simulate " + (tmp / "ok.yaml").string() + " -o " + (tmp / "o").string() + " --config " + (tmp / "cfg.yaml").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("cfg.yaml:2: expected names and values"), std::string::npos) << r.out;
}

TEST(Cli, HelpExplainsEveryCommandAndSetting) {
  Result r = RunCli("--help");
  EXPECT_EQ(r.code, 0);
  for (const char* cmd : {"simulate", "run", "scene"}) EXPECT_NE(r.out.find(cmd), std::string::npos) << cmd;
  r = RunCli("simulate --help");
  EXPECT_EQ(r.code, 0);
  for (const auto& key : eval::ConfigKeys())
    if (key.scope & eval::kSimulation) {
      EXPECT_NE(r.out.find(key.key), std::string::npos) << key.key;
    }
  EXPECT_NE(RunCli("scene generate --help").out.find("--clutter"), std::string::npos);
  EXPECT_NE(RunCli("").code, 0);
}

TEST(Cli, SceneGenerateWritesAScenethatSimulates) {
  TempDir tmp;
  Result r = RunCli("scene generate --seed 3 --doors 2 --pillars 1 --clutter 2 --round 2 -o " + (tmp / "c.yaml").string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(sim::LoadScene((tmp / "c.yaml").string()).objects.size(),
            sim::GenerateCorridor({.doors = 2, .pillars = 1, .clutter = 2, .round = 2}, 3).objects.size());
  r = RunCli("scene check " + (tmp / "c.yaml").string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("plane"), std::string::npos);
  r = RunCli("scene generate --seed 3 --round -1 -o " + (tmp / "bad.yaml").string());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("--round"), std::string::npos) << r.out;
  r = RunCli("simulate " + (tmp / "c.yaml").string() + " -o " + (tmp / "ds").string() + " --set tilt.steps=20 --set camera.enabled=false -q");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(ReadDataset(tmp / "ds").stations.size(), 2u);
}

// The robot drives from s0 to s1 in MuJoCo, the dataset gets its wheel
// odometry (5% and 2 deg off), reconstruct registers the stations and the
// merged model scores as with true poses; evaluate reports the pose errors.
TEST(Cli, DrivenRobotWithWheelOdometryIsRegisteredEndToEnd) {
  TempDir tmp;
  const Result r = RunCli("run -o " + (tmp / "out").string() +
                          " --set robot.enabled=true --set odometry.enabled=true --set camera.enabled=false"
                          " --set tilt.steps=250 --set tilt.step_deg=0.36 -q");
  ASSERT_EQ(r.code, 0) << r.out;
  const Dataset ds = ReadDataset(tmp / "out");
  ASSERT_EQ(ds.stations.size(), 2u);
  EXPECT_EQ(ds.stations[1].pose_source, PoseSource::kOdometry);
  const auto reg = nlohmann::json::parse(ReadFile(tmp / "out" / "recon" / "registration.json"));
  EXPECT_TRUE(reg["stations"][1]["success"].get<bool>()) << reg.dump(1);
  const auto m = nlohmann::json::parse(ReadFile(tmp / "out" / "metrics.json"));
  const auto& poses = m["poses"];
  EXPECT_TRUE(poses["registered"].get<bool>());
  EXPECT_GT(poses["max_translation_error_before_m"].get<double>(), 0.15);
  EXPECT_GT(poses["max_rotation_error_before_deg"].get<double>(), 1.5);
  // Bounded by the simulated device's systematic range error (docs/registration.md).
  EXPECT_LT(poses["max_translation_error_after_m"].get<double>(), 0.035);
  EXPECT_LT(poses["max_rotation_error_after_deg"].get<double>(), 0.4);
  const auto& planes = m["planes"];
  EXPECT_GE(planes["correct"].get<int>(), 11);
  EXPECT_EQ(planes["over_segmented"].get<int>(), 0);  // no wall counted twice
  // Evaluating the reconstruction again gives the same pose errors.
  ASSERT_EQ(RunCli("evaluate " + (tmp / "out").string() + " " + (tmp / "out" / "recon").string() + " -o " +
                   (tmp / "ev").string()).code, 0);
  const auto ev = nlohmann::json::parse(ReadFile(tmp / "ev" / "metrics.json"));
  EXPECT_DOUBLE_EQ(ev["poses"]["max_translation_error_after_m"].get<double>(),
                   poses["max_translation_error_after_m"].get<double>());
}

TEST(Cli, RunWritesAReportBesideTheDataset) {
  TempDir tmp;
  const Result r = RunCli("run -o " + (tmp / "out").string() +
                          " --set tilt.steps=100 --set camera.pans=4 --set camera.tilts=2 --set camera.calibration_views=8"
                          " --set camera.pointing_error_deg=0.3 -q");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("results: "), std::string::npos);
  const std::string report = ReadFile(tmp / "out" / "report.md");
  EXPECT_NE(report.find("cartif_corridor"), std::string::npos);
  const auto m = nlohmann::json::parse(ReadFile(tmp / "out" / "metrics.json"));
  EXPECT_GT(m["scan"]["returns"].get<long>(), 10000);
  EXPECT_EQ(ReadDataset(tmp / "out").stations.size(), 2u);
  // The webcam's photographs textured the model, in every format, and were scored.
  for (const char* f : {"model.obj", "model.mtl", "model.glb", "textures"})
    EXPECT_TRUE(std::filesystem::exists(tmp / "out" / "recon" / f)) << f;
  EXPECT_GT(m["texture"]["textured_texels"].get<long>(), 0);
  EXPECT_NE(report.find("## Textures against the true textures"), std::string::npos);
  // The rig's camera was calibrated from rendered target photographs, and
  // scored against the true one (eight views here; twenty by default).
  const auto& cc = m["camera_calibration"];
  EXPECT_EQ(cc["views_used"].get<int>(), 8);
  EXPECT_LT(std::abs(cc["fx_relative_error"].get<double>()), 0.01);
  EXPECT_LT(std::abs(cc["cx_error_px"].get<double>()), 2.0);
  EXPECT_LT(cc["reprojection_rms_px"].get<double>(), 0.3);
  EXPECT_NE(report.find("## Camera calibration against the true camera"), std::string::npos);
  // Mosaics of neighbouring photographs scored against the true homographies:
  // the LM alignment improves on the rough 4-point start.
  const auto& mo = m["mosaic"];
  ASSERT_GT(mo["pairs_scored"].get<int>(), 0);
  int good = 0;
  for (const auto& p : mo["pairs"]) good += p["rms_px"].get<double>() < 0.3 ? 1 : 0;
  EXPECT_GE(2 * good, mo["pairs_scored"].get<int>());
  EXPECT_LT(mo["rms_px"].get<double>(), mo["start_rms_px"].get<double>());
  // The pan-tilt unit pointed 0.3 deg off (1 sigma): the texturing refined
  // the photographs' orientations by aligning them, and they are nearer the truth.
  const auto& vo = m["view_orientations"];
  EXPECT_GT(vo["pairs_used"].get<int>(), 0);
  EXPECT_GT(vo["rms_error_before_deg"].get<double>(), 0.2);
  EXPECT_LT(vo["rms_error_after_deg"].get<double>(), 0.7 * vo["rms_error_before_deg"].get<double>());
  EXPECT_TRUE(std::filesystem::exists(tmp / "out" / "recon" / "views.json"));
  EXPECT_NE(ReadDataset(tmp / "out").rig.camera->camera.fx, 500.0);  // the calibrated focal length, not the true one
  // Running again replaces our own earlier output, leaving nothing stale.
  WriteFile(tmp / "out" / "recon" / "stale.txt", "from an earlier run");
  EXPECT_EQ(RunCli("run -o " + (tmp / "out").string() + " --set tilt.steps=10 --set camera.enabled=false -q").code, 0);
  EXPECT_EQ(ReadDataset(tmp / "out").stations[0].lines.size(), 10u);
  EXPECT_FALSE(std::filesystem::exists(tmp / "out" / "recon" / "stale.txt"));
  EXPECT_FALSE(std::filesystem::exists(tmp / "out" / "images"));  // no camera this time: no photographs left from the first
  EXPECT_FALSE(std::filesystem::exists(tmp / "out" / "recon" / "views.json"));
  EXPECT_TRUE(std::filesystem::exists(tmp / "out" / "recon" / "model.wrl"));
}

TEST(Config, KeysConvertUserUnitsIntoTheOptionStructs) {
  eval::Options o;
  const unsigned sim = eval::kSimulation, all = eval::kSimulation | eval::kReconstruction;
  eval::ApplySetting(o, "laser.fov_deg=100", sim);
  eval::ApplySetting(o, "laser.noise_sigma_mm=3", sim);
  eval::ApplySetting(o, "tilt.mode=continuous", sim);
  eval::ApplySetting(o, "mount.tilt_axis=1,0,0", sim);
  eval::ApplySetting(o, "segment.grow_angle_deg=4", all);
  EXPECT_NEAR(o.sim.laser.fov_rad, 100 * std::numbers::pi / 180, 1e-15);
  EXPECT_DOUBLE_EQ(o.sim.laser.noise_sigma_m, 0.003);
  EXPECT_EQ(o.sim.tilt.mode, sim::TiltMode::kContinuous);
  EXPECT_EQ(o.sim.mount.tilt_axis, Eigen::Vector3d::UnitX());
  EXPECT_NEAR(o.recon.segment.grow_angle_rad, 4 * std::numbers::pi / 180, 1e-15);
  EXPECT_THROW(eval::ApplySetting(o, "mount.tilt_axis=1,0", sim), OptionError);
  EXPECT_THROW(eval::ApplySetting(o, "tilt.mode=sideways", sim), OptionError);
  EXPECT_THROW(eval::ApplySetting(o, "laser.fov_deg", sim), OptionError);
  EXPECT_THROW(eval::ApplySetting(o, "segment.grow_angle_deg=4", sim), OptionError);  // not a simulation setting
  // Every key reads back what it set.
  const auto cfg = eval::EffectiveConfig(o, all);
  EXPECT_NEAR(cfg["laser.fov_deg"].get<double>(), 100.0, 1e-12);
  EXPECT_NEAR(cfg["laser.noise_sigma_mm"].get<double>(), 3.0, 1e-12);
  EXPECT_NEAR(cfg["segment.grow_angle_deg"].get<double>(), 4.0, 1e-12);
  EXPECT_EQ(cfg.size(), eval::ConfigKeys().size());
}

}  // namespace
}  // namespace envrecon

namespace envrecon {
namespace {

TEST(Cli, ReconstructAndEvaluateADatasetAndACloudFile) {
  TempDir tmp;
  WriteFile(tmp / "small.yaml", kSmallScene);
  ASSERT_EQ(RunCli("simulate " + (tmp / "small.yaml").string() + " -o " + (tmp / "ds").string() + " --set tilt.steps=300 --set tilt.step_deg=0.3 --set camera.pans=3 --set camera.tilts=1 --set camera.calibration_views=0 -q").code, 0);
  Result r = RunCli("reconstruct " + (tmp / "ds").string() + " -o " + (tmp / "rec").string() + " -q");
  ASSERT_EQ(r.code, 0) << r.out;
  for (const char* f : {"labels.ply", "planes.json", "model.wrl", "stats.json", "run.json"})
    EXPECT_TRUE(std::filesystem::exists(tmp / "rec" / f)) << f;
  const auto stats = nlohmann::json::parse(ReadFile(tmp / "rec" / "stats.json"));
  EXPECT_GE(stats["table_i"]["final_planes"].get<int>(), 2);
  r = RunCli("evaluate " + (tmp / "ds").string() + " " + (tmp / "rec").string() + " -o " + (tmp / "ev").string());
  ASSERT_EQ(r.code, 0) << r.out;
  const auto m = nlohmann::json::parse(ReadFile(tmp / "ev" / "metrics.json"))["planes"];
  EXPECT_EQ(m["correct"], m["true_planes_scored"]);  // floor and front wall
  EXPECT_LT(m["mean_normal_error_deg"].get<double>(), 0.5);
  // Its photographs' orientations were refined (views.json); again into the
  // same folder without that, nothing of the first run's stays.
  EXPECT_TRUE(std::filesystem::exists(tmp / "rec" / "views.json"));
  EXPECT_TRUE(std::filesystem::exists(tmp / "rec" / "model.glb"));
  ASSERT_EQ(RunCli("reconstruct " + (tmp / "ds").string() + " -o " + (tmp / "rec").string() +
                   " --set texture.refine_orientations=false -q").code, 0);
  EXPECT_FALSE(std::filesystem::exists(tmp / "rec" / "views.json"));
  EXPECT_TRUE(std::filesystem::exists(tmp / "rec" / "model.glb"));
  // The same points as a plain cloud file: labels come back in input order.
  const PlyPoints labels = ReadPly(tmp / "rec" / "labels.ply");
  std::string xyz;
  for (const auto& p : labels.points) xyz += std::to_string(p.x()) + " " + std::to_string(p.y()) + " " + std::to_string(p.z()) + "\n";
  WriteFile(tmp / "cloud.xyz", xyz);
  r = RunCli("reconstruct " + (tmp / "cloud.xyz").string() + " -o " + (tmp / "rec2").string() + " -q");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(ReadPly(tmp / "rec2" / "labels.ply").points.size(), labels.points.size());
  // A broken cloud: one line, the file and line named, nonzero exit.
  WriteFile(tmp / "bad.xyz", "1 2 3\n4 x 6\n");
  r = RunCli("reconstruct " + (tmp / "bad.xyz").string() + " -o " + (tmp / "rec3").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("bad.xyz:2:"), std::string::npos) << r.out;
  // A truncated photograph: the file named, nonzero exit.
  std::filesystem::path photo;
  for (const auto& e : std::filesystem::directory_iterator(tmp / "ds" / "images")) photo = e.path();
  ASSERT_FALSE(photo.empty());
  WriteFile(photo, ReadFile(photo).substr(0, 100));
  r = RunCli("reconstruct " + (tmp / "ds").string() + " -o " + (tmp / "rec4").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find(photo.filename().string()), std::string::npos) << r.out;
  // Evaluating a directory that is not a reconstruction fails clearly.
  r = RunCli("evaluate " + (tmp / "ds").string() + " " + (tmp / "ds").string() + " -o " + (tmp / "ev2").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("labels.ply"), std::string::npos) << r.out;
}

// The small scene's two stations (300 lines each, no photographs) in tmp/ds.
void SimulateSmallSweep(const TempDir& tmp) {
  WriteFile(tmp / "small.yaml", kSmallScene);
  ASSERT_EQ(RunCli("simulate " + (tmp / "small.yaml").string() + " -o " + (tmp / "ds").string() +
                   " --set tilt.steps=300 --set tilt.step_deg=0.3 --set camera.enabled=false -q").code, 0);
}

// The largest distance between the two datasets' points (infinite if their counts differ).
double WorstPointError(const Dataset& a, const Dataset& b) {
  const Cloud ca = AssembleCloud(a), cb = AssembleCloud(b);
  if (ca.size() != cb.size()) return std::numeric_limits<double>::infinity();
  double worst = 0;
  for (size_t i = 0; i < ca.size(); ++i) worst = std::max(worst, (ca.points[i] - cb.points[i]).norm());
  return worst;
}

// 3DTK both ways: a simulated dataset exported as scanNNN.3d/.pose, read by
// reconstruct as it is and imported back onto the rig's grid, which then
// reconstructs exactly as the original did.
TEST(Cli, ThreeDtkExportImportAndReconstruct) {
  TempDir tmp;
  ASSERT_NO_FATAL_FAILURE(SimulateSmallSweep(tmp));
  Result r = RunCli("export 3dtk " + (tmp / "ds").string() + " -o " + (tmp / "tk").string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("scan001: station b"), std::string::npos) << r.out;
  for (const char* f : {"scan000.3d", "scan000.pose", "scan001.3d", "scan001.pose"})
    EXPECT_TRUE(std::filesystem::exists(tmp / "tk" / f)) << f;
  // Not over a scan already there.
  r = RunCli("export 3dtk " + (tmp / "ds").string() + " -o " + (tmp / "tk").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("scan000.3d: exists"), std::string::npos) << r.out;

  r = RunCli("import 3dtk " + (tmp / "tk").string() + " --rig " + (tmp / "ds" / "manifest.json").string() + " -o " +
             (tmp / "back").string());
  ASSERT_EQ(r.code, 0) << r.out;
  const Dataset a = ReadDataset(tmp / "ds"), b = ReadDataset(tmp / "back");
  ASSERT_EQ(b.stations.size(), a.stations.size());
  EXPECT_LT(WorstPointError(a, b), 1e-6);
  for (size_t s = 0; s < a.stations.size(); ++s) {
    EXPECT_LT((a.stations[s].world_from_robot.matrix() - b.stations[s].world_from_robot.matrix()).cwiseAbs().maxCoeff(), 1e-9);
    // Every line that saw something (3DTK keeps no empty ones).
    size_t seen = 0;
    for (const ScanLine& l : a.stations[s].lines)
      seen += std::any_of(l.raw.begin(), l.raw.end(), [&](uint16_t w) { return DecodeRange(w, a.rig.scanner.units).valid; });
    EXPECT_EQ(b.stations[s].lines.size(), seen);
  }
  EXPECT_TRUE(std::filesystem::exists(tmp / "back" / "run.json"));

  // The imported dataset reconstructs as the original (same grid, the
  // stations left where they are); the 3DTK directory itself, unorganised, finds the same walls.
  ASSERT_EQ(RunCli("reconstruct " + (tmp / "ds").string() + " -o " + (tmp / "ra").string() + " -q").code, 0);
  ASSERT_EQ(RunCli("reconstruct " + (tmp / "back").string() + " -o " + (tmp / "rb").string() +
                   " --set registration.mode=off -q").code, 0);
  // (The sweeps' first lines, which saw only sky, are not in the scans: the
  // grids differ by those rows, the labels and planes do not.)
  const PlyPoints la = ReadPly(tmp / "ra" / "labels.ply"), lb = ReadPly(tmp / "rb" / "labels.ply");
  ASSERT_EQ(la.plane.size(), lb.plane.size());
  EXPECT_TRUE(la.plane == lb.plane);
  const auto pa = nlohmann::json::parse(ReadFile(tmp / "ra" / "planes.json"))["planes"];
  const auto pb = nlohmann::json::parse(ReadFile(tmp / "rb" / "planes.json"))["planes"];
  ASSERT_EQ(pa.size(), pb.size());
  for (size_t k = 0; k < pa.size(); ++k) {
    EXPECT_NEAR(pa[k]["d"].get<double>(), pb[k]["d"].get<double>(), 1e-9);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(pa[k]["normal"][c].get<double>(), pb[k]["normal"][c].get<double>(), 1e-9);
  }
  r = RunCli("reconstruct " + (tmp / "tk").string() + " -o " + (tmp / "rt").string() + " -q");
  ASSERT_EQ(r.code, 0) << r.out;
  const auto planes = nlohmann::json::parse(ReadFile(tmp / "rt" / "planes.json"))["planes"];
  ASSERT_TRUE(a.truth.has_value());
  for (const PlaneTruth& t : a.truth->planes) {
    bool found = false;
    for (const auto& p : planes) {
      const Eigen::Vector3d n(p["normal"][0].get<double>(), p["normal"][1].get<double>(), p["normal"][2].get<double>());
      if (std::abs(n.dot(t.normal)) > std::cos(1.0 * std::numbers::pi / 180) &&
          std::abs(p["d"].get<double>() - t.d * (n.dot(t.normal) > 0 ? 1 : -1)) < 0.02)
        found = true;
    }
    EXPECT_TRUE(found) << t.name;
  }

  // Bad input: one line naming the file and line, exit 1, no dataset left.
  WriteFile(tmp / "tk" / "scan001.3d", "100 20 30\n100 zz 30\n");
  r = RunCli("import 3dtk " + (tmp / "tk").string() + " --rig " + (tmp / "ds" / "manifest.json").string() + " -o " +
             (tmp / "bad").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("scan001.3d:2: expected y (cm)"), std::string::npos) << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  EXPECT_FALSE(std::filesystem::exists(tmp / "bad" / "manifest.json"));
  r = RunCli("reconstruct " + (tmp / "tk").string() + " -o " + (tmp / "rbad").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("scan001.3d:2:"), std::string::npos) << r.out;
  std::filesystem::remove(tmp / "tk" / "scan001.pose");
  r = RunCli("reconstruct " + (tmp / "tk").string() + " -o " + (tmp / "rbad").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("scan001.pose: missing"), std::string::npos) << r.out;
  // Into a folder that holds something else: refused before anything is read.
  r = RunCli("import 3dtk " + (tmp / "tk").string() + " --rig " + (tmp / "ds" / "manifest.json").string() + " -o " +
             (tmp / "ds").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("not an empty directory"), std::string::npos) << r.out;
}

// ROS bags through the CLI: a simulated dataset exported, imported back with
// the tilt and the geometry from tf, and reconstructed to the same planes;
// a truncated bag is one error line and no dataset.
TEST(Cli, BagExportImportAndReconstruct) {
  TempDir tmp;
  ASSERT_NO_FATAL_FAILURE(SimulateSmallSweep(tmp));
  Result r = RunCli("export bag " + (tmp / "ds").string() + " -o " + (tmp / "s.bag").string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("600 LaserScans on /scan"), std::string::npos) << r.out;
  r = RunCli("import bag " + (tmp / "s.bag").string() + " -o " + (tmp / "back").string() +
             " --tilt-frame tilt_link --fixed-frame world --rig " + (tmp / "ds" / "manifest.json").string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("2 stations, 600 scan lines of 600 scans (361 beams, mm)"), std::string::npos) << r.out;
  const Dataset a = ReadDataset(tmp / "ds"), b = ReadDataset(tmp / "back");
  EXPECT_LT(WorstPointError(a, b), 1e-6);
  const auto run = nlohmann::json::parse(ReadFile(tmp / "back" / "run.json"));
  EXPECT_EQ(run["lines"], 600);
  EXPECT_EQ(run["tilt_frame"], "tilt_link");
  // Same grid, same stations: the same labels as the original.
  ASSERT_EQ(RunCli("reconstruct " + (tmp / "ds").string() + " -o " + (tmp / "ra").string() + " -q").code, 0);
  ASSERT_EQ(RunCli("reconstruct " + (tmp / "back").string() + " -o " + (tmp / "rb").string() + " --set registration.mode=off -q").code, 0);
  EXPECT_TRUE(ReadPly(tmp / "ra" / "labels.ply").plane == ReadPly(tmp / "rb" / "labels.ply").plane);
  // Usage errors exit 2; a truncated bag exits 1 with one line naming it, and leaves no dataset.
  r = RunCli("import bag " + (tmp / "s.bag").string() + " -o " + (tmp / "x").string());
  EXPECT_EQ(r.code, 2) << r.out;
  const std::string whole = ReadFile(tmp / "s.bag");
  WriteFile(tmp / "cut.bag", whole.substr(0, whole.size() * 2 / 3));
  r = RunCli("import bag " + (tmp / "cut.bag").string() + " -o " + (tmp / "cut").string() + " --tilt-frame tilt_link");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("cut.bag: not a"), std::string::npos) << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  EXPECT_FALSE(std::filesystem::exists(tmp / "cut" / "manifest.json"));
  r = RunCli("export bag " + (tmp / "ds").string() + " -o " + (tmp / "s.bag").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("s.bag: exists"), std::string::npos) << r.out;
}

// Calibration through the CLI, read back the way an OpenCV user would.
TEST(Cli, CalibrateWritesAnOpenCvCameraFile) {
  TempDir tmp;
  const std::string points = std::string(ENVRECON_TEST_DATA) + "/tsai/ncc_cd.dat";
  Result r = RunCli("calibrate " + points + " -o " + (tmp / "cam.yaml").string() + " --center 258,204 --image-size 576x384");
  ASSERT_EQ(r.code, 0) << r.out;
  cv::FileStorage fs((tmp / "cam.yaml").string(), cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  cv::Mat k, d;
  fs["camera_matrix"] >> k;
  fs["distortion_coefficients"] >> d;
  ASSERT_EQ(k.rows, 3);
  ASSERT_EQ(d.cols, 5);
  EXPECT_EQ(static_cast<int>(fs["image_width"]), 576);
  EXPECT_EQ(static_cast<int>(fs["image_height"]), 384);
  // The same camera as the library gives.
  const TsaiResult lib = CalibrateTsai(ParseControlPoints(ReadFile(points), points), TsaiSensor{}, {258, 204});
  EXPECT_NEAR(k.at<double>(1, 1), lib.camera.f / 0.023, 1e-6);
  EXPECT_NEAR(k.at<double>(0, 2), lib.camera.cx, 1e-9);
  EXPECT_NEAR(k.at<double>(1, 2), lib.camera.cy, 1e-9);
  EXPECT_NEAR(static_cast<double>(fs["tsai"]["f_mm"]), lib.camera.f, 1e-9);
  // OpenCV's k1 is about -kappa1 f^2 to first order.
  EXPECT_NEAR(d.at<double>(0, 0), -lib.camera.kappa1 * lib.camera.f * lib.camera.f, 0.05 * std::abs(d.at<double>(0, 0)));
  EXPECT_LT(static_cast<double>(fs["distortion_fit_max_error_px"]), 0.1);
  cv::FileNode views = fs["views"];
  ASSERT_EQ(views.size(), 1u);
  cv::Mat tvec;
  views[0]["tvec"] >> tvec;
  EXPECT_NEAR(tvec.at<double>(2, 0), lib.camera.T.z(), 1e-9);
  EXPECT_NEAR(static_cast<double>(fs["reprojection_error_px"]), lib.errors.distorted_px.mean, 1e-12);
  // Bad input: the line that breaks, and a nonzero exit.
  WriteFile(tmp / "bad.dat", "1 2 0 3 4\n1 2 0 3\n");
  r = RunCli("calibrate " + (tmp / "bad.dat").string() + " -o " + (tmp / "cam2.yaml").string());
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("bad.dat:2"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(tmp / "cam2.yaml"));
}

// --method willson: Tsai staged as Willson's code, the library's camera.
TEST(Cli, CalibrateWillsonIsTheStagedLibraryCalibration) {
  TempDir tmp;
  const std::string points = std::string(ENVRECON_TEST_DATA) + "/tsai/cc_cd.dat";
  const Result r = RunCli("calibrate " + points + " --method willson -q -o " + (tmp / "cam.yaml").string() +
                          " --center 258,204 --image-size 576x384");
  ASSERT_EQ(r.code, 0) << r.out;
  cv::FileStorage fs((tmp / "cam.yaml").string(), cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  EXPECT_EQ(static_cast<std::string>(fs["calibration_method"]), "tsai coplanar, staged as Willson's reference code");
  const std::vector<ControlPoint> pts = ParseControlPoints(ReadFile(points), points);
  const TsaiResult lib = CalibrateTsaiWillson(pts, TsaiSensor{}, {258, 204});
  EXPECT_NEAR(static_cast<double>(fs["tsai"]["f_mm"]), lib.camera.f, 1e-9);
  EXPECT_NEAR(static_cast<double>(fs["tsai"]["cx_px"]), lib.camera.cx, 1e-9);
  EXPECT_GT(static_cast<int>(fs["tsai"]["lmdif_evaluations"]), 0);
  // The default goes further down the f-Tz valley: another f, a lower error.
  const TsaiResult full = CalibrateTsai(pts, TsaiSensor{}, {258, 204});
  EXPECT_GT(std::abs(full.camera.f - lib.camera.f), 0.005 * lib.camera.f);
  EXPECT_LT(full.errors.undistorted_px.sse, lib.errors.undistorted_px.sse);
}

TEST(Cli, CalibratePlanarTakesOneFilePerView) {
  TempDir tmp;
  PinholeCamera cam;
  cam.fx = 700, cam.fy = 700, cam.cx = 320, cam.cy = 240, cam.k1 = -0.1, cam.width = 640, cam.height = 480;
  std::string args = "calibrate --method planar --image-size 640x480 -q -o " + (tmp / "cam.yaml").string();
  const double angles[6][2] = {{0.3, 0}, {-0.3, 0.1}, {0, 0.35}, {0.1, -0.35}, {0.25, 0.25}, {-0.2, -0.25}};
  for (int v = 0; v < 6; ++v) {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() = (Eigen::AngleAxisd(angles[v][0], Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(angles[v][1], Eigen::Vector3d::UnitY()))
                     .toRotationMatrix();
    t.translation() = Eigen::Vector3d(-100, -60, 450);
    std::string text;
    for (int i = 0; i < 8; ++i)
      for (int j = 0; j < 5; ++j) {
        const Eigen::Vector3d w(30.0 * i, 30.0 * j, 0);
        Eigen::Vector2d px;
        ASSERT_TRUE(cam.Project(t * w, px));
        text += std::to_string(w.x()) + " " + std::to_string(w.y()) + " 0 " + std::to_string(px.x()) + " " + std::to_string(px.y()) + "\n";
      }
    const auto file = tmp / ("view" + std::to_string(v) + ".dat");
    WriteFile(file, text);
    args += " " + file.string();
  }
  const Result r = RunCli(args);
  ASSERT_EQ(r.code, 0) << r.out;
  cv::FileStorage fs((tmp / "cam.yaml").string(), cv::FileStorage::READ);
  cv::Mat k;
  fs["camera_matrix"] >> k;
  EXPECT_NEAR(k.at<double>(0, 0), 700, 0.5);  // noise-free points: only print rounding
  EXPECT_NEAR(k.at<double>(0, 2), 320, 0.5);
  EXPECT_EQ(fs["views"].size(), 6u);
  EXPECT_LT(static_cast<double>(fs["reprojection_rms_px"]), 0.01);
  // Tsai takes one view only, and says so.
  const Result two = RunCli("calibrate " + (tmp / "view0.dat").string() + " " + (tmp / "view1.dat").string() + " -o " +
                            (tmp / "x.yaml").string());
  EXPECT_NE(two.code, 0);
  EXPECT_NE(two.out.find("--method planar"), std::string::npos) << two.out;
}

}  // namespace
}  // namespace envrecon

namespace envrecon {
namespace {

// Rows of a decode CSV after its header, each split at commas.
std::vector<std::vector<std::string>> CsvRows(const std::string& csv) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::istringstream l(line);
    for (std::string c; std::getline(l, c, ',');) cells.push_back(c);
    rows.push_back(cells);
  }
  return rows;
}

TEST(Cli, DecodePrintsTheScanLinesOfRealCaptures) {
  TempDir tmp;
  const std::string sick = std::string(ENVRECON_TEST_DATA) + "/sick/";
  // The real CoLa-B capture (pcapng): sixteen TiM scans of 811 values.
  Result r = RunCli("decode " + sick + "cola_b_lmdscandata.pcapng -o " + (tmp / "tim.csv").string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("cola-b, 16 scan lines"), std::string::npos) << r.out;
  const auto rows = CsvRows(ReadFile(tmp / "tim.csv"));
  ASSERT_EQ(rows.size(), 16u);
  for (const auto& row : rows) {
    ASSERT_EQ(row.size(), 5u + 811u);
    EXPECT_EQ(row[2], "-45");
    EXPECT_EQ(row[3], "0.3333");
    EXPECT_EQ(row[4], "811");
  }
  EXPECT_EQ(std::stoul(rows[1][0]), std::stoul(rows[0][0]) + 1);
  // An LMS2xx serial capture: ACKs, garbage, the real 0xB0 frame twice and a
  // copy with a flipped bit, which is counted and skipped.
  std::istringstream hex(ReadFile(sick + "lms2xx_b0_361_mm_frame.txt"));
  std::string frame;
  for (std::string t; hex >> t;) frame += static_cast<char>(std::stoul(t, nullptr, 16));
  std::string bad = frame;
  bad[400] = static_cast<char>(bad[400] ^ 0x08);
  WriteFile(tmp / "port.bin", std::string("\x06", 1) + frame + "noise" + bad + std::string("\x06", 1) + frame);
  r = RunCli("decode " + (tmp / "port.bin").string() + " --protocol lms2xx");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("lms2xx, 2 scan lines"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find(" 0 bad frames"), std::string::npos) << r.out;
  const size_t csv_at = r.out.find("counter,time_s");
  ASSERT_NE(csv_at, std::string::npos) << r.out;
  const auto lms = CsvRows(r.out.substr(csv_at));
  ASSERT_GE(lms.size(), 2u);
  EXPECT_EQ(lms[0][2], "-90");
  EXPECT_EQ(lms[0][3], "0.5");
  EXPECT_EQ(lms[0][4], "361");
  EXPECT_EQ(lms[0][5], "2.251");  // 0x08CB mm
  // Nothing to decode: a clear error and a nonzero exit.
  WriteFile(tmp / "text.txt", "hello\n");
  r = RunCli("decode " + (tmp / "text.txt").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("text.txt: no scan lines found"), std::string::npos) << r.out;
  r = RunCli("decode " + (tmp / "text.txt").string() + " --measuring-mode 9");
  EXPECT_EQ(r.code, 2);
  // -o onto a folder: refused before any work, nothing left behind.
  std::filesystem::create_directories(tmp / "outdir");
  r = RunCli("decode " + sick + "cola_b_lmdscandata.pcapng -o " + (tmp / "outdir").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.out.find("is a directory"), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::is_empty(tmp / "outdir"));
  EXPECT_FALSE(std::filesystem::exists((tmp / "outdir").string() + ".tmp"));
  // A capture cut short: every frame before the cut, and the cut reported.
  const std::string whole = ReadFile(sick + "cola_b_lmdscandata.pcapng");
  WriteFile(tmp / "cut.pcapng", whole.substr(0, whole.size() - 10));
  r = RunCli("decode " + (tmp / "cut.pcapng").string() + " -q -o " + (tmp / "cut.csv").string());
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("the capture is cut short at byte"), std::string::npos) << r.out;
  const std::string cut_csv = ReadFile(tmp / "cut.csv");
  EXPECT_GE(std::count(cut_csv.begin(), cut_csv.end(), '\n'), 16);  // the header and 15 or 16 lines
  // Random bytes named .pcd: the message quotes them escaped, not raw.
  std::string noise(64, '\0');
  for (size_t k = 0; k < noise.size(); ++k) noise[k] = static_cast<char>(0x80 + (k * 37) % 120);
  WriteFile(tmp / "noise.pcd", noise);
  r = RunCli("reconstruct " + (tmp / "noise.pcd").string() + " -o " + (tmp / "nrec").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("\\x8"), std::string::npos) << r.out;
  for (char c : r.out) EXPECT_TRUE(c == '\n' || (c >= 0x20 && c < 0x7F)) << "a raw byte in: " << r.out;
}

// The real-scanner path of the range calibration: the simulated LMS200
// faces a wall at 22 distances, its 0xB0 telegrams go through `decode` to
// CSV as a user's captures would, and `calibrate --range-target` fits the
// bias; against the device's true systematic error it is within a
// millimetre or two. A rig file takes the written file.
TEST(Cli, CalibratesTheScannersRangeFromDecodedScansOfAWall) {
  TempDir tmp;
  const sim::LaserOptions laser;
  const uint64_t seed = 4;
  sim::RangeTargetOptions to;
  to.distances_m = sim::RangeTargetDistances(22, 8.0);
  std::vector<std::vector<std::vector<uint16_t>>> raw;
  sim::ScanRangeTarget(to, laser, sim::SystematicPhase(seed), seed, &raw);
  std::string targets;
  for (size_t v = 0; v < raw.size(); ++v) {
    std::string bytes;
    for (const auto& words : raw[v]) {
      const std::vector<uint8_t> t = hw::BuildLms2xxMeasuredValues(words, true);
      bytes.append(reinterpret_cast<const char*>(t.data()), t.size());
    }
    const std::string name = "wall_" + std::to_string(v);
    WriteFile(tmp / (name + ".bin"), bytes);
    const Result d = RunCli("decode " + (tmp / (name + ".bin")).string() + " --protocol lms2xx -o " + (tmp / (name + ".csv")).string());
    ASSERT_EQ(d.code, 0) << d.out;
    char item[64];
    std::snprintf(item, sizeof item, " %.6f=", to.distances_m[v]);
    targets += item + (tmp / (name + ".csv")).string();
  }
  const Result r = RunCli("calibrate --range-target" + targets + " -o " + (tmp / "range.yaml").string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("residual"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(ReadFile(tmp / "range.yaml"));
  RangeCorrection c;
  c.range_m = j["range_correction"]["range_m"].get<std::vector<double>>();
  c.bias_m = j["range_correction"]["bias_m"].get<std::vector<double>>();
  EXPECT_EQ(j["fit"]["views"].size(), 22u);
  double ss = 0, worst = 0;
  int n = 0;
  for (double x = 0.55; x <= 8.1; x += 0.01) {
    const double e = c.Bias(x) - sim::SystematicError(laser, x, sim::SystematicPhase(seed));
    ss += e * e, worst = std::max(worst, std::abs(e)), ++n;
  }
  EXPECT_LT(std::sqrt(ss / n), 0.0015);
  EXPECT_LT(worst, 0.004);
  // Bad input names the file and line; a missing distance is refused.
  WriteFile(tmp / "bad.csv", "counter,time_s,start_angle_deg,step_deg,count,ranges_m...\n1,,-90,0.5,3,1.0,x,1.2\n");
  Result bad = RunCli("calibrate --range-target 1=" + (tmp / "wall_0.csv").string() + " 2=" + (tmp / "bad.csv").string() + " -o " +
                      (tmp / "x.yaml").string());
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.out.find("bad.csv:2"), std::string::npos) << bad.out;
  bad = RunCli("calibrate --range-target " + (tmp / "wall_0.csv").string() + " -o " + (tmp / "x.yaml").string());
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.out.find("DISTANCE_M=FILE.csv"), std::string::npos) << bad.out;
  EXPECT_FALSE(std::filesystem::exists(tmp / "x.yaml"));
  // A rig file names the calibration: acquire reads it (and then finds no
  // scanner on the port); a corrupt one is named.
  WriteFile(tmp / "rig.yaml", "envrecon_rig: 1\nscanner: {port: /nonexistent/tty, range_correction: range.yaml}\n"
                              "tilt: {port: /nonexistent/tty2}\nstations: [{name: s0}]\n");
  Result acq = RunCli("acquire --rig " + (tmp / "rig.yaml").string() + " -o " + (tmp / "ds").string());
  EXPECT_NE(acq.code, 0);
  EXPECT_NE(acq.out.find("/nonexistent/tty"), std::string::npos) << acq.out;
  WriteFile(tmp / "range.yaml", "{\"range_correction\": {\"range_m\": [1, 0.5], \"bias_m\": [0, 0]}}");
  acq = RunCli("acquire --rig " + (tmp / "rig.yaml").string() + " -o " + (tmp / "ds2").string());
  EXPECT_EQ(acq.code, 1);
  EXPECT_NE(acq.out.find("range.yaml"), std::string::npos) << acq.out;
  EXPECT_NE(acq.out.find("knot 1"), std::string::npos) << acq.out;
}

// The simulated webcam photographs the chessboard target; calibrate finds
// its corners in the photographs and scores itself against the true camera
// written beside them. A photograph without the board is left out, named.
TEST(Cli, CalibrateFromRenderedTargetPhotographs) {
  TempDir tmp;
  const Result t = RunCli("target -o " + (tmp / "target").string() + " --views 8 --seed 3");
  ASSERT_EQ(t.code, 0) << t.out;
  EXPECT_TRUE(std::filesystem::exists(tmp / "target" / "true_camera.yaml"));
  {
    cv::FileStorage truth((tmp / "target" / "true_camera.yaml").string(), cv::FileStorage::READ);
    EXPECT_EQ(static_cast<int>(truth["image_width"]), 640);
    EXPECT_EQ(truth["views"].size(), 8u);
  }
  // A photograph with no board in it.
  WriteImage(tmp / "target" / "view_99.png", Image8(640, 480, 3, 200));
  const Result r = RunCli("calibrate --images " + (tmp / "target").string() + " -o " + (tmp / "cam.yaml").string());
  ASSERT_EQ(r.code, 0) << r.out;
  cv::FileStorage fs((tmp / "cam.yaml").string(), cv::FileStorage::READ);
  cv::Mat k;
  fs["camera_matrix"] >> k;
  // The corners refined on fronto-parallel views (at seed 3: fx +0.006%,
  // centre (-0.04, -0.01) px, RMS 0.078 -> 0.010 px).
  EXPECT_NEAR(k.at<double>(0, 0), 500, 500 * 0.0005);
  EXPECT_NEAR(k.at<double>(0, 2), 319.5, 0.3);
  EXPECT_NEAR(k.at<double>(1, 2), 239.5, 0.3);
  EXPECT_LT(static_cast<double>(fs["reprojection_rms_px"]), 0.03);
  EXPECT_EQ(fs["views"].size(), 8u);
  const cv::FileNode err = fs["errors_vs_true_camera"];
  ASSERT_FALSE(err.empty());
  EXPECT_LT(std::abs(static_cast<double>(err["fx_relative"])), 0.0005);
  EXPECT_LT(std::abs(static_cast<double>(err["cx_px"])), 0.3);
  EXPECT_NE(r.out.find("corners refined on fronto-parallel views of the board"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("8 of 8 views"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("view_99.png: no 9x6 chessboard found"), std::string::npos) << r.out;
  // Nothing to calibrate from: a clear error.
  std::filesystem::create_directories(tmp / "empty");
  const Result e = RunCli("calibrate --images " + (tmp / "empty").string() + " -o " + (tmp / "x.yaml").string());
  EXPECT_NE(e.code, 0);
  EXPECT_NE(e.out.find("no photographs"), std::string::npos) << e.out;
}

}  // namespace
}  // namespace envrecon
