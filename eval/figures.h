// The report's pictures (PNG files beside report.md and report.html):
//
//   model_<view>.png    the textured model rendered (OSMesa, sim/webcam.h)
//                       beside the true scene from the same viewpoint: from
//                       each station and from above (the ceiling cut away)
//   cloud_<view>.png    the points coloured by plane (discarded ones grey)
//   contours.png        the plane regions' contours, the paper's Fig. 14
//   table_i.png         the paper's Table I as a chart, this run beside the paper
//   fig17.png, fig17_views.png
//                       the paper's Fig. 17 as a measurement: the textured
//                       model and the truth rendered from viewpoints frontal
//                       to lateral of the largest textured wall (and the
//                       stations' own), PSNR and SSIM of each view
//
// Everything that needs the truth is left out without it.
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "eval/evaluate.h"
#include "recon/data/camera.h"
#include "recon/data/dataset.h"
#include "recon/io/recon_files.h"
#include "recon/pipeline.h"
#include "sim/scene.h"

namespace envrecon::eval {

struct FigureInputs {
  const Dataset* dataset = nullptr;   // its stations, camera and photographs' poses (without: the views from above only)
  const ReconFolder* recon = nullptr;  // required; its textures are read from recon->dir
  const sim::Scene* truth = nullptr;   // the true scene, where known
  const Evaluation* evaluation = nullptr;  // the texture brightness scale and the plane scores, where scored
  const ImageSource* photos = nullptr;     // the dataset's photographs by file, where at hand (their own agreement with the truth)
  int width = 960;                     // of the rendered views
};

struct ViewAgreement {
  std::string view;        // "frontal", "30 deg", "s0", ...
  double angle_deg = 0;    // between the view's axis and the wall's normal
  double coverage = 0;     // fraction of the image the model covers with texture
  double psnr_db = 0, ssim = 0;  // over the covered pixels
  long long pixels = 0;    // the pixels scored
};

struct ReportFigures {
  std::vector<std::pair<std::string, std::string>> pictures;  // file (relative to the report's folder), caption
  std::vector<ViewAgreement> fig17;                          // empty without truth or textures
  // The free-form objects' textures (where the model has objects and the
  // truth is known): each true object from each station's photograph that
  // sees it best, and the largest from frontal, left and right lateral
  // viewpoints (the paper's Fig. 17 for its extinguisher), the model with
  // its objects against the planes-only model.
  std::vector<ObjectView> object_views, fig17_objects;
  int fig17_plane = -1;                                      // the wall the views look at
};

// Writes the pictures into `dir` (made if needed); file names in the result
// are `prefix` + name (the folder as report.md links it, e.g. "report/").
ReportFigures WriteReportFigures(const FigureInputs& in, const std::filesystem::path& dir, const std::string& prefix);

// The free-form objects' textures scored without pictures, as the report's
// objects_views.png shows them: each true free-form object from each
// station's photograph whose optical axis points nearest it (within 60 deg,
// at least 100 of its pixels), the model (its objects textured from the
// spherical mosaics, `recon`'s files) rendered against the truth; `gain`
// the textures' brightness scale against the truth's (TextureScore::scale,
// 1 where unknown). Empty without a camera or free-form objects.
// With `photos`, each view also scores the photograph it is made from
// against the truth over the same pixels (ObjectView::photo_psnr_db).
std::vector<ObjectView> ScoreObjectTextures(const Dataset& dataset, const ReconFolder& recon, const sim::Scene& truth, double gain = 1.0,
                                            const ImageSource* photos = nullptr);

// One view of the true scene's object `object` (an index into truth.objects)
// scored against `model` (whose objects' materials are front_only, as
// ModelScene makes them) and `planes_only`, as ScoreObjectTextures scores
// each: the texture over the object's interior where the model shows one of
// its objects at the true surface's depth (within 3 cm), and over all its
// pixels.
ObjectView ScoreObjectViewOf(const sim::Scene& model, const sim::Scene& planes_only, const sim::Scene& truth, size_t object,
                             const PinholeCamera& camera, const Eigen::Isometry3d& pose, double gain = 1.0);

// The paper's Fig. 8: the largest free-form object's points and its
// image on the sphere: the station's spherical mosaic around the object,
// with the mesh's vertices drawn at their (theta, phi). Written as `dir`/
// fig8.png; returns its (prefix + file, caption), or nothing where no
// object has a mesh on a station's mosaic.
std::optional<std::pair<std::string, std::string>> WriteSphereFigure(const Reconstruction& r, const std::filesystem::path& dir,
                                                                     const std::string& prefix);

// The figures' section of report.md: every picture with its caption, and
// Fig. 17's table (PSNR and SSIM per view, each under its floor marked).
std::string FiguresMarkdown(const ReportFigures& figures, double psnr_floor_db, double ssim_floor);

// The model as a scene the webcam renders: each plane's regions as a mesh
// with its texture (unseen texels black); `untextured` the colour of planes
// without one.
sim::Scene ModelScene(const ReconFolder& recon, const Eigen::Vector3d& untextured, bool with_objects = true);

}  // namespace envrecon::eval
