// Camera calibration by Tsai's method (R. Y. Tsai, "A versatile camera
// calibration technique for high-accuracy 3D machine vision metrology using
// off-the-shelf TV cameras and lenses", IEEE J. Robotics and Automation
// 3(4):323-344, 1987), as in R. Willson's reference implementation (release
// 3.0b3): the two-stage linear start for coplanar and non-coplanar control
// points, then a full Levenberg-Marquardt optimisation (Ceres).
//
// The camera model (Tsai's eq. 1-4, the paper's eq. 5-9):
//   camera point     Xc = R Xw + T, R = Rz(Rz) Ry(Ry) Rx(Rx)
//   undistorted      Xu = f xc / zc, Yu = f yc / zc            (sensor plane, mm)
//   radial           Xu = Xd (1 + kappa1 r^2), r^2 = Xd^2 + Yd^2 (distorted -> undistorted)
//   frame            Xf = sx Xd / dpx + Cx, Yf = Yd / dpy + Cy   (pixels)
// with dpx = dx Ncx / Nfx and dpy = dy from the sensor's data sheet.
#pragma once

#include <Eigen/Core>
#include <string>
#include <string_view>
#include <vector>

namespace envrecon {

struct TsaiSensor {
  double ncx = 576, nfx = 576;   // sensor elements in x, pixels per line sampled by the frame grabber
  double dx = 0.023, dy = 0.023; // element size, mm (the defaults: Photometrics Star I, Willson's data)
  double dpx() const { return dx * ncx / nfx; }
  double dpy() const { return dy; }
};

struct TsaiCamera {
  TsaiSensor sensor;
  double f = 0;                  // effective focal length, mm
  double kappa1 = 0;             // radial distortion, 1/mm^2 (distorted -> undistorted)
  double cx = 0, cy = 0;         // principal point, pixels
  double sx = 1;                 // horizontal scale uncertainty
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // camera from world
  Eigen::Vector3d T = Eigen::Vector3d::Zero();      // mm

  Eigen::Vector3d EulerRad() const;                // (Rx, Ry, Rz) with R = Rz Ry Rx
  static Eigen::Matrix3d FromEuler(const Eigen::Vector3d& rx_ry_rz);
  // The world point's distorted frame coordinates (pixels); false behind the camera.
  bool Project(const Eigen::Vector3d& world, Eigen::Vector2d& frame) const;
  // The calibration matrix of the paper's eq. 9 (pixels): K [R | T] with
  // K = [[f sx / dpx, 0, Cx], [0, f / dpy, Cy], [0, 0, 1]] (distortion apart).
  Eigen::Matrix<double, 3, 4> Matrix() const;
};

struct ControlPoint {
  Eigen::Vector3d world;         // mm
  Eigen::Vector2d frame;         // pixels
};

// One point a line: xw yw zw Xf Yf (Willson's .dat layout); blank lines and
// '#' comments skipped. InputError naming file and line otherwise.
std::vector<ControlPoint> ParseControlPoints(std::string_view text, const std::string& file);

struct ErrorStats {
  double mean = 0, stddev = 0, max = 0, sse = 0;
};

// Willson's error measures: distorted and undistorted image plane (pixels),
// object space (mm: distance of each world point from the ray of its pixel).
struct TsaiErrors {
  ErrorStats distorted_px, undistorted_px, object_mm;
};
TsaiErrors CalibrationErrors(const TsaiCamera& camera, const std::vector<ControlPoint>& points);

struct TsaiResult {
  TsaiCamera camera;
  bool coplanar = false;         // all control points on zw = 0
  bool converged = false;        // the full optimisation's verdict
  int iterations = 0;            // solver iterations (CalibrateTsaiWillson: lmdif evaluations over its stages)
  TsaiErrors errors;
  std::string message;           // why not converged
};

// Calibrates from control points: coplanar when every zw is 0 (then sx is
// fixed at 1), else non-coplanar. The principal point starts at
// `initial_center` (pixels; Willson's Cx, Cy default is the sensor centre).
// OptionError for fewer than 11 points (coplanar) or 11 (non-coplanar), or
// points that determine no camera. `max_iterations` bounds the
// Levenberg-Marquardt refinement (500 reaches the optimum on Willson's data
// with room to spare; the fuzz target uses a few).
TsaiResult CalibrateTsai(const std::vector<ControlPoint>& points, const TsaiSensor& sensor,
                         const Eigen::Vector2d& initial_center, int max_iterations = 500);

// Tsai's method staged as Willson's reference implementation runs it
// (release 3.0b3, cal_main.c: coplanar_calibration_with_full_optimization and
// noncoplanar_calibration_with_full_optimization), each stage a MINPACK
// lmdif (Debian's cminpack) with his tolerances (ftol 1e-5, xtol 1e-7,
// epsfcn 1e-16, factor 100) and his residual, one distance a point:
//   coplanar: f, Tz, kappa1 with R, Tx, Ty from the linear start; f, Tz,
//     kappa1, Cx, Cy with the linear stage redone at every Cx, Cy, the
//     distortion removed late, then early; all but Cx, Cy; everything;
//   non-coplanar: f, Tz, kappa1; all but Cx, Cy; everything.
// Its loose ftol stops the coplanar run early in the flat f-Tz valley (Tz/f
// is what one far view of a plane pins down); this is how his published
// numbers came about, and it reproduces them. CalibrateTsai goes on to the
// optimum (a lower error, f elsewhere in the same valley): use this one to
// compare with results of his code. Same errors as CalibrateTsai.
TsaiResult CalibrateTsaiWillson(const std::vector<ControlPoint>& points, const TsaiSensor& sensor,
                                const Eigen::Vector2d& initial_center);

}  // namespace envrecon
