// libFuzzer: --config files (eval/settings.h), every setting of every command:
// bad input is an InputError, never a crash.
#include <cstddef>
#include <cstdint>
#include <string>

#include "eval/settings.h"
#include "recon/base/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  envrecon::eval::Options o;
  try {
    envrecon::eval::ApplyConfigText(o, text, "config.yaml", envrecon::eval::kSimulation | envrecon::eval::kReconstruction);
  } catch (const envrecon::InputError&) {
  }
  return 0;
}
