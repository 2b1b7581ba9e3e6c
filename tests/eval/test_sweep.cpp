// Parameter sweeps (eval/sweep.h): the spec's errors with their lines, the
// cells a spec makes and their keys, the local backend (shared simulations,
// failures, time limits, resume) and the aggregation.
#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <sstream>

#include "eval/sweep.h"
#include "recon/base/error.h"
#include "recon/base/json_io.h"
#include "tests/support/sweep_csv.h"
#include "tests/support/test_support.h"

namespace envrecon::eval {
namespace {
namespace fs = std::filesystem;
using envrecon::test::TempDir;
using envrecon::test::WriteFile;

fs::path Spec(const TempDir& t, const std::string& text, const std::string& name = "spec.yaml") {
  WriteFile(t / name, text);
  return t / name;
}

void ExpectSpecError(const std::string& text, const std::string& line, const std::string& what) {
  TempDir t;
  const fs::path p = Spec(t, text);
  try {
    ReadSweepSpec(p);
    FAIL() << "accepted:\n" << text;
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(p.string() + ":" + line + ":"), std::string::npos) << m;
    EXPECT_NE(m.find(what), std::string::npos) << m;
  }
}

TEST(SweepSpec, ErrorsNameTheLineBeforeAnythingRuns) {
  const std::string h = "envrecon_sweep: 1\n";
  ExpectSpecError(h + "axis:\n  laser.fov_deg: [100]\n", "2", "unknown key 'axis'");
  ExpectSpecError(h + "axes:\n  laser.fov_deg: []\n", "3", "at least one value");
  ExpectSpecError(h + "axes:\n  laser.noise_sigma_mm: [5, five]\n", "3", "laser.noise_sigma_mm");
  ExpectSpecError(h + "axes:\n  laser.no_such_key: [1]\n", "3", "laser.no_such_key");
  ExpectSpecError(h + "set:\n  tilt.steps: 0.5\n", "3", "tilt.steps");
  ExpectSpecError(h + "seeds: many\n", "2", "expected a number");
  ExpectSpecError(h + "seeds: [1, 1]\n", "2", "seed 1 is listed twice");
  ExpectSpecError(h + "zip:\n  - {tilt.steps: [100, 200], tilt.step_deg: [0.9]}\n", "3", "vary together");
  ExpectSpecError(h + "axes:\n  laser.resolution_deg: {from: 0.25, to: 1}\n", "3", "one of step or count");
  ExpectSpecError(h + "stages: [simulate, evaluate]\n", "2", "evaluate needs reconstruct");
  ExpectSpecError(h + "scenes: [no_such_scene.yaml]\n", "2", "does not exist");
  ExpectSpecError(h + "set: {tilt.steps: 100}\naxes: {tilt.steps: [50, 60]}\n", "1", "'tilt.steps' is set twice");
  ExpectSpecError("name: x\n", "1", "not a sweep spec");
  ExpectSpecError(h + "axes: [unclosed\n", "3", "invalid YAML");
}

TEST(SweepSpec, CellsAreTheGridTimesTheZipsTimesTheSeedsKeyedByTheirConfiguration) {
  TempDir t;
  const SweepSpec spec = ReadSweepSpec(Spec(t, R"(envrecon_sweep: 1
set: {camera.enabled: false}
axes:
  laser.noise_sigma_mm: {from: 5, to: 15, step: 5}
  segment.grow_angle_deg: [6, 10]
zip:
  - {tilt.steps: [100, 200], tilt.step_deg: [0.9, 0.45]}
seeds: [3, 7]
)"));
  EXPECT_EQ((std::vector<std::string>{"5", "10", "15"}), spec.axes[0].values);
  // A range of steps of 0.1 reads as written (0.3, not 0.30000000000000004).
  const SweepSpec tenths = ReadSweepSpec(Spec(t, "envrecon_sweep: 1\naxes: {laser.noise_sigma_mm: {from: 0.1, to: 0.5, step: 0.1}}\n", "tenths.yaml"));
  EXPECT_EQ((std::vector<std::string>{"0.1", "0.2", "0.3", "0.4", "0.5"}), tenths.axes[0].values);
  const std::vector<SweepCell> cells = ExpandSweep(spec);
  ASSERT_EQ(cells.size(), 3u * 2 * 2 * 2);
  std::set<std::string> keys, sims;
  for (const SweepCell& c : cells) keys.insert(c.key), sims.insert(c.sim_key);
  EXPECT_EQ(keys.size(), cells.size());
  // segment.* is a reconstruction setting: the two cells that differ only in
  // it share one simulation; noise, sweep and seed make new ones.
  EXPECT_EQ(sims.size(), 3u * 2 * 2);
  EXPECT_EQ(cells[0].sim_key, cells[4].sim_key);  // grow angle 6 and 10, same zip and seed
  EXPECT_EQ(cells[0].axis_values[1].second, "6");
  EXPECT_EQ(cells[4].axis_values[1].second, "10");
  // The zip's axes move together.
  for (const SweepCell& c : cells) EXPECT_EQ(c.axis_values[2].second == "100", c.axis_values[3].second == "0.9");
  // The effective configuration decides the key: the same cell in other words has the same key.
  const SweepSpec again = ReadSweepSpec(Spec(t, R"(envrecon_sweep: 1
set: {camera.enabled: false, tilt.steps: 100, tilt.step_deg: 0.9, segment.grow_angle_deg: 6}
axes: {laser.noise_sigma_mm: [5.0]}
seeds: [3]
)", "again.yaml"));
  EXPECT_EQ(ExpandSweep(again).at(0).key, cells[0].key);
}

// A small sweep through the local backend: 2 noise levels x 2 grow angles
// x 2 seeds, 4 simulations shared by 8 cells.
const char* kSmall = R"(envrecon_sweep: 1
name: small
set: {camera.enabled: false, tilt.steps: 90, tilt.step_deg: 1.0}
axes:
  laser.noise_sigma_mm: [5, 20]
  segment.grow_angle_deg: [6, 10]
seeds: 2
)";

using test::CsvWithoutTimes;

TEST(SweepLocal, SharesSimulationsAggregatesAndResumesOnlyWhatIsNotDone) {
  TempDir t;
  const SweepSpec spec = ReadSweepSpec(Spec(t, kSmall));
  SweepRunOptions o;
  o.jobs = 2;
  const SweepOutcome r = RunSweepLocal(spec, t / "sw", o);
  EXPECT_EQ(r.cells, 8u);
  EXPECT_EQ(r.ran, 8u);
  EXPECT_TRUE(r.failed.empty()) << r.failed.front().second;
  size_t sims = 0;
  for (const auto& e : fs::directory_iterator(t / "sw" / "sims")) sims += e.is_directory();
  EXPECT_EQ(sims, 4u);
  // summary.csv: a header and a row a cell, the axes and the metrics.
  const std::vector<std::string> csv = CsvWithoutTimes(t / "sw" / "summary.csv");
  ASSERT_EQ(csv.size(), 9u);
  EXPECT_EQ(csv[0].rfind("key,status,scene,seed,laser.noise_sigma_mm,segment.grow_angle_deg,planes.correct,", 0), 0u) << csv[0];
  const auto summary = ReadJsonFile(t / "sw" / "summary.json");
  EXPECT_EQ(summary["done"], 8);
  for (const auto& c : summary["cells"]) {
    EXPECT_EQ(c["status"], "done");
    // Every cell's metric is the one its own metrics.json holds.
    const auto m = ReadJsonFile(t / "sw" / "cells" / c["key"].get<std::string>() / "metrics.json");
    EXPECT_EQ(c["metrics"]["planes.correct"], m["planes"]["correct"]);
    EXPECT_GT(m["planes"]["correct"].get<int>(), 3);
  }
  for (const char* f : {"report.md", "report.html", "plots/planes_correct__laser_noise_sigma_mm.svg"})
    EXPECT_TRUE(fs::exists(t / "sw" / f)) << f;
  // A cell and a simulation lost (as a kill leaves them): --resume makes only those again.
  const std::string lost = summary["cells"][5]["key"];
  const auto before = ReadJsonFile(t / "sw" / "cells" / summary["cells"][0]["key"].get<std::string>() / "run.json")["utc"];
  fs::remove_all(t / "sw" / "cells" / lost);
  fs::rename(t / "sw" / "cells" / summary["cells"][6]["key"].get<std::string>(),
             t / "sw" / "cells" / ("." + summary["cells"][6]["key"].get<std::string>() + ".tmp"));  // half-made
  o.resume = true;
  const SweepOutcome again = RunSweepLocal(spec, t / "sw", o);
  EXPECT_EQ(again.ran, 2u);
  EXPECT_EQ(again.skipped, 6u);
  EXPECT_EQ(ReadJsonFile(t / "sw" / "cells" / summary["cells"][0]["key"].get<std::string>() / "run.json")["utc"], before);
  EXPECT_EQ(CsvWithoutTimes(t / "sw" / "summary.csv"), csv);
  // Without --resume the folder is not touched.
  o.resume = false;
  EXPECT_THROW(RunSweepLocal(spec, t / "sw", o), InputError);
}

// A cell past its time limit is that cell's failure: named with its error,
// the others run, and --resume runs it again.
TEST(SweepLocal, ACellPastItsTimeLimitFailsAloneNamedWithItsError) {
  TempDir t;
  // 20000 tilt steps (14 million beams) take the simulation or the cell far
  // past 8 s on any machine of today; 90 steps take a fraction of a second
  // (3-5 s in the sanitizer build, with the other cell running beside it).
  const SweepSpec spec = ReadSweepSpec(Spec(t, R"(envrecon_sweep: 1
set: {camera.enabled: false}
zip:
  - {tilt.steps: [90, 20000], tilt.step_deg: [1.0, 0.0045]}
time_limit_s: 8
)"));
  SweepRunOptions o;
  o.jobs = 2;
  const SweepOutcome r = RunSweepLocal(spec, t / "sw", o);
  ASSERT_EQ(r.failed.size(), 1u);
  EXPECT_NE(r.failed[0].second.find("passed the time limit of 8 s"), std::string::npos) << r.failed[0].second;
  const auto summary = ReadJsonFile(t / "sw" / "summary.json");
  EXPECT_EQ(summary["done"], 1);
  EXPECT_EQ(summary["failed"], 1);
  const auto f = ReadJsonFile(t / "sw" / "failed" / (r.failed[0].first + ".json"));
  EXPECT_EQ(f["axes"]["tilt.steps"], "20000");
  const std::string md = ReadWholeFile(t / "sw" / "report.md");
  EXPECT_NE(md.find("## Failed cells"), std::string::npos);
  EXPECT_NE(md.find("passed the time limit"), std::string::npos);
}

TEST(Sweep, FlattenScalarsGivesEveryNumberByItsDottedPath) {
  const nlohmann::json doc = {{"a", {{"b", 1.5}, {"c", {{"d", true}}}, {"s", "text"}}}, {"n", 3}, {"l", {1, 2}}};
  const auto flat = FlattenScalars(doc);
  ASSERT_EQ(flat.size(), 3u);
  EXPECT_EQ(flat[0].first, "a.b");
  EXPECT_EQ(flat[1].first, "a.c.d");
  EXPECT_EQ(flat[2].first, "n");
}

}  // namespace
}  // namespace envrecon::eval
