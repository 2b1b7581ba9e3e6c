// libFuzzer: the decode CSV reader of `calibrate --range-target`, and the
// range calibration's fit on what it reads (two views of it, 1 and 2 m).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "recon/base/error.h"
#include "recon/calib/range_calib.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    const envrecon::RangeTargetView v = envrecon::ParseDecodedScanCsv(text, "fuzz.csv", 1.0);
    for (double r : v.range_m)
      if (!(r > 0)) __builtin_trap();  // the reader hands out measurements only
    envrecon::RangeTargetView w = v;
    w.distance_m = 2.0;
    envrecon::FitRangeCorrection({v, w});
  } catch (const envrecon::InputError&) {
  }
  return 0;
}
