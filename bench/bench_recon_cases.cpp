// The reconstruction on the scans users bring, beyond the reference corridor
// (issue 20): each case's whole pipeline (ReconstructCloud, cloud in,
// labelled planes and their regions out) with its stages' own times as
// counters (normals_ms, grouping_ms, regions_ms, objects_ms: one thread), and on two threads.
//
//   corridor_mm      the reference corridor, station s0, 1000 x 361, mm mode (5 mm noise)
//   corridor_cm      the same in cm mode: 1 cm quantisation, 1 cm noise
//   generated_mm     a generated corridor (seed 7: 3 doors, 2 pillars, 4 pieces of clutter), s0
//   generated_cm     the same in cm mode
//   unorganised      corridor_mm without its scan grid (as a PLY without scan and beam gives it)
//   corridor_ply     corridor_mm read back from a binary PLY with scan and beam, in the world frame
//                    (as another tool writes a sweep: no viewpoint; EstimateGridViewpoint finds it)
//   generated_ply    generated_mm the same way
//   dataset_3m       the corridor from both stations at 0.25 deg beams (100 deg field of view) and
//                    4000 tilt steps of 0.0225 deg: 3.2 M points
#include <benchmark/benchmark.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <numbers>
#include <string>

#include "recon/data/cloud.h"
#include "recon/io/cloud_io.h"
#include "recon/io/recon_files.h"
#include "recon/pipeline.h"
#include "sim/scene_generate.h"
#include "sim/scene_io.h"
#include "sim/simulate.h"

namespace {

using namespace envrecon;

constexpr double kDeg = std::numbers::pi / 180.0;

Cloud Simulated(sim::Scene scene, bool cm, size_t stations, double resolution_deg = 0.5, int steps = 1000) {
  scene.stations.resize(std::min(stations, scene.stations.size()));
  sim::SimOptions o;
  o.camera.enabled = false;
  if (cm) o.laser.units = RangeUnits::kCentimetre, o.laser.noise_sigma_m = 0.01;
  if (resolution_deg < 0.5) o.laser.fov_rad = 100 * kDeg;
  o.laser.resolution_rad = resolution_deg * kDeg;
  o.tilt.steps = steps;
  o.tilt.step_rad = 90.0 * kDeg / steps;
  return AssembleCloud(sim::Simulate(scene, o, 1).dataset);
}

sim::Scene Corridor() { return sim::ParseScene(sim::EmbeddedCartifCorridor(), "cartif_corridor.yaml", "."); }
sim::Scene Generated() {
  sim::CorridorSpec s;
  s.doors = 3, s.pillars = 2, s.clutter = 4;
  return sim::GenerateCorridor(s, 7);
}

const std::filesystem::path& SweepPly(const std::string& of = "corridor_mm");

const Cloud& Case(const std::string& name) {
  static std::map<std::string, Cloud> made;
  auto it = made.find(name);
  if (it != made.end()) return it->second;
  Cloud c;
  if (name == "corridor_mm") c = Simulated(Corridor(), false, 1);
  else if (name == "corridor_cm") c = Simulated(Corridor(), true, 1);
  else if (name == "generated_mm") c = Simulated(Generated(), false, 1);
  else if (name == "generated_cm") c = Simulated(Generated(), true, 1);
  else if (name == "unorganised") {
    c = Case("corridor_mm");
    c.grids.clear(), c.grid_id.clear(), c.row.clear(), c.col.clear();
    c.grid_id.assign(c.size(), -1);
  } else if (name == "corridor_ply") {
    c = ReadCloudFile(SweepPly());
  } else if (name == "generated_ply") {
    c = ReadCloudFile(SweepPly("generated_mm"));
  } else if (name == "dataset_3m") {
    c = Simulated(Corridor(), false, 2, 0.25, 4000);
  }
  return made.emplace(name, std::move(c)).first->second;
}

void BM_Reconstruct(benchmark::State& state, const std::string& name, int threads) {
  const Cloud& cloud = Case(name);
  ReconOptions o;
  o.threads = threads;
  double normals = 0, grouping = 0, regions = 0, objects = 0;
  double grow = 0, vicinity = 0, occupation = 0, residual = 0, final_stage = 0;
  long long planes = 0;
  for (auto _ : state) {
    state.PauseTiming();
    Cloud copy = cloud;
    state.ResumeTiming();
    const Reconstruction r = ReconstructCloud(std::move(copy), o);
    normals += r.times.normals_s, grouping += r.times.segment_s, regions += r.times.regions_s, objects += r.times.objects_s;
    planes = r.segmentation.stats.final_planes;
    const SegmentStats& st = r.segmentation.stats;
    grow += st.grow_s, vicinity += st.vicinity_s, occupation += st.occupation_s, residual += st.residual_s, final_stage += st.final_s;
    benchmark::DoNotOptimize(r.segmentation.label.data());
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["points"] = static_cast<double>(cloud.size());
  state.counters["planes"] = static_cast<double>(planes);
  state.counters["normals_ms"] = 1000 * normals / n;
  state.counters["grouping_ms"] = 1000 * grouping / n;
  state.counters["regions_ms"] = 1000 * regions / n;
  // The grouping's own stages (SegmentStats), where its time goes.
  state.counters["grow_ms"] = 1000 * grow / n;
  state.counters["vicinity_ms"] = 1000 * vicinity / n;
  state.counters["occupation_ms"] = 1000 * occupation / n;
  state.counters["residual_ms"] = 1000 * residual / n;
  state.counters["final_ms"] = 1000 * final_stage / n;
  state.counters["objects_ms"] = 1000 * objects / n;
  state.counters["ns_per_point"] = 1e9 * (normals + grouping + regions) / n / std::max<double>(1, static_cast<double>(cloud.size()));
}

// A sweep as another tool writes it: binary little-endian PLY, float x y z,
// int scan and beam (the grid position), in a temporary file
// (envrecon_bench_sweep.ply for corridor_mm, envrecon_bench_sweep_CASE.ply
// for another case: also for timing `envrecon reconstruct` on it).
const std::filesystem::path& SweepPly(const std::string& of) {
  static std::map<std::string, std::filesystem::path> written;
  auto it = written.find(of);
  if (it != written.end()) return it->second;
  const Cloud& c = Case(of);
  const std::filesystem::path p =
      std::filesystem::temp_directory_path() / (of == "corridor_mm" ? "envrecon_bench_sweep.ply" : "envrecon_bench_sweep_" + of + ".ply");
  std::string out = "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(c.size()) +
                    "\nproperty float x\nproperty float y\nproperty float z\nproperty int scan\nproperty int beam\nend_header\n";
  const size_t head = out.size();
  out.resize(head + 20 * c.size());
  for (size_t i = 0; i < c.size(); ++i) {
    const float xyz[3] = {static_cast<float>(c.points[i].x()), static_cast<float>(c.points[i].y()), static_cast<float>(c.points[i].z())};
    const int32_t rc[2] = {c.row[i], c.col[i]};
    std::memcpy(&out[head + 20 * i], xyz, 12);
    std::memcpy(&out[head + 20 * i + 12], rc, 8);
  }
  std::ofstream(p, std::ios::binary) << out;
  return written.emplace(of, p).first->second;
}

// Issue 20's I/O floors: reading such a PLY and building the grid at most 20 ms.
void BM_ReadPly(benchmark::State& state) {
  size_t n = 0;
  for (auto _ : state) {
    const Cloud c = ReadCloudFile(SweepPly());
    n = c.size();
    benchmark::DoNotOptimize(c.points.data());
  }
  state.counters["points"] = static_cast<double>(n);
  state.counters["MB"] = static_cast<double>(std::filesystem::file_size(SweepPly())) / 1e6;
}

// ... and writing labels.ply and the models at most 20 ms.
void BM_WriteReconstruction(benchmark::State& state) {
  ReconOptions o;
  o.threads = 1;
  Cloud copy = Case("corridor_mm");
  const Reconstruction r = ReconstructCloud(std::move(copy), o);
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "envrecon_bench_write";
  std::filesystem::create_directories(dir);
  for (auto _ : state) WriteReconstruction(r, dir);
  std::filesystem::remove_all(dir);
}

const bool kRegistered = [] {
  benchmark::RegisterBenchmark("BM_ReadPly/sweep_binary", BM_ReadPly)->Unit(benchmark::kMillisecond)->UseRealTime();
  benchmark::RegisterBenchmark("BM_WriteReconstruction/corridor_mm", BM_WriteReconstruction)->Unit(benchmark::kMillisecond)->UseRealTime();
  for (const char* name : {"corridor_mm", "corridor_cm", "generated_mm", "generated_cm", "unorganised", "corridor_ply", "generated_ply", "dataset_3m"})
    for (int threads : {1, 2})
      benchmark::RegisterBenchmark(("BM_Reconstruct/" + std::string(name) + "/threads:" + std::to_string(threads)).c_str(),
                                   [name, threads](benchmark::State& s) { BM_Reconstruct(s, name, threads); })
          ->Unit(benchmark::kMillisecond)
          ->UseRealTime();
  return true;
}();

}  // namespace
