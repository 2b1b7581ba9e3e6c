// libFuzzer: the calibration control-point reader, and Tsai's method on what it reads.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "recon/base/error.h"
#include "recon/calib/tsai.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const auto pts = envrecon::ParseControlPoints(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.dat");
    // A few points and iterations: the parser and the calibration's guards are
    // what is fuzzed, not the optimiser's convergence (Ceres per input is slow).
    if (pts.size() <= 32) envrecon::CalibrateTsai(pts, envrecon::TsaiSensor{}, {258, 204}, 5);
  } catch (const envrecon::InputError&) {
  } catch (const envrecon::OptionError&) {
  }
  return 0;
}
