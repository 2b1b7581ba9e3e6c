// The free-form objects' meshes scored against the true surfaces (issue
// 19, deliverable 6): accuracy and completeness both ways, and the F-score
// at a distance as Knapitsch, Park, Zhou and Koltun define it ("Tanks and
// Temples: benchmarking large-scale scene reconstruction", ACM TOG 36(4),
// 2017, sec. 4: precision the share of the reconstruction within d of the
// truth, recall the share of the truth within d of the reconstruction,
// F = 2 P R / (P + R)).
//
// The reconstruction's side: points sampled uniformly on each object mesh's
// triangles (seeded); their distance to the true surface is exact
// (sim::DistanceToShape). The truth's side: the surface the stations' beams
// reached, sampled where they reached it, i.e. every return whose true
// surface is the object, moved to its noise-free range (TruthPoints); its
// distance to the meshes is to their nearest triangles (exact on the 16
// triangles with the nearest centroids). Completeness is thus of the
// visible surface: the back of a bin against a wall, which no beam reached,
// is no part of it.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "recon/data/dataset.h"
#include "recon/io/recon_files.h"
#include "recon/pipeline.h"
#include "recon/texture/sphere_mosaic.h"
#include "sim/scene.h"

namespace envrecon {

struct ObjectMeshScore {
  int surface = -1;               // the true free-form surface
  std::string name;
  long long returns = 0;          // the stations' returns on it
  long long most_from_one_station = 0;
  long long on_planes = 0;        // of those returns, the ones the grouping put on a plane (the mesh cannot cover them)
  std::vector<int> objects;       // the reconstruction's objects with triangles on it (most of their vertices' returns)
  long long triangles = 0;
  double accuracy_mean_m = 0, accuracy_median_m = 0;          // reconstruction to truth
  double completeness_mean_m = 0, completeness_median_m = 0;  // truth to reconstruction
  double precision_1cm = 0, recall_1cm = 0, f_1cm = 0;
  double precision_2cm = 0, recall_2cm = 0, f_2cm = 0;
  // Issue 19's floors: for a surface one station saw with at least 500
  // returns, F at 1 cm at least 0.75 and at 2 cm at least 0.90.
  static constexpr long long kFlooredReturns = 500;
  static constexpr double kFloorF1cm = 0.75, kFloorF2cm = 0.90;
  bool Floored() const { return most_from_one_station >= kFlooredReturns; }
  bool MeetsFloors() const { return f_1cm >= kFloorF1cm && f_2cm >= kFloorF2cm; }
};

struct ObjectMeshScoreOptions {
  double sample_spacing_m = 0.003;  // the reconstruction's samples: one per this squared
  uint64_t seed = 1;                // with each triangle's corners, the seed of its samples (the same in any order)
};

// One score per true free-form surface that any return reached (a surface
// no mesh covers scores precision 0, recall 0). `reconstruction` made from
// `dataset` (its cloud in AssembleCloud's order), `scene` its truth.
std::vector<ObjectMeshScore> ScoreObjectMeshes(const sim::Scene& scene, const Dataset& dataset,
                                               const Reconstruction& reconstruction,
                                               const ObjectMeshScoreOptions& options = {});

// ... of a reconstruction read back from its folder, as `envrecon
// evaluate` scores it: object_meshes.json's parts (an object's parts are
// the ones named object{k}, object{k}_station{g} and object{k}_untextured),
// whose vertices are returns of the dataset's cloud posed as the model was
// built (registration.json's poses where written), and labels.ply's planes.
// The same scores as the reconstruction's in memory. InputError naming the
// file where the folder is not of this dataset: labels.ply's points not the
// dataset's count, a mesh vertex farther than 0.1 mm from every return.
std::vector<ObjectMeshScore> ScoreObjectMeshes(const sim::Scene& scene, const Dataset& dataset, const ReconFolder& folder,
                                               const ObjectMeshScoreOptions& options = {});

nlohmann::json ToJson(const std::vector<ObjectMeshScore>& scores);

// The paper's Fig. 18 as a measurement (section IV: "we have first mapped a
// regular (theta, phi) discrete grid on a regular image (through the inverse
// transformation)"): one photograph stitched alone on the sphere about its
// own optical centre with the given R and grid steps, then mapped back onto
// its own pixels (bilinear both ways); the round trip's error over the
// pixels inside the photograph's border, as PSNR. R/A is the radius over
// the image's width.
struct SphereRoundTrip {
  double radius_px = 0, radius_over_image = 0, theta_step = 0, phi_step = 0;
  long long pixels = 0;
  double rms = 0, psnr_db = 0;  // of the colours in [0, 1]
};
SphereRoundTrip SphereResampling(const TextureView& view, const SphereMosaicOptions& options);

}  // namespace envrecon
