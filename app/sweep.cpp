// envrecon sweep: a parameter sweep through the library (eval/sweep.h).
#include <unistd.h>

#include <cstdio>

#include "app/commands.h"
#include "eval/sweep.h"
#include "recon/base/error.h"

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

int RunSweep(const SweepArgs& a) {
  if (!a.aggregate.empty()) {
    const eval::SweepSpec spec = eval::ReadSweepSpec(eval::SweepSpecOf(a.aggregate));
    eval::AggregateSweep(spec, a.aggregate);
    std::printf("aggregated %s: report.html, report.md, summary.csv, summary.json\n", a.aggregate.string().c_str());
    return 0;
  }
  if (a.out.empty()) throw OptionError("sweep: -o DIR names the sweep's folder");
  const eval::SweepSpec spec = eval::ReadSweepSpec(a.spec);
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
