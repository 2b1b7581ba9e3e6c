// Parameter sweeps (`envrecon sweep`, docs/sweeps.md): a spec names scenes,
// base settings, axes (a full grid, and groups of axes that vary together)
// and seeds; each cell is the experiment at one combination, keyed by a hash
// of its effective configuration. A simulation is made once and shared by the
// cells that differ only in reconstruction settings.
//
//   DIR/spec.yaml            the spec as run
//   DIR/sims/<sim key>/      a shared simulated dataset (run.json beside it)
//   DIR/cells/<key>/         a cell: recon/, metrics.json, run.json, report.md
//   DIR/failed/<key>.json    a cell that failed: its error and exit status
//   DIR/summary.csv, summary.json, report.md, report.html (AggregateSweep)
//
// A sim or cell folder appears only complete (made as .<key>.tmp, renamed).
// Cells run in-process (RunSweepSimulation, RunSweepCell) and, by the local
// backend, each in a forked child: a cell that crashes or passes its time
// limit is that cell's failure, not the sweep's, and its memory goes with it.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace envrecon::eval {

using Setting = std::pair<std::string, std::string>;  // a key and its value as --set takes it

struct SweepScene {
  std::string label;                       // "corridor" (the embedded one), a file's stem, "generated"
  std::filesystem::path file;              // empty: the embedded corridor or a generated one
  std::optional<nlohmann::json> generate;  // `scene generate`'s parameters (sim::CorridorSpec's fields)
  uint64_t generate_seed = 0;
  std::string identity;                    // what the keys hash: the file's text, or the parameters and seed
};

struct SweepAxis {
  std::string key;
  std::vector<std::string> values;
};

struct SweepSpec {
  std::filesystem::path file;  // relative paths in it are from its folder
  std::string text;            // as read
  std::string name;
  std::vector<SweepScene> scenes;
  std::filesystem::path config_file;  // base settings from a --config file (empty: none)
  std::vector<Setting> settings;      // base --set settings, after the config file
  std::vector<SweepAxis> axes;        // the full grid of these
  std::vector<std::vector<SweepAxis>> zips;  // each group varies together (equal lengths), crossed with the rest
  std::vector<uint64_t> seeds;
  bool reconstruct = true, evaluate = true;  // the stages after simulate
  std::vector<std::string> metrics;          // metrics.json paths the report plots (dotted)
  double time_limit_s = 0;                   // per cell and per simulation (0: none)
  int slurm_max_tasks = 0;                   // the job array's %K (0: no limit)
  std::map<std::string, long> lines;         // each setting's and axis's line in the file, for messages
};

// Reads and checks a spec: every error (an unknown key, a value of the
// wrong type, an empty axis, a setting its command refuses) an InputError
// naming the file and line, before anything runs.
SweepSpec ReadSweepSpec(const std::filesystem::path& file);
// The same from the spec's text; `file` names it (and its folder the relative paths).
SweepSpec ParseSweepSpec(const std::string& text, const std::filesystem::path& file);

struct SweepCell {
  std::string key;      // 16 hex digits
  std::string sim_key;  // the simulation it shares
  size_t scene = 0;     // into spec.scenes
  uint64_t seed = 1;
  std::vector<Setting> axis_values;  // this cell's value of each axis (grid, then zips), in the spec's order
  std::vector<Setting> settings;     // every setting of the cell: base, then axes
  nlohmann::json sim_config, recon_config;  // effective (eval/settings.h EffectiveConfig)
};

// Every cell of the spec: scenes x grid x zips x seeds, in that order.
std::vector<SweepCell> ExpandSweep(const SweepSpec& spec);

// The cell's shared simulation into dir/sims/<sim key>, unless it is there.
// `threads`: the worker threads of a simulation or reconstruction whose
// settings leave them at 0 (all cores); the results do not depend on it
// (recon/base/parallel.h), so neither does the key.
void RunSweepSimulation(const SweepSpec& spec, const SweepCell& cell, const std::filesystem::path& dir, int threads = 0);
// The cell's stages after the simulation (which must be there) into dir/cells/<key>.
void RunSweepCell(const SweepSpec& spec, const SweepCell& cell, const std::filesystem::path& dir, int threads = 0);

// The sweep folder for `spec`: made (refused when it holds anything), or for
// resume one a sweep made; spec.yaml is the spec as run, sweep.json names
// the spec's own file (whose relative paths hold).
void PrepareSweepDir(const SweepSpec& spec, const std::filesystem::path& dir, bool resume);
// The spec a sweep folder was made from: its own file, or (moved away) the copy.
std::filesystem::path SweepSpecOf(const std::filesystem::path& dir);

struct SweepProgress {
  size_t cells = 0, done = 0, failed = 0, running = 0;
  size_t sims = 0, sims_done = 0;
  double elapsed_s = 0, eta_s = -1;  // -1: not known yet
};

struct SweepRunOptions {
  int jobs = 0;         // cells at a time (0: the core count); each gets the cores / jobs threads its settings leave to it
  bool resume = false;  // run only what is not done (and what failed before)
  std::function<void(const SweepProgress&)> progress;
  const std::atomic<bool>* stop = nullptr;  // set: the running cells are ended, the rest left for --resume
};

struct SweepOutcome {
  size_t cells = 0, ran = 0, skipped = 0;  // skipped: done before (resume)
  std::vector<std::pair<std::string, std::string>> failed;  // key, why
  bool interrupted = false;  // stopped before the end (not aggregated)
  double wall_s = 0;
};

// The local backend: simulations first (each once), cells as their
// simulation is ready, `jobs` children at a time, then AggregateSweep.
// Each child is forked: call it from a process that has not yet started
// thread pools of its own (Embree's TBB), as `envrecon sweep` does.
SweepOutcome RunSweepLocal(const SweepSpec& spec, const std::filesystem::path& dir, const SweepRunOptions& options);

// The SLURM backend (docs/sweeps.md): the work left is written as job
// arrays, one task per simulation and one per cell (cells after every
// simulation ended: --dependency=afterany), then an aggregation job after
// the cells (afterany). Each task is `envrecon sweep --task sim|cell
// --index I DIR`: RunSweepTask, the same supervised child as the local
// backend's, so a crash or a time limit is recorded the same way.
struct SlurmOptions {
  std::filesystem::path executable;  // the envrecon each task runs (absolute)
  int max_tasks = 0;                 // the arrays' %K: tasks at a time (0: the spec's slurm.max_tasks, or no limit)
  int cpus_per_task = 1;             // --cpus-per-task, and the threads of each task
  std::string partition;             // --partition (empty: the cluster's default)
  std::vector<std::string> sbatch_args;  // more sbatch options, each as one argument ("--account=x")
  size_t array_chunk = 1000;         // tasks in one array at most (SLURM's MaxArraySize is 1001 by default); more chain
  bool resume = false;
};

struct SlurmSubmission {
  std::filesystem::path script;    // the batch script it submits
  std::vector<std::string> args;   // sbatch's arguments before the script (--array, --dependency=afterany:<jobs of...>)
  std::vector<size_t> after;       // the submissions (indices) it waits for; their job ids fill its --dependency
  std::string job_id;              // once submitted
};

struct SlurmPlan {
  std::vector<std::pair<std::filesystem::path, std::string>> files;  // the scripts and task lists, by path, with their text
  std::vector<SlurmSubmission> submissions;                          // in the order they are submitted
  size_t sims = 0, cells = 0, skipped = 0;                           // tasks, and cells done before
  bool resume = false;
};

// The scripts and sbatch calls for the work left in `dir` (a new sweep
// folder, or with options.resume one a sweep made); nothing is written.
SlurmPlan PlanSlurmSweep(const SweepSpec& spec, const std::filesystem::path& dir, const SlurmOptions& options);
// The sbatch command lines of a plan, as a shell would run them (job ids as $JOB_<n>).
std::string SlurmCommands(const SlurmPlan& plan);
// Prepares the folder as RunSweepLocal does, writes the plan's files and
// submits it with `sbatch` (found on PATH; SLURM_CONF names the cluster),
// filling the job ids. `wait`: returns when the aggregation job has ended
// (throws if it failed), so the sweep's summary is there.
void SubmitSlurmSweep(const SweepSpec& spec, const std::filesystem::path& dir, SlurmPlan& plan, bool wait);

// One task of a SLURM sweep: the index-th line of DIR/slurm/sims.txt or
// cells.txt, run in a supervised child (the spec's time limit); a failure
// is recorded in DIR/failed/ as the local backend does. Returns whether it succeeded.
bool RunSweepTask(const std::filesystem::path& dir, bool sim, size_t index, int threads);

// summary.csv, summary.json, report.md and report.html from the cells on disk.
void AggregateSweep(const SweepSpec& spec, const std::filesystem::path& dir);

// A cell's metrics.json (and its run.json's timings) as one row: every
// scalar by its dotted path.
std::vector<std::pair<std::string, nlohmann::json>> FlattenScalars(const nlohmann::json& doc, const std::string& prefix = "");

}  // namespace envrecon::eval
