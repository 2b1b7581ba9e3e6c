// The SLURM backend of a sweep (eval/sweep.h, docs/sweeps.md): job arrays
// written as batch scripts and submitted with sbatch; each task runs
// `envrecon sweep --task sim|cell --index I -o DIR`.
//
// sbatch options as SLURM 22.05 documents them (sbatch(1)): --array=0-N%K
// (a task count limit K), --dependency=afterany:<id>[:<id>...] (start after
// those jobs ended, however they ended), --parsable (print "<id>[;cluster]"),
// --wait (return when the job has ended, with its exit code).
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <sstream>
#include <thread>

#include "eval/sweep.h"
#include "eval/sweep_detail.h"
#include "recon/base/error.h"
#include "recon/base/json_io.h"

extern char** environ;

namespace envrecon::eval {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

// 'text' for a POSIX shell.
std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string ListText(const std::vector<std::string>& keys) {
  std::string t;
  for (const auto& k : keys) t += k + "\n";
  return t;
}

// A batch script running tasks of `kind` ("sim" or "cell").
std::string TaskScript(const SweepSpec& spec, const fs::path& dir, const SlurmOptions& o, const std::string& kind) {
  std::string s = "#!/bin/bash\n# envrecon sweep '" + spec.name + "': one " + (kind == "sim" ? "simulation" : "cell") +
                  " per array task, the index-th line of " + kind + "s.txt beside this script.\n"
                  "# Written by `envrecon sweep --backend slurm`; submitted with --array (and --export=ALL,ENVRECON_TASK_OFFSET=<first> past one array).\n";
  s += "#SBATCH --job-name=envrecon-" + kind + "\n";
  s += "#SBATCH --output=" + (dir / "slurm" / "logs" / (kind + "-%A_%a.out")).string() + "\n";
  s += "#SBATCH --cpus-per-task=" + std::to_string(o.cpus_per_task) + "\n";
  // SLURM's limit a little past the spec's own, so the task records the time limit itself.
  if (spec.time_limit_s > 0) s += "#SBATCH --time=" + std::to_string(static_cast<long>(std::ceil(spec.time_limit_s / 60.0)) + 1) + "\n";
  if (!o.partition.empty()) s += "#SBATCH --partition=" + o.partition + "\n";
  for (const auto& a : o.sbatch_args) s += "#SBATCH " + a + "\n";
  s += "exec " + Quote(o.executable.string()) + " sweep --task " + kind +
       " --index \"$(( ${ENVRECON_TASK_OFFSET:-0} + SLURM_ARRAY_TASK_ID ))\" --threads " + std::to_string(o.cpus_per_task) + " -q -o " +
       Quote(dir.string()) + "\n";
  return s;
}

struct Command {
  int status = 0;
  std::string output;  // stdout and stderr
};

Command Run(const std::vector<std::string>& argv) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) throw InputError(std::string("pipe: ") + std::strerror(errno));
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, fds[1], 1);
  posix_spawn_file_actions_adddup2(&fa, fds[1], 2);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, argv[0].c_str(), &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  ::close(fds[1]);
  if (rc != 0) {
    ::close(fds[0]);
    throw InputError(argv[0] + ": cannot be run (" + std::strerror(rc) + "): is SLURM's client (slurm-client) installed?");
  }
  Command c;
  char buf[4096];
  for (ssize_t n; (n = ::read(fds[0], buf, sizeof buf)) != 0;) {
    if (n < 0) {
      if (errno == EINTR) continue;
      break;
    }
    c.output.append(buf, static_cast<size_t>(n));
  }
  ::close(fds[0]);
  while (::waitpid(pid, &c.status, 0) < 0 && errno == EINTR) {
  }
  return c;
}

std::string OneLine(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  for (char& c : s)
    if (c == '\n') c = ' ';
  return s;
}

// Adds the submissions of `n` tasks of `script`, chained so the %K limit
// holds over them all; each also after `after`. Returns their indices.
std::vector<size_t> AddArrays(SlurmPlan& plan, const fs::path& script, size_t n, const SlurmOptions& o, int max_tasks,
                              const std::vector<size_t>& after) {
  std::vector<size_t> mine;
  const size_t chunk = std::max<size_t>(1, o.array_chunk);
  for (size_t first = 0; first < n; first += chunk) {
    SlurmSubmission s;
    s.script = script;
    const size_t count = std::min(chunk, n - first);
    s.args.push_back("--array=0-" + std::to_string(count - 1) + (max_tasks > 0 ? "%" + std::to_string(max_tasks) : ""));
    if (first > 0) s.args.push_back("--export=ALL,ENVRECON_TASK_OFFSET=" + std::to_string(first));
    s.after = after;
    if (!mine.empty()) s.after.push_back(mine.back());
    mine.push_back(plan.submissions.size());
    plan.submissions.push_back(std::move(s));
  }
  return mine;
}

std::string Dependency(const SlurmPlan& plan, const SlurmSubmission& s, bool with_ids) {
  if (s.after.empty()) return "";
  std::string d = "--dependency=afterany";
  for (size_t i : s.after) d += ":" + (with_ids ? plan.submissions[i].job_id : "$JOB_" + std::to_string(i));
  return d;
}

// Runs `work` in a supervised child (the spec's time limit); "" or why it failed.
std::string Supervised(const SweepSpec& spec, const fs::path& log, const fs::path& err, const std::function<void()>& work,
                       std::string* status_text, double* seconds) {
  fs::remove(err);
  const auto t0 = Clock::now();
  const pid_t pid = detail::Spawn(log, err, work);
  int status = 0;
  for (;;) {
    const pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) break;
    if (r < 0 && errno != EINTR) throw InputError(std::string("waitpid: ") + std::strerror(errno));
    if (spec.time_limit_s > 0 && std::chrono::duration<double>(Clock::now() - t0).count() > spec.time_limit_s) ::kill(pid, SIGKILL);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  *seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  *status_text = detail::Describe(status);
  return detail::WhyEnded(spec, status, *seconds, err);
}

// The job id sbatch --parsable printed: a line "<id>" or "<id>;<cluster>" ("" if none).
std::string ParsableJobId(const std::string& output) {
  std::istringstream in(output);
  for (std::string line; std::getline(in, line);) {
    std::string id = line.substr(0, line.find(';'));
    while (!id.empty() && (id.back() == ' ' || id.back() == '\r' || id.back() == '\t')) id.pop_back();
    if (!id.empty() && id.find_first_not_of("0123456789") == std::string::npos) return id;
  }
  return "";
}

// The value of `key=` in scontrol's one-line output ("" if absent).
std::string Field(const std::string& text, const std::string& key) {
  const size_t at = text.find(key + "=");
  if (at == std::string::npos || (at > 0 && text[at - 1] != ' ' && text[at - 1] != '\n')) return "";
  const size_t from = at + key.size() + 1;
  return text.substr(from, text.find_first_of(" \n", from) - from);
}

// Polls the controller (scontrol, twice a second: sbatch --wait's own
// polling backs off to 10 s) until the job has ended; throws if it failed.
void WaitForSlurmJob(const std::string& job, const fs::path& log) {
  for (int lost = 0;;) {
    const Command c = Run({"scontrol", "show", "job", "-o", job});
    const std::string st = Field(c.output, "JobState");
    if (st.empty()) {
      // Gone from the controller (it keeps ended jobs for MinJobAge), or the controller is not answering.
      if (++lost >= 20) throw InputError("job " + job + ": the controller no longer knows it: " + OneLine(c.output));
    } else {
      lost = 0;
      if (st != "PENDING" && st != "RUNNING" && st != "CONFIGURING" && st != "COMPLETING" && st != "SUSPENDED" && st != "REQUEUED") {
        if (st != "COMPLETED" || Field(c.output, "ExitCode") != "0:0") throw InputError("the aggregation job " + job + " ended " + st + ": see " + log.string());
        return;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
}

}  // namespace

SlurmPlan PlanSlurmSweep(const SweepSpec& spec, const fs::path& dir_in, const SlurmOptions& o) {
  if (o.executable.empty() || !o.executable.is_absolute()) throw InputError("sweep --backend slurm: the tasks' envrecon must be an absolute path");
  if (o.cpus_per_task < 1) throw OptionError("sweep --backend slurm: --cpus-per-task must be at least 1");
  detail::CheckSweepDir(dir_in, o.resume);
  const fs::path dir = fs::absolute(dir_in).lexically_normal();
  const detail::SweepWork w = detail::PendingWork(spec, dir, false);
  SlurmPlan plan;
  plan.resume = o.resume;
  std::vector<std::string> sims = w.sims_to_run, cells;
  for (const std::string& k : w.sim_order)
    for (size_t i : w.by_sim.at(k)) cells.push_back(w.cells[i].key);
  plan.sims = sims.size(), plan.cells = cells.size(), plan.skipped = w.skipped;
  const fs::path sd = dir / "slurm";
  plan.files.emplace_back(sd / "sims.txt", ListText(sims));
  plan.files.emplace_back(sd / "cells.txt", ListText(cells));
  plan.files.emplace_back(sd / "sim.sh", TaskScript(spec, dir, o, "sim"));
  plan.files.emplace_back(sd / "cell.sh", TaskScript(spec, dir, o, "cell"));
  std::string agg = "#!/bin/bash\n# envrecon sweep '" + spec.name +
                    "': summary.csv, summary.json, report.md and report.html, after the cells ended.\n"
                    "#SBATCH --job-name=envrecon-aggregate\n#SBATCH --output=" +
                    (sd / "logs" / "aggregate-%j.out").string() + "\n#SBATCH --cpus-per-task=1\n";
  if (!o.partition.empty()) agg += "#SBATCH --partition=" + o.partition + "\n";
  for (const auto& a : o.sbatch_args) agg += "#SBATCH " + a + "\n";
  agg += "exec " + Quote(o.executable.string()) + " sweep -q --aggregate " + Quote(dir.string()) + "\n";
  plan.files.emplace_back(sd / "aggregate.sh", agg);
  const int k = o.max_tasks > 0 ? o.max_tasks : spec.slurm_max_tasks;
  const std::vector<size_t> sim_jobs = AddArrays(plan, sd / "sim.sh", sims.size(), o, k, {});
  std::vector<size_t> cell_jobs = AddArrays(plan, sd / "cell.sh", cells.size(), o, k, sim_jobs);
  SlurmSubmission a;
  a.script = sd / "aggregate.sh";
  a.after = cell_jobs.empty() ? sim_jobs : cell_jobs;
  plan.submissions.push_back(std::move(a));
  return plan;
}

std::string SlurmCommands(const SlurmPlan& plan) {
  std::string t;
  for (size_t i = 0; i < plan.submissions.size(); ++i) {
    const SlurmSubmission& s = plan.submissions[i];
    t += "JOB_" + std::to_string(i) + "=$(sbatch --parsable";
    for (const auto& a : s.args) t += " " + Quote(a);
    const std::string d = Dependency(plan, s, false);
    if (!d.empty()) t += " " + d;
    t += " " + Quote(s.script.string()) + ")\n";
  }
  return t;
}

void SubmitSlurmSweep(const SweepSpec& spec, const fs::path& dir, SlurmPlan& plan, bool wait) {
  PrepareSweepDir(spec, dir, plan.resume);
  detail::PendingWork(spec, dir, true);  // half-made folders and the old failures of what runs again go
  for (const auto& [path, text] : plan.files) {
    fs::create_directories(path.parent_path());
    WriteFileAtomic(path, text);
    if (path.extension() == ".sh") fs::permissions(path, fs::perms::owner_exec | fs::perms::group_exec, fs::perm_options::add);
  }
  fs::create_directories(dir / "slurm" / "logs");
  for (size_t i = 0; i < plan.submissions.size(); ++i) {
    SlurmSubmission& s = plan.submissions[i];
    std::vector<std::string> argv = {"sbatch", "--parsable"};
    argv.insert(argv.end(), s.args.begin(), s.args.end());
    const std::string d = Dependency(plan, s, true);
    if (!d.empty()) argv.push_back(d);
    argv.push_back(s.script.string());
    const Command c = Run(argv);
    s.job_id = ParsableJobId(c.output);
    if (s.job_id.empty()) {
      std::string done;
      for (size_t j = 0; j < i; ++j) done += (done.empty() ? "" : " ") + plan.submissions[j].job_id;
      throw InputError("sbatch " + s.script.string() + " failed (" + detail::Describe(c.status) + "): " + OneLine(c.output) +
                       (done.empty() ? "; nothing submitted (--resume submits it)" : "; jobs already submitted: " + done + " (scancel them, then --resume)"));
    }
  }
  if (wait) WaitForSlurmJob(plan.submissions.back().job_id, dir / "slurm" / "logs" / ("aggregate-" + plan.submissions.back().job_id + ".out"));
}

bool RunSweepTask(const fs::path& dir, bool sim, size_t index, int threads) {
  const SweepSpec spec = ReadSweepSpec(SweepSpecOf(dir));
  const fs::path list = dir / "slurm" / (sim ? "sims.txt" : "cells.txt");
  std::istringstream in(ReadWholeFile(list));
  std::string key;
  for (size_t i = 0; i <= index; ++i)
    if (!std::getline(in, key))
      throw InputError(list.string() + ": has no line " + std::to_string(index + 1) + " (task index " + std::to_string(index) + ")");
  const std::vector<SweepCell> cells = ExpandSweep(spec);
  std::string status;
  double seconds = 0;
  if (sim) {
    std::vector<const SweepCell*> mine;
    for (const auto& c : cells)
      if (c.sim_key == key) mine.push_back(&c);
    if (mine.empty()) throw InputError(list.string() + ":" + std::to_string(index + 1) + ": no cell of the spec has simulation " + key);
    if (fs::exists(dir / "sims" / key)) return true;
    const std::string why = Supervised(spec, dir / "sims" / ("." + key + ".log"), dir / "sims" / ("." + key + ".error"),
                                       [&] { RunSweepSimulation(spec, *mine.front(), dir, threads); }, &status, &seconds);
    if (why.empty() && fs::exists(dir / "sims" / key)) {
      fs::remove(dir / "sims" / ("." + key + ".log"));
      return true;
    }
    for (const SweepCell* c : mine)
      if (!fs::exists(dir / "cells" / c->key)) detail::RecordFailure(spec, dir, *c, "its simulation " + key + " failed: " + why, status, seconds);
    return false;
  }
  const SweepCell* cell = nullptr;
  for (const auto& c : cells)
    if (c.key == key) cell = &c;
  if (!cell) throw InputError(list.string() + ":" + std::to_string(index + 1) + ": no cell of the spec has key " + key);
  if (fs::exists(dir / "cells" / key)) return true;
  if (!fs::exists(dir / "sims" / cell->sim_key)) {
    // Its simulation's task recorded why, unless it never ended well enough to (killed, node lost).
    if (!fs::exists(dir / "failed" / (key + ".json")))
      detail::RecordFailure(spec, dir, *cell,
                            "its simulation " + cell->sim_key + " is not there: its task ended without it (see " +
                                (dir / "slurm" / "logs").string() + ")",
                            "not run", 0);
    return false;
  }
  const std::string why = Supervised(spec, dir / "cells" / ("." + key + ".log"), dir / "cells" / ("." + key + ".error"),
                                     [&] { RunSweepCell(spec, *cell, dir, threads); }, &status, &seconds);
  if (why.empty() && fs::exists(dir / "cells" / key)) {
    fs::remove(dir / "cells" / ("." + key + ".log"));
    return true;
  }
  detail::RecordFailure(spec, dir, *cell, why, status, seconds);
  return false;
}

}  // namespace envrecon::eval
