// envrecon sweep: a parameter sweep through the library (eval/sweep.h).
#include <unistd.h>

#include <cstdio>

#include "app/commands.h"
#include "eval/sweep.h"
#include "recon/base/error.h"
#include "recon/base/json_io.h"

namespace envrecon::app {
namespace fs = std::filesystem;

namespace {

std::string Duration(double s) {
  char b[32];
  if (s < 0) return "?";
  if (s < 90) std::snprintf(b, sizeof b, "%.0f s", s);
  else if (s < 5400) std::snprintf(b, sizeof b, "%.0f min", s / 60);
  else std::snprintf(b, sizeof b, "%.1f h", s / 3600);
  return b;
}

}  // namespace

int RunSlurm(const SweepArgs& a, const eval::SweepSpec& spec) {
  eval::SlurmOptions so;
  so.executable = fs::read_symlink("/proc/self/exe");
  so.max_tasks = a.max_tasks, so.cpus_per_task = a.cpus_per_task, so.partition = a.partition, so.sbatch_args = a.sbatch_args;
  so.resume = a.resume;
  eval::SlurmPlan plan = eval::PlanSlurmSweep(spec, a.out, so);
  if (a.dry_run) {
    for (const auto& [path, text] : plan.files)
      if (path.extension() == ".sh") std::printf("# ---- %s\n%s\n", path.string().c_str(), text.c_str());
    std::printf("# ---- submitted as (%zu simulations, %zu cells; %zu cells done before)\n%s", plan.sims, plan.cells, plan.skipped,
                eval::SlurmCommands(plan).c_str());
    return 0;
  }
  eval::SubmitSlurmSweep(spec, a.out, plan, a.wait);
  std::string ids;
  for (const auto& s : plan.submissions) ids += " " + s.job_id;
  std::printf("sweep %s: %zu simulations and %zu cells submitted (%zu done before); jobs%s\n", a.out.string().c_str(), plan.sims,
              plan.cells, plan.skipped, ids.c_str());
  if (!a.wait) {
    std::printf("squeue shows them; the last writes %s/report.html and summary.csv when the cells have ended\n", a.out.string().c_str());
    return 0;
  }
  // Ended: the same account as the local backend's.
  const nlohmann::json sum = ReadJsonFile(a.out / "summary.json");
  const size_t done = sum.value("done", 0), failed = sum.value("failed", 0), total = sum.value("total", 0);
  std::printf("sweep %s: %zu cells, %zu done, %zu failed: %s/report.html, summary.csv\n", a.out.string().c_str(), total, done, failed,
              a.out.string().c_str());
  if (done < total) {
    for (const auto& e : fs::directory_iterator(a.out / "failed"))
      if (e.path().extension() == ".json") {
        const nlohmann::json f = ReadJsonFile(e.path());
        std::fprintf(stderr, "envrecon: cell %s failed: %s\n", f.value("key", std::string("?")).c_str(), f.value("error", std::string("?")).c_str());
      }
    std::fprintf(stderr, "envrecon: error: %zu of %zu cells failed or did not run (%s/failed/, %s/slurm/logs/): --resume runs them again\n",
                 total - done, total, a.out.string().c_str(), a.out.string().c_str());
    return 1;
  }
  return 0;
}

int RunSweep(const SweepArgs& a) {
  if (!a.task.empty()) return eval::RunSweepTask(a.out, a.task == "sim", static_cast<size_t>(a.index), a.threads) ? 0 : 1;
  if (!a.aggregate.empty()) {
    const eval::SweepSpec spec = eval::ReadSweepSpec(eval::SweepSpecOf(a.aggregate));
    eval::AggregateSweep(spec, a.aggregate);
    std::printf("aggregated %s: report.html, report.md, summary.csv, summary.json\n", a.aggregate.string().c_str());
    return 0;
  }
  if (a.out.empty()) throw OptionError("sweep: -o DIR names the sweep's folder");
  const eval::SweepSpec spec = eval::ReadSweepSpec(a.spec);
  if (a.backend == "slurm") return RunSlurm(a, spec);
  eval::SweepRunOptions o;
  o.jobs = a.jobs, o.resume = a.resume;
  const bool bar = !a.quiet && ::isatty(2);  // a progress bar on a terminal, nothing in a log
  if (bar)
    o.progress = [](const eval::SweepProgress& p) {
      const size_t ended = p.done + p.failed, width = 30;
      const size_t fill = p.cells ? ended * width / p.cells : 0;
      std::fprintf(stderr, "\r[%s%s] %zu/%zu cells done, %zu failed, %zu running (simulations %zu/%zu); %s, %s left   ",
                   std::string(fill, '#').c_str(), std::string(width - fill, '.').c_str(), p.done, p.cells, p.failed, p.running,
                   p.sims_done, p.sims, Duration(p.elapsed_s).c_str(), Duration(p.eta_s).c_str());
    };
  CatchStopSignals();
  o.stop = &g_stop;
  const eval::SweepOutcome r = eval::RunSweepLocal(spec, a.out, o);
  if (bar) std::fprintf(stderr, "\n");
  if (r.interrupted) {
    std::printf("stopped: the cells done stay; envrecon sweep %s -o %s --resume runs the rest\n", a.spec.string().c_str(),
                a.out.string().c_str());
    return 130;
  }
  std::printf("sweep %s: %zu cells, %zu run now, %zu done before, %zu failed in %.1f s: %s/report.html, summary.csv\n",
              a.out.string().c_str(), r.cells, r.ran, r.skipped, r.failed.size(), r.wall_s, a.out.string().c_str());
  for (const auto& [key, why] : r.failed) std::fprintf(stderr, "envrecon: cell %s failed: %s\n", key.c_str(), why.c_str());
  if (!r.failed.empty()) {
    std::fprintf(stderr, "envrecon: error: %zu of %zu cells failed (%s/failed/): --resume runs them again\n", r.failed.size(), r.cells,
                 a.out.string().c_str());
    return 1;
  }
  return 0;
}

}  // namespace envrecon::app
