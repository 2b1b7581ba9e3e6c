// Speed of the virtual SICK: the paper's 1000 x 361 sweep of the reference
// corridor with 4 divergence sub-rays per beam, ray casting alone, and the
// dataset I/O. Accuracy is eval/'s business, not this file's.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "recon/data/dataset.h"
#include "sim/raycaster.h"
#include "sim/scene_io.h"
#include "sim/simulate.h"
#include "sim/webcam.h"

namespace {

using namespace envrecon;
using namespace envrecon::sim;

Scene OneStationCorridor() {
  Scene s = ParseScene(EmbeddedCartifCorridor(), "cartif_corridor.yaml", ".");
  s.stations.resize(1);
  return s;
}

// One whole sweep (1000 lines x 361 beams x 4 sub-rays) on `threads` threads.
void BM_CorridorSweep(benchmark::State& state) {
  const Scene scene = OneStationCorridor();
  SimOptions o;
  o.threads = static_cast<int>(state.range(0));
  double cast_wall = 0, cast_cpu = 0;
  long long rays = 0;
  for (auto _ : state) {
    const SimResult r = Simulate(scene, o, 1);
    cast_wall += r.stats.cast_wall_s;
    cast_cpu += r.stats.cast_cpu_s;
    rays += r.stats.rays;
    benchmark::DoNotOptimize(r.dataset.stations.data());
  }
  state.counters["ray_cast_wall_s"] = cast_wall / state.iterations();
  state.counters["rays_per_s_per_core"] = rays / cast_cpu;
  state.counters["rays_per_sweep"] = static_cast<double>(rays) / state.iterations();
}
BENCHMARK(BM_CorridorSweep)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// The same sweep without photographs, its tilt kinematic (0) or the
// MuJoCo robot's (1: the stepper's dynamics stepped at 2 ms through the
// whole sweep, the robot standing on its wheels in the corridor).
void BM_SweepTiltModel(benchmark::State& state) {
  const Scene scene = OneStationCorridor();
  SimOptions o;
  o.threads = 2;
  o.camera.enabled = false;
  o.robot.enabled = state.range(0) == 1;
  double tilt_wall = 0;
  for (auto _ : state) {
    const SimResult r = Simulate(scene, o, 1);
    tilt_wall += r.stats.tilt_wall_s;
    benchmark::DoNotOptimize(r.dataset.stations.data());
  }
  state.counters["tilt_wall_s"] = tilt_wall / state.iterations();
}
BENCHMARK(BM_SweepTiltModel)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

// Ray casting alone, one thread: the scanner's rays from the first station.
void CastThroughput(benchmark::State& state, const Scene& scene) {
  const RayCaster caster(scene);
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> a(-1.5, 1.5), e(-0.8, 0.8);
  const size_t n = 4096;
  std::vector<float> org(3 * n), dir(3 * n);
  for (size_t i = 0; i < n; ++i) {
    const double az = a(rng), el = e(rng);
    const float d[3] = {float(std::cos(el) * std::cos(az)), float(std::cos(el) * std::sin(az)), float(std::sin(el))};
    for (int c = 0; c < 3; ++c) {
      org[3 * i + c] = c == 0 ? 0.5f : (c == 2 ? 0.56f : 0.0f);
      dir[3 * i + c] = d[c];
    }
  }
  std::vector<RayHit> hits(n);
  for (auto _ : state) {
    caster.CastMany(org.data(), dir.data(), n, 100.0, hits.data());
    benchmark::DoNotOptimize(hits.data());
  }
  state.counters["rays_per_s"] = benchmark::Counter(static_cast<double>(n * state.iterations()), benchmark::Counter::kIsRate);
}

void BM_CastCorridor(benchmark::State& state) { CastThroughput(state, OneStationCorridor()); }
BENCHMARK(BM_CastCorridor);

// The same rays against one large plane: the trivial-scene reference.
void BM_CastTrivialPlane(benchmark::State& state) {
  CastThroughput(state, ParseScene("envrecon_scene: 1\nname: t\nmaterials:\n  - {name: m}\nobjects:\n"
                                   "  - {type: polygon, name: p, material: m, vertices: [[3, -50, -50], [3, 50, -50], [3, 50, 50], [3, -50, 50]]}\n"
                                   "stations:\n  - {name: s, position: [0, 0, 0]}\n",
                                   "trivial.yaml", "."));
}
BENCHMARK(BM_CastTrivialPlane);

// Writing and reading one sweep's dataset (two stations of the corridor).
void BM_DatasetWriteRead(benchmark::State& state) {
  const Scene scene = ParseScene(EmbeddedCartifCorridor(), "cartif_corridor.yaml", ".");
  SimResult r = Simulate(scene, SimOptions{}, 1);
  const auto dir = std::filesystem::temp_directory_path() / "envrecon_bench_dataset";
  std::filesystem::create_directories(dir / "ground_truth");
  r.dataset.truth->scene_file = "ground_truth/scene.yaml";
  std::ofstream(dir / "ground_truth/scene.yaml") << EmbeddedCartifCorridor();
  for (auto _ : state) {
    WriteDataset(r.dataset, dir);
    const Dataset back = ReadDataset(dir);
    benchmark::DoNotOptimize(back.stations.data());
  }
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_DatasetWriteRead)->Unit(benchmark::kMillisecond);

}  // namespace

// main(): bench_main.cpp.

namespace {

// One 640 x 480 webcam frame of the corridor (the default camera, 2x
// supersampled), rendering alone and with noise and 8-bit exposure.
void BM_WebcamFrame(benchmark::State& state) {
  const Scene scene = OneStationCorridor();
  const CameraOptions o;
  const Webcam webcam(scene, o.camera, o.supersample);
  const Eigen::Isometry3d pose = scene.stations[0].world_from_robot * RobotFromScanner(MountOptions().Tilt(0.0016), 0.0) *
                                 ScannerFromCamera(o.PanTilt(), 0.5, 0.0);
  uint64_t seed = 1;
  for (auto _ : state) {
    const ImageF frame = webcam.Render(pose, 0.9);
    if (state.range(0)) benchmark::DoNotOptimize(Expose(frame, o.noise, seed++));
    else benchmark::DoNotOptimize(frame.data.data());
  }
  state.counters["fps"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_WebcamFrame)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
