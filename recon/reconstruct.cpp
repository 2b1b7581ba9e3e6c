#include "recon/reconstruct.h"

#include <chrono>
#include <thread>

#include "recon/error.h"

namespace envrecon {

ReconResult Reconstruct(const Cloud& cloud, const ReconOptions& o) {
  o.Check();
  using Clock = std::chrono::steady_clock;
  ReconResult r;
  const int threads = o.threads > 0 ? o.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  auto t = Clock::now();
  r.normals = ComputeNormals(cloud, o.normals, threads);
  r.normals_s = std::chrono::duration<double>(Clock::now() - t).count();
  t = Clock::now();
  r.segmentation = SegmentPlanes(cloud, r.normals, o.segment);
  r.segment_s = std::chrono::duration<double>(Clock::now() - t).count();
  if (!r.segmentation.success) return r;
  t = Clock::now();
  r.regions = ExtractRegions(cloud, r.segmentation.label, r.segmentation.planes, o.regions);
  r.regions_s = std::chrono::duration<double>(Clock::now() - t).count();
  return r;
}

}  // namespace envrecon
