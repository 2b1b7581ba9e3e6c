// libFuzzer: the point-cloud readers (the first byte picks PCD, PLY, XYZ, or
// 3DTK's scan, pose and frames files).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "recon/io/cloud_io.h"
#include "recon/base/error.h"
#include "recon/io/ply.h"
#include "recon/io/scan3dtk.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
  try {
    switch (data[0] % 6) {
      case 0: envrecon::ParsePcd(text, "fuzz.pcd"); break;
      case 1: envrecon::ParsePlyCloud(text, "fuzz.ply"); break;  // ParsePly, the grid, its viewpoint
      case 2: envrecon::ParseXyz(text, "fuzz.xyz"); break;
      case 3: envrecon::Parse3dtkPoints(text, "scan000.3d"); break;
      case 4: envrecon::Parse3dtkPose(text, "scan000.pose"); break;
      default: envrecon::Parse3dtkFrames(text, "scan000.frames"); break;
    }
  } catch (const envrecon::InputError&) {
  }
  return 0;
}
