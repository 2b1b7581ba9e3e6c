// Image mosaics on a plane region (the paper's section III.B.3): the
// 8-parameter homography from 4 correspondences (eq. 10), fine alignment by
// Levenberg-Marquardt on the luminance error over the overlap (eq. 11-13),
// bilinear sampling, and the pyramidal blending weight (eq. 14).
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "recon/data/camera.h"
#include "recon/io/image_io.h"

namespace envrecon {

// A luminance image (row-major, values in [0, 1]; NaN where there is no
// data, e.g. outside a photograph once its lens distortion is removed: the
// alignment leaves such pixels out, and a bilinear sample touching one is NaN).
struct GrayImage {
  int width = 0, height = 0;
  std::vector<float> pixels;
  GrayImage() = default;
  GrayImage(int w, int h, float fill = 0.0f) : width(w), height(h), pixels(static_cast<size_t>(w) * h, fill) {}
  float& at(int x, int y) { return pixels[static_cast<size_t>(y) * width + x]; }
  float at(int x, int y) const { return pixels[static_cast<size_t>(y) * width + x]; }
};

// Bilinear interpolation at (x, y) (pixel centres at integers); false
// outside [0, w-1] x [0, h-1]. The gradient too when asked.
bool SampleBilinear(const GrayImage& img, double x, double y, double& value, Eigen::Vector2d* gradient = nullptr);

// The homography M (m8 = 1) with M a_k ~ b_k for four correspondences, from
// the 8 x 8 system of eq. 10 solved by SVD. (The paper's printed matrix has
// two typos: the rows are [x y 1 0 0 0 -x x' -y x'] and
// [0 0 0 x y 1 -x y' -y y'].) OptionError when three points are collinear.
Eigen::Matrix3d HomographyFrom4(const std::array<Eigen::Vector2d, 4>& a, const std::array<Eigen::Vector2d, 4>& b);

// Maps a point through a homography.
Eigen::Vector2d Apply(const Eigen::Matrix3d& m, const Eigen::Vector2d& p);

struct AlignOptions {
  int max_iterations = 30;
  int levels = 3;                 // coarse-to-fine: image pyramid levels (1: full resolution only)
  double min_overlap = 0.1;       // of B's pixels; less: failure
  double step_tolerance = 0.01;   // stop when the corners move less than this (pixels)
  double lambda0 = 1e-3;          // Levenberg-Marquardt damping, relative to the diagonal
  int threads = 0;                // the sums over the pixels split over this many threads (0: all cores)
  // A pair whose result is this uncertain (corner_sigma_px) is refused as
  // unconstrained (too little texture in the overlap for eq. 11 to hold the
  // homography): converged false, with the reason.
  double max_corner_sigma_px = 0.05;
  // When the two photographs differ only by a turn of the camera about its
  // optical centre (a pan-tilt unit's neighbours, lens distortion removed),
  // their homography is K R K^-1 (Hartley and Zisserman 2004, sec. 8.4.2;
  // the model of Brown and Lowe's panoramas): given the camera matrix K,
  // the alignment solves for the 3 angles of R instead of the 8 entries of M,
  // on the same luminance error (its 8 x 8 sums projected on the rotation's
  // tangent). Zero (the default): the paper's 8-parameter homography.
  Eigen::Matrix3d rotation_k = Eigen::Matrix3d::Zero();
  // The alignment is run a second time from a start whose corners are moved
  // by this much (0: not); where the two end farther apart than
  // max_start_disagreement_px (at B's inner corners), the minimum is a flat
  // valley's, not the texture's, and the pair is refused.
  double start_check_px = 0;
  double max_start_disagreement_px = 0.1;
  // Both photographs are smoothed by a Gaussian of this sigma (pixels; 0:
  // not) before the alignment. Eq. 11 samples A between its pixels, where
  // bilinear interpolation averages A's sensor noise: the expected error is
  // lowest at half-pixel offsets, and where the texture is faint against the
  // noise that pulls the minimum up to half a pixel off (the noise-induced
  // bias of interpolated matching: Wang, Sutton et al., Strain 45, 2009, on
  // digital image correlation). Smoothing first
  // makes neighbouring noise samples alike, so interpolation no longer
  // lowers it. Pixels within 3 sigma of the image's border or of a NaN
  // pixel (no data) are left out.
  double prefilter_sigma_px = 1.0;
  void Check() const;             // throws OptionError
};

struct AlignResult {
  Eigen::Matrix3d m = Eigen::Matrix3d::Identity();  // B point = M (A point)
  bool converged = false;
  int iterations = 0;
  double rms = 0;                 // luminance RMS over the overlap at the end
  long overlap = 0;               // pixels
  // 1-sigma uncertainty of B's corners placed in A (pixels), from the
  // covariance sigma^2 (J^T J)^-1 at the solution (sigma: the luminance RMS;
  // a lower bound, as the pixels' errors are not independent).
  double corner_sigma_px = 0;
  double start_disagreement_px = 0;  // with AlignOptions::start_check_px: how far the second start's result lies
  std::string message;
};

// Refines `initial` (A to B) by minimising eq. 11, sum over B's pixels x in
// the overlap of [A(M^-1 x) - B(x)]^2, with the Levenberg-Marquardt system
// of eq. 12 whose coefficients are normalised by the overlap's pixel count
// (eq. 13; the paper's b_k lacks the factor e_i: b_k = -sum e_i de_i/dm_k / n).
AlignResult AlignImages(const GrayImage& a, const GrayImage& b, const Eigen::Matrix3d& initial,
                        const AlignOptions& options = {});

// The rotation nearest to M (SVD, determinant +1).
Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m);

// The camera turn R (camera B from camera A) of a homography M = K R K^-1
// between undistorted photographs: the rotation nearest to K^-1 M K scaled
// to determinant 1. OptionError for a singular M.
Eigen::Matrix3d TurnFromHomography(const Eigen::Matrix3d& m, const Eigen::Matrix3d& k);

// A photograph's luminance (the mean of its colour channels, in [0, 1])
// resampled to the ideal pinhole of the same K: lens distortion removed;
// NaN (no data) where the distorted image has no pixel.
GrayImage UndistortedLuminance(const Image8& image, const PinholeCamera& camera);

// Eq. 14: the pyramidal weight of a pixel at (x, y) of a width x height
// source image: 1 at the centre, 0 on the border, linear in between along each axis.
double PyramidWeight(double x, double y, int width, int height);

}  // namespace envrecon
