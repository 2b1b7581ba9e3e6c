// The photographs' orientations refined by mosaic alignment (the paper's
// eq. 10-13 put to work on the model's textures). The poses the texturing
// starts from come from the pan-tilt unit's reported angles and the rig's
// mount calibration; where those are off by a fraction of a degree, the
// photographs disagree on the walls and the blended texture shows seams and
// ghosts. Neighbouring photographs of one station share their optical
// centre, so their overlap is mapped by the camera turn M = K R K^-1
// (Hartley and Zisserman 2004, sec. 8.4.2): for each pair the
// Levenberg-Marquardt luminance alignment (recon/texture/mosaic.h, the camera-turn
// model) measures the turn, and the orientations are then adjusted all
// together to agree with every accepted measurement and, weakly, with the
// poses (the rotation-only bundle adjustment of panorama stitching: Brown
// and Lowe, IJCV 74(1) 2007, sec. 4; Shum and Szeliski, IJCV 36(2) 2000).
#pragma once

#include <Eigen/Geometry>
#include <numbers>
#include <string>
#include <vector>

#include "recon/texture/texture.h"

namespace envrecon {

struct ViewRefineOptions {
  bool enabled = true;
  // Photographs are neighbours when their optical centres lie this close
  // (one station, a camera turning about its centre) and at least this
  // fraction of one falls inside the other by the poses.
  double max_centre_distance_m = 0.01;
  double min_overlap = 0.2;
  // How far the poses' orientations may be off (1 sigma): the weak pull of
  // each photograph towards its pose, which also fixes what the pairs leave
  // free (a turn of the whole station).
  double prior_sigma_rad = 0.5 * std::numbers::pi / 180.0;
  // 1 sigma of one pair's measured turn (about 0.1 px at f = 500 px).
  double pair_sigma_rad = 0.01 * std::numbers::pi / 180.0;
  // A pair whose measured turn differs from the poses' by more than this is
  // refused (a false minimum): no pan-tilt unit is that far off.
  double max_pair_correction_rad = 2.0 * std::numbers::pi / 180.0;
  int threads = 0;                     // pairs aligned at once, one thread each (0: all cores)
  void Check() const;                  // throws OptionError
};

struct ViewRefineResult {
  std::vector<Eigen::Isometry3d> world_from_camera;  // per view, refined (the input where not refined)
  std::vector<double> correction_rad;                // per view: the angle of its correction
  int pairs_tried = 0;                 // neighbouring pairs aligned
  int pairs_used = 0;                  // ... whose turn entered the adjustment
  int views_refined = 0;               // views in at least one used pair
  double residual_rms_rad = 0;         // the used pairs' turns against the refined orientations
  std::vector<std::string> refused;    // "A - B: why" for every pair left out
  double seconds = 0;
};

// Every view's camera must be the same model (one webcam). Views without
// a used neighbour keep their pose.
ViewRefineResult RefineViewOrientations(const std::vector<TextureView>& views, const ViewRefineOptions& options);

}  // namespace envrecon
