// The SLURM backend of envrecon sweep against a real one-node cluster
// (Debian's slurmctld, slurmd and munge), started and stopped around these
// tests by scripts/slurm-cluster (ctest fixture "slurm", tests/CMakeLists.txt),
// which names it in SLURM_CONF: the sweep through sbatch job arrays gives
// the local backend's summary.csv number for number; a cell past its time
// limit is recorded as failed, the sweep exits nonzero, and --resume runs it.
#include <gtest/gtest.h>

#include <cstdlib>
#include <set>

#include "recon/base/json_io.h"
#include "tests/support/cli.h"
#include "tests/support/sweep_csv.h"
#include "tests/support/test_support.h"

namespace envrecon {
namespace {
namespace fs = std::filesystem;
using test::CsvWithoutTimes;
using test::RunCli;
using test::TempDir;

// 6 cells on 3 shared simulations, at most 2 tasks at a time.
const char* kSpec = R"(envrecon_sweep: 1
name: slurm_equals_local
set: {camera.enabled: false, tilt.steps: 120, tilt.step_deg: 0.75}
axes:
  laser.noise_sigma_mm: [5, 15, 30]
  segment.grow_angle_deg: [4, 8]
seeds: 1
slurm: {max_tasks: 2}
)";

class SlurmSweep : public ::testing::Test {
 protected:
  void SetUp() override {
    const char* conf = std::getenv("SLURM_CONF");
    ASSERT_TRUE(conf && fs::exists(conf)) << "SLURM_CONF names no cluster: these tests run under ctest, whose fixture starts one "
                                             "(scripts/slurm-cluster start DIR)";
  }
  static std::set<std::string> Logs(const fs::path& dir, const std::string& kind) {
    std::set<std::string> s;
    for (const auto& e : fs::directory_iterator(dir / "slurm" / "logs"))
      if (e.path().filename().string().rfind(kind + "-", 0) == 0) s.insert(e.path().filename().string());
    return s;
  }
};

TEST_F(SlurmSweep, JobArraysThroughSbatchGiveTheLocalSummaryNumberForNumber) {
  TempDir tmp;
  test::WriteFile(tmp / "spec.yaml", kSpec);
  const std::string spec = (tmp / "spec.yaml").string();
  const test::CliResult local = RunCli("sweep " + spec + " -o " + (tmp / "local").string() + " -q --jobs 2");
  ASSERT_EQ(local.code, 0) << local.out;
  const test::CliResult slurm = RunCli("sweep " + spec + " -o " + (tmp / "slurm").string() + " --backend slurm --wait");
  ASSERT_EQ(slurm.code, 0) << slurm.out;
  EXPECT_NE(slurm.out.find("3 simulations and 6 cells submitted"), std::string::npos) << slurm.out;
  const std::vector<std::string> csv = CsvWithoutTimes(tmp / "local" / "summary.csv");
  ASSERT_EQ(csv.size(), 7u);  // the header and 6 cells
  EXPECT_EQ(CsvWithoutTimes(tmp / "slurm" / "summary.csv"), csv);
  // It ran as arrays: one task (and its log) per simulation and per cell, and the aggregation job after them.
  EXPECT_EQ(Logs(tmp / "slurm", "sim").size(), 3u);
  EXPECT_EQ(Logs(tmp / "slurm", "cell").size(), 6u);
  EXPECT_EQ(Logs(tmp / "slurm", "aggregate").size(), 1u);
  const nlohmann::json sum = ReadJsonFile(tmp / "slurm" / "summary.json");
  EXPECT_EQ(sum["done"], 6);
  EXPECT_EQ(sum["failed"], 0);
  EXPECT_TRUE(fs::exists(tmp / "slurm" / "report.html"));
}

TEST_F(SlurmSweep, ATaskPastItsTimeLimitIsRecordedTheSweepFailsAndResumeRunsIt) {
  TempDir tmp;
  test::WriteFile(tmp / "slow.yaml", std::string(kSpec) + "time_limit_s: 0.02\n");
  test::WriteFile(tmp / "spec.yaml", kSpec);
  const test::CliResult r = RunCli("sweep " + (tmp / "slow.yaml").string() + " -o " + (tmp / "s").string() + " --backend slurm --wait");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("6 of 6 cells failed"), std::string::npos) << r.out;
  size_t failed = 0;
  for (const auto& e : fs::directory_iterator(tmp / "s" / "failed")) {
    const nlohmann::json f = ReadJsonFile(e.path());
    EXPECT_NE(f["error"].get<std::string>().find("passed the time limit of 0.02 s"), std::string::npos) << f.dump();
    EXPECT_EQ(f["status"], "killed by signal 9 (Killed)");
    ++failed;
  }
  EXPECT_EQ(failed, 6u);
  EXPECT_EQ(ReadJsonFile(tmp / "s" / "summary.json")["failed"], 6);
  // Without the limit, --resume runs them: the same summary as a local run of the spec.
  const test::CliResult again = RunCli("sweep " + (tmp / "spec.yaml").string() + " -o " + (tmp / "s").string() + " --backend slurm --wait --resume");
  ASSERT_EQ(again.code, 0) << again.out;
  EXPECT_TRUE(fs::is_empty(tmp / "s" / "failed"));
  ASSERT_EQ(RunCli("sweep " + (tmp / "spec.yaml").string() + " -o " + (tmp / "l").string() + " -q").code, 0);
  EXPECT_EQ(CsvWithoutTimes(tmp / "s" / "summary.csv"), CsvWithoutTimes(tmp / "l" / "summary.csv"));
}

}  // namespace
}  // namespace envrecon
