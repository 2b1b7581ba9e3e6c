// Multi-view planar calibration: a flat target (the paper's black squares on
// white) seen in several poses, Zhang's method (Z. Zhang, "A flexible new
// technique for camera calibration", IEEE PAMI 22(11):1330-1334, 2000) as
// OpenCV's calibrateCamera implements it, with its Levenberg-Marquardt
// refinement of every parameter.
//
// The model is OpenCV's pinhole with radial distortion (docs/camera.md):
//   x = X / Z, y = Y / Z (camera frame), r^2 = x^2 + y^2,
//   x' = x (1 + k1 r^2 + k2 r^4), y' likewise, u = fx x' + cx, v = fy y' + cy.
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <string>
#include <vector>

#include "recon/data/camera.h"
#include "recon/io/image_io.h"
#include "recon/calib/tsai.h"

#include <optional>

namespace envrecon {

struct PlanarCalibration {
  PinholeCamera camera;
  std::vector<Eigen::Isometry3d> camera_from_target;  // per view (target units, e.g. mm)
  std::vector<double> view_rms_px;                    // per view reprojection RMS
  double rms_px = 0;                                  // over all points
};

// Each view: control points of the target (zw = 0: the target's plane) and
// their pixels. OptionError for fewer than 3 views, a view with fewer than 6
// points or points off the target plane.
PlanarCalibration CalibratePlanar(const std::vector<std::vector<ControlPoint>>& views, int width, int height);

// The inner corners of a chessboard of cols x rows inner corners in a
// photograph, to sub-pixel (OpenCV's findChessboardCornersSB, the sector-
// based detector of Duda and Frese 2018), row by row; nothing when the
// whole board is not found. Pixel centres at integer coordinates.
std::optional<std::vector<Eigen::Vector2d>> FindChessboard(const Image8& image, int cols, int rows);

// The corners refined on fronto-parallel views of the board (A. Datta,
// J.-S. Kim and T. Kanade, "Accurate camera calibration using iterative
// refinement of control points", ICCV Workshops 2009): each photograph is
// unwarped through the current calibration (its pose, intrinsics and
// distortion) into a fronto-parallel image of the board, at least 60
// pixels a square and never fewer than the photograph gives it; the
// board's corners are found again there (FindChessboard's detector),
// where the perspective no longer biases them, taken back into the
// photograph through the same camera, and the camera is calibrated again;
// `rounds` times. Found in the photographs themselves, the corners lean
// toward the board's nearer side (0.016 px on average on the simulated
// webcam's target photographs), which shortens the perspective the
// calibration sees: its focal length came out 0.06-0.21% long on six
// seeds, refined within 0.012% (docs/camera.md). A view whose unwarped
// board is not found, or is found off its corners by more than a
// quarter of a square, keeps its corners; the refinement is kept only
// where it fits its points better than the calibration it started from.
struct ChessboardRefinement {
  int rounds = 0;                // rounds run
  size_t views_refined = 0;      // views whose corners the last round refined
  double initial_rms_px = 0;     // the calibration on the photographs' own corners ...
  PinholeCamera initial_camera;  // ... and its camera
  bool kept = false;             // whether the refined calibration replaced it
};
inline constexpr int kChessboardRefineRounds = 1;  // a second round changes the focal length by under 0.01%
// `views[v]` the control points of `images[v]`'s board (cols x rows corners
// row by row, squares of square_mm, zw = 0), their pixels refined in place
// where the refinement is kept; `initial` CalibratePlanar's result on them.
PlanarCalibration RefineChessboardCalibration(const std::vector<Image8>& images, int cols, int rows, double square_mm,
                                             std::vector<std::vector<ControlPoint>>& views, const PlanarCalibration& initial,
                                             int rounds = kChessboardRefineRounds, ChessboardRefinement* info = nullptr);

// Photographs of a chessboard (cols x rows inner corners, squares of
// square_mm): the corners found (FindChessboard), CalibratePlanar, then
// RefineChessboardCalibration with `refine_rounds` rounds (0: none).
// InputError for photographs of different sizes or fewer than 3 where the
// board was found; OptionError for a board under 3 x 3 or a bad square.
struct ChessboardCalibration {
  PlanarCalibration calibration;
  int width = 0, height = 0;
  std::vector<std::string> images;   // the photographs used, by name
  std::vector<size_t> points;        // corners per photograph used
  std::vector<std::string> skipped;  // where the board was not found
  ChessboardRefinement refinement;
};
ChessboardCalibration CalibrateChessboardImages(const std::vector<Image8>& images, const std::vector<std::string>& names, int cols,
                                                int rows, double square_mm, int refine_rounds = kChessboardRefineRounds);
// ... of the photographs in a folder (.png, .jpg, .jpeg, .tif, .tiff, in
// name order); InputError also for a folder without photographs.
ChessboardCalibration CalibrateChessboardFolder(const std::filesystem::path& dir, int cols, int rows, double square_mm,
                                                int refine_rounds = kChessboardRefineRounds);

}  // namespace envrecon
