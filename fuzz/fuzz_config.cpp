// libFuzzer: --config files (app/config.h), every setting of every command:
// bad input is an InputError, never a crash.
#include <cstddef>
#include <cstdint>
#include <string>

#include "app/config.h"
#include "recon/base/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  envrecon::app::Options o;
  try {
    envrecon::app::ApplyConfigText(o, text, "config.yaml", envrecon::app::kSimulation | envrecon::app::kReconstruction);
  } catch (const envrecon::InputError&) {
  }
  return 0;
}
