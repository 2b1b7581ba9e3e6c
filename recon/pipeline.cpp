#include "recon/pipeline.h"

#include <chrono>

#include "recon/base/log.h"
#include "recon/base/parallel.h"
#include "recon/io/cloud_io.h"
#include "recon/io/scan3dtk.h"

namespace envrecon {
namespace {

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Normals, grouping, regions of r.cloud; `normals` the cloud's where the
// registration computed them already (organised clouds only).
void Geometry(Reconstruction& r, const ReconOptions& o, const Normals* normals) {
  const Cloud& cloud = r.cloud;
  const int threads = ThreadCount(o.threads);
  auto t = Clock::now();
  if (!cloud.organised() && o.segment.voxel_m > 0 && cloud.size() > 0) {
    // Unorganised: normals and grouping on voxel centroids, carried back.
    const VoxelCloud voxels = ReduceToVoxels(cloud, o.segment.voxel_m);
    const Normals vn = ComputeNormals(voxels.cloud, o.normals, threads);
    r.normals.normal.resize(cloud.size());
    if (!vn.eigenvalues.empty()) r.normals.eigenvalues.resize(cloud.size());
    r.normals.flatness.resize(cloud.size());
    r.normals.valid.resize(cloud.size());
    for (size_t i = 0; i < cloud.size(); ++i) {
      const int32_t v = voxels.voxel_of[i];
      r.normals.normal[i] = vn.normal[v];
      if (!vn.eigenvalues.empty()) r.normals.eigenvalues[i] = vn.eigenvalues[v];
      r.normals.flatness[i] = vn.flatness[v];
      r.normals.valid[i] = vn.valid[v];
    }
    r.times.normals_s = Since(t);
    t = Clock::now();
    r.segmentation = CarryToPoints(cloud, voxels, SegmentPlanes(voxels.cloud, vn, o.segment), o.segment);
  } else {
    if (normals && normals->normal.size() == cloud.size()) r.normals = *normals;
    else r.normals = ComputeNormals(cloud, o.normals, threads);
    r.times.normals_s = Since(t);
    t = Clock::now();
    r.segmentation = SegmentPlanes(cloud, r.normals, o.segment);
  }
  r.times.segment_s = Since(t);
  if (!r.segmentation.success) {
    r.message = r.segmentation.message;
    return;
  }
  t = Clock::now();
  // Small planes on the objects' flat parts (a chair's seat) are the objects'.
  const std::vector<int> parts = ObjectPartPlanes(cloud, r.segmentation.label, r.segmentation.planes, r.segmentation.area_m2, o.objects);
  const long long discarded_before = r.segmentation.stats.final_discarded;
  RemovePlanes(r.segmentation, parts);
  const long long in_parts = r.segmentation.stats.final_discarded - discarded_before;
  const double parts_s = Since(t);
  t = Clock::now();
  if (o.regions.ray_fit_iterations > 0 && cloud.viewpoint_measured && cloud.HasViewpoints()) {
    std::vector<std::vector<int32_t>> members(r.segmentation.planes.size());
    for (size_t i = 0; i < cloud.size(); ++i)
      if (r.segmentation.label[i] >= 0) members[r.segmentation.label[i]].push_back(static_cast<int32_t>(i));
    // Each plane's fit is its own: the planes in turn over the threads (the
    // ids go by size, so turn by turn they share the work about evenly).
    ParallelFor(members.size(), threads, 1, [&](size_t b, size_t e, int) {
      for (size_t p = b; p < e; ++p)
        r.segmentation.planes[p] = FitPlaneAlongRays(r.segmentation.planes[p], cloud, members[p],
                                                     o.regions.ray_fit_bearing_per_range, o.regions.ray_fit_iterations);
    });
  }
  // The regions read the labels and the planes, the objects the labels
  // alone, and neither writes what the other reads: the objects are
  // clustered and meshed as one more of the regions' tasks, so with two
  // threads or more they take a worker while the others draw the planes'
  // regions (the same results as one after the other; each part's time is
  // its own, so with threads they overlap).
  auto objects_part = [&] {
    auto t0 = Clock::now();
    r.objects = ClusterObjects(cloud, r.segmentation.label, o.objects);
    r.objects.stats.part_planes = static_cast<long long>(parts.size()), r.objects.stats.in_part_planes = in_parts;
    r.times.objects_s = Since(t0) + parts_s;
    t0 = Clock::now();
    r.object_meshes = MeshObjects(cloud, r.objects, o.object_mesh);
    r.times.object_mesh_s = Since(t0);
  };
  // regions_s: from the ray fits to the last region (with threads, the
  // objects' parts within it).
  const bool beside = threads >= 2;
  r.regions = ExtractRegions(cloud, r.segmentation.label, r.segmentation.planes, o.regions, threads,
                             beside ? std::function<void()>(objects_part) : std::function<void()>());
  r.times.regions_s = Since(t);
  if (!beside) objects_part();
  r.success = true;
  r.message = "ok";
}

// The dataset's stations registered (their poses are not ground truth):
// `ds` gets the poses the model is built on, r.cloud is reassembled from
// them and the normals, computed for the registration, turned with it.
Normals RegisterStationsOf(Dataset& ds, Reconstruction& r, const ReconOptions& o) {
  const auto t = Clock::now();
  Normals normals = ComputeNormals(r.cloud, o.normals, ThreadCount(o.threads));
  const std::vector<RegistrationResult> reg = RegisterStations(r.cloud, normals, o.registration);
  for (size_t s = 0; s < ds.stations.size(); ++s) {
    Station& st = ds.stations[s];
    StationPose p{st.name, st.pose_source, st.world_from_robot, st.world_from_robot, reg[s]};
    if (reg[s].success) st.world_from_robot = reg[s].correction * p.start;
    else Log(LogLevel::kWarning, "station " + st.name + " not registered (" + reg[s].message + "): its start pose is used");
    p.registered = st.world_from_robot;
    r.stations.push_back(std::move(p));
  }
  r.cloud = AssembleCloud(ds);
  for (size_t i = 0; i < r.cloud.size(); ++i) {
    const int32_t g = r.cloud.grid_id[i];
    if (g > 0 && reg[static_cast<size_t>(g)].success)
      normals.normal[i] = (reg[static_cast<size_t>(g)].correction.linear().cast<float>() * normals.normal[i]).normalized();
  }
  r.times.register_s = Since(t);
  return normals;
}

// Which views a station took, and its forward axis.
struct StationViews {
  std::string name;
  std::vector<int> views;
  Eigen::Vector3d forward = Eigen::Vector3d::UnitX();
};

std::vector<StationViews> ViewsByStation(const Dataset& ds) {
  std::vector<StationViews> out;
  int k = 0;
  for (const Station& st : ds.stations) {
    StationViews sv;
    sv.name = st.name;
    sv.forward = st.world_from_robot.linear().col(0);
    for (size_t i = 0; i < st.shots.size(); ++i) sv.views.push_back(k++);
    out.push_back(std::move(sv));
  }
  return out;
}

// The photographs as texture views, posed by the rig from each station's
// pose; `images` keeps their pixels (the views point into it).
std::vector<TextureView> ReadViews(const Dataset& ds, const ImageSource& read, const std::string& where,
                                   std::vector<Image8>& images) {
  for (const Station& st : ds.stations)
    for (const CameraShot& shot : st.shots) images.push_back(read(shot.file));
  std::vector<TextureView> views;
  const PinholeCamera& cam = ds.rig.camera->camera;
  size_t k = 0;
  for (const Station& st : ds.stations)
    for (const CameraShot& shot : st.shots) {
      const Image8& img = images[k++];
      if (img.width != cam.width || img.height != cam.height)
        throw InputError(where + shot.file + ": " + std::to_string(img.width) + " x " + std::to_string(img.height) +
                         " pixels, the rig's camera has " + std::to_string(cam.width) + " x " + std::to_string(cam.height));
      views.push_back({&img, cam, WorldFromCamera(ds.rig, st, shot), shot.file});
    }
  return views;
}

// The photographs' orientations refined (where the options ask), then the
// textures; the points on no plane occlude as the regions do.
void Texture(Reconstruction& r, std::vector<TextureView> views, const std::vector<StationViews>& station_views,
             const ReconOptions& o) {
  std::vector<Eigen::Vector3d> occluders;
  for (size_t i = 0; i < r.segmentation.label.size(); ++i)
    if (r.segmentation.label[i] < 0) occluders.push_back(r.cloud.points[i]);
  for (const TextureView& v : views) r.views.push_back({v.name, v.world_from_camera, v.world_from_camera, 0.0});
  if (o.view_refine.enabled) {
    r.view_refine = RefineViewOrientations(views, o.view_refine);
    r.times.view_refine_s = r.view_refine->seconds;
    for (size_t i = 0; i < views.size(); ++i) {
      views[i].world_from_camera = r.view_refine->world_from_camera[i];
      r.views[i].used = views[i].world_from_camera;
      r.views[i].correction_rad = r.view_refine->correction_rad[i];
    }
  }
  r.textures = TexturePlanes(r.segmentation.planes, r.regions, views, o.texture, occluders);
  r.times.texture_s = r.textures->seconds;
  // Each station's spherical mosaic, where its objects are (the free-form
  // objects' textures; none with ReconOptions::sphere_mosaics off).
  if (!o.sphere_mosaics || station_views.empty()) return;
  const auto t = Clock::now();
  std::vector<bool> wanted(station_views.size(), o.sphere_mosaics_everywhere);
  for (const ObjectMesh& m : r.object_meshes)
    for (int g : m.stations)
      if (g >= 0 && static_cast<size_t>(g) < wanted.size()) wanted[g] = true;
  for (size_t s = 0; s < station_views.size(); ++s) {
    if (!wanted[s] || station_views[s].views.empty()) continue;
    std::vector<Eigen::Vector3d> pts;
    for (size_t i = 0; i < r.cloud.size(); ++i)
      if (r.cloud.grid_id.empty() || r.cloud.grid_id[i] == static_cast<int32_t>(s)) pts.push_back(r.cloud.points[i]);
    SphereMosaicOptions so = o.sphere;
    if (so.threads == 0) so.threads = o.threads;
    r.spheres.push_back(StitchSphere(views, station_views[s].views, r.textures->gains, station_views[s].forward, so, pts,
                                     station_views[s].name));
    r.sphere_station.push_back(static_cast<int>(s));
  }
  r.times.sphere_s = Since(t);
}

Reconstruction FromDataset(const Dataset& input, const ImageSource& read, const std::string& where, const ReconOptions& o) {
  o.Check();
  Reconstruction r;
  for (const Station& st : input.stations) {
    if (!st.acquiring) continue;
    std::string name = where.empty() ? std::string("the dataset") : where;
    if (name.size() > 1 && name.back() == '/') name.pop_back();
    if (!o.allow_partial)
      throw InputError(name + ": station " + st.name + " is incomplete (its acquisition stopped after " +
                       std::to_string(st.lines.size()) + " lines): `envrecon acquire --resume` completes it, or --allow-partial "
                       "reconstructs what it has");
    r.partial_stations.emplace_back(st.name, st.lines.size());
  }
  auto t = Clock::now();
  r.cloud = AssembleCloud(input);
  r.times.assemble_s = Since(t);
  std::optional<Dataset> registered;
  std::optional<Normals> normals;
  if (RegistrationWanted(input, o.registration)) {
    registered = input;
    normals = RegisterStationsOf(*registered, r, o);
  }
  const Dataset& ds = registered ? *registered : input;
  std::vector<Image8> images;
  std::vector<TextureView> views;
  if (ds.rig.camera) {
    t = Clock::now();
    views = ReadViews(ds, read, where, images);
    r.times.read_images_s = Since(t);
  }
  Geometry(r, o, normals ? &*normals : nullptr);
  if (r.success && !views.empty()) Texture(r, std::move(views), ViewsByStation(ds), o);
  return r;
}

}  // namespace

void ReconOptions::Check() const {
  normals.Check();
  segment.Check();
  regions.Check();
  objects.Check();
  texture.Check();
  view_refine.Check();
  registration.Check();
  object_mesh.Check();
  sphere.Check();
  if (threads < 0 || threads > 256) throw OptionError("recon threads must be in [0, 256]");
}

Reconstruction ReconstructCloud(Cloud cloud, const ReconOptions& options) {
  options.Check();
  Reconstruction r;
  r.cloud = std::move(cloud);
  Geometry(r, options, nullptr);
  return r;
}

Reconstruction ReconstructDataset(const Dataset& dataset, const ImageSource& images, const ReconOptions& options) {
  return FromDataset(dataset, images, "", options);
}

Reconstruction ReconstructDataset(const Dataset& dataset, const std::filesystem::path& dataset_dir,
                                  const ReconOptions& options) {
  return FromDataset(dataset, [&](const std::string& file) { return ReadImage8(dataset_dir / file); },
                     (dataset_dir / "").string(), options);
}

Reconstruction Reconstruct(const std::filesystem::path& input, const ReconOptions& options) {
  options.Check();
  const auto t = Clock::now();
  Cloud cloud;
  if (Is3dtkDirectory(input)) cloud = CloudFrom3dtk(Read3dtkDirectory(input, {.frames = options.frames_3dtk}));
  else if (std::filesystem::is_directory(input))  // the truth is the scoring's, never the reconstruction's
    return ReconstructDataset(ReadDataset(input, {.ground_truth = false}), input, options);
  else cloud = ReadCloudFile(input);
  const double assemble_s = Since(t);
  Reconstruction r = ReconstructCloud(std::move(cloud), options);
  r.times.assemble_s = assemble_s;
  return r;
}

}  // namespace envrecon
