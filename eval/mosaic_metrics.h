// Mosaic registration against the true homographies (issue: mosaics, eq.
// 10-13): for pairs of neighbouring photographs of a station (adjacent pans
// of the pan-tilt unit, whose camera turns about its optical centre, so one
// homography K R K^-1 maps the undistorted images for any scene), the
// homography from four roughly placed correspondences (the paper's manual
// step: each corner off by up to start_error_px), refined by our
// Levenberg-Marquardt alignment, against the one the true poses give.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "recon/data/dataset.h"
#include "recon/io/image_io.h"

namespace envrecon::eval {

struct MosaicPairScore {
  std::string a, b;              // image files
  bool converged = false;
  double start_rms_px = 0;       // the 4-point start against the truth, over the overlap
  double rms_px = 0;             // after the alignment
  long overlap_px = 0;
  double corner_sigma_px = 0;    // the alignment's own uncertainty (recon/texture/mosaic.h)
  std::string message;           // why it was refused, if it was
};

struct MosaicScore {
  std::vector<MosaicPairScore> pairs;
  int failed = 0;                // pairs the alignment refused (too little texture) or lost
  double rms_px = 0;             // over the accepted pairs' overlap samples
  double all_rms_px = 0;         // over every pair's, refused ones included
  double start_rms_px = 0;
  double max_pair_rms_px = 0;
};

// `image(file)` gives a photograph of the dataset. Pairs: per station and
// camera tilt row, each pan with the next, at most max_pairs in all (0: all).
// Needs the dataset's truth (true camera and poses).
// rotation_model: align with the camera-turn model (AlignOptions::rotation_k,
// the camera's K; 3 angles), else with the paper's 8-parameter homography.
MosaicScore ScoreMosaics(const Dataset& dataset, const std::function<Image8(const std::string&)>& image,
                         double start_error_px = 3.0, uint64_t seed = 1, int max_pairs = 0, bool rotation_model = true);

}  // namespace envrecon::eval
