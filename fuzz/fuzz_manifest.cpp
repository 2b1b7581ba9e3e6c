// libFuzzer: a dataset manifest (the input) over small, valid scan files.
#include <cstddef>
#include <cstdint>
#include <string>

#include "recon/data/dataset.h"
#include "recon/base/error.h"

namespace {
// Two valid lines of 181 beams (the 180 deg, 1 deg mode of the seed corpus).
std::string Lines(bool truth) {
  std::string out = truth ? "envrecon-truth 1\n" : "envrecon-scan 1\n";
  for (int k = 0; k < 2; ++k) {
    out += std::to_string(k) + (truth ? " 0 0 181" : " 0 0 0 0 181");
    for (int j = 0; j < 181; ++j) out += truth ? " 0" : " 1000";
    if (truth) {
      for (int j = 0; j < 181; ++j) out += " 1";
      for (int j = 0; j < 181; ++j) out += " 0";
    }
    out += "\n";
  }
  return out;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string scan = Lines(false), truth = Lines(true);
  const std::string manifest(reinterpret_cast<const char*>(data), size);
  auto read = [&](const std::string& rel) -> std::string {
    if (rel == "manifest.json") return manifest;
    if (rel.rfind("scans/", 0) == 0) return scan;
    if (rel.rfind("ground_truth/", 0) == 0 && rel.size() > 6 && rel.substr(rel.size() - 6) == ".truth") return truth;
    if (rel == "ground_truth/planes.json")
      return R"({"surfaces": [{"id": 0, "name": "a", "planar": true, "plane_id": 0, "material": "m"}],
                 "planes": [{"id": 0, "name": "a", "normal": [0, 0, 1], "d": 0, "surfaces": [0],
                             "polygons": [[[0, 0, 0], [1, 0, 0], [0, 1, 0]]]}]})";
    if (rel.rfind("ground_truth/scene", 0) == 0) return "scene";
    throw envrecon::InputError(rel + ": no such file");
  };
  try {
    envrecon::ReadDatasetFrom(read, "fuzz");
  } catch (const envrecon::InputError&) {
  }
  return 0;
}
