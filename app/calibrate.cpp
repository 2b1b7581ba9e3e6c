// envrecon calibrate and envrecon target: the camera (Tsai, planar, from
// photographs of a chessboard) or the scanner's range, and the simulated
// target's photographs.
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "app/commands.h"
#include "recon/base/error.h"
#include "recon/base/json_io.h"
#include "recon/calib/camera_file.h"
#include "recon/calib/planar_calib.h"
#include "recon/calib/range_calib.h"
#include "recon/calib/tsai.h"
#include "recon/data/range_word.h"
#include "sim/target.h"

namespace envrecon::app {
namespace {

void PrintPlanar(const PlanarCalibration& r, size_t views, const CalibrateArgs& args, const std::optional<PinholeCamera>& truth) {
  if (args.quiet) return;
  const PinholeCamera& c = r.camera;
  std::printf("wrote %s: %zu views, fx %.2f fy %.2f px, centre (%.2f, %.2f) px, k1 %.4f k2 %.4f, reprojection RMS %.4f px\n",
              args.out.string().c_str(), views, c.fx, c.fy, c.cx, c.cy, c.k1, c.k2, r.rms_px);
  if (truth)
    std::printf("against the true camera: fx %+.3f%%, fy %+.3f%%, centre (%+.3f, %+.3f) px, k1 %+.4f, k2 %+.4f\n",
                100 * (c.fx / truth->fx - 1), 100 * (c.fy / truth->fy - 1), c.cx - truth->cx, c.cy - truth->cy,
                c.k1 - truth->k1, c.k2 - truth->k2);
}

int RunPlanar(const CalibrateArgs& args) {
  std::vector<std::vector<ControlPoint>> views;
  std::vector<size_t> points;
  for (const auto& file : args.points) {
    views.push_back(ParseControlPoints(ReadWholeFile(file), file));
    points.push_back(views.back().size());
  }
  const PlanarCalibration r = CalibratePlanar(views, args.width, args.height);
  WriteFileAtomic(args.out, PlanarCameraFile(r, args.width, args.height, args.points, points, "points_file"));
  PrintPlanar(r, views.size(), args, std::nullopt);
  return 0;
}

// Photographs of a chessboard in a folder; a true_camera.yaml beside them is scored.
int RunImages(const CalibrateArgs& args) {
  const ChessboardCalibration c = CalibrateChessboardFolder(args.images, args.board_cols, args.board_rows, args.square_mm);
  for (const std::string& f : c.skipped)
    std::fprintf(stderr, "calibrate: %s: no %dx%d chessboard found, view left out\n", (args.images / f).string().c_str(),
                 args.board_cols, args.board_rows);
  const std::optional<PinholeCamera> truth = ReadCameraFile(args.images / "true_camera.yaml");
  WriteFileAtomic(args.out, PlanarCameraFile(c.calibration, c.width, c.height, c.images, c.points, "image", truth));
  PrintPlanar(c.calibration, c.images.size(), args, truth);
  if (!args.quiet) {
    const ChessboardRefinement& f = c.refinement;
    if (f.kept)
      std::printf("corners refined on fronto-parallel views of the board (Datta, Kim and Kanade 2009): %zu of %zu views, reprojection RMS %.4f -> %.4f px\n",
                  f.views_refined, c.images.size(), f.initial_rms_px, c.calibration.rms_px);
    else
      std::printf("corners as found in the photographs: the fronto-parallel refinement (%zu of %zu views) did not fit them better\n", f.views_refined,
                  c.images.size());
  }
  return 0;
}

// --range-target DISTANCE=CSV ...: the scanner's range bias fitted against a
// flat wall at known distances; the correction written for the rig file.
int RunRangeTarget(const CalibrateArgs& args) {
  std::vector<RangeTargetView> views;
  std::vector<std::string> files;
  for (const std::string& item : args.range_target) {
    const size_t eq = item.find('=');
    char* e = nullptr;
    const std::string d = item.substr(0, eq == std::string::npos ? 0 : eq);
    const double distance = std::strtod(d.c_str(), &e);
    if (eq == std::string::npos || d.empty() || e != d.c_str() + d.size() || !(distance > 0) || !std::isfinite(distance))
      throw OptionError("calibrate --range-target: expected DISTANCE_M=FILE.csv (a wall at that distance, as `envrecon decode` prints its scans), got '" + item + "'");
    files.push_back(item.substr(eq + 1));
    views.push_back(ParseDecodedScanCsv(ReadWholeFile(files.back()), files.back(), distance));
  }
  RangeCalibOptions o;
  o.max_valid_range_m = (kFirstErrorCode - 1) * MetresPerCount(args.range_units_cm ? RangeUnits::kCentimetre : RangeUnits::kMillimetre);
  const RangeCalibration rc = FitRangeCorrection(views, o);
  WriteFileAtomic(args.out, RangeCalibrationFile(rc, views, files));
  if (args.quiet) return 0;
  double worst = 0;
  for (double b : rc.correction.bias_m) worst = std::max(worst, std::abs(b));
  std::printf("wrote %s: range bias at %zu knots over %.2f to %.2f m (largest %.1f mm), residual %.2f mm RMS over %zu returns of %zu views\n",
              args.out.string().c_str(), rc.correction.range_m.size(), rc.covered_min_m, rc.covered_max_m, worst * 1000,
              rc.rms_m * 1000, rc.samples, views.size());
  const auto empty = std::count(rc.knot_samples.begin(), rc.knot_samples.end(), 0);
  if (empty > 0)
    std::printf("note: %ld knots have no return near them (bridged by the smoothness term): use distances at most 15%% apart\n",
                static_cast<long>(empty));
  return 0;
}

}  // namespace

int RunCalibrate(const CalibrateArgs& args) {
  if (!args.range_target.empty()) {
    if (!args.points.empty() || !args.images.empty())
      throw OptionError("calibrate: --range-target calibrates the scanner; give no control points or --images with it");
    return RunRangeTarget(args);
  }
  if (!args.images.empty()) {
    if (!args.points.empty()) throw OptionError("calibrate: give control-point files or --images DIR, not both");
    return RunImages(args);
  }
  if (args.points.empty()) throw OptionError("calibrate: give control-point files, or --images DIR of target photographs");
  if (args.width <= 0 || args.height <= 0) throw OptionError("calibrate: --image-size must be positive, as WxH");
  if (args.method == "planar") return RunPlanar(args);
  if (args.points.size() != 1)
    throw OptionError("calibrate --method " + args.method + " takes one control-point file (one view; several views: --method planar); got " +
                      std::to_string(args.points.size()));
  const std::string& file = args.points[0];
  const std::vector<ControlPoint> pts = ParseControlPoints(ReadWholeFile(file), file);
  const TsaiSensor sensor{args.sensor[0], args.sensor[1], args.sensor[2], args.sensor[3]};
  if (!(sensor.ncx > 0 && sensor.nfx > 0 && sensor.dx > 0 && sensor.dy > 0))
    throw OptionError("calibrate: --sensor NCX,NFX,DX,DY must be positive");
  const Eigen::Vector2d center = args.center_set ? Eigen::Vector2d(args.center[0], args.center[1])
                                                 : Eigen::Vector2d(0.5 * args.width, 0.5 * args.height);
  const bool willson = args.method == "willson";
  const TsaiResult r = willson ? CalibrateTsaiWillson(pts, sensor, center) : CalibrateTsai(pts, sensor, center);
  if (!r.converged) throw InputError(file + ": the calibration did not converge: " + r.message);
  WriteFileAtomic(args.out, TsaiCameraFile(r, args.width, args.height, file, pts.size(), willson));
  const TsaiCamera& c = r.camera;
  if (!args.quiet)
    std::printf("wrote %s: %s, f %.4f mm (fx %.2f px), centre (%.2f, %.2f) px, kappa1 %.4e /mm^2, reprojection %.4f px mean\n",
                args.out.string().c_str(), r.coplanar ? "coplanar" : "non-coplanar", c.f, c.f * c.sx / sensor.dpx(), c.cx, c.cy,
                c.kappa1, r.errors.distorted_px.mean);
  return 0;
}

int RunTarget(const TargetArgs& args) {
  const Options o = BuildOptions(args.common, kSimulation);
  CheckOptions(o, kSimulation);
  sim::TargetOptions to;
  to.views = args.views, to.cols = args.cols, to.rows = args.rows, to.square_m = args.square_mm / 1000.0;
  const sim::TargetViews tv = sim::WriteTargetPhotographs(to, o.sim.camera, args.common.seed, args.common.out);
  if (!args.common.quiet)
    std::printf("wrote %s: %zu photographs of a %dx%d chessboard (%.1f mm squares) and true_camera.yaml\n",
                args.common.out.string().c_str(), tv.images.size(), to.cols, to.rows, args.square_mm);
  return 0;
}

}  // namespace envrecon::app
