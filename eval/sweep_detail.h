// What the sweep's backends share (eval/sweep.cpp, eval/sweep_slurm.cpp):
// the work left to do in a sweep folder, and a child process that runs one
// simulation or cell under the spec's time limit. Not a public API.
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "eval/sweep.h"

namespace envrecon::eval::detail {

struct SweepWork {
  std::vector<SweepCell> cells;  // every cell of the spec
  size_t skipped = 0;            // done before
  std::map<std::string, std::vector<size_t>> by_sim;  // sim key -> its cells not done
  std::vector<std::string> sim_order;                 // the sims of those cells, first seen first
  std::vector<size_t> ready;                          // cells not done whose simulation is there
  std::vector<std::string> sims_to_run;               // sims not there
};

// The work left in a prepared sweep folder; half-made folders removed, and
// the failure records of the cells not done (they run again).
// `tidy` false: only look (the folder may not exist yet).
SweepWork PendingWork(const SweepSpec& spec, const std::filesystem::path& dir, bool tidy = true);

// PrepareSweepDir's refusals: a new sweep into a folder with something in
// it, or a resume where no sweep was made.
void CheckSweepDir(const std::filesystem::path& dir, bool resume);

// Forks a child that runs `work` with its output in `log`; an exception's
// message goes to `error_file`. Killed with its parent. The child never returns.
pid_t Spawn(const std::filesystem::path& log, const std::filesystem::path& error_file, const std::function<void()>& work);
// "exit status 1", "killed by signal 9 (Killed)".
std::string Describe(int status);
// Why a child ended ("": it did not fail): its error file's message, the
// time limit, or a crash. Removes the error file.
std::string WhyEnded(const SweepSpec& spec, int status, double seconds, const std::filesystem::path& error_file);
// DIR/failed/<key>.json: the cell, its error, status and seconds.
void RecordFailure(const SweepSpec& spec, const std::filesystem::path& dir, const SweepCell& cell, const std::string& why,
                   const std::string& status, double seconds);

}  // namespace envrecon::eval::detail
