// Station registration: the scans of each station aligned to those of the
// stations before it, starting from the poses the dataset gives (odometry on
// a robot), by point-to-plane ICP with a robust loss (Chen and Medioni 1992;
// the Cauchy weight as in KISS-ICP's and Open3D's robust kernels).
// The same code serves simulated and real datasets.
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "recon/data/cloud.h"
#include "recon/base/error.h"
#include "recon/geometry/normals.h"

namespace envrecon {

struct RegistrationOptions {
  // auto: register when some station's pose is not ground truth (odometry,
  // manual); on: always; off: never (the dataset's poses are used as given).
  std::string mode = "auto";
  double voxel_m = 0.05;              // the source thinned to one point a voxel, the target to half that
  // Correspondences farther than this are ignored; the gate shrinks from
  // start to end by halving, each stage iterated to convergence, so the
  // start pose may be off by several times the final gate.
  double max_distance_start_m = 0.8;
  double max_distance_end_m = 0.1;
  double max_normal_angle_rad = 0.5236;  // 30 deg between matched normals
  double robust_scale_m = 0.02;       // Cauchy kernel width on the point-to-plane residual
  int max_iterations = 40;            // per stage
  double converged_translation_m = 1e-5, converged_rotation_rad = 1e-6;
  // Honest failure: too few of the source's points matched at the final
  // gate (the stations see too little of the same scene), or the normal
  // equations leave a direction unconstrained (a featureless corridor).
  double min_overlap = 0.2;           // fraction of the source's voxels matched
  int min_correspondences = 100;
  double min_constraint_ratio = 1e-4;  // smallest / largest eigenvalue of the (scaled) normal equations
  // A correction larger than the start pose's own uncertainty can be is a
  // wrong match (a symmetric room lines up one wall step off just as well):
  // refused, the start pose kept.
  double max_correction_m = 1.0;
  double max_correction_rad = 0.7854;  // 45 deg
  void Check() const;                 // throws OptionError
};

// A rigid alignment of a source cloud to a target. Starts as a failure.
struct RegistrationResult {
  bool success = false;
  std::string message = "not run";
  // target_from_source on top of the start pose: the solver's last estimate
  // (to apply only on success; kept on failure to show how far it got).
  Eigen::Isometry3d correction = Eigen::Isometry3d::Identity();
  int iterations = 0;                 // summed over stages
  int stages = 0;
  long long correspondences = 0;      // at the final gate
  double overlap = 0.0;               // matched fraction of the source's voxels
  double rms_m = 0.0;                 // point-to-plane rms of the matched pairs
  double constraint_ratio = 0.0;      // see min_constraint_ratio
  // Covariance of the correction's (rotation vector, translation), rad and
  // m, from sigma^2 (J^T W J)^-1 at the solution (a lower bound: it does not
  // know the systematic errors).
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  double seconds = 0.0;
};

// Aligns `source` (points with unit normals, in the frame the start pose put
// them) to `target` (likewise): the returned correction maps source points
// onto the target. Points with a zero normal are not used.
RegistrationResult RegisterPointToPlane(const std::vector<Eigen::Vector3d>& source_points,
                                        const std::vector<Eigen::Vector3f>& source_normals,
                                        const std::vector<Eigen::Vector3d>& target_points,
                                        const std::vector<Eigen::Vector3f>& target_normals,
                                        const RegistrationOptions& options);

// Every station of an organised cloud (one grid a station) after the first
// aligned to the stations before it, in order. `normals` are the cloud's.
// Returns per station the correction to its start pose (the first: the
// identity, success); a failed station should keep its start pose, and is
// left out of the target of the stations after it.
std::vector<RegistrationResult> RegisterStations(const Cloud& cloud, const Normals& normals,
                                                 const RegistrationOptions& options);

// Whether the options ask to register this dataset.
bool RegistrationWanted(const Dataset& dataset, const RegistrationOptions& options);

}  // namespace envrecon
