// Speed of the free-form objects' steps on one station of the reference
// corridor (issue 19's floors: clustering, triangulation on the sphere and
// texture coordinates at most 0.2 s a station on one core; the spherical
// mosaic of the station's 36 photographs at most 2 s).
#include <benchmark/benchmark.h>

#include "recon/io/recon_files.h"
#include "recon/pipeline.h"
#include "sim/scene_io.h"
#include "sim/simulate.h"

namespace {

using namespace envrecon;

struct Station {
  sim::SimResult sim;
  Reconstruction r;
  std::vector<TextureView> views;
  std::vector<int> all;
};

const Station& One() {
  static const Station s = [] {
    Station x;
    sim::Scene scene = sim::ParseScene(sim::EmbeddedCartifCorridor(), "cartif_corridor.yaml", ".");
    scene.stations.resize(1);
    x.sim = sim::Simulate(scene, sim::SimOptions{}, 1);
    ReconOptions o;
    o.threads = 2;
    x.r = ReconstructCloud(AssembleCloud(x.sim.dataset), o);
    const Dataset& ds = x.sim.dataset;
    for (const CameraShot& shot : ds.stations[0].shots) {
      x.views.push_back({&x.sim.images.at(shot.file), ds.rig.camera->camera, WorldFromCamera(ds.rig, ds.stations[0], shot), shot.file});
      x.all.push_back(static_cast<int>(x.all.size()));
    }
    return x;
  }();
  return s;
}

void BM_SphereMosaic(benchmark::State& state) {
  const Station& s = One();
  SphereMosaicOptions o;
  o.threads = static_cast<int>(state.range(0));
  for (auto _ : state)
    benchmark::DoNotOptimize(StitchSphere(s.views, s.all, {}, Eigen::Vector3d::UnitX(), o, s.r.cloud.points, "s0").rgb.data.data());
  state.counters["views"] = static_cast<double>(s.views.size());
}
BENCHMARK(BM_SphereMosaic)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// The planes that are objects' flat parts, clustering, the meshes on the
// sphere and every corner's texture coordinate, one core.
void BM_ObjectsClusterMeshTexture(benchmark::State& state) {
  const Station& s = One();
  Reconstruction r;
  r.cloud = s.r.cloud;
  r.segmentation = s.r.segmentation;
  r.spheres.push_back(StitchSphere(s.views, s.all, {}, Eigen::Vector3d::UnitX(), SphereMosaicOptions{}, {}, "s0"));
  r.sphere_station = {0};
  long long corners = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(ObjectPartPlanes(r.cloud, r.segmentation.label, r.segmentation.planes, r.segmentation.area_m2, ObjectOptions{}).size());
    r.objects = ClusterObjects(r.cloud, r.segmentation.label, ObjectOptions{});
    r.object_meshes = MeshObjects(r.cloud, r.objects, ObjectMeshOptions{});
    const std::vector<ModelObject> models = ObjectModels(r);
    corners = 0;
    for (const ModelObject& m : models) corners += static_cast<long long>(m.corner_st.size());
    benchmark::DoNotOptimize(corners);
  }
  state.counters["corners"] = static_cast<double>(corners);
}
BENCHMARK(BM_ObjectsClusterMeshTexture)->Unit(benchmark::kMillisecond);

}  // namespace
