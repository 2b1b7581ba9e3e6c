// libFuzzer: the readers of the reconstruction's output folder (planes.json,
// stats.json, views.json, registration.json, object_meshes.json; recon/io/recon_files.h), each
// given every input: bad input is an InputError, never a crash or a hang.
#include <cstddef>
#include <cstdint>
#include <string>

#include "recon/base/error.h"
#include "recon/io/recon_files.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    envrecon::ParsePlanesJson(text, "planes.json");
  } catch (const envrecon::InputError&) {
  }
  try {
    envrecon::ParseStatsJson(text, "stats.json");
  } catch (const envrecon::InputError&) {
  }
  try {
    envrecon::ParseViewsJson(text, "views.json");
  } catch (const envrecon::InputError&) {
  }
  try {
    envrecon::ParseRegistrationJson(text, "registration.json");
  } catch (const envrecon::InputError&) {
  }
  try {
    envrecon::ParseObjectMeshesJson(text, "object_meshes.json");
  } catch (const envrecon::InputError&) {
  }
  return 0;
}
