// `envrecon calibrate`: control points to a camera model in OpenCV's
// FileStorage YAML (the only translation unit that sees OpenCV here).
#include <opencv2/core.hpp>

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <chrono>
#include <filesystem>

#include "app/commands.h"
#include "recon/error.h"
#include "recon/json_io.h"
#include "recon/image_io.h"
#include "recon/planar_calib.h"
#include "recon/range_calib.h"
#include "recon/range_word.h"
#include "recon/tsai.h"
#include "app/config.h"
#include "sim/simulate.h"
#include "sim/target.h"

namespace envrecon::app {
namespace {

namespace fs = std::filesystem;

cv::Mat ToMat(const Eigen::MatrixXd& m) {
  cv::Mat out(static_cast<int>(m.rows()), static_cast<int>(m.cols()), CV_64F);
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) out.at<double>(r, c) = m(r, c);
  return out;
}

}  // namespace

Eigen::Vector2d FitOpenCvRadial(const TsaiCamera& cam, int width, int height, double* max_error_px) {
  // Tsai maps distorted to undistorted sensor radii (mm): ru = rd (1 + kappa1 rd^2);
  // OpenCV undistorted to distorted normalised radii: pd = pu (1 + k1 pu^2 + k2 pu^4),
  // p = r / f. Least squares of (k1, k2) over the radii the image holds.
  const double dpx = cam.sensor.dpx() / cam.sx, dpy = cam.sensor.dpy();
  const double rx = std::max(cam.cx, width - cam.cx) * dpx, ry = std::max(cam.cy, height - cam.cy) * dpy;
  const double rd_max = std::hypot(rx, ry);
  Eigen::MatrixXd a(200, 2);
  Eigen::VectorXd b(200), pu_all(200), rd_all(200);
  for (int k = 0; k < 200; ++k) {
    const double rd = rd_max * (k + 1) / 200.0, ru = rd * (1 + cam.kappa1 * rd * rd), pu = ru / cam.f;
    a.row(k) << pu * pu, pu * pu * pu * pu;
    b(k) = rd / ru - 1;
    pu_all(k) = pu, rd_all(k) = rd;
  }
  const Eigen::Vector2d k12 = a.colPivHouseholderQr().solve(b);
  double worst = 0;
  for (int k = 0; k < 200; ++k) {
    const double pu = pu_all(k), pd = pu * (1 + k12(0) * pu * pu + k12(1) * pu * pu * pu * pu);
    worst = std::max(worst, std::abs(pd * cam.f - rd_all(k)) / std::min(dpx, dpy));
  }
  if (max_error_px) *max_error_px = worst;
  return k12;
}

namespace {

// The true camera beside rendered target photographs (`envrecon target`).
struct TrueCamera {
  PinholeCamera camera;
  bool present = false;
};

TrueCamera ReadTrueCamera(const fs::path& file) {
  TrueCamera t;
  if (!fs::exists(file)) return t;
  cv::FileStorage f;
  try {
    f.open(file.string(), cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw InputError(file.string() + ": not an OpenCV FileStorage file (" + e.what() + ")");
  }
  cv::Mat k, d;
  int w = 0, h = 0;
  f["camera_matrix"] >> k;
  f["distortion_coefficients"] >> d;
  f["image_width"] >> w;
  f["image_height"] >> h;
  if (k.rows != 3 || k.cols != 3 || d.total() < 2 || w <= 0 || h <= 0)
    throw InputError(file.string() + ": needs camera_matrix (3 x 3), distortion_coefficients, image_width, image_height");
  k.convertTo(k, CV_64F);
  d.convertTo(d, CV_64F);
  t.camera = {k.at<double>(0, 0), k.at<double>(1, 1), k.at<double>(0, 2), k.at<double>(1, 2), d.at<double>(0), d.at<double>(1), w, h};
  t.present = true;
  return t;
}

// Calibrates views (control points in mm) named by `names` and writes the
// camera; with a true camera, also its errors against it.
int WritePlanar(const std::vector<std::vector<ControlPoint>>& views, const std::vector<std::string>& names,
                const char* name_key, int width, int height, const CalibrateArgs& args, const TrueCamera& truth) {
  const PlanarCalibration r = CalibratePlanar(views, width, height);
  const PinholeCamera& c = r.camera;
  Eigen::Matrix3d k;
  k << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1;
  cv::FileStorage fs(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  fs << "calibration_method" << "planar (Zhang, OpenCV calibrateCamera)";
  fs << "image_width" << width << "image_height" << height;
  fs << "camera_matrix" << ToMat(k);
  fs << "distortion_coefficients" << ToMat((Eigen::Matrix<double, 1, 5>() << c.k1, c.k2, 0, 0, 0).finished());
  fs << "reprojection_rms_px" << r.rms_px;
  fs << "views" << "[";
  for (size_t v = 0; v < views.size(); ++v) {
    const Eigen::AngleAxisd aa(r.camera_from_target[v].linear());
    fs << "{" << name_key << names[v] << "points" << static_cast<int>(views[v].size());
    fs << "rvec" << ToMat(aa.angle() * aa.axis()) << "tvec" << ToMat(r.camera_from_target[v].translation());
    fs << "reprojection_rms_px" << r.view_rms_px[v] << "}";
  }
  fs << "]";
  if (truth.present) {
    const PinholeCamera& t = truth.camera;
    fs << "errors_vs_true_camera" << "{";
    fs << "fx_relative" << c.fx / t.fx - 1 << "fy_relative" << c.fy / t.fy - 1;
    fs << "cx_px" << c.cx - t.cx << "cy_px" << c.cy - t.cy << "k1" << c.k1 - t.k1 << "k2" << c.k2 - t.k2;
    fs << "}";
  }
  WriteFileAtomic(args.out, fs.releaseAndGetString());
  if (!args.quiet) {
    std::printf("wrote %s: %zu views, fx %.2f fy %.2f px, centre (%.2f, %.2f) px, k1 %.4f k2 %.4f, reprojection RMS %.4f px\n",
                args.out.string().c_str(), views.size(), c.fx, c.fy, c.cx, c.cy, c.k1, c.k2, r.rms_px);
    if (truth.present)
      std::printf("against the true camera: fx %+.3f%%, fy %+.3f%%, centre (%+.3f, %+.3f) px, k1 %+.4f, k2 %+.4f\n",
                  100 * (c.fx / truth.camera.fx - 1), 100 * (c.fy / truth.camera.fy - 1), c.cx - truth.camera.cx,
                  c.cy - truth.camera.cy, c.k1 - truth.camera.k1, c.k2 - truth.camera.k2);
  }
  return 0;
}

int RunPlanar(const CalibrateArgs& args) {
  std::vector<std::vector<ControlPoint>> views;
  for (const auto& file : args.points) views.push_back(ParseControlPoints(ReadWholeFile(file), file));
  return WritePlanar(views, args.points, "points_file", args.width, args.height, args, TrueCamera{});
}

// Photographs of a chessboard (PNG, JPEG, TIFF) in a folder: corners found,
// then the planar calibration; a true_camera.yaml beside them is scored.
int RunImages(const CalibrateArgs& args) {
  if (args.board_cols < 3 || args.board_rows < 3) throw OptionError("calibrate: --board needs at least 3x3 inner corners");
  if (!(args.square_mm > 0) || !std::isfinite(args.square_mm)) throw OptionError("calibrate: --square-mm must be positive");
  const fs::path dir = args.images;
  if (!fs::is_directory(dir)) throw InputError(dir.string() + ": not a directory of photographs");
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    std::string ext = e.path().extension().string();
    for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (e.is_regular_file() && (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".tif" || ext == ".tiff"))
      files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) throw InputError(dir.string() + ": no photographs (.png, .jpg, .tif) in it");
  std::vector<std::vector<ControlPoint>> views;
  std::vector<std::string> names;
  int width = 0, height = 0;
  for (const fs::path& f : files) {
    const Image8 img = ReadImage8(f);
    if (width == 0) width = img.width, height = img.height;
    if (img.width != width || img.height != height)
      throw InputError(f.string() + ": " + std::to_string(img.width) + " x " + std::to_string(img.height) +
                       " pixels, the first photograph has " + std::to_string(width) + " x " + std::to_string(height));
    const auto corners = FindChessboard(img, args.board_cols, args.board_rows);
    if (!corners) {
      std::fprintf(stderr, "calibrate: %s: no %dx%d chessboard found, view left out\n", f.string().c_str(), args.board_cols,
                   args.board_rows);
      continue;
    }
    std::vector<ControlPoint> pts;
    for (size_t k = 0; k < corners->size(); ++k)
      pts.push_back({Eigen::Vector3d(static_cast<double>(k % static_cast<size_t>(args.board_cols)) * args.square_mm,
                                     static_cast<double>(k / static_cast<size_t>(args.board_cols)) * args.square_mm, 0.0),
                     (*corners)[k]});
    views.push_back(std::move(pts));
    names.push_back(f.filename().string());
  }
  if (views.size() < 3)
    throw InputError(dir.string() + ": the chessboard was found in " + std::to_string(views.size()) + " of " +
                     std::to_string(files.size()) + " photographs; the calibration needs at least 3");
  return WritePlanar(views, names, "image", width, height, args, ReadTrueCamera(dir / "true_camera.yaml"));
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
  nlohmann::ordered_json vs = nlohmann::ordered_json::array();
  for (size_t v = 0; v < views.size(); ++v)
    vs.push_back({{"file", files[v]}, {"distance_m", views[v].distance_m}, {"returns", views[v].range_m.size()},
                  {"wall_normal_deg", rc.view_yaw_rad[v] * 180 / 3.14159265358979323846}, {"mean_bias_m", rc.view_bias_m[v]}});
  const nlohmann::ordered_json out = {
      {"envrecon_range_calibration", 1},
      {"range_correction", {{"range_m", rc.correction.range_m}, {"bias_m", rc.correction.bias_m}}},
      {"fit", {{"samples", rc.samples}, {"rejected", rc.rejected}, {"residual_rms_m", rc.rms_m},
               {"knots_without_returns", std::count(rc.knot_samples.begin(), rc.knot_samples.end(), 0)},
               {"covered_range_m", {rc.covered_min_m, rc.covered_max_m}}, {"views", vs}}}};
  WriteFileAtomic(args.out, out.dump(2) + "\n");  // JSON is YAML: a rig file's scanner.range_correction names it
  if (!args.quiet) {
    double worst = 0;
    for (double b : rc.correction.bias_m) worst = std::max(worst, std::abs(b));
    std::printf("wrote %s: range bias at %zu knots over %.2f to %.2f m (largest %.1f mm), residual %.2f mm RMS over %zu returns of %zu views\n",
                args.out.string().c_str(), rc.correction.range_m.size(), rc.covered_min_m, rc.covered_max_m, worst * 1000,
                rc.rms_m * 1000, rc.samples, views.size());
    const auto empty = std::count(rc.knot_samples.begin(), rc.knot_samples.end(), 0);
    if (empty > 0)
      std::printf("note: %ld knots have no return near them (bridged by the smoothness term): use distances at most 15%% apart\n",
                  static_cast<long>(empty));
  }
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
  TsaiSensor sensor{args.sensor[0], args.sensor[1], args.sensor[2], args.sensor[3]};
  if (!(sensor.ncx > 0 && sensor.nfx > 0 && sensor.dx > 0 && sensor.dy > 0))
    throw OptionError("calibrate: --sensor NCX,NFX,DX,DY must be positive");
  const Eigen::Vector2d center = args.center_set ? Eigen::Vector2d(args.center[0], args.center[1])
                                                 : Eigen::Vector2d(0.5 * args.width, 0.5 * args.height);
  const bool willson = args.method == "willson";
  const TsaiResult r = willson ? CalibrateTsaiWillson(pts, sensor, center) : CalibrateTsai(pts, sensor, center);
  if (!r.converged) throw InputError(file + ": the calibration did not converge: " + r.message);
  const TsaiCamera& c = r.camera;
  double fit_px = 0;
  const Eigen::Vector2d k12 = FitOpenCvRadial(c, args.width, args.height, &fit_px);
  Eigen::Matrix3d k;
  k << c.f * c.sx / sensor.dpx(), 0, c.cx, 0, c.f / sensor.dpy(), c.cy, 0, 0, 1;
  const Eigen::AngleAxisd aa(c.R);
  const Eigen::Vector3d rvec = aa.angle() * aa.axis();
  const Eigen::Vector3d euler = c.EulerRad() * (180.0 / 3.14159265358979323846);
  cv::FileStorage fs(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  fs << "calibration_method"
     << std::string(r.coplanar ? "tsai coplanar" : "tsai non-coplanar") + (willson ? ", staged as Willson's reference code" : "");
  fs << "image_width" << args.width << "image_height" << args.height;
  fs << "camera_matrix" << ToMat(k);
  // OpenCV's k1, k2 fitted to Tsai's kappa1 (a different radial model) over the image.
  fs << "distortion_coefficients" << ToMat((Eigen::Matrix<double, 1, 5>() << k12(0), k12(1), 0, 0, 0).finished());
  fs << "distortion_fit_max_error_px" << fit_px;
  fs << "reprojection_error_px" << r.errors.distorted_px.mean;
  fs << "reprojection_rms_px" << std::sqrt(r.errors.distorted_px.sse / static_cast<double>(pts.size()));
  fs << "views" << "[" << "{";
  fs << "points_file" << file << "points" << static_cast<int>(pts.size());
  fs << "rvec" << ToMat(rvec) << "tvec" << ToMat(c.T);
  fs << "reprojection_error_px" << r.errors.distorted_px.mean << "reprojection_max_px" << r.errors.distorted_px.max;
  fs << "}" << "]";
  fs << "tsai" << "{";
  fs << "f_mm" << c.f << "kappa1_per_mm2" << c.kappa1 << "sx" << c.sx << "cx_px" << c.cx << "cy_px" << c.cy;
  fs << "ncx" << sensor.ncx << "nfx" << sensor.nfx << "dx_mm" << sensor.dx << "dy_mm" << sensor.dy;
  fs << "R" << ToMat(c.R) << "T_mm" << ToMat(c.T) << "euler_rx_ry_rz_deg" << ToMat(euler);
  fs << "calibration_matrix_eq9" << ToMat(c.Matrix());
  fs << "undistorted_error_mean_px" << r.errors.undistorted_px.mean;
  fs << "object_space_error_mean_mm" << r.errors.object_mm.mean;
  fs << (willson ? "lmdif_evaluations" : "iterations") << r.iterations;
  fs << "}";
  WriteFileAtomic(args.out, fs.releaseAndGetString());
  if (!args.quiet)
    std::printf("wrote %s: %s, f %.4f mm (fx %.2f px), centre (%.2f, %.2f) px, kappa1 %.4e /mm^2, reprojection %.4f px mean\n",
                args.out.string().c_str(), r.coplanar ? "coplanar" : "non-coplanar", c.f, k(0, 0), c.cx, c.cy, c.kappa1,
                r.errors.distorted_px.mean);
  return 0;
}

int RunTarget(const TargetArgs& args) {
  const Options o = BuildOptions(args.common, kSimulation);
  o.sim.camera.Check();
  sim::TargetOptions to;
  to.views = args.views, to.cols = args.cols, to.rows = args.rows, to.square_m = args.square_mm / 1000.0;
  to.Check();
  const PinholeCamera& cam = o.sim.camera.camera;
  const sim::TargetViews tv = sim::RenderTarget(to, cam, o.sim.camera.noise, o.sim.camera.supersample, args.common.seed);
  const fs::path& dir = args.common.out;
  fs::create_directories(dir);
  for (size_t v = 0; v < tv.images.size(); ++v) {
    char name[32];
    std::snprintf(name, sizeof name, "view_%02zu.png", v);
    WriteImage(dir / name, tv.images[v]);
  }
  Eigen::Matrix3d k;
  k << cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1;
  cv::FileStorage fs(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  fs << "what" << "the true camera of the simulated photographs beside this file (envrecon target)";
  fs << "image_width" << cam.width << "image_height" << cam.height;
  fs << "camera_matrix" << ToMat(k);
  fs << "distortion_coefficients" << ToMat((Eigen::Matrix<double, 1, 5>() << cam.k1, cam.k2, 0, 0, 0).finished());
  fs << "board_inner_corners" << "{" << "cols" << to.cols << "rows" << to.rows << "}" << "square_mm" << args.square_mm;
  fs << "seed" << static_cast<double>(args.common.seed);
  fs << "views" << "[";
  for (size_t v = 0; v < tv.images.size(); ++v) {
    const Eigen::AngleAxisd aa(tv.camera_from_target[v].linear());
    char name[32];
    std::snprintf(name, sizeof name, "view_%02zu.png", v);
    fs << "{" << "image" << name << "rvec" << ToMat(aa.angle() * aa.axis())
       << "tvec_mm" << ToMat(tv.camera_from_target[v].translation() * 1000.0) << "}";
  }
  fs << "]";
  WriteFileAtomic(dir / "true_camera.yaml", fs.releaseAndGetString());
  if (!args.common.quiet)
    std::printf("wrote %s: %zu photographs of a %dx%d chessboard (%.1f mm squares) and true_camera.yaml\n",
                dir.string().c_str(), tv.images.size(), to.cols, to.rows, args.square_mm);
  return 0;
}

PinholeCamera CalibrateSimulatedCamera(const sim::CameraOptions& co, uint64_t seed, nlohmann::json& report) {
  const auto t0 = std::chrono::steady_clock::now();
  sim::TargetOptions to;
  to.views = co.calibration_views;
  const sim::TargetViews tv = sim::RenderTarget(to, co.camera, co.noise, co.supersample, seed ^ 0xCA11B8A7Eull);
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
  report = {{"method", "planar (Zhang, OpenCV calibrateCamera) on rendered chessboard photographs"},
            {"views", tv.images.size()}, {"views_used", views.size()}, {"reprojection_rms_px", r.rms_px},
            {"fx_relative_error", c.fx / t.fx - 1}, {"fy_relative_error", c.fy / t.fy - 1},
            {"cx_error_px", c.cx - t.cx}, {"cy_error_px", c.cy - t.cy}, {"k1_error", c.k1 - t.k1}, {"k2_error", c.k2 - t.k2},
            {"calibrated", {{"fx", c.fx}, {"fy", c.fy}, {"cx", c.cx}, {"cy", c.cy}, {"k1", c.k1}, {"k2", c.k2}}},
            {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()}};
  PinholeCamera out = c;
  out.width = t.width, out.height = t.height;
  return out;
}

RangeCorrection CalibrateSimulatedRange(const sim::LaserOptions& laser, uint64_t seed, nlohmann::json& report) {
  const auto t0 = std::chrono::steady_clock::now();
  const RangeCalibration rc = sim::CalibrateSimulatedRange(laser, seed);
  const double phase = sim::SystematicPhase(seed);
  // Against the device's true systematic error, over the ranges the views covered.
  double max_err = 0, ss = 0, max_bias = 0;
  int n = 0;
  const RangeCorrection& c = rc.correction;
  for (double r = rc.covered_min_m; r <= rc.covered_max_m; r += 0.01) {
    const double e = c.Bias(r) - sim::SystematicError(laser, r, phase);
    max_err = std::max(max_err, std::abs(e)), ss += e * e, ++n;
    max_bias = std::max(max_bias, std::abs(sim::SystematicError(laser, r, phase)));
  }
  report = {{"method", "flat wall at known distances, piecewise-linear bias (recon/range_calib.h)"},
            {"distances_m", sim::RangeTargetDistances(laser.range_calibration_distances, laser.range_calibration_max_m)},
            {"lines_per_distance", sim::RangeTargetOptions{}.lines},
            {"samples", rc.samples}, {"rejected", rc.rejected}, {"residual_rms_m", rc.rms_m},
            {"knots", c.range_m.size()}, {"covered_range_m", {rc.covered_min_m, rc.covered_max_m}},
            {"true_bias_max_abs_m", max_bias},
            {"bias_error_max_abs_m", max_err}, {"bias_error_rms_m", std::sqrt(ss / std::max(n, 1))},
            {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()}};
  return c;
}

}  // namespace envrecon::app
