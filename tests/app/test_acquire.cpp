// envrecon acquire through envrecon emulate, as separate processes talking
// over pseudo-terminals: what a user runs against the real robot.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "recon/data/dataset.h"
#include "recon/data/range_word.h"
#include "tests/support/cli.h"
#include "tests/support/test_support.h"

extern char** environ;

namespace envrecon {
namespace {

using test::ReadFile;
using test::TempDir;

using Result = test::CliResult;
using test::Background;
using test::RunCli;

// Waits for a file the background command writes (the emulator's rig file).
bool WaitFor(const std::filesystem::path& p, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (std::filesystem::exists(p)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

// A short sweep, so each test takes seconds.
const std::string kSweep = " --set tilt.steps=60 --set tilt.step_deg=1.5 --set tilt.settle_s=0";

// Starts the emulators for one station of the corridor and returns the rig file.
std::string Emulate(const TempDir& tmp, Background*& emu, const std::string& station, const std::string& extra) {
  const std::string rig = (tmp / ("rig_" + station + ".yaml")).string();
  emu = new Background({"emulate sick-lms2xx tmcl ptu --station", station, "--write-rig", rig, "--timeout-scale 0.3", kSweep, extra},
                       (tmp / ("emu_" + station + ".log")).string());
  EXPECT_TRUE(WaitFor(rig, 30)) << ReadFile(tmp / ("emu_" + station + ".log"));
  return rig;
}

std::vector<std::vector<uint16_t>> Raw(const Station& st) {
  std::vector<std::vector<uint16_t>> r;
  for (const ScanLine& l : st.lines) r.push_back(l.raw);
  return r;
}

TEST(Acquire, ThroughTheEmulatorsEqualsTheSimulatorAndScoresTheSame) {
  TempDir tmp;
  // The rig file's camera is the true one: so is the direct run's (no calibration step).
  const std::string cam = " --set camera.pans=4 --set camera.tilts=2 --set camera.calibration_views=0";
  for (const std::string st : {"s0", "s1"}) {
    Background* emu = nullptr;
    const std::string rig = Emulate(tmp, emu, st, "--pace 0" + cam);
    const Result r = RunCli("acquire --rig " + rig + " --station " + st + " -o " + (tmp / "ds").string() + " -q" + cam);
    delete emu;
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("acquired"), std::string::npos) << r.out;
  }
  const Dataset acquired = ReadDataset(tmp / "ds");
  ASSERT_EQ(acquired.stations.size(), 2u);
  ASSERT_TRUE(acquired.truth.has_value());
  EXPECT_EQ(acquired.stations[1].shots.size(), 8u);
  // The same experiment simulated directly: the scans are the same words.
  ASSERT_EQ(RunCli("run -o " + (tmp / "direct").string() + " -q" + kSweep + cam).code, 0);
  const Dataset direct = ReadDataset(tmp / "direct");
  for (size_t s = 0; s < 2; ++s) EXPECT_EQ(Raw(acquired.stations[s]), Raw(direct.stations[s])) << s;
  // Reconstructed and scored, the plane metrics agree within 5%.
  ASSERT_EQ(RunCli("reconstruct " + (tmp / "ds").string() + " -o " + (tmp / "rec").string() + " -q").code, 0);
  const Result ev = RunCli("evaluate " + (tmp / "ds").string() + " " + (tmp / "rec").string() + " -o " + (tmp / "ev").string());
  ASSERT_EQ(ev.code, 0) << ev.out;
  const auto a = nlohmann::json::parse(ReadFile(tmp / "ev" / "metrics.json"))["planes"];
  const auto d = nlohmann::json::parse(ReadFile(tmp / "direct" / "metrics.json"))["planes"];
  EXPECT_EQ(a["correct"], d["correct"]);
  for (const char* k : {"mean_normal_error_deg", "mean_offset_error_m", "mean_dimension_error_m"})
    EXPECT_NEAR(a[k].get<double>(), d[k].get<double>(), 0.05 * d[k].get<double>()) << k;
}

TEST(Acquire, LosesNoLineThroughNoiseLostBytesMissedRequestsAndAScannerReset) {
  TempDir tmp;
  Background* emu = nullptr;
  const std::string rig = Emulate(tmp, emu, "s0", "--pace 0 --corrupt 0.05 --drop 0.03 --stall 0.05 --reset-after 25");
  const Result r = RunCli("acquire --rig " + rig + " -o " + (tmp / "ds").string() + " --set camera.enabled=false");
  delete emu;
  ASSERT_EQ(r.code, 0) << r.out;
  const auto run = nlohmann::json::parse(ReadFile(tmp / "ds" / "run.json"));
  EXPECT_GE(run["drivers"]["scanner"]["recoveries"].get<int>(), 1) << run["drivers"].dump();
  EXPECT_GT(run["drivers"]["scanner"]["retries"].get<int>(), 0);
  ASSERT_EQ(RunCli("simulate \"\" -o " + (tmp / "direct").string() + " -q --set camera.enabled=false" + kSweep).code, 0);
  EXPECT_EQ(Raw(ReadDataset(tmp / "ds").stations[0]), Raw(ReadDataset(tmp / "direct").stations[0]));
}

TEST(Acquire, ACoLaScannerOverTcpGivesTheSimulatorsRanges) {
  TempDir tmp;
  const std::string rig = (tmp / "rig.yaml").string();
  auto* emu = new Background({"emulate sick-cola tmcl --write-rig", rig, "--pace 0 --timeout-scale 0.3", kSweep},
                             (tmp / "emu.log").string());
  ASSERT_TRUE(WaitFor(rig, 30)) << ReadFile(tmp / "emu.log");
  const Result r = RunCli("acquire --rig " + rig + " -o " + (tmp / "ds").string() + " -q --set camera.enabled=false");
  delete emu;
  ASSERT_EQ(r.code, 0) << r.out;
  ASSERT_EQ(RunCli("simulate \"\" -o " + (tmp / "direct").string() + " -q --set camera.enabled=false" + kSweep).code, 0);
  const Station a = ReadDataset(tmp / "ds").stations[0], d = ReadDataset(tmp / "direct").stations[0];
  ASSERT_EQ(a.lines.size(), d.lines.size());
  long same = 0, ranges = 0;
  for (size_t k = 0; k < a.lines.size(); ++k)
    for (size_t j = 0; j < a.lines[k].raw.size(); ++j) {
      const DecodedRange x = DecodeRange(a.lines[k].raw[j], RangeUnits::kMillimetre), y = DecodeRange(d.lines[k].raw[j], RangeUnits::kMillimetre);
      if (!y.valid) {
        EXPECT_FALSE(x.valid);  // CoLa sends 0 for no echo: the dataset's "no echo" code
        continue;
      }
      ++ranges;
      same += x.valid && x.code == y.code;  // millimetres both ways; the flag bits are the LMS2xx's own
    }
  EXPECT_GT(ranges, 10000);
  EXPECT_EQ(same, ranges);
}

// Waits until the dataset at `dir` has committed at least `lines` lines.
void WaitForLines(const std::filesystem::path& dir, size_t lines) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (!std::filesystem::exists(dir / "manifest.json")) continue;
    try {
      if (ReadDataset(dir).stations.at(0).lines.size() >= lines) return;
    } catch (const InputError&) {
    }
  }
}

TEST(Acquire, CtrlCStopsAfterTheCurrentLineWithAValidDataset) {
  TempDir tmp;
  Background* emu = nullptr;
  const std::string rig = Emulate(tmp, emu, "s0", "--pace 1");
  Background acq({"acquire --rig", rig, "-o", (tmp / "ds").string(), "--set camera.enabled=false"}, (tmp / "acq.log").string());
  WaitForLines(tmp / "ds", 5);
  EXPECT_EQ(acq.Kill(SIGINT), 130) << ReadFile(tmp / "acq.log");
  delete emu;
  EXPECT_NE(ReadFile(tmp / "acq.log").find("--resume continues it"), std::string::npos) << ReadFile(tmp / "acq.log");
  const Dataset ds = ReadDataset(tmp / "ds");
  EXPECT_TRUE(ds.stations[0].acquiring);
  EXPECT_GE(ds.stations[0].lines.size(), 5u);
}

// The devices vanish mid-sweep (the emulator killed: its ptys gone, as a
// USB adapter pulled for good): acquire ends with the device error's exit
// code, names the device, says how to resume, and keeps its counters.
TEST(Acquire, ADeviceThatStopsAnsweringEndsWithItsExitCodeARunJsonAndHowToResume) {
  TempDir tmp;
  Background* emu = nullptr;
  const std::string rig = Emulate(tmp, emu, "s0", "--pace 1");
  Background acq({"acquire --rig", rig, "-o", (tmp / "ds").string(), "--set camera.enabled=false"}, (tmp / "acq.log").string());
  WaitForLines(tmp / "ds", 5);
  emu->Kill(SIGKILL);
  delete emu;
  EXPECT_EQ(acq.Wait(), 3) << ReadFile(tmp / "acq.log");
  const std::string log = ReadFile(tmp / "acq.log");
  // Named by the stable link the rig file gives (as udev's /dev/serial/by-id/).
  EXPECT_NE(log.find("envrecon: error: " + (tmp / "rig_s0-").string()), std::string::npos) << log;
  EXPECT_NE(log.find("--resume continues it"), std::string::npos) << log;
  const auto run = nlohmann::json::parse(ReadFile(tmp / "ds" / "run.json"));
  EXPECT_FALSE(run["complete"].get<bool>());
  EXPECT_FALSE(run["error"].get<std::string>().empty());
  const Dataset ds = ReadDataset(tmp / "ds");
  EXPECT_EQ(run["lines_reached"].get<size_t>(), ds.stations[0].lines.size());
  EXPECT_GE(ds.stations[0].lines.size(), 5u);
  EXPECT_GT(run["drivers"]["tilt"]["requests"].get<long>(), 0);
}

TEST(Acquire, KilledMidSweepLeavesAValidDatasetThatResumes) {
  TempDir tmp;
  Background* emu = nullptr;
  // Paced at the real baud rates: a line takes tens of milliseconds.
  const std::string rig = Emulate(tmp, emu, "s0", "--pace 1");
  const std::string out = (tmp / "ds").string();
  {
    Background acq({"acquire --rig", rig, "-o", out, "-q --set camera.enabled=false"}, (tmp / "acq.log").string());
    WaitForLines(tmp / "ds", 10);  // kill it once some lines are committed
    acq.Kill(SIGKILL);
  }
  const Dataset partial = ReadDataset(tmp / "ds");  // valid as it was left
  ASSERT_EQ(partial.stations.size(), 1u);
  EXPECT_TRUE(partial.stations[0].acquiring);
  EXPECT_GE(partial.stations[0].lines.size(), 10u);
  EXPECT_LT(partial.stations[0].lines.size(), 60u);
  // The incomplete station is not reconstructed as if it were whole: refused,
  // naming it; taken with --allow-partial, and marked so in stats.json.
  Result rec = RunCli("reconstruct " + out + " -o " + (tmp / "rec").string() + " -q");
  EXPECT_EQ(rec.code, 1);
  EXPECT_NE(rec.out.find("station s0 is incomplete"), std::string::npos) << rec.out;
  EXPECT_NE(rec.out.find("--allow-partial"), std::string::npos) << rec.out;
  EXPECT_FALSE(std::filesystem::exists(tmp / "rec"));
  rec = RunCli("reconstruct " + out + " -o " + (tmp / "rec").string() + " -q --allow-partial");
  ASSERT_EQ(rec.code, 0) << rec.out;
  const auto stats = nlohmann::json::parse(ReadFile(tmp / "rec" / "stats.json"));
  ASSERT_EQ(stats["partial_stations"].size(), 1u) << stats.dump();
  EXPECT_EQ(stats["partial_stations"][0]["station"], "s0");
  EXPECT_EQ(stats["partial_stations"][0]["lines"].get<size_t>(), partial.stations[0].lines.size());
  // Without --resume the dataset is not overwritten.
  Result r = RunCli("acquire --rig " + rig + " -o " + out + " -q --set camera.enabled=false");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("--resume"), std::string::npos) << r.out;
  r = RunCli("acquire --rig " + rig + " -o " + out + " -q --resume --set camera.enabled=false");
  delete emu;
  ASSERT_EQ(r.code, 0) << r.out;
  const Dataset full = ReadDataset(tmp / "ds");
  ASSERT_EQ(full.stations[0].lines.size(), 60u);
  EXPECT_FALSE(full.stations[0].acquiring);
  for (size_t k = 0; k < partial.stations[0].lines.size(); ++k) EXPECT_EQ(full.stations[0].lines[k].raw, partial.stations[0].lines[k].raw);
  ASSERT_EQ(RunCli("simulate \"\" -o " + (tmp / "direct").string() + " -q --set camera.enabled=false" + kSweep).code, 0);
  EXPECT_EQ(Raw(full.stations[0]), Raw(ReadDataset(tmp / "direct").stations[0]));
}

}  // namespace
}  // namespace envrecon
