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
  std::vector<std::string> names;
  for (size_t v = 0; v < tv.images.size(); ++v) names.push_back("simulated target photograph " + std::to_string(v + 1));
  ChessboardCalibration cc;
  try {
    cc = CalibrateChessboardImages(tv.images, names, to.cols, to.rows, to.square_m * 1000.0);
  } catch (const InputError& e) {
    throw InputError(std::string("camera calibration: ") + e.what());
  }
  const PlanarCalibration& r = cc.calibration;
  const PinholeCamera& c = r.camera;
  const PinholeCamera& t = co.camera;
  SimulatedCameraCalibration out;
  out.report = {{"method", std::string("planar (Zhang, OpenCV calibrateCamera) on rendered chessboard photographs") +
                                (cc.refinement.kept ? ", the corners refined on fronto-parallel views (Datta, Kim and Kanade 2009)" : "")},
                {"views", tv.images.size()}, {"views_used", cc.images.size()}, {"reprojection_rms_px", r.rms_px},
                {"unrefined_reprojection_rms_px", cc.refinement.initial_rms_px}, {"refinement_rounds", cc.refinement.rounds},
                {"views_refined", cc.refinement.views_refined}, {"refinement_kept", cc.refinement.kept},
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
