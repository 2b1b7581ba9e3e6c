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

// Photographs of a chessboard (cols x rows inner corners, squares of
// square_mm) in a folder (.png, .jpg, .jpeg, .tif, .tiff, in name order):
// the corners found, then CalibratePlanar. InputError for a folder without
// photographs, photographs of different sizes, or fewer than 3 where the
// board was found; OptionError for a board under 3 x 3 or a bad square.
struct ChessboardCalibration {
  PlanarCalibration calibration;
  int width = 0, height = 0;
  std::vector<std::string> images;   // the photographs used, by file name
  std::vector<size_t> points;        // corners per photograph used
  std::vector<std::string> skipped;  // where the board was not found
};
ChessboardCalibration CalibrateChessboardFolder(const std::filesystem::path& dir, int cols, int rows, double square_mm);

}  // namespace envrecon
