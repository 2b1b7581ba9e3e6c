#include "eval/scan_metrics.h"

#include <cmath>

#include "recon/base/error.h"

namespace envrecon::eval {

ScanMetrics EvaluateScans(const Dataset& ds) {
  if (!ds.truth) throw InputError("dataset has no ground truth: scan metrics need a simulated dataset");
  ScanMetrics m;
  double sum = 0, sum_sq = 0;
  long long n = 0;
  const RangeUnits units = ds.rig.scanner.units;
  for (size_t s = 0; s < ds.stations.size(); ++s) {
    const auto& lines = ds.stations[s].lines;
    const auto& truth = ds.truth->stations[s].lines;
    for (size_t k = 0; k < lines.size(); ++k) {
      for (size_t j = 0; j < lines[k].raw.size(); ++j) {
        ++m.beams;
        const DecodedRange r = DecodeRange(lines[k].raw[j], units);
        const bool target = truth[k].surface[j] >= 0;
        if (!r.valid) {
          if (target) ++m.dropouts;
          else ++m.no_target;
          continue;
        }
        ++m.returns;
        if (r.field_a || r.field_b) ++m.flagged_returns;
        if (truth[k].mixed[j]) {
          ++m.mixed_returns;
          continue;
        }
        const double e = r.range_m - truth[k].range_m[j];
        sum += e;
        sum_sq += e * e;
        m.range_error_max_abs_m = std::max(m.range_error_max_abs_m, std::abs(e));
        ++n;
      }
    }
  }
  if (n > 0) {
    m.range_error_mean_m = sum / n;
    m.range_error_sigma_m = n > 1 ? std::sqrt(std::max(0.0, (sum_sq - sum * sum / n) / (n - 1))) : 0.0;
  }
  return m;
}

}  // namespace envrecon::eval
