#include "recon/calib/planar_calib.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>

#include "recon/base/error.h"

namespace envrecon {

PlanarCalibration CalibratePlanar(const std::vector<std::vector<ControlPoint>>& views, int width, int height) {
  if (views.size() < 3) throw OptionError("planar calibration needs at least 3 views of the target, got " + std::to_string(views.size()));
  if (width <= 0 || height <= 0) throw OptionError("planar calibration: the image size must be positive");
  std::vector<std::vector<cv::Point3f>> object(views.size());
  std::vector<std::vector<cv::Point2f>> image(views.size());
  for (size_t v = 0; v < views.size(); ++v) {
    if (views[v].size() < 6)
      throw OptionError("planar calibration: view " + std::to_string(v + 1) + " has " + std::to_string(views[v].size()) +
                        " points, at least 6 needed");
    for (const auto& p : views[v]) {
      if (p.world.z() != 0)
        throw OptionError("planar calibration: view " + std::to_string(v + 1) +
                          " has a point off the target plane (zw must be 0)");
      if (!p.world.allFinite() || !p.frame.allFinite()) throw InputError("planar calibration: a point is not finite");
      object[v].emplace_back(static_cast<float>(p.world.x()), static_cast<float>(p.world.y()), 0.0f);
      image[v].emplace_back(static_cast<float>(p.frame.x()), static_cast<float>(p.frame.y()));
    }
  }
  cv::Mat k = cv::Mat::eye(3, 3, CV_64F), dist = cv::Mat::zeros(1, 5, CV_64F);
  std::vector<cv::Mat> rvecs, tvecs;
  const int flags = cv::CALIB_ZERO_TANGENT_DIST | cv::CALIB_FIX_K3;  // radial k1, k2 only
  const cv::TermCriteria stop(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-12);
  const double rms = cv::calibrateCamera(object, image, cv::Size(width, height), k, dist, rvecs, tvecs, flags, stop);
  PlanarCalibration out;
  out.rms_px = rms;
  PinholeCamera& c = out.camera;
  c.fx = k.at<double>(0, 0), c.fy = k.at<double>(1, 1), c.cx = k.at<double>(0, 2), c.cy = k.at<double>(1, 2);
  c.k1 = dist.at<double>(0, 0), c.k2 = dist.at<double>(0, 1);
  c.width = width, c.height = height;
  if (!(c.fx > 0 && c.fy > 0) || !std::isfinite(rms)) throw OptionError("planar calibration: the views determine no camera");
  for (size_t v = 0; v < views.size(); ++v) {
    cv::Mat r;
    cv::Rodrigues(rvecs[v], r);
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) t.linear()(i, j) = r.at<double>(i, j);
      t.translation()(i) = tvecs[v].at<double>(i, 0);
    }
    out.camera_from_target.push_back(t);
    double s2 = 0;
    for (const auto& p : views[v]) {
      Eigen::Vector2d px;
      if (c.Project(t * p.world, px)) s2 += (px - p.frame).squaredNorm();
    }
    out.view_rms_px.push_back(std::sqrt(s2 / static_cast<double>(views[v].size())));
  }
  return out;
}

std::optional<std::vector<Eigen::Vector2d>> FindChessboard(const Image8& image, int cols, int rows) {
  if (image.empty() || (image.channels != 1 && image.channels != 3 && image.channels != 4))
    throw InputError("FindChessboard: expected a grey, RGB or RGBA image");
  cv::Mat in(image.height, image.width, CV_8UC(image.channels), const_cast<uint8_t*>(image.data.data()));
  cv::Mat grey;
  if (image.channels == 1) grey = in;
  else cv::cvtColor(in, grey, image.channels == 3 ? cv::COLOR_RGB2GRAY : cv::COLOR_RGBA2GRAY);
  std::vector<cv::Point2f> corners;
  if (!cv::findChessboardCornersSB(grey, cv::Size(cols, rows), corners, cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY))
    return std::nullopt;
  if (corners.size() != static_cast<size_t>(cols) * rows) return std::nullopt;
  std::vector<Eigen::Vector2d> out;
  out.reserve(corners.size());
  for (const auto& p : corners) out.emplace_back(p.x, p.y);
  return out;
}

ChessboardCalibration CalibrateChessboardFolder(const std::filesystem::path& dir, int cols, int rows, double square_mm) {
  namespace fs = std::filesystem;
  if (cols < 3 || rows < 3) throw OptionError("calibrate: --board needs at least 3x3 inner corners");
  if (!(square_mm > 0) || !std::isfinite(square_mm)) throw OptionError("calibrate: --square-mm must be positive");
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
  ChessboardCalibration out;
  std::vector<std::vector<ControlPoint>> views;
  for (const fs::path& f : files) {
    const Image8 img = ReadImage8(f);
    if (out.width == 0) out.width = img.width, out.height = img.height;
    if (img.width != out.width || img.height != out.height)
      throw InputError(f.string() + ": " + std::to_string(img.width) + " x " + std::to_string(img.height) +
                       " pixels, the first photograph has " + std::to_string(out.width) + " x " + std::to_string(out.height));
    const auto corners = FindChessboard(img, cols, rows);
    if (!corners) {
      out.skipped.push_back(f.filename().string());
      continue;
    }
    std::vector<ControlPoint> pts;
    for (size_t k = 0; k < corners->size(); ++k)
      pts.push_back({Eigen::Vector3d(static_cast<double>(k % static_cast<size_t>(cols)) * square_mm,
                                     static_cast<double>(k / static_cast<size_t>(cols)) * square_mm, 0.0),
                     (*corners)[k]});
    out.points.push_back(pts.size());
    views.push_back(std::move(pts));
    out.images.push_back(f.filename().string());
  }
  if (views.size() < 3)
    throw InputError(dir.string() + ": the chessboard was found in " + std::to_string(views.size()) + " of " +
                     std::to_string(files.size()) + " photographs; the calibration needs at least 3");
  out.calibration = CalibratePlanar(views, out.width, out.height);
  return out;
}

}  // namespace envrecon
