#include "sim/calibration.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "recon/base/error.h"
#include "recon/calib/planar_calib.h"
#include "sim/target.h"

namespace envrecon::sim {

SimulatedCameraCalibration CalibrateSimulatedCamera(const CameraOptions& co, uint64_t seed) {
  const auto t0 = std::chrono::steady_clock::now();
  TargetOptions to;
  to.views = co.calibration_views;
  const TargetViews tv = RenderTarget(to, co.camera, co.noise, co.supersample, seed ^ 0xCA11B8A7Eull);
  std::vector<std::vector<ControlPoint>> views;
  for (const Image8& img : tv.images) {
    const auto corners = FindChessboard(img, to.cols, to.rows);
    if (!corners) continue;
    std::vector<ControlPoint> pts;
    for (size_t k = 0; k < corners->size(); ++k) pts.push_back({tv.corners_in_target[k] * 1000.0, (*corners)[k]});
    views.push_back(std::move(pts));
  }
  if (views.size() < 3)
    throw InputError("camera calibration: the chessboard was found in " + std::to_string(views.size()) + " of " +
                     std::to_string(tv.images.size()) + " simulated photographs");
  const PlanarCalibration r = CalibratePlanar(views, co.camera.width, co.camera.height);
  const PinholeCamera& c = r.camera;
  const PinholeCamera& t = co.camera;
  SimulatedCameraCalibration out;
  out.report = {{"method", "planar (Zhang, OpenCV calibrateCamera) on rendered chessboard photographs"},
                {"views", tv.images.size()}, {"views_used", views.size()}, {"reprojection_rms_px", r.rms_px},
                {"fx_relative_error", c.fx / t.fx - 1}, {"fy_relative_error", c.fy / t.fy - 1},
                {"cx_error_px", c.cx - t.cx}, {"cy_error_px", c.cy - t.cy}, {"k1_error", c.k1 - t.k1}, {"k2_error", c.k2 - t.k2},
                {"calibrated", {{"fx", c.fx}, {"fy", c.fy}, {"cx", c.cx}, {"cy", c.cy}, {"k1", c.k1}, {"k2", c.k2}}},
                {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()}};
  out.camera = c;
  out.camera.width = t.width, out.camera.height = t.height;
  return out;
}

SimulatedRangeCalibration CalibrateAndScoreSimulatedRange(const LaserOptions& laser, uint64_t seed) {
  const auto t0 = std::chrono::steady_clock::now();
  const RangeCalibration rc = CalibrateSimulatedRange(laser, seed);
  const double phase = SystematicPhase(seed);
  // Against the device's true systematic error, over the ranges the views covered.
  double max_err = 0, ss = 0, max_bias = 0;
  int n = 0;
  const RangeCorrection& c = rc.correction;
  for (double r = rc.covered_min_m; r <= rc.covered_max_m; r += 0.01) {
    const double e = c.Bias(r) - SystematicError(laser, r, phase);
    max_err = std::max(max_err, std::abs(e)), ss += e * e, ++n;
    max_bias = std::max(max_bias, std::abs(SystematicError(laser, r, phase)));
  }
  SimulatedRangeCalibration out;
  out.correction = c;
  out.report = {{"method", "flat wall at known distances, piecewise-linear bias (recon/calib/range_calib.h)"},
                {"distances_m", RangeTargetDistances(laser.range_calibration_distances, laser.range_calibration_max_m)},
                {"lines_per_distance", RangeTargetOptions{}.lines},
                {"samples", rc.samples}, {"rejected", rc.rejected}, {"residual_rms_m", rc.rms_m},
                {"knots", c.range_m.size()}, {"covered_range_m", {rc.covered_min_m, rc.covered_max_m}},
                {"true_bias_max_abs_m", max_bias},
                {"bias_error_max_abs_m", max_err}, {"bias_error_rms_m", std::sqrt(ss / std::max(n, 1))},
                {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()}};
  return out;
}

}  // namespace envrecon::sim
