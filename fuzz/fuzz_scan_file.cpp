// libFuzzer: the scan and truth line files of a dataset (first byte picks the
// beam count: the LMS2xx modes 181, 361, 101, 201, 401, or a tiny 1-3).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "recon/data/dataset.h"
#include "recon/base/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  static const int kBeams[8] = {181, 361, 101, 201, 401, 1, 2, 3};
  const int beams = kBeams[data[0] % 8];
  const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
  try {
    envrecon::ParseScanFile(text, "fuzz.scan", beams);
  } catch (const envrecon::InputError&) {
  }
  try {
    envrecon::ParseTruthFile(text, "fuzz.truth", beams);
  } catch (const envrecon::InputError&) {
  }
  return 0;
}
