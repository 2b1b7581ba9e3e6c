// libFuzzer: the scene YAML parser must reject any input with InputError, never crash.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "recon/base/error.h"
#include "sim/scene.h"
#include "sim/scene_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const envrecon::sim::Scene scene =
        envrecon::sim::ParseScene(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.yaml", "/nonexistent");
    envrecon::sim::SceneGroundTruth(scene);
  } catch (const envrecon::InputError&) {
  }
  return 0;
}
