#include "recon/calib/planar_calib.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>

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

namespace {

// A photograph as one grey 8-bit channel (shared with `image` where it is one).
cv::Mat GreyOf(const Image8& image, const char* who) {
  if (image.empty() || (image.channels != 1 && image.channels != 3 && image.channels != 4))
    throw InputError(std::string(who) + ": expected a grey, RGB or RGBA image");
  cv::Mat in(image.height, image.width, CV_8UC(image.channels), const_cast<uint8_t*>(image.data.data()));
  if (image.channels == 1) return in;
  cv::Mat grey;
  cv::cvtColor(in, grey, image.channels == 3 ? cv::COLOR_RGB2GRAY : cv::COLOR_RGBA2GRAY);
  return grey;
}

std::optional<std::vector<cv::Point2f>> FindBoard(const cv::Mat& grey, int cols, int rows) {
  std::vector<cv::Point2f> corners;
  if (!cv::findChessboardCornersSB(grey, cv::Size(cols, rows), corners, cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY))
    return std::nullopt;
  if (corners.size() != static_cast<size_t>(cols) * rows) return std::nullopt;
  return corners;
}

// One view's corners found again on the board's fronto-parallel image
// (RefineChessboardCalibration): `pts` refined in place; false, and `pts`
// as they were, where the unwarped board is not found on its corners.
bool RefineView(const cv::Mat& grey, const PinholeCamera& camera, const Eigen::Isometry3d& camera_from_target, int cols, int rows,
                double square_mm, std::vector<ControlPoint>& pts) {
  if (pts.size() != static_cast<size_t>(cols) * rows) return false;
  // The board's corners in squares, and the unwarped image's scale: at
  // least 60 px a square (the detector's accuracy settles there on the
  // simulated webcam), never fewer than the photograph's largest square
  // (no detail is lost), at most 400.
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300, largest = 0;
  for (const ControlPoint& p : pts) x0 = std::min(x0, p.world.x()), y0 = std::min(y0, p.world.y()), x1 = std::max(x1, p.world.x()), y1 = std::max(y1, p.world.y());
  for (size_t a = 0; a < pts.size(); ++a)
    for (size_t b = a + 1; b < pts.size(); ++b)
      if (std::abs((pts[a].world - pts[b].world).norm() - square_mm) < 1e-6 * square_mm) largest = std::max(largest, (pts[a].frame - pts[b].frame).norm());
  const int p_sq = static_cast<int>(std::clamp(std::ceil(largest), 60.0, 400.0));
  const double sq = static_cast<double>(p_sq), off = 2 * sq;  // the white margin square included
  const int w = static_cast<int>(std::lround((x1 - x0) / square_mm * sq + 2 * off)) + 1, h = static_cast<int>(std::lround((y1 - y0) / square_mm * sq + 2 * off)) + 1;
  if (w > 8192 || h > 8192) return false;
  auto target_of = [&](double u, double v) { return Eigen::Vector3d(x0 + (u - off) / sq * square_mm, y0 + (v - off) / sq * square_mm, 0.0); };
  cv::Mat mx(h, w, CV_32F), my(h, w, CV_32F);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      Eigen::Vector2d px(-1e4, -1e4);
      if (!camera.Project(camera_from_target * target_of(u, v), px)) px = Eigen::Vector2d(-1e4, -1e4);
      mx.at<float>(v, u) = static_cast<float>(px.x()), my.at<float>(v, u) = static_cast<float>(px.y());
    }
  cv::Mat gf, unwarped, unwarped8;
  grey.convertTo(gf, CV_32F);
  cv::remap(gf, unwarped, mx, my, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
  unwarped.convertTo(unwarped8, CV_8U);
  const auto found = FindBoard(unwarped8, cols, rows);
  if (!found) return false;
  // Each corner found matched to the view's point nearest it, within a
  // quarter of a square (whatever order the detector gives).
  std::vector<Eigen::Vector2d> refined(pts.size());
  std::vector<char> taken(pts.size(), 0);
  for (const cv::Point2f& c : *found) {
    size_t best = pts.size();
    double best_d = 0.25 * sq;
    for (size_t k = 0; k < pts.size(); ++k) {
      const double d = std::hypot(c.x - (off + (pts[k].world.x() - x0) / square_mm * sq), c.y - (off + (pts[k].world.y() - y0) / square_mm * sq));
      if (d < best_d) best_d = d, best = k;
    }
    if (best == pts.size() || taken[best]) return false;
    taken[best] = 1;
    if (!camera.Project(camera_from_target * target_of(c.x, c.y), refined[best])) return false;
  }
  for (size_t k = 0; k < pts.size(); ++k) pts[k].frame = refined[k];
  return true;
}

}  // namespace

std::optional<std::vector<Eigen::Vector2d>> FindChessboard(const Image8& image, int cols, int rows) {
  const auto corners = FindBoard(GreyOf(image, "FindChessboard"), cols, rows);
  if (!corners) return std::nullopt;
  std::vector<Eigen::Vector2d> out;
  out.reserve(corners->size());
  for (const auto& p : *corners) out.emplace_back(p.x, p.y);
  return out;
}

namespace {

// RefineChessboardCalibration on photographs held elsewhere (no copies).
PlanarCalibration RefineOnPhotographs(const std::vector<const Image8*>& images, int cols, int rows, double square_mm,
                                      std::vector<std::vector<ControlPoint>>& views, const PlanarCalibration& initial, int rounds,
                                      ChessboardRefinement* info) {
  if (images.size() != views.size() || initial.camera_from_target.size() != views.size())
    throw OptionError("chessboard refinement: " + std::to_string(images.size()) + " photographs, " + std::to_string(views.size()) +
                      " views and " + std::to_string(initial.camera_from_target.size()) + " poses");
  if (rounds < 0 || rounds > 20) throw OptionError("chessboard refinement: rounds must be in [0, 20]");
  ChessboardRefinement r;
  r.initial_rms_px = initial.rms_px, r.initial_camera = initial.camera;
  PlanarCalibration current = initial;
  std::vector<std::vector<ControlPoint>> refined = views;
  std::vector<cv::Mat> grey;
  if (rounds > 0) {
    grey.reserve(images.size());
    for (const Image8* im : images) grey.push_back(GreyOf(*im, "chessboard refinement"));
  }
  for (int round = 0; round < rounds; ++round) {
    refined = views;
    r.views_refined = 0;
    for (size_t v = 0; v < views.size(); ++v)
      r.views_refined += RefineView(grey[v], current.camera, current.camera_from_target[v], cols, rows, square_mm, refined[v]);
    if (r.views_refined == 0) break;
    current = CalibratePlanar(refined, initial.camera.width, initial.camera.height);
    ++r.rounds;
  }
  r.kept = r.rounds > 0 && current.rms_px < initial.rms_px;
  if (r.kept) views = std::move(refined);
  if (info) *info = r;
  return r.kept ? current : initial;
}

void CheckBoard(int cols, int rows, double square_mm) {
  if (cols < 3 || rows < 3) throw OptionError("calibrate: --board needs at least 3x3 inner corners");
  if (!(square_mm > 0) || !std::isfinite(square_mm)) throw OptionError("calibrate: --square-mm must be positive");
}

}  // namespace

PlanarCalibration RefineChessboardCalibration(const std::vector<Image8>& images, int cols, int rows, double square_mm,
                                             std::vector<std::vector<ControlPoint>>& views, const PlanarCalibration& initial, int rounds,
                                             ChessboardRefinement* info) {
  std::vector<const Image8*> photographs;
  for (const Image8& im : images) photographs.push_back(&im);
  return RefineOnPhotographs(photographs, cols, rows, square_mm, views, initial, rounds, info);
}

ChessboardCalibration CalibrateChessboardImages(const std::vector<Image8>& images, const std::vector<std::string>& names, int cols,
                                                int rows, double square_mm, int refine_rounds) {
  CheckBoard(cols, rows, square_mm);
  if (names.size() != images.size()) throw OptionError("calibrate: " + std::to_string(images.size()) + " photographs and " + std::to_string(names.size()) + " names");
  ChessboardCalibration out;
  std::vector<std::vector<ControlPoint>> views;
  std::vector<const Image8*> used;  // the photographs of `views`
  for (size_t i = 0; i < images.size(); ++i) {
    const Image8& img = images[i];
    if (out.width == 0) out.width = img.width, out.height = img.height;
    if (img.width != out.width || img.height != out.height)
      throw InputError(names[i] + ": " + std::to_string(img.width) + " x " + std::to_string(img.height) +
                       " pixels, the first photograph has " + std::to_string(out.width) + " x " + std::to_string(out.height));
  }
  for (size_t i = 0; i < images.size(); ++i) {
    const Image8& img = images[i];
    const auto corners = FindChessboard(img, cols, rows);
    if (!corners) {
      out.skipped.push_back(names[i]);
      continue;
    }
    std::vector<ControlPoint> pts;
    for (size_t k = 0; k < corners->size(); ++k)
      pts.push_back({Eigen::Vector3d(static_cast<double>(k % static_cast<size_t>(cols)) * square_mm,
                                     static_cast<double>(k / static_cast<size_t>(cols)) * square_mm, 0.0),
                     (*corners)[k]});
    out.points.push_back(pts.size());
    views.push_back(std::move(pts));
    out.images.push_back(names[i]);
    used.push_back(&img);
  }
  if (views.size() < 3)
    throw InputError("the chessboard was found in " + std::to_string(views.size()) + " of " +
                     std::to_string(images.size()) + " photographs; the calibration needs at least 3");
  out.calibration = CalibratePlanar(views, out.width, out.height);
  out.refinement.initial_rms_px = out.calibration.rms_px, out.refinement.initial_camera = out.calibration.camera;
  if (refine_rounds > 0) out.calibration = RefineOnPhotographs(used, cols, rows, square_mm, views, out.calibration, refine_rounds, &out.refinement);
  return out;
}

ChessboardCalibration CalibrateChessboardFolder(const std::filesystem::path& dir, int cols, int rows, double square_mm, int refine_rounds) {
  namespace fs = std::filesystem;
  CheckBoard(cols, rows, square_mm);  // before reading the photographs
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
  // Kept grey (one byte a pixel) for the refinement.
  std::vector<Image8> images;
  std::vector<std::string> names;
  for (const fs::path& f : files) {
    const Image8 img = ReadImage8(f);
    const cv::Mat g = GreyOf(img, f.string().c_str());
    Image8 grey(img.width, img.height, 1);
    for (int y = 0; y < img.height; ++y) std::memcpy(&grey.data[static_cast<size_t>(y) * img.width], g.ptr<uint8_t>(y), static_cast<size_t>(img.width));
    images.push_back(std::move(grey));
    names.push_back(f.filename().string());
  }
  try {
    return CalibrateChessboardImages(images, names, cols, rows, square_mm, refine_rounds);
  } catch (const InputError& e) {
    throw InputError(dir.string() + ": " + e.what());
  }
}

}  // namespace envrecon
