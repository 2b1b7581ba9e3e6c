// `envrecon calibrate`: control points to a camera model in OpenCV's
// FileStorage YAML (the only translation unit that sees OpenCV here).
#include <opencv2/core.hpp>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>

#include "app/commands.h"
#include "recon/error.h"
#include "recon/json_io.h"
#include "recon/planar_calib.h"
#include "recon/tsai.h"

namespace envrecon::app {
namespace {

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

int RunPlanar(const CalibrateArgs& args) {
  std::vector<std::vector<ControlPoint>> views;
  for (const auto& file : args.points) views.push_back(ParseControlPoints(ReadWholeFile(file), file));
  const PlanarCalibration r = CalibratePlanar(views, args.width, args.height);
  const PinholeCamera& c = r.camera;
  Eigen::Matrix3d k;
  k << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1;
  cv::FileStorage fs(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  fs << "calibration_method" << "planar (Zhang, OpenCV calibrateCamera)";
  fs << "image_width" << args.width << "image_height" << args.height;
  fs << "camera_matrix" << ToMat(k);
  fs << "distortion_coefficients" << ToMat((Eigen::Matrix<double, 1, 5>() << c.k1, c.k2, 0, 0, 0).finished());
  fs << "reprojection_rms_px" << r.rms_px;
  fs << "views" << "[";
  for (size_t v = 0; v < views.size(); ++v) {
    const Eigen::AngleAxisd aa(r.camera_from_target[v].linear());
    fs << "{" << "points_file" << args.points[v] << "points" << static_cast<int>(views[v].size());
    fs << "rvec" << ToMat(aa.angle() * aa.axis()) << "tvec" << ToMat(r.camera_from_target[v].translation());
    fs << "reprojection_rms_px" << r.view_rms_px[v] << "}";
  }
  fs << "]";
  WriteFileAtomic(args.out, fs.releaseAndGetString());
  if (!args.quiet)
    std::printf("wrote %s: %zu views, fx %.2f fy %.2f px, centre (%.2f, %.2f) px, k1 %.4f k2 %.4f, reprojection RMS %.4f px\n",
                args.out.string().c_str(), views.size(), c.fx, c.fy, c.cx, c.cy, c.k1, c.k2, r.rms_px);
  return 0;
}

}  // namespace

int RunCalibrate(const CalibrateArgs& args) {
  if (args.width <= 0 || args.height <= 0) throw OptionError("calibrate: --image-size must be positive, as WxH");
  if (args.method == "planar") return RunPlanar(args);
  if (args.points.size() != 1)
    throw OptionError("calibrate --method tsai takes one control-point file (one view; several views: --method planar); got " +
                      std::to_string(args.points.size()));
  const std::string& file = args.points[0];
  const std::vector<ControlPoint> pts = ParseControlPoints(ReadWholeFile(file), file);
  TsaiSensor sensor{args.sensor[0], args.sensor[1], args.sensor[2], args.sensor[3]};
  if (!(sensor.ncx > 0 && sensor.nfx > 0 && sensor.dx > 0 && sensor.dy > 0))
    throw OptionError("calibrate: --sensor NCX,NFX,DX,DY must be positive");
  const Eigen::Vector2d center = args.center_set ? Eigen::Vector2d(args.center[0], args.center[1])
                                                 : Eigen::Vector2d(0.5 * args.width, 0.5 * args.height);
  const TsaiResult r = CalibrateTsai(pts, sensor, center);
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
  fs << "calibration_method" << (r.coplanar ? "tsai coplanar" : "tsai non-coplanar");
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
  fs << "iterations" << r.iterations;
  fs << "}";
  WriteFileAtomic(args.out, fs.releaseAndGetString());
  if (!args.quiet)
    std::printf("wrote %s: %s, f %.4f mm (fx %.2f px), centre (%.2f, %.2f) px, kappa1 %.4e /mm^2, reprojection %.4f px mean\n",
                args.out.string().c_str(), r.coplanar ? "coplanar" : "non-coplanar", c.f, k(0, 0), c.cx, c.cy, c.kappa1,
                r.errors.distorted_px.mean);
  return 0;
}

}  // namespace envrecon::app
