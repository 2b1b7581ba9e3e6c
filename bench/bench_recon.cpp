// Speed of the reconstruction on one 1000 x 361 sweep of the reference
// corridor (station s0, default noise): normals, grouping, and the whole
// pipeline from the dataset to the labelled planes.
#include <benchmark/benchmark.h>

#include "recon/cloud.h"
#include "recon/memory.h"
#include "recon/reconstruct.h"
#include "sim/scene_io.h"
#include "sim/simulate.h"

namespace envrecon::bench {
const Cloud& SweepCloud();
}

namespace {

using namespace envrecon;
using envrecon::bench::SweepCloud;

const Dataset& Sweep() {
  static const Dataset ds = [] {
    sim::Scene scene = sim::ParseScene(sim::EmbeddedCartifCorridor(), "cartif_corridor.yaml", ".");
    scene.stations.resize(1);
    return sim::Simulate(scene, sim::SimOptions{}, 1).dataset;
  }();
  return ds;
}


}  // namespace

// Shared with bench_cgal_reference.cpp: the same sweep for both.
const envrecon::Cloud& envrecon::bench::SweepCloud() {
  static const Cloud cloud = AssembleCloud(Sweep());
  return cloud;
}

namespace {

void BM_Assemble(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(AssembleCloud(Sweep()).points.data());
  state.counters["points"] = static_cast<double>(SweepCloud().size());
}
BENCHMARK(BM_Assemble)->Unit(benchmark::kMillisecond);

void BM_Normals(benchmark::State& state) {
  const Cloud& cloud = SweepCloud();
  for (auto _ : state) benchmark::DoNotOptimize(ComputeNormals(cloud, NormalOptions{}, static_cast<int>(state.range(0))).normal.data());
}
BENCHMARK(BM_Normals)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Grouping(benchmark::State& state) {
  const Cloud& cloud = SweepCloud();
  const Normals normals = ComputeNormals(cloud, NormalOptions{}, 2);
  long long planes = 0;
  for (auto _ : state) {
    const Segmentation s = SegmentPlanes(cloud, normals, SegmentOptions{});
    planes = s.stats.final_planes;
    benchmark::DoNotOptimize(s.label.data());
  }
  state.counters["planes"] = static_cast<double>(planes);
}
BENCHMARK(BM_Grouping)->Unit(benchmark::kMillisecond);

// Dataset to labelled planes: assembly, normals (2 threads), grouping.
void BM_WholeReconstruct(benchmark::State& state) {
  ReconOptions o;
  o.threads = static_cast<int>(state.range(0));
  for (auto _ : state) {
    const Cloud cloud = AssembleCloud(Sweep());
    benchmark::DoNotOptimize(Reconstruct(cloud, o).segmentation.label.data());
  }
}
BENCHMARK(BM_WholeReconstruct)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

// The allocator settings of the envrecon executable (recon/memory.h).
int main(int argc, char** argv) {
  envrecon::KeepFreedMemoryForReuse();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
