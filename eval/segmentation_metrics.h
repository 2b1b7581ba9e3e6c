// Plane segmentation against ground truth: the region-level comparison of
// Hoover et al. (1996), "An experimental comparison of range image
// segmentation algorithms", IEEE PAMI 18(7), at tolerance T.
#pragma once

#include <cstdint>
#include <vector>

#include "recon/data/dataset.h"
#include "recon/geometry/plane.h"

namespace envrecon::eval {

struct PlaneMatch {
  int true_plane = -1;
  int est_plane = -1;
  long long true_points = 0, est_points = 0, overlap = 0;
  double normal_error_rad = 0;   // angle between the normals (either orientation)
  double offset_error_m = 0;     // distance of the estimated plane from the true one at the true region
  // Dimension error: for each true piece (surface polygon) of the plane and
  // each of its two axes (its longest edge and the perpendicular) along which
  // the scan saw it whole (true points within 5 cm of both ends), the
  // difference between the piece's true extent and the extent of the points
  // labelled with this plane on it, where the model puts them (ModelPoints);
  // the mean over those measured dimensions.
  int dimensions_measured = 0;
  double dimension_error_m = -1;  // -1: not measured (no region polygons)
};

struct HooverScore {
  double tolerance = 0.8;
  int min_true_points = 300;     // true planes with fewer returns are not scored
  int true_regions = 0, est_regions = 0;
  int correct = 0, over = 0, under = 0, missed = 0, noise = 0;
  std::vector<PlaneMatch> matches;  // the correct detections
  std::vector<int> missed_planes;   // true plane ids
  double mean_normal_error_rad = 0, max_normal_error_rad = 0;
  double mean_offset_error_m = 0, max_offset_error_m = 0;
  double mean_dimension_error_m = -1, max_dimension_error_m = -1;  // -1: not measured
  // Point-level fractions.
  long long returns = 0, on_true_planes = 0, on_true_planes_discarded = 0, free_form = 0, free_form_on_planes = 0,
            discarded = 0;
  double located_fraction() const { return true_regions ? static_cast<double>(correct) / true_regions : 0.0; }
};

// `truth_surface` per point (-1: none), `label` per point (-1: discarded),
// `points` the cloud the labels belong to, `planes` indexed by label.
HooverScore ScoreSegmentation(const GroundTruth& gt, const std::vector<int32_t>& truth_surface,
                              const std::vector<Eigen::Vector3d>& points, const std::vector<int32_t>& label,
                              const std::vector<Plane>& planes, double tolerance = 0.8, int min_true_points = 300);

// Where the model puts each labelled point: on its plane, along its sensor
// ray when `viewpoints` (one per point) are given (recon's OntoPlane, as the
// region outlines are built); unlabelled points stay where they are.
std::vector<Eigen::Vector3d> ModelPoints(const std::vector<Eigen::Vector3d>& points, const std::vector<int32_t>& label,
                                         const std::vector<Plane>& planes,
                                         const std::vector<Eigen::Vector3d>* viewpoints = nullptr);

// Adds the dimension errors of the correct detections (see PlaneMatch):
// `true_points` are the noise-free points (recon's TruthPoints), `points`
// the labelled points where the model puts them (ModelPoints) and `label`
// their plane labels.
void ScoreDimensions(HooverScore& score, const GroundTruth& gt, const std::vector<int32_t>& truth_surface,
                     const std::vector<Eigen::Vector3d>& true_points, const std::vector<Eigen::Vector3d>& points,
                     const std::vector<int32_t>& label, double seen_margin_m = 0.05);

}  // namespace envrecon::eval
