// envrecon sweep as a user runs it: killed (SIGKILL) about half way and
// resumed, it gives the summary an uninterrupted sweep gives and runs no cell
// twice; a bad spec is refused with its line before anything runs.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include "recon/base/json_io.h"
#include "tests/support/cli.h"
#include "tests/support/sweep_csv.h"
#include "tests/support/test_support.h"

namespace envrecon {
namespace {
namespace fs = std::filesystem;
using test::Background;
using test::CsvWithoutTimes;
using test::RunCli;
using test::TempDir;

// 12 cells: 6 noise levels x 2 seeds, each simulated (no shared simulations).
const char* kSpec = R"(envrecon_sweep: 1
name: kill_and_resume
set: {camera.enabled: false, tilt.steps: 120, tilt.step_deg: 0.75}
axes:
  laser.noise_sigma_mm: {from: 5, to: 30, step: 5}
seeds: 2
)";

size_t CellsDone(const fs::path& dir) {
  size_t n = 0;
  if (!fs::exists(dir / "cells")) return 0;
  for (const auto& e : fs::directory_iterator(dir / "cells")) n += e.path().filename().string()[0] != '.';
  return n;
}

TEST(SweepCli, KilledHalfWayThenResumedGivesTheSameSummaryAndRunsNoCellTwice) {
  TempDir tmp;
  test::WriteFile(tmp / "spec.yaml", kSpec);
  const std::string spec = (tmp / "spec.yaml").string();
  ASSERT_EQ(RunCli("sweep " + spec + " -o " + (tmp / "whole").string() + " -q --jobs 2").code, 0);
  {
    Background sweep({"sweep", spec, "-o", (tmp / "killed").string(), "-q --jobs 2"}, (tmp / "killed.log").string());
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    while (CellsDone(tmp / "killed") < 6 && std::chrono::steady_clock::now() < end)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    EXPECT_EQ(sweep.Kill(SIGKILL), 128 + SIGKILL);
  }
  const size_t before = CellsDone(tmp / "killed");
  ASSERT_GE(before, 6u);
  ASSERT_LT(before, 12u) << "the sweep ended before it was killed";
  // What each finished cell recorded when it ran: a cell run again would change it.
  std::map<std::string, std::string> utc;
  for (const auto& e : fs::directory_iterator(tmp / "killed" / "cells"))
    if (e.path().filename().string()[0] != '.') utc[e.path().filename().string()] = ReadJsonFile(e.path() / "run.json")["utc"];
  // Without --resume the folder is refused, named.
  const test::CliResult refused = RunCli("sweep " + spec + " -o " + (tmp / "killed").string() + " -q");
  EXPECT_EQ(refused.code, 1);
  EXPECT_NE(refused.out.find("--resume"), std::string::npos) << refused.out;
  const test::CliResult resumed = RunCli("sweep " + spec + " -o " + (tmp / "killed").string() + " -q --resume --jobs 2");
  ASSERT_EQ(resumed.code, 0) << resumed.out;
  EXPECT_NE(resumed.out.find(std::to_string(12 - before) + " run now, " + std::to_string(before) + " done before"), std::string::npos)
      << resumed.out;
  for (const auto& [key, when] : utc) EXPECT_EQ(ReadJsonFile(tmp / "killed" / "cells" / key / "run.json")["utc"], when) << key;
  EXPECT_EQ(CsvWithoutTimes(tmp / "killed" / "summary.csv"), CsvWithoutTimes(tmp / "whole" / "summary.csv"));
  // --aggregate writes the same summary again from the cells on disk.
  fs::remove(tmp / "whole" / "summary.csv");
  ASSERT_EQ(RunCli("sweep --aggregate " + (tmp / "whole").string()).code, 0);
  EXPECT_EQ(CsvWithoutTimes(tmp / "killed" / "summary.csv"), CsvWithoutTimes(tmp / "whole" / "summary.csv"));
}

TEST(SweepCli, ABadSpecIsRefusedWithItsLineAndNothingIsMade) {
  TempDir tmp;
  test::WriteFile(tmp / "spec.yaml", "envrecon_sweep: 1\naxes:\n  laser.noise_sigma_mm: [5, -1]\n");
  const test::CliResult r = RunCli("sweep " + (tmp / "spec.yaml").string() + " -o " + (tmp / "out").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find((tmp / "spec.yaml").string() + ":3:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("laser.noise_sigma_mm"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(tmp / "out"));
}

// The running children of `pid` (Linux's /proc/PID/task/PID/children).
std::vector<pid_t> Children(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/task/" + std::to_string(pid) + "/children");
  std::vector<pid_t> out;
  for (pid_t c; in >> c;) out.push_back(c);
  return out;
}

TEST(SweepCli, ACellThatCrashesIsRecordedWithItsSignalAndTheOthersFinish) {
  TempDir tmp;
  test::WriteFile(tmp / "spec.yaml", "envrecon_sweep: 1\nset: {camera.enabled: false}\naxes:\n  segment.grow_angle_deg: [4, 6, 8, 10]\n");
  const fs::path out = tmp / "out";
  Background sweep({"sweep", (tmp / "spec.yaml").string(), "-o", out.string(), "-q --jobs 1"}, (tmp / "log").string());
  // The first cell's child (after the one shared simulation), crashed by a segmentation fault.
  std::string victim;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (victim.empty() && std::chrono::steady_clock::now() < end) {
    if (fs::exists(out / "cells"))
      for (const auto& e : fs::directory_iterator(out / "cells")) {
        const std::string name = e.path().filename().string();
        if (name.size() > 5 && name.front() == '.' && name.substr(name.size() - 4) == ".log") victim = name.substr(1, name.size() - 5);
      }
    if (victim.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_FALSE(victim.empty()) << "no cell started";
  const std::vector<pid_t> kids = Children(sweep.pid());
  ASSERT_EQ(kids.size(), 1u);
  ::kill(kids[0], SIGSEGV);
  EXPECT_EQ(sweep.Wait(), 1);
  const fs::path record = out / "failed" / (victim + ".json");
  ASSERT_TRUE(fs::exists(record)) << ReadWholeFile(tmp / "log");
  const nlohmann::json f = ReadJsonFile(record);
  // Killed by its SIGSEGV (under AddressSanitizer, whose handler takes the signal: by the abort it ends with).
  EXPECT_NE(f["error"].get<std::string>().find("crashed (killed by signal "), std::string::npos) << f.dump();
  EXPECT_NE(f["status"].get<std::string>().find("killed by signal "), std::string::npos) << f.dump();
  EXPECT_EQ(CellsDone(out), 3u);
  EXPECT_NE(ReadWholeFile(tmp / "log").find("cell " + victim + " failed: crashed"), std::string::npos) << ReadWholeFile(tmp / "log");
  // --resume runs only it.
  const test::CliResult again = RunCli("sweep " + (tmp / "spec.yaml").string() + " -o " + out.string() + " -q --resume");
  EXPECT_EQ(again.code, 0) << again.out;
  EXPECT_NE(again.out.find("4 cells, 1 run now, 3 done before, 0 failed"), std::string::npos) << again.out;
}

TEST(SweepCli, SlurmDryRunPrintsTheArraysAndTheirDependenciesAndWritesNothing) {
  TempDir tmp;
  test::WriteFile(tmp / "spec.yaml", std::string(kSpec) + "slurm: {max_tasks: 3}\ntime_limit_s: 90\n");
  const fs::path out = tmp / "out";
  const test::CliResult r = RunCli("sweep " + (tmp / "spec.yaml").string() + " -o " + out.string() +
                                   " --backend slurm --dry-run --cpus-per-task 2 --partition lab --sbatch-arg=--account=x");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_FALSE(fs::exists(out));
  // 12 cells, none sharing a simulation: two arrays of 12 tasks at most 3 at a time, cells after every simulation, the aggregation after the cells.
  for (const char* want : {"(12 simulations, 12 cells; 0 cells done before)", "JOB_0=$(sbatch --parsable '--array=0-11%3' ",
                           "JOB_1=$(sbatch --parsable '--array=0-11%3' --dependency=afterany:$JOB_0 ",
                           "JOB_2=$(sbatch --parsable --dependency=afterany:$JOB_1 ", "#SBATCH --cpus-per-task=2\n", "#SBATCH --partition=lab\n",
                           "#SBATCH --account=x\n", "#SBATCH --time=3\n", " sweep --task cell --index ", " sweep -q --aggregate "})
    EXPECT_NE(r.out.find(want), std::string::npos) << want << "\n" << r.out;
  // The local backend refuses SLURM's options.
  EXPECT_NE(RunCli("sweep " + (tmp / "spec.yaml").string() + " -o " + out.string() + " --dry-run").code, 0);
}

}  // namespace
}  // namespace envrecon
