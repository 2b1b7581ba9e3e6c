// Speed of the reconstruction on one 1000 x 361 sweep of the reference
// corridor (station s0, default noise): normals, grouping, and the whole
// pipeline from the dataset to the labelled planes.
#include <benchmark/benchmark.h>

#include <Eigen/Dense>
#include <cmath>
#include <filesystem>

#include "recon/data/cloud.h"
#include "recon/io/bag.h"
#include "recon/texture/mosaic.h"
#include "recon/pipeline.h"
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


// Eq. 11-13: LM alignment of one 640 x 480 pair from a start a few pixels
// off (a smooth multi-scale texture; B is A under a known homography).
void BM_AlignPair(benchmark::State& state) {
  GrayImage a(640, 480), b(640, 480);
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x)
      a.at(x, y) = static_cast<float>(0.5 + 0.1 * std::sin(0.05 * x + 0.03 * y) + 0.08 * std::sin(0.11 * x - 0.07 * y + 1) +
                                      0.05 * std::sin(0.013 * x + 0.021 * y + 2));
  Eigen::Matrix3d truth;
  truth << 0.98, 0.03, -60.0, -0.02, 1.01, 15.0, 1.5e-5, -1e-5, 1.0;
  const Eigen::Matrix3d inv = truth.inverse();
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x) {
      const Eigen::Vector2d p = Apply(inv, {double(x), double(y)});
      double v = 0;
      if (SampleBilinear(a, p.x(), p.y(), v)) b.at(x, y) = static_cast<float>(v);
    }
  Eigen::Matrix3d start = truth;
  start(0, 2) += 3, start(1, 2) -= 2, start(0, 1) += 0.004;
  double corner = 0;
  for (auto _ : state) {
    const AlignResult r = AlignImages(a, b, start);
    corner = (Apply(r.m, {639, 479}) - Apply(truth, {639, 479})).norm();
    benchmark::DoNotOptimize(r.m.data());
  }
  state.counters["corner_error_px"] = corner;
}
BENCHMARK(BM_AlignPair)->Unit(benchmark::kMillisecond);

}  // namespace

// Shared with bench_cgal_reference.cpp: the same sweep for both.
const envrecon::Cloud& envrecon::bench::SweepCloud() {
  static const Cloud cloud = AssembleCloud(Sweep());
  return cloud;
}

namespace {

// Issue 21's floor: a 1,000-line sweep bag (361 beams) imported at least 10x
// faster than the LMS2xx took to record it (26.7 s): under 2.7 s. The bag is
// the reference sweep exported once (LaserScan, JointState, tf); each
// iteration reads it with rosbag, interpolates the tilt and writes nothing.
void BM_ImportBag(benchmark::State& state) {
  const std::filesystem::path bag = std::filesystem::temp_directory_path() / "envrecon_bench_sweep.bag";
  std::filesystem::remove(bag);
  ExportBag(Sweep(), bag);
  BagImportOptions o;
  o.tilt_joint = "tilt_joint";
  o.fixed_frame = "world";
  o.rig = Sweep().rig;
  if (state.range(0)) o.tilt_frame = "tilt_link", o.rig.reset();  // the geometry from tf
  size_t lines = 0;
  for (auto _ : state) lines = ImportBag(bag, o).stations.at(0).lines.size();
  state.counters["lines"] = static_cast<double>(lines);
  state.counters["bag_MB"] = static_cast<double>(std::filesystem::file_size(bag)) / 1e6;
  std::filesystem::remove(bag);
}
BENCHMARK(BM_ImportBag)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_Assemble(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(AssembleCloud(Sweep()).points.data());
  state.counters["points"] = static_cast<double>(SweepCloud().size());
}
BENCHMARK(BM_Assemble)->Unit(benchmark::kMillisecond);

// Issue 20: the dataset's scan lines read at least as fast as a binary PLY
// of the same sweep (20 ms): ReadDataset of the sweep written once (its
// text scan file, manifest and, for /1, the ground truth), then the cloud
// assembled, as `envrecon reconstruct DATASET` starts (without the truth,
// /0) and as `envrecon evaluate` does (with it, /1).
void BM_ReadDataset(benchmark::State& state) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "envrecon_bench_dataset";
  std::filesystem::remove_all(dir);
  WriteDataset(Sweep(), dir);
  const DatasetReadOptions o{.ground_truth = state.range(0) != 0};
  size_t points = 0;
  for (auto _ : state) points = AssembleCloud(ReadDataset(dir, o)).size();
  state.counters["points"] = static_cast<double>(points);
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_ReadDataset)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Normals(benchmark::State& state) {
  const Cloud& cloud = SweepCloud();
  for (auto _ : state) benchmark::DoNotOptimize(ComputeNormals(cloud, NormalOptions{}, static_cast<int>(state.range(0))).normal.data());
}
BENCHMARK(BM_Normals)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// Arg 1: every stage; 0: without the search among the discarded points
// (its cost is the difference, measured in the same run).
void BM_Grouping(benchmark::State& state) {
  const Cloud& cloud = SweepCloud();
  const Normals normals = ComputeNormals(cloud, NormalOptions{}, 2);
  SegmentOptions o;
  if (state.range(0) == 0) o.residual_iterations = 0;
  long long planes = 0;
  for (auto _ : state) {
    const Segmentation s = SegmentPlanes(cloud, normals, o);
    planes = s.stats.final_planes;
    benchmark::DoNotOptimize(s.label.data());
  }
  state.counters["planes"] = static_cast<double>(planes);
}
BENCHMARK(BM_Grouping)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

// Dataset to labelled planes: assembly, normals (2 threads), grouping.
void BM_WholeReconstruct(benchmark::State& state) {
  ReconOptions o;
  o.threads = static_cast<int>(state.range(0));
  for (auto _ : state) {
    // The assembled cloud moves into the reconstruction (no copy).
    benchmark::DoNotOptimize(ReconstructCloud(AssembleCloud(Sweep()), o).segmentation.label.data());
  }
}
BENCHMARK(BM_WholeReconstruct)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

// main(): bench_main.cpp.
