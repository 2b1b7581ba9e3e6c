// libFuzzer: sweep specs (eval/sweep.h ParseSweepSpec): bad input is an
// InputError with its line, never a crash or a runaway expansion.
#include <cstddef>
#include <cstdint>
#include <string>

#include "eval/sweep.h"
#include "recon/base/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    envrecon::eval::ParseSweepSpec(text, "/nonexistent/sweep.yaml");
  } catch (const envrecon::InputError&) {
  }
  return 0;
}
