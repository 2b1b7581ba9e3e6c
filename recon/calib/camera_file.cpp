// The only translation unit that sees OpenCV's FileStorage.
#include "recon/calib/camera_file.h"

#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "recon/base/error.h"

namespace envrecon {
namespace {

cv::Mat ToMat(const Eigen::MatrixXd& m) {
  cv::Mat out(static_cast<int>(m.rows()), static_cast<int>(m.cols()), CV_64F);
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < m.cols(); ++c) out.at<double>(r, c) = m(r, c);
  return out;
}

cv::Mat CameraMatrix(double fx, double fy, double cx, double cy) {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return ToMat(k);
}

cv::Mat Distortion(double k1, double k2) { return ToMat((Eigen::Matrix<double, 1, 5>() << k1, k2, 0, 0, 0).finished()); }

cv::Mat Rvec(const Eigen::Matrix3d& r) {
  const Eigen::AngleAxisd aa(r);
  return ToMat(aa.angle() * aa.axis());
}

cv::FileStorage Writer() {
  return cv::FileStorage(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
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

std::string TsaiCameraFile(const TsaiResult& r, int width, int height, const std::string& points_file, size_t points,
                           bool willson) {
  const TsaiCamera& c = r.camera;
  const TsaiSensor& sensor = c.sensor;
  double fit_px = 0;
  const Eigen::Vector2d k12 = FitOpenCvRadial(c, width, height, &fit_px);
  const Eigen::Vector3d euler = c.EulerRad() * (180.0 / std::numbers::pi);
  cv::FileStorage fs = Writer();
  fs << "calibration_method"
     << std::string(r.coplanar ? "tsai coplanar" : "tsai non-coplanar") + (willson ? ", staged as Willson's reference code" : "");
  fs << "image_width" << width << "image_height" << height;
  fs << "camera_matrix" << CameraMatrix(c.f * c.sx / sensor.dpx(), c.f / sensor.dpy(), c.cx, c.cy);
  // OpenCV's k1, k2 fitted to Tsai's kappa1 (a different radial model) over the image.
  fs << "distortion_coefficients" << Distortion(k12(0), k12(1));
  fs << "distortion_fit_max_error_px" << fit_px;
  fs << "reprojection_error_px" << r.errors.distorted_px.mean;
  fs << "reprojection_rms_px" << std::sqrt(r.errors.distorted_px.sse / static_cast<double>(points));
  fs << "views" << "[" << "{";
  fs << "points_file" << points_file << "points" << static_cast<int>(points);
  fs << "rvec" << Rvec(c.R) << "tvec" << ToMat(c.T);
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
  return fs.releaseAndGetString();
}

std::string PlanarCameraFile(const PlanarCalibration& r, int width, int height, const std::vector<std::string>& names,
                             const std::vector<size_t>& points, const std::string& name_key,
                             const std::optional<PinholeCamera>& truth) {
  if (names.size() != r.camera_from_target.size() || points.size() != names.size())
    throw std::invalid_argument("PlanarCameraFile: one name and point count per calibrated view");
  const PinholeCamera& c = r.camera;
  cv::FileStorage fs = Writer();
  fs << "calibration_method" << "planar (Zhang, OpenCV calibrateCamera)";
  fs << "image_width" << width << "image_height" << height;
  fs << "camera_matrix" << CameraMatrix(c.fx, c.fy, c.cx, c.cy);
  fs << "distortion_coefficients" << Distortion(c.k1, c.k2);
  fs << "reprojection_rms_px" << r.rms_px;
  fs << "views" << "[";
  for (size_t v = 0; v < names.size(); ++v) {
    fs << "{" << name_key << names[v] << "points" << static_cast<int>(points[v]);
    fs << "rvec" << Rvec(r.camera_from_target[v].linear()) << "tvec" << ToMat(r.camera_from_target[v].translation());
    fs << "reprojection_rms_px" << r.view_rms_px[v] << "}";
  }
  fs << "]";
  if (truth) {
    const PinholeCamera& t = *truth;
    fs << "errors_vs_true_camera" << "{";
    fs << "fx_relative" << c.fx / t.fx - 1 << "fy_relative" << c.fy / t.fy - 1;
    fs << "cx_px" << c.cx - t.cx << "cy_px" << c.cy - t.cy << "k1" << c.k1 - t.k1 << "k2" << c.k2 - t.k2;
    fs << "}";
  }
  return fs.releaseAndGetString();
}

std::string TrueCameraFile(const PinholeCamera& cam, int cols, int rows, double square_mm, uint64_t seed,
                           const std::vector<TargetPhotograph>& photographs) {
  cv::FileStorage fs = Writer();
  fs << "what" << "the true camera of the simulated photographs beside this file (envrecon target)";
  fs << "image_width" << cam.width << "image_height" << cam.height;
  fs << "camera_matrix" << CameraMatrix(cam.fx, cam.fy, cam.cx, cam.cy);
  fs << "distortion_coefficients" << Distortion(cam.k1, cam.k2);
  fs << "board_inner_corners" << "{" << "cols" << cols << "rows" << rows << "}" << "square_mm" << square_mm;
  fs << "seed" << static_cast<double>(seed);
  fs << "views" << "[";
  for (const TargetPhotograph& p : photographs)
    fs << "{" << "image" << p.image << "rvec" << Rvec(p.camera_from_target.linear())
       << "tvec_mm" << ToMat(p.camera_from_target.translation() * 1000.0) << "}";
  fs << "]";
  return fs.releaseAndGetString();
}

std::optional<PinholeCamera> ReadCameraFile(const std::filesystem::path& file) {
  if (!std::filesystem::exists(file)) return std::nullopt;
  cv::FileStorage f;
  try {
    f.open(file.string(), cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw InputError(file.string() + ": not an OpenCV FileStorage file (" + e.what() + ")");
  }
  cv::Mat k, d;
  int w = 0, h = 0;
  try {
    f["camera_matrix"] >> k;
    f["distortion_coefficients"] >> d;
    f["image_width"] >> w;
    f["image_height"] >> h;
  } catch (const cv::Exception& e) {
    throw InputError(file.string() + ": not a camera file (" + e.what() + ")");
  }
  if (k.rows != 3 || k.cols != 3 || d.total() < 2 || w <= 0 || h <= 0)
    throw InputError(file.string() + ": needs camera_matrix (3 x 3), distortion_coefficients, image_width, image_height");
  k.convertTo(k, CV_64F);
  d.convertTo(d, CV_64F);
  const PinholeCamera c{k.at<double>(0, 0), k.at<double>(1, 1), k.at<double>(0, 2), k.at<double>(1, 2),
                        d.at<double>(0), d.at<double>(1), w, h};
  if (!(c.fx > 0 && c.fy > 0) || !std::isfinite(c.cx) || !std::isfinite(c.cy) || !std::isfinite(c.k1) || !std::isfinite(c.k2))
    throw InputError(file.string() + ": camera_matrix needs positive, finite focal lengths and a finite centre");
  return c;
}

}  // namespace envrecon
