// libFuzzer: rig files (hw/rig_file.h), YAML or JSON: bad input is an
// InputError, never a crash or a hang.
#include <cstddef>
#include <cstdint>
#include <string>

#include "hw/rig_file.h"
#include "recon/base/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    envrecon::hw::ParseRigFile(text, "rig.yaml", "/nonexistent-fuzz-dir");
  } catch (const envrecon::InputError&) {
  }
  return 0;
}
