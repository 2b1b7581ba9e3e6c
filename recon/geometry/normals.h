// Local normals (the paper's eq. 3-4): the smallest-variance direction of the
// points in a size-adaptive box around each point, with the eigenvalues of
// the space variance matrix kept as a planarity measure.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <numbers>
#include <vector>

#include "recon/data/cloud.h"

namespace envrecon {

struct NormalOptions {
  // Organised clouds: a (2 * half_window + 1)^2 lattice of grid cells, strided
  // so its rows and columns are equally spaced in angle; the box therefore
  // grows with range (size-adaptive), and near the sensor the lattice spreads
  // out so the box is never smaller than min_half_extent_m (noise would
  // dominate a smaller one).
  int half_window = 2;
  double min_half_extent_m = 0.06;
  // Neighbours farther than gate_factor * half_window * (range * angular step)
  // (and at least min_gate_m) are left out: they lie across a depth edge.
  double gate_factor = 4.0;
  double min_gate_m = 0.03;
  int min_neighbours = 8;          // fewer: no normal
  // The neighbours must spread in two directions (the paper: sigma3 << sigma2
  // <= sigma1): lambda2 / lambda1 below this is a line (one scan line at
  // grazing incidence), whose smallest-variance direction is meaningless.
  double min_spread_ratio = 0.01;
  // Near a crease the box straddles two planes. Where the first fit is not
  // flat (lambda3 / lambda2 above refine_flatness), neighbours farther than
  // max(refine_min_gate_m, refine_sigmas * sqrt(lambda3)) from it (the other
  // plane) are dropped and the fit repeated, up to refine_iterations times.
  double refine_flatness = 0.02;
  double refine_min_gate_m = 0.008;
  double refine_sigmas = 1.5;
  int refine_iterations = 2;
  // Organised clouds: where the centred box does not fit a plane within
  // shift_rms_m (sqrt(lambda3) above it, about the range noise), boxes with
  // the point on their edge and thin boxes two cells wide are tried too, and
  // the flattest kept: near a crease, or on a surface narrower than the box
  // (a door jamb a few beams wide), one of them lies on the point's own
  // plane. 0: off.
  double shift_rms_m = 0.006;
  // ... and where none does and the centred box was cut short (the grid's
  // border, missing returns, a depth edge), the same boxes at half the
  // strides: a sliver of a surface a few pixels wide at a depth image's
  // border has no box of the full size on it.
  bool half_boxes = true;
  // Where the centred box would reach past the grid's border (the first and
  // last rows of a sweep; near a tilting scanner's axis, where the rows
  // converge and one lattice step spans a hundred rows or more), the box is
  // moved inside the grid, the point off its centre, and kept if it fits a
  // plane within the noise; else the centred box, cut short, and the boxes
  // above decide. A cut box has as few as a third of its cells: on the
  // reference corridor's side walls at normal incidence, a quarter of the
  // normals within 3 deg of the tilt axis were 8 deg or more off their wall.
  bool inside_boxes = true;
  // The range noise (1 sigma along the rays, m) of an organised cloud:
  // negative, estimated from the cloud (EstimateRangeNoise); 0, not known.
  // Where noise_sigmas times it exceeds shift_rms_m (a scanner noisier than
  // the crease tests above were made for: an LMS200 in cm mode, 1 cm of
  // noise on 1 cm steps), the noise takes over from those tests: a box as
  // flat as noise_sigmas sigma |n . u| (n its normal, u the ray) straddles
  // no crease, so it is neither refitted without its far side nor replaced
  // by the flattest of the shifted boxes (both only fit the noise: at
  // normal incidence under 1 cm of noise they turned a third of the normals
  // 8 deg or more off their plane), and the flatness is that of the box
  // beyond its noise, (lambda3 - sigma^2 (n . u)^2) / lambda2 (else the
  // noise alone makes a plane's boxes too thick for the growth).
  double range_noise_m = -1;
  double noise_sigmas = 1.0;
  // Organised grids sampled more densely along their rows than the normal
  // box needs (the tilt rows of a stepper sweep: 0.09 deg against 0.5 deg
  // beams, and near the sensor a box widened to min_half_extent_m) are
  // fitted on a sub-lattice: every n-th row, n the rows one lattice step of
  // the point's own box spans (5 to 8 on that sweep), at most row_subsample;
  // a point between takes the normal of the nearest fitted row above or
  // below in its column (within copy_max_m), else its own fit. 1 fits every point.
  int row_subsample = 8;
  double copy_max_m = 0.05;
  // Where positive, on those rows only every 4th column is fitted; a point
  // of the columns between whose two neighbours in the row (2 columns off,
  // then 1) fitted whole boxes within shift_rms_m, their normals within this
  // angle of each other, and that lies on both planes, takes their mean
  // normal (no box of its own); else it is fitted. 0 (the default): every
  // column fitted. A speed setting, off by default: at 4 deg, normals +
  // grouping of a generated mm-mode sweep took 4.6 ms less (80.3 -> 75.7
  // ms, one core; in cm mode it fills nothing) and the 25 comparison scans
  // scored alike but for one plane (263 against 264 of 282 correct, 47
  // against 48 noise planes): round seed 5 in cm mode misses one that the
  // search among the discarded points finds only under some of its seeds
  // (with every column fitted, seeds 2 and 3 miss it too). Since the
  // eigen-solutions got cheaper (session 28) it measured no gain at all
  // (docs/benchmarks.md).
  double column_copy_max_rad = 0;
  int knn = 16;                    // unorganised clouds: nearest neighbours (k-d tree)
  double knn_max_radius_m = 0.15;  // ... within this radius
  // A surface seen at more than this incidence (angle between its normal and
  // the ray) gives no normal: such returns are smeared along their rays
  // (a depth camera's noise there reaches decimetres; drivers commonly drop
  // them as veil points). 90: all kept.
  double max_incidence_rad = 90.0 * std::numbers::pi / 180.0;
  // Keep each point's three eigenvalues (Normals::eigenvalues), 12 bytes a
  // point that the pipeline itself never reads (it uses the flatness):
  // off, that vector stays empty.
  bool eigenvalues = false;
  void Check() const;              // throws OptionError
};

struct Normals {
  std::vector<Eigen::Vector3f> normal;       // unit, turned toward the point's viewpoint
  // lambda3 <= lambda2 <= lambda1 (smallest first); empty unless
  // NormalOptions::eigenvalues.
  std::vector<Eigen::Vector3f> eigenvalues;
  // Flatness lambda3 / lambda2: the paper's sigma3 << sigma2 (0 on a plane;
  // unlike lambda3 / (l1 + l2 + l3) it does not hide a neighbourhood that is
  // thin in one direction).
  std::vector<float> flatness;
  std::vector<uint8_t> valid;                // 0 where too few neighbours
  // The range noise the boxes were judged by (organised clouds: given or
  // estimated, NormalOptions::range_noise_m; 0 unknown), and whether it took
  // over from the crease tests (it exceeded shift_rms_m / noise_sigmas).
  double range_noise_m = 0;
  bool noise_judged = false;
};

// The range noise of an organised cloud (1 sigma along the rays, m), from
// the cloud itself: over some 1024 points sampled evenly, each one's plain
// centred box (no refit, no shifted boxes) facing the sensor within 60 deg,
// the median of lambda3 N / (N - 3) / (n . u)^2 (the variance across the
// box's plane, unbiased for its three parameters, back along the ray), over
// 0.97 (a chi-square's median against its mean at some 20 degrees of
// freedom). The median leaves the boxes across creases and edges out. 0
// where fewer than 100 boxes qualify or the cloud is not organised.
double EstimateRangeNoise(const Cloud& cloud, const NormalOptions& options);

Normals ComputeNormals(const Cloud& cloud, const NormalOptions& options, int threads = 1);

// The eigen-decomposition each normal box takes of its points' covariance
// (symmetric, positive semi-definite): the eigenvalues ascending (clamped
// at 0) and the unit eigenvector of the smallest, up to sign. The smallest
// by Newton's method on the characteristic polynomial from 0 (mostly three to five
// steps on a plane's box, to some 1e-10 of the trace there), the closed
// form where that does not settle, Eigen's solver where the two smallest
// nearly coincide.
struct CovarianceEigen {
  Eigen::Vector3d values = Eigen::Vector3d::Zero();
  Eigen::Vector3d vector = Eigen::Vector3d::UnitZ();
};
CovarianceEigen SolveCovariance(const Eigen::Matrix3d& cov);

}  // namespace envrecon
