// A point cloud (.ply, .pcd, .xyz) or an envrecon dataset folder, its planes
// found with the paper's method, printed: the Table I of the grouping, then
// each plane in Hessian normal form (eq. 1) with its points and area.
//   reconstruct_planes INPUT
#include <cstdio>
#include <exception>

#include "recon/pipeline.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s CLOUD_OR_DATASET\n", argv[0]);
    return 2;
  }
  try {
    const envrecon::Reconstruction r = envrecon::Reconstruct(argv[1], envrecon::ReconOptions{});
    if (!r.success) {
      std::fprintf(stderr, "%s: %s\n", argv[1], r.message.c_str());
      return 1;
    }
    const envrecon::SegmentStats& t = r.segmentation.stats;
    std::printf("%lld points: %lld initial planes -> %lld vicinity -> %lld occupation -> %lld final, %lld discarded\n",
                t.points, t.initial_planes, t.vicinity_planes, t.occupation_planes, t.final_planes, t.final_discarded);
    for (size_t i = 0; i < r.segmentation.planes.size(); ++i) {
      const envrecon::Plane& p = r.segmentation.planes[i];
      std::printf("plane %zu: n = (%+.4f %+.4f %+.4f), d = %+.4f m, %lld points, %.2f m2, rms %.1f mm\n", i, p.normal.x(),
                  p.normal.y(), p.normal.z(), p.d, p.count, r.regions[i].area_m2, 1000 * p.rms_m);
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
}
