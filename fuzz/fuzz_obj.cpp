// libFuzzer: the OBJ reader.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "recon/base/error.h"
#include "sim/scene_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    envrecon::sim::ParseObj(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.obj");
  } catch (const envrecon::InputError&) {
  }
  return 0;
}
