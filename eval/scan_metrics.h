// Scan-level accuracy against ground truth: how far measured ranges are from
// the noise-free ones, and how many beams returned nothing.
#pragma once

#include <string>
#include <vector>

#include "recon/data/dataset.h"

namespace envrecon::eval {

struct ScanMetrics {
  long long beams = 0;
  long long returns = 0;          // valid range words
  long long dropouts = 0;         // error codes where the truth has a surface in range
  long long no_target = 0;        // nothing hit (open directions)
  long long mixed_returns = 0;    // returns whose beam straddled a depth edge
  long long flagged_returns = 0;  // returns carrying field-A/B flag bits
  // Measured minus true range over non-mixed returns.
  double range_error_mean_m = 0;
  double range_error_sigma_m = 0;
  double range_error_max_abs_m = 0;
  double return_fraction() const { return beams ? static_cast<double>(returns) / beams : 0.0; }
};

// Throws InputError if the dataset has no ground truth.
ScanMetrics EvaluateScans(const Dataset& dataset);

}  // namespace envrecon::eval
