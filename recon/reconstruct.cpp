#include "recon/reconstruct.h"

#include <chrono>
#include <thread>

#include "recon/error.h"

namespace envrecon {

ReconResult Reconstruct(const Cloud& cloud, const ReconOptions& o, const Normals* normals) {
  o.Check();
  using Clock = std::chrono::steady_clock;
  ReconResult r;
  const int threads = o.threads > 0 ? o.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  auto t = Clock::now();
  if (!cloud.organised() && o.segment.voxel_m > 0 && cloud.size() > 0) {
    // Unorganised: normals and grouping on voxel centroids, carried back.
    const VoxelCloud voxels = ReduceToVoxels(cloud, o.segment.voxel_m);
    const Normals vn = ComputeNormals(voxels.cloud, o.normals, threads);
    r.normals.normal.resize(cloud.size());
    r.normals.eigenvalues.resize(cloud.size());
    r.normals.flatness.resize(cloud.size());
    r.normals.valid.resize(cloud.size());
    for (size_t i = 0; i < cloud.size(); ++i) {
      const int32_t v = voxels.voxel_of[i];
      r.normals.normal[i] = vn.normal[v];
      r.normals.eigenvalues[i] = vn.eigenvalues[v];
      r.normals.flatness[i] = vn.flatness[v];
      r.normals.valid[i] = vn.valid[v];
    }
    r.normals_s = std::chrono::duration<double>(Clock::now() - t).count();
    t = Clock::now();
    r.segmentation = CarryToPoints(cloud, voxels, SegmentPlanes(voxels.cloud, vn, o.segment), o.segment);
  } else {
    if (normals && normals->normal.size() == cloud.size()) r.normals = *normals;
    else r.normals = ComputeNormals(cloud, o.normals, threads);
    r.normals_s = std::chrono::duration<double>(Clock::now() - t).count();
    t = Clock::now();
    r.segmentation = SegmentPlanes(cloud, r.normals, o.segment);
  }
  r.segment_s = std::chrono::duration<double>(Clock::now() - t).count();
  if (!r.segmentation.success) return r;
  t = Clock::now();
  if (o.regions.ray_fit_iterations > 0 && cloud.viewpoint_measured && cloud.viewpoint.size() == cloud.size()) {
    std::vector<std::vector<int32_t>> members(r.segmentation.planes.size());
    for (size_t i = 0; i < cloud.size(); ++i)
      if (r.segmentation.label[i] >= 0) members[r.segmentation.label[i]].push_back(static_cast<int32_t>(i));
    for (size_t p = 0; p < members.size(); ++p)
      r.segmentation.planes[p] = FitPlaneAlongRays(r.segmentation.planes[p], cloud.points, cloud.viewpoint, members[p],
                                                   o.regions.ray_fit_bearing_per_range, o.regions.ray_fit_iterations);
  }
  r.regions = ExtractRegions(cloud, r.segmentation.label, r.segmentation.planes, o.regions);
  r.regions_s = std::chrono::duration<double>(Clock::now() - t).count();
  return r;
}

}  // namespace envrecon
