// libFuzzer: the point-cloud readers (first byte picks PCD, PLY or XYZ).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "recon/io/cloud_io.h"
#include "recon/base/error.h"
#include "recon/io/ply.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
  try {
    switch (data[0] % 3) {
      case 0: envrecon::ParsePcd(text, "fuzz.pcd"); break;
      case 1: envrecon::ParsePly(text, "fuzz.ply"); break;
      default: envrecon::ParseXyz(text, "fuzz.xyz"); break;
    }
  } catch (const envrecon::InputError&) {
  }
  return 0;
}
