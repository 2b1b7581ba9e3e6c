// libFuzzer: the calibration control-point reader, and Tsai's method on what it reads.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "recon/error.h"
#include "recon/tsai.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const auto pts = envrecon::ParseControlPoints(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.dat");
    if (pts.size() <= 64) envrecon::CalibrateTsai(pts, envrecon::TsaiSensor{}, {258, 204});
  } catch (const envrecon::InputError&) {
  } catch (const envrecon::OptionError&) {
  }
  return 0;
}
