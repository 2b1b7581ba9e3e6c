// A reconstruction scored against its dataset's ground truth, as `envrecon
// evaluate` and `envrecon run` do: the planes (Hoover et al. 1996, with the
// normal, offset and dimension errors), the station poses before and after
// the registration, the rig's calibrated camera, the photographs'
// orientations before and after their refinement, the mosaics against the
// true homographies, and the textures against the true ones.
#pragma once

#include <filesystem>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "eval/mosaic_metrics.h"
#include "eval/object_metrics.h"
#include "eval/segmentation_metrics.h"
#include "eval/texture_metrics.h"
#include "recon/data/dataset.h"
#include "recon/io/image_io.h"
#include "recon/io/recon_files.h"
#include "recon/pipeline.h"
#include "sim/scene.h"

namespace envrecon::eval {

// Labelled points against per-point truth given in the same order: surface
// ids and noise-free points, and each point's sensor origin where it is
// known (the model puts points on their plane along their rays). InputError
// (naming `where`) if the sizes do not match or a label names no plane.
HooverScore ScoreLabelledPoints(const GroundTruth& gt, const std::vector<int32_t>& truth_surface,
                                const std::vector<Eigen::Vector3d>& true_points,
                                const std::vector<Eigen::Vector3d>& points, const std::vector<int32_t>& labels,
                                const std::vector<Plane>& planes, const std::vector<Eigen::Vector3d>* viewpoints,
                                const std::string& where);
// ... of a reconstruction in memory, or of one read back from its folder.
HooverScore ScoreReconstruction(const GroundTruth& gt, const std::vector<int32_t>& truth_surface,
                                const std::vector<Eigen::Vector3d>& true_points, const Reconstruction& reconstruction,
                                const std::vector<Eigen::Vector3d>* viewpoints = nullptr);
HooverScore ScoreReconstruction(const GroundTruth& gt, const std::vector<int32_t>& truth_surface,
                                const std::vector<Eigen::Vector3d>& true_points, const ReconFolder& folder,
                                const std::vector<Eigen::Vector3d>* viewpoints = nullptr);

// A dataset's reconstruction (its folder) against the dataset's truth: the
// true points are placed from the true station poses, whatever poses the
// dataset gave the pipeline. InputError without ground truth.
HooverScore ScoreDatasetPlanes(const Dataset& dataset, const ReconFolder& folder);

// A pose's error against the truth.
struct PoseError {
  double translation_m = 0, rotation_rad = 0;
};
PoseError PoseDifference(const Eigen::Isometry3d& estimate, const Eigen::Isometry3d& truth);

// The stations' poses against the truth: the dataset's (before) and the
// ones the model was built on (after: the registered poses where the
// reconstruction registered the stations, else the dataset's).
struct StationPoseScore {
  std::string name;
  PoseSource pose_source = PoseSource::kManual;
  PoseError before, after;
};
struct PoseScore {
  bool registered = false;
  std::vector<StationPoseScore> stations;
  PoseError worst_before, worst_after;  // the largest translation and rotation errors, each on its own
};
// `registered`: per station of the dataset (names checked), empty where not registered.
PoseScore ScorePoses(const Dataset& dataset, const std::vector<StationPose>& registered);

// The rig's (calibrated) camera against the true one.
struct CameraScore {
  double fx_relative = 0, fy_relative = 0, cx_px = 0, cy_px = 0, k1 = 0, k2 = 0;
};
std::optional<CameraScore> ScoreCamera(const Dataset& dataset);  // nullopt without both cameras

// Each photograph's orientation against the true camera's, as the poses
// gave it (before) and as the texturing used it (after).
struct ViewOrientationScore {
  size_t views = 0;
  int pairs_tried = 0, pairs_used = 0, views_refined = 0;
  // Degrees, as metrics.json reports them (summed in degrees, so the file's
  // numbers are those computed).
  double rms_before_deg = 0, max_before_deg = 0, rms_after_deg = 0, max_after_deg = 0;
};
// `views` parallel to the dataset's photographs (files checked).
ViewOrientationScore ScoreViewOrientations(const Dataset& dataset, const ViewsRecord& views);

struct EvaluateOptions {
  uint64_t seed = 1;             // the mosaic scoring's corner errors
  double mosaic_start_error_px = 3.0;
  bool object_textures = true;   // render the model's free-form objects against the truth (envrecon run takes them from its figures)
  bool object_meshes = true;     // score the objects' meshes from object_meshes.json (envrecon run scores them in memory)
  void Check() const;            // throws OptionError
};

// One free-form object seen from one viewpoint, over its pixels in the truth.
struct ObjectView {
  std::string object, view;
  double angle_deg = 0;       // from the frontal view (Fig. 17's) or the optical axis (a station's)
  long long pixels = 0;       // the object's, in the true render
  double coverage = 0;        // of its interior, the share the model's objects cover at the true surface's depth
  long long scored_pixels = 0;  // those pixels: the texture is scored where there are at least kMinScoredPixels
  static constexpr long long kMinScoredPixels = 100;
  bool Scored() const { return scored_pixels >= kMinScoredPixels; }
  double psnr_db = 0, ssim = 0;            // the texture: over the covered pixels (0 unless Scored())
  double psnr_all_db = 0, ssim_all = 0;    // over all the object's pixels (uncovered ones black)
  double planes_only_psnr_db = 0, planes_only_ssim = 0;  // the planes-only model over all of them
  // The photograph the view is the pose of, against the truth over the
  // texture's pixels after its own least-squares brightness scale: what a
  // texture taken from it can reach there (its sensor noise, its
  // antialiasing); NaN where the photographs were not at hand.
  double photo_psnr_db = std::numeric_limits<double>::quiet_NaN(), photo_ssim = std::numeric_limits<double>::quiet_NaN();
};

// Everything `envrecon evaluate` measures.
struct Evaluation {
  HooverScore planes;
  PoseScore poses;
  std::optional<CameraScore> camera;
  std::optional<ViewOrientationScore> view_orientations;
  std::optional<MosaicScore> mosaic, mosaic_8_parameter;  // the camera-turn and the paper's 8-parameter model
  std::optional<TextureScore> texture;
  // The spherical mosaics' round trip (Fig. 18; eval/object_metrics.h) at
  // the folder's R and steps (objects.json), over up to four photographs of
  // the first mosaic's station; the mean PSNR.
  std::optional<SphereRoundTrip> sphere;
  // The free-form objects' textures from the stations' photographs
  // (ScoreObjectTextures, eval/figures.h), where the model has textured
  // objects and the scene is given; metrics.json's objects.textures and
  // their means sphere.objects_texture_psnr_db and _ssim.
  std::vector<ObjectView> object_textures;
  // The free-form objects' meshes against the true surfaces
  // (ScoreObjectMeshes on the folder, eval/object_metrics.h), where the
  // model has objects and the scene is given: metrics.json's objects.meshes.
  std::vector<ObjectMeshScore> object_meshes;
};

// `folder` read back from the reconstruction's output; `textures` its
// textures (ReadTextures, or the reconstruction's own in memory), scored
// against `scene`'s (needed only with textures); `images` the dataset's
// photographs (for the mosaics). InputError without ground truth, or where
// the folder does not belong to the dataset.
Evaluation Evaluate(const Dataset& dataset, const ReconFolder& folder, const std::vector<PlaneTexture>& textures,
                    const sim::Scene* scene, const ImageSource& images, const EvaluateOptions& options = {});

// `envrecon evaluate`: the dataset and the reconstruction folder as on disk,
// the textures from their files, the true scene the dataset's ground truth
// names. InputError for a station still being acquired unless
// `allow_partial`, and for a dataset without ground truth.
Evaluation EvaluateFolders(const std::filesystem::path& dataset, const std::filesystem::path& recon_dir,
                           bool allow_partial = false);

// metrics.json's parts.
nlohmann::json ToJson(const HooverScore& score);
nlohmann::json ToJson(const PoseScore& score);
nlohmann::json ToJson(const CameraScore& score);
nlohmann::json ToJson(const ViewOrientationScore& score);
nlohmann::json ToJson(const MosaicScore& score, bool rotation_model);
nlohmann::json ToJson(const TextureScore& score);
nlohmann::json ToJson(const Evaluation& evaluation);  // {"planes", "poses", ...}: the parts present
nlohmann::json ToJson(const std::vector<ObjectView>& views);  // one object per view, every figure
// The mean PSNR and SSIM of the views scored (ObjectView::Scored; zeros without any) ...
struct ObjectTextureMeans {
  double psnr_db = 0, ssim = 0;
  int views = 0;  // the views the means are over: those the model's objects cover
};
ObjectTextureMeans MeanOfObjectViews(const std::vector<ObjectView>& views);
// ... as metrics.json's sphere.objects_texture_psnr_db and _ssim (nothing without views).
void AddObjectTextureMeans(const std::vector<ObjectView>& views, nlohmann::json& sphere);

}  // namespace envrecon::eval
