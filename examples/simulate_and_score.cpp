// A scene (a scene file, or the paper's corridor compiled into envrecon)
// scanned by the virtual tilting SICK from each of its stations, the sweep
// reconstructed, and the planes scored against the scene's truth (Hoover et
// al. 1996): the experiment of the paper's section IV in a few lines.
//   simulate_and_score [SCENE.yaml] [TILT_STEPS]
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <numbers>

#include "eval/evaluate.h"
#include "recon/pipeline.h"
#include "sim/scene_io.h"
#include "sim/simulate.h"

int main(int argc, char** argv) {
  try {
    const envrecon::sim::Scene scene = envrecon::sim::LoadSceneOrEmbedded(argc > 1 ? argv[1] : "");
    envrecon::sim::SimOptions sim;
    sim.camera.enabled = false;  // the geometry only
    if (argc > 2) {
      // Fewer tilt steps over the same 90 deg: a quicker, coarser sweep.
      sim.tilt.steps = std::atoi(argv[2]);
      if (sim.tilt.steps > 0) sim.tilt.step_rad = 0.5 * std::numbers::pi / sim.tilt.steps;
    }
    const envrecon::Dataset ds = envrecon::sim::Simulate(scene, sim, /*seed=*/1).dataset;
    const envrecon::Reconstruction r = envrecon::ReconstructDataset(ds, envrecon::ImageSource{}, envrecon::ReconOptions{});
    if (!r.success) {
      std::fprintf(stderr, "reconstruction failed: %s\n", r.message.c_str());
      return 1;
    }
    // The truth of each point, where the simulator knows it.
    const std::vector<Eigen::Vector3d> viewpoints = r.cloud.ViewpointPerPoint();
    const envrecon::eval::HooverScore h = envrecon::eval::ScoreReconstruction(
        *ds.truth, envrecon::TruthSurfaces(ds), envrecon::TruthPoints(ds, r.cloud), r, &viewpoints);
    std::printf("%s: %zu stations, %zu points, %lld planes found; %d of %d true planes correct, normal error %.3f deg, "
                "offset %.1f mm, dimension %.1f mm\n",
                scene.name.c_str(), ds.stations.size(), r.cloud.size(), r.segmentation.stats.final_planes, h.correct,
                h.true_regions, h.mean_normal_error_rad * 180 / std::numbers::pi, 1000 * h.mean_offset_error_m,
                1000 * h.mean_dimension_error_m);
    return h.correct > 0 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
}
