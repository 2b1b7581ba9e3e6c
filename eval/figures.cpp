#include "eval/figures.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <opencv2/quality/qualityssim.hpp>

#include "recon/base/error.h"
#include "recon/geometry/regions.h"
#include "recon/io/image_io.h"
#include "recon/io/vrml.h"
#include "sim/webcam.h"

namespace envrecon::eval {
namespace fs = std::filesystem;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// A virtual camera: no distortion, `hfov` across `w` pixels.
PinholeCamera Camera(int w, int h, double hfov_rad) {
  PinholeCamera c;
  c.width = w, c.height = h;
  c.fx = c.fy = 0.5 * w / std::tan(0.5 * hfov_rad);
  c.cx = 0.5 * w - 0.5, c.cy = 0.5 * h - 0.5;
  return c;
}

// The optical frame (x right, y down, z forward) at `eye` looking at `target`.
Eigen::Isometry3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, const Eigen::Vector3d& up) {
  const Eigen::Vector3d f = (target - eye).normalized();
  Eigen::Vector3d r = f.cross(up);
  if (r.norm() < 1e-9) r = f.cross(Eigen::Vector3d::UnitY());
  r.normalize();
  const Eigen::Vector3d d = f.cross(r);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = r, T.linear().col(1) = d, T.linear().col(2) = f;
  T.translation() = eye;
  return T;
}

struct View {
  std::string name, title;
  PinholeCamera camera;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  bool cutaway = false;  // the ceiling left out (views from above)
};

// The box the model's points fill (the 1st to 99th percentile on each
// axis, so a few stray returns through a door do not set the views).
Eigen::AlignedBox3d Extent(const std::vector<Eigen::Vector3d>& pts) {
  Eigen::AlignedBox3d box;
  if (pts.empty()) return box.extend(Eigen::Vector3d::Zero()).extend(Eigen::Vector3d::Ones());
  for (int k = 0; k < 3; ++k) {
    std::vector<double> v;
    v.reserve(pts.size() / 7 + 1);
    for (size_t i = 0; i < pts.size(); i += 7) v.push_back(pts[i][k]);
    std::sort(v.begin(), v.end());
    box.min()[k] = v[v.size() / 100], box.max()[k] = v[v.size() - 1 - v.size() / 100];
  }
  return box;
}

// Heights above which a view from above cuts the model and the truth away:
// the lowest near-horizontal plane above mid height (a ceiling), less 5 cm.
double CutHeight(const ReconFolder& r, const Eigen::AlignedBox3d& box) {
  double cut = box.max().z() + 1;
  for (const PlaneRecord& p : r.planes)
    if (std::abs(p.plane.normal.z()) > 0.9 && p.plane.centroid.z() > box.center().z()) cut = std::min(cut, p.plane.centroid.z() - 0.05);
  return cut;
}

std::vector<View> Views(const FigureInputs& in, const Eigen::AlignedBox3d& box, int W) {
  std::vector<View> views;
  static const Dataset kNone;
  const Dataset& ds = in.dataset ? *in.dataset : kNone;
  for (const Station& st : ds.stations) {
    // From where the camera stood (the mean of its photographs' centres), looking ahead, level.
    Eigen::Vector3d eye = st.world_from_robot * Eigen::Vector3d(0, 0, 0.7);
    if (ds.rig.camera && !st.shots.empty()) {
      eye.setZero();
      for (const CameraShot& s : st.shots) eye += WorldFromCamera(ds.rig, st, s).translation();
      eye /= static_cast<double>(st.shots.size());
    }
    Eigen::Vector3d ahead = st.world_from_robot.linear() * Eigen::Vector3d::UnitX();
    ahead.z() = 0;
    if (ahead.norm() < 1e-6) ahead = Eigen::Vector3d::UnitX();
    View v;
    v.name = st.name, v.title = "from station " + st.name;
    v.camera = Camera(W, W * 5 / 8, 100 * kDeg);
    v.pose = LookAt(eye, eye + ahead.normalized(), Eigen::Vector3d::UnitZ());
    views.push_back(v);
  }
  // From above: straight down over the middle, the floor filling the width.
  const Eigen::Vector3d c = box.center(), size = box.sizes();
  const double ex = std::max(size.x(), 0.5), ey = std::max(size.y(), 0.5);
  View top;
  top.name = "above", top.title = "from above, the ceiling cut away";
  top.cutaway = true;
  const int h = std::clamp(static_cast<int>(W * ey / ex), W / 3, W);
  const double height = box.max().z() + 0.5;
  top.camera = Camera(W, h, 1.0);  // the focal length set below
  top.camera.fx = top.camera.fy = std::min(W / (1.08 * ex), h / (1.08 * ey)) * (height - box.min().z());
  top.pose = LookAt({c.x(), c.y(), height}, {c.x(), c.y(), box.min().z()}, Eigen::Vector3d::UnitY());
  views.push_back(top);
  return views;
}

// An oblique view from behind the first station and above, for the cloud and
// the contours: the whole model in sight.
View Oblique(const FigureInputs& in, const Eigen::AlignedBox3d& box, int W) {
  Eigen::Vector3d ahead = Eigen::Vector3d::UnitX();
  if (in.dataset && !in.dataset->stations.empty()) ahead = in.dataset->stations.front().world_from_robot.linear() * Eigen::Vector3d::UnitX();
  else if (box.sizes().y() > box.sizes().x()) ahead = Eigen::Vector3d::UnitY();  // along the longer side
  ahead.z() = 0;
  if (ahead.norm() < 1e-6) ahead = Eigen::Vector3d::UnitX();
  ahead.normalize();
  const Eigen::Vector3d c = box.center();
  const double len = std::max(0.5, std::abs(box.sizes().dot(ahead.cwiseAbs())));
  View v;
  v.name = "oblique", v.title = "from behind and above";
  v.cutaway = true;
  v.camera = Camera(W, W * 5 / 8, 70 * kDeg);
  const Eigen::Vector3d side = Eigen::Vector3d::UnitZ().cross(ahead);
  const Eigen::Vector3d dir = (-0.75 * ahead + 0.2 * side + Eigen::Vector3d(0, 0, 0.6)).normalized();
  // Back along that direction until every corner of the box is in the picture.
  for (double dist = 0.5 * len; dist < 20 * len; dist *= 1.1) {
    v.pose = LookAt(c + dist * dir, c, Eigen::Vector3d::UnitZ());
    bool all = true;
    for (int k = 0; k < 8 && all; ++k) {
      const Eigen::Vector3d q = v.pose.inverse() * box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(k));
      Eigen::Vector2d px;
      all = q.z() > 0.05 && v.camera.Project(q, px) && px.x() > 0.03 * v.camera.width && px.x() < 0.97 * v.camera.width &&
            px.y() > 0.06 * v.camera.height && px.y() < 0.97 * v.camera.height;
    }
    if (all) break;
  }
  return v;
}

// The truth without what lies above `cut` and faces down or up (a ceiling).
sim::Scene CutTruth(const sim::Scene& s, double cut) {
  sim::Scene out = s;
  out.objects.clear();
  for (const sim::Object& o : s.objects) {
    if (auto* p = std::get_if<sim::PolygonShape>(&o.shape); p && p->vertices.size() >= 3) {
      const Eigen::Vector3d n = (p->vertices[1] - p->vertices[0]).cross(p->vertices[2] - p->vertices[0]).normalized();
      double z = 0;
      for (const auto& q : p->vertices) z += q.z();
      if (std::abs(n.z()) > 0.9 && z / double(p->vertices.size()) > cut) continue;
    }
    out.objects.push_back(o);
  }
  return out;
}

sim::Scene CutModel(const sim::Scene& s, double cut) {
  sim::Scene out = s;
  out.objects.clear();
  for (const sim::Object& o : s.objects) {
    const auto& m = std::get<sim::MeshShape>(o.shape);
    double z = 0;
    for (const auto& q : m.vertices) z += q.z();
    if (!m.vertices.empty() && z / double(m.vertices.size()) > cut) continue;
    out.objects.push_back(o);
  }
  return out;
}

cv::Mat ToMat(const ImageF& img, double gain) {
  cv::Mat m(img.height, img.width, CV_8UC3);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      for (int k = 0; k < 3; ++k)
        m.at<cv::Vec3b>(y, x)[k] =
            static_cast<uint8_t>(std::lround(std::clamp(gain * img.at(x, y, std::min(k, img.channels - 1)), 0.0, 1.0) * 255.0));
  return m;  // RGB order, as the PNG writer takes it
}

void Write(const fs::path& file, const cv::Mat& rgb) {
  Image8 out(rgb.cols, rgb.rows, 3);
  for (int y = 0; y < rgb.rows; ++y)
    for (int x = 0; x < rgb.cols; ++x)
      for (int k = 0; k < 3; ++k) out.at(x, y, k) = rgb.at<cv::Vec3b>(y, x)[k];
  WriteImage(file, out);
}

void Label(cv::Mat& m, const std::string& text, cv::Point at, double scale = 0.6) {
  cv::putText(m, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(255, 255, 255), 3, cv::LINE_AA);
  cv::putText(m, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
}

cv::Mat SideBySide(const cv::Mat& a, const std::string& la, const cv::Mat& b, const std::string& lb) {
  cv::Mat out(a.rows, a.cols + (b.empty() ? 0 : b.cols + 6), CV_8UC3, cv::Scalar(255, 255, 255));
  a.copyTo(out(cv::Rect(0, 0, a.cols, a.rows)));
  Label(out, la, {8, 22});
  if (!b.empty()) {
    b.copyTo(out(cv::Rect(a.cols + 6, 0, b.cols, b.rows)));
    Label(out, lb, {a.cols + 14, 22});
  }
  return out;
}

cv::Scalar Colour(int plane) {
  if (plane < 0) return {185, 185, 185};
  const Eigen::Vector3d c = PlaneColour(static_cast<size_t>(plane)) * 255.0;
  return {c.x(), c.y(), c.z()};  // RGB order
}

// The points splatted (2 px, nearest first) in the view, coloured by plane.
cv::Mat Cloud(const ReconFolder& r, const View& v, double cut) {
  cv::Mat img(v.camera.height, v.camera.width, CV_8UC3, cv::Scalar(255, 255, 255));
  std::vector<float> depth(static_cast<size_t>(img.rows) * img.cols, std::numeric_limits<float>::infinity());
  const Eigen::Isometry3d cam_from_world = v.pose.inverse();
  for (size_t i = 0; i < r.points.size(); ++i) {
    if (v.cutaway && r.points[i].z() > cut) continue;
    const Eigen::Vector3d q = cam_from_world * r.points[i];
    Eigen::Vector2d px;
    if (q.z() < 0.05 || !v.camera.Project(q, px)) continue;
    const cv::Scalar c = Colour(r.labels[i]);
    const int x0 = static_cast<int>(std::floor(px.x())), y0 = static_cast<int>(std::floor(px.y()));
    for (int y = y0; y <= y0 + 1; ++y)
      for (int x = x0; x <= x0 + 1; ++x) {
        if (x < 0 || y < 0 || x >= img.cols || y >= img.rows) continue;
        float& d = depth[static_cast<size_t>(y) * img.cols + x];
        if (q.z() >= d) continue;
        d = static_cast<float>(q.z());
        img.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uint8_t>(c[0]), static_cast<uint8_t>(c[1]), static_cast<uint8_t>(c[2]));
      }
  }
  return img;
}

// A segment in the view, clipped at the near plane; false where none of it is in front.
bool ProjectSegment(const View& v, const Eigen::Vector3d& a_w, const Eigen::Vector3d& b_w, cv::Point2d& pa, cv::Point2d& pb) {
  const Eigen::Isometry3d T = v.pose.inverse();
  Eigen::Vector3d a = T * a_w, b = T * b_w;
  const double near = 0.05;
  if (a.z() < near && b.z() < near) return false;
  if (a.z() < near) a = a + (b - a) * ((near - a.z()) / (b.z() - a.z()));
  if (b.z() < near) b = b + (a - b) * ((near - b.z()) / (a.z() - b.z()));
  const PinholeCamera& c = v.camera;
  pa = {c.fx * a.x() / a.z() + c.cx, c.fy * a.y() / a.z() + c.cy};
  pb = {c.fx * b.x() / b.z() + c.cx, c.fy * b.y() / b.z() + c.cy};
  return true;
}

// The paper's Fig. 14: every region's contour (holes thinner), by plane colour.
cv::Mat Contours(const ReconFolder& r, const View& v) {
  cv::Mat img(v.camera.height, v.camera.width, CV_8UC3, cv::Scalar(255, 255, 255));
  constexpr int kShift = 4;  // sub-pixel lines
  auto line = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b, const cv::Scalar& c, int thick) {
    cv::Point2d pa, pb;
    if (!ProjectSegment(v, a, b, pa, pb)) return;
    const double lim = 1e5;
    if (std::abs(pa.x) > lim || std::abs(pa.y) > lim || std::abs(pb.x) > lim || std::abs(pb.y) > lim) return;
    cv::line(img, cv::Point(cvRound(pa.x * (1 << kShift)), cvRound(pa.y * (1 << kShift))),
             cv::Point(cvRound(pb.x * (1 << kShift)), cvRound(pb.y * (1 << kShift))), c, thick, cv::LINE_AA, kShift);
  };
  for (size_t p = 0; p < r.planes.size(); ++p) {
    const cv::Scalar c = Colour(static_cast<int>(p)) * 0.8;
    for (const PlaneRegion& reg : r.planes[p].regions) {
      for (size_t i = 0; i < reg.outer.size(); ++i) line(reg.outer[i], reg.outer[(i + 1) % reg.outer.size()], c, 2);
      for (const auto& h : reg.holes)
        for (size_t i = 0; i < h.size(); ++i) line(h[i], h[(i + 1) % h.size()], c, 1);
    }
    Eigen::Vector2d px;
    const Eigen::Vector3d q = v.pose.inverse() * r.planes[p].plane.centroid;
    if (q.z() > 0.05 && v.camera.Project(q, px))
      cv::putText(img, std::to_string(p), cv::Point(cvRound(px.x()), cvRound(px.y())), cv::FONT_HERSHEY_SIMPLEX, 0.5, c, 1, cv::LINE_AA);
  }
  Label(img, "plane contours (the paper's Fig. 14), " + v.title, {8, 22});
  return img;
}

// Table I as bars: this run beside the paper at each stage.
cv::Mat TableIChart(const SegmentStats& s) {
  struct Row {
    std::string name;
    double paper, ours;
  };
  // The paper's Table I (its section IV): 56 initial planes, 18 after
  // vicinity, 15 after occupation, 14 located; 40% then 25.4% of the 32,400
  // points discarded.
  const double pts = std::max<double>(1, static_cast<double>(s.points));
  const std::vector<Row> planes = {{"initial planes", 56, double(s.initial_planes)},
                                   {"after vicinity", 18, double(s.vicinity_planes)},
                                   {"after occupation", 15, double(s.occupation_planes)},
                                   {"located planes", 14, double(s.final_planes)}};
  const std::vector<Row> discarded = {{"discarded, initial (%)", 40.0, 100.0 * double(s.initial_discarded) / pts},
                                      {"discarded, final (%)", 25.4, 100.0 * double(s.final_discarded) / pts}};
  const int W = 860, rowh = 44, L = 200, top = 40;
  const int H = top + rowh * static_cast<int>(planes.size() + discarded.size()) + 60;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  Label(img, "Table I: the paper (grey) and this run (blue)", {10, 24});
  const cv::Scalar paper(150, 150, 150), ours(31, 119, 180);
  auto bars = [&](const std::vector<Row>& rows, int y0, double vmax) {
    for (size_t i = 0; i < rows.size(); ++i) {
      const int y = y0 + rowh * static_cast<int>(i);
      cv::putText(img, rows[i].name, {10, y + 26}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
      const double span = W - L - 90;
      const int wp = static_cast<int>(span * rows[i].paper / vmax), wo = static_cast<int>(span * rows[i].ours / vmax);
      cv::rectangle(img, cv::Rect(L, y + 6, std::max(1, wp), 14), paper, cv::FILLED);
      cv::rectangle(img, cv::Rect(L, y + 22, std::max(1, wo), 14), ours, cv::FILLED);
      char b[64];
      std::snprintf(b, sizeof b, "%g", rows[i].paper);
      cv::putText(img, b, {L + wp + 6, y + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.42, cv::Scalar(80, 80, 80), 1, cv::LINE_AA);
      std::snprintf(b, sizeof b, "%.4g", rows[i].ours);
      cv::putText(img, b, {L + wo + 6, y + 34}, cv::FONT_HERSHEY_SIMPLEX, 0.42, ours, 1, cv::LINE_AA);
    }
  };
  double pmax = 1;
  for (const Row& r : planes) pmax = std::max({pmax, r.paper, r.ours});
  bars(planes, top, pmax);
  bars(discarded, top + rowh * static_cast<int>(planes.size()) + 20, 100.0);
  return img;
}

double Mse(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask, long long* n) {
  double sq = 0;
  *n = 0;
  for (int y = 0; y < a.rows; ++y)
    for (int x = 0; x < a.cols; ++x) {
      if (!mask.at<uint8_t>(y, x)) continue;
      const cv::Vec3f p = a.at<cv::Vec3f>(y, x), q = b.at<cv::Vec3f>(y, x);
      for (int k = 0; k < 3; ++k) sq += (p[k] - q[k]) * (p[k] - q[k]);
      ++*n;
    }
  return *n ? sq / (3.0 * double(*n)) : 0;
}

// PSNR of the mean squared error and SSIM (Wang et al. 2004, OpenCV's
// quality module) averaged over `mask`'s pixels of two 0-255 float images.
void PsnrSsim(const cv::Mat& m, const cv::Mat& t, const cv::Mat& mask, ViewAgreement& a) {
  long long n = 0;
  const double mse = Mse(m, t, mask, &n) / (255.0 * 255.0);
  a.psnr_db = mse > 0 ? 10 * std::log10(1.0 / mse) : 99.0;
  cv::Mat map;
  cv::quality::QualitySSIM::compute(t, m, map);
  std::vector<cv::Mat> ch;
  cv::split(map, ch);
  a.ssim = cv::mean((ch[0] + ch[1] + ch[2]) / 3.0, mask)[0];
}

// The model's render against the truth's over the pixels the model covers
// with texture (not black): PSNR of the mean squared error, SSIM (Wang et
// al. 2004, OpenCV's quality module) averaged over them; outside them the
// model image holds the truth, so SSIM's window sees no false edge.
ViewAgreement Agreement(const ImageF& model, double gain, const ImageF& truth) {
  ViewAgreement a;
  cv::Mat m(model.height, model.width, CV_32FC3), t(model.height, model.width, CV_32FC3), mask(model.height, model.width, CV_8U);
  long long covered = 0;
  for (int y = 0; y < model.height; ++y)
    for (int x = 0; x < model.width; ++x) {
      const bool ok = model.at(x, y, 0) + model.at(x, y, 1) + model.at(x, y, 2) > 1e-5f;
      mask.at<uint8_t>(y, x) = ok ? 255 : 0;
      covered += ok;
      for (int k = 0; k < 3; ++k) {
        const float tv = std::clamp(truth.at(x, y, k), 0.0f, 1.0f);
        t.at<cv::Vec3f>(y, x)[k] = 255.0f * tv;
        m.at<cv::Vec3f>(y, x)[k] = ok ? 255.0f * std::clamp(static_cast<float>(gain) * model.at(x, y, k), 0.0f, 1.0f) : 255.0f * tv;
      }
    }
  a.coverage = double(covered) / (double(model.width) * model.height);
  if (covered == 0) return a;
  PsnrSsim(m, t, mask, a);
  return a;
}

// Agreement over a mask of pixels (the object's, in the truth): PSNR of the
// mean squared error and SSIM averaged over them. With `model_objects`
// (the mask of where the model shows one of its objects) only the pixels
// the model's objects cover count, for the texture's own score. A `gain`
// below 0: the model's brightness scale fitted by least squares over the
// pixels scored.
ViewAgreement MaskedAgreement(const ImageF& model, double gain, const ImageF& truth, const cv::Mat& object, const cv::Mat* model_objects) {
  ViewAgreement a;
  cv::Mat m(model.height, model.width, CV_32FC3), t(model.height, model.width, CV_32FC3), mask(model.height, model.width, CV_8U);
  cv::Mat covered, inner = object.clone();
  const bool covered_only = model_objects != nullptr;
  if (covered_only) {
    // The texture's own score: the object's interior (2 pixels in from its
    // true outline) where the model's objects cover a whole neighbourhood
    // (1 pixel in from their own outlines), so the outlines, which the
    // F-score scores, do not count twice. Where the model shows a wall or
    // nothing instead, its object is incomplete (the F-score's and the
    // all-pixels score's matter), not badly textured.
    cv::erode(object, inner, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(5, 5)));
    cv::erode(*model_objects, covered, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3)));
  }
  long long in_object = 0, used = 0;
  double mt = 0, mm = 0;  // for the fitted scale
  for (int y = 0; y < model.height; ++y)
    for (int x = 0; x < model.width; ++x) {
      const bool obj = inner.at<uint8_t>(y, x) != 0;
      const bool ok = obj && (!covered_only || covered.at<uint8_t>(y, x));
      mask.at<uint8_t>(y, x) = ok ? 255 : 0;
      in_object += obj, used += ok;
      if (ok && gain < 0)
        for (int k = 0; k < 3; ++k) mt += double(model.at(x, y, k)) * truth.at(x, y, k), mm += double(model.at(x, y, k)) * model.at(x, y, k);
    }
  if (gain < 0) gain = mm > 0 ? mt / mm : 1.0;
  for (int y = 0; y < model.height; ++y)
    for (int x = 0; x < model.width; ++x) {
      const bool ok = mask.at<uint8_t>(y, x) != 0;
      for (int k = 0; k < 3; ++k) {
        const float tv = std::clamp(truth.at(x, y, k), 0.0f, 1.0f);
        t.at<cv::Vec3f>(y, x)[k] = 255.0f * tv;
        m.at<cv::Vec3f>(y, x)[k] = ok ? 255.0f * std::clamp(static_cast<float>(gain) * model.at(x, y, k), 0.0f, 1.0f) : 255.0f * tv;
      }
    }
  a.coverage = in_object ? double(used) / double(in_object) : 0.0;
  a.pixels = used;
  if (used == 0) return a;
  PsnrSsim(m, t, mask, a);
  return a;
}

// The truth with one object white and everything else black, untextured:
// its render is the object's mask.
sim::Scene ObjectMaskScene(const sim::Scene& truth, size_t object) {
  sim::Scene s = truth;
  for (sim::Material& m : s.materials) m.color = Eigen::Vector3d::Zero(), m.texture.reset();
  sim::Material white;
  white.name = "mask_white", white.color = Eigen::Vector3d::Ones();
  s.materials.push_back(white);
  s.objects[object].material = static_cast<int>(s.materials.size()) - 1;
  return s;
}

// The model with its objects white and everything else black, untextured
// (the objects' materials are the front-only ones): its render is where
// the model shows an object.
sim::Scene ModelObjectsMaskScene(const sim::Scene& model) {
  sim::Scene s = model;
  for (sim::Material& m : s.materials) {
    m.texture.reset();
    m.color = m.front_only ? Eigen::Vector3d::Ones() : Eigen::Vector3d::Zero();
  }
  return s;
}

cv::Mat MaskOf(const ImageF& img) {
  cv::Mat m(img.height, img.width, CV_8U);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) m.at<uint8_t>(y, x) = img.at(x, y, 0) > 0.5f ? 255 : 0;
  return m;
}

// A point inside a free-form shape, and its size.
std::pair<Eigen::Vector3d, double> ShapeCentre(const sim::Shape& shape) {
  if (const auto* s = std::get_if<sim::SphereShape>(&shape)) return {s->center, 2 * s->radius};
  if (const auto* c = std::get_if<sim::CylinderShape>(&shape)) return {c->base + 0.5 * c->height * c->axis.normalized(), std::max(c->height, 2 * c->radius)};
  if (const auto* k = std::get_if<sim::CapsuleShape>(&shape)) return {0.5 * (k->p0 + k->p1), (k->p1 - k->p0).norm() + 2 * k->radius};
  if (const auto* k = std::get_if<sim::ConeShape>(&shape))
    return {k->base + 0.5 * k->height * k->axis.normalized(), std::max(k->height, 2 * std::max(k->radius, k->top_radius))};
  Eigen::AlignedBox3d box;
  if (const auto* m = std::get_if<sim::MeshShape>(&shape))
    for (const auto& v : m->vertices) box.extend(v);
  if (box.isEmpty()) return {Eigen::Vector3d::Zero(), 0.0};
  return {box.center(), box.sizes().maxCoeff()};
}

// PSNR and SSIM against the view angle, two panels.
cv::Mat Fig17Plot(const std::vector<ViewAgreement>& sweep, const std::vector<ViewAgreement>& stations) {
  const int W = 860, H = 340, L = 60, R = 20, T = 40, B = 50, gap = 60;
  const int pw = (W - 2 * L - R - gap) / 2 + L / 2;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  Label(img, "the paper's Fig. 17: the model against the truth, by view angle (stations as squares)", {10, 24}, 0.5);
  double amax = 80;
  for (const auto& v : sweep) amax = std::max(amax, v.angle_deg);
  for (const auto& v : stations) amax = std::max(amax, v.angle_deg);
  auto panel = [&](int x0, const char* name, double lo, double hi, auto value) {
    const int x1 = x0 + pw;
    cv::line(img, {x0, H - B}, {x1, H - B}, cv::Scalar(0, 0, 0));
    cv::line(img, {x0, T}, {x0, H - B}, cv::Scalar(0, 0, 0));
    auto px = [&](double a) { return cvRound(x0 + a / amax * (x1 - x0)); };
    auto py = [&](double v) { return cvRound(H - B - (std::clamp(v, lo, hi) - lo) / (hi - lo) * (H - T - B)); };
    for (int k = 0; k <= 4; ++k) {
      const double v = lo + (hi - lo) * k / 4;
      char b[32];
      std::snprintf(b, sizeof b, "%.3g", v);
      cv::line(img, {x0, py(v)}, {x1, py(v)}, cv::Scalar(225, 225, 225));
      cv::putText(img, b, {x0 - 48, py(v) + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    }
    for (int a = 0; a <= amax; a += 15) {
      cv::putText(img, std::to_string(a), {px(a) - 8, H - B + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    }
    cv::putText(img, std::string(name) + " against the view angle (deg)", {x0 + 10, H - 14}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    const cv::Scalar c(31, 119, 180), cs(214, 39, 40);
    for (size_t i = 0; i + 1 < sweep.size(); ++i)
      cv::line(img, {px(sweep[i].angle_deg), py(value(sweep[i]))}, {px(sweep[i + 1].angle_deg), py(value(sweep[i + 1]))}, c, 2, cv::LINE_AA);
    for (const auto& v : sweep) cv::circle(img, {px(v.angle_deg), py(value(v))}, 4, c, cv::FILLED, cv::LINE_AA);
    for (const auto& v : stations) {
      cv::rectangle(img, cv::Rect(px(v.angle_deg) - 4, py(value(v)) - 4, 9, 9), cs, cv::FILLED);
      cv::putText(img, v.view, {px(v.angle_deg) + 6, py(value(v)) - 6}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cs, 1, cv::LINE_AA);
    }
  };
  double plo = 1e9, phi = -1e9;
  for (const auto* list : {&sweep, &stations})
    for (const auto& v : *list) plo = std::min(plo, v.psnr_db), phi = std::max(phi, v.psnr_db);
  plo = std::floor(std::min(plo, 28.0) / 2 - 1) * 2, phi = std::ceil(std::max(phi, 30.0) / 2 + 0.5) * 2;
  panel(L, "PSNR (dB)", plo, phi, [](const ViewAgreement& v) { return v.psnr_db; });
  panel(L + pw + gap, "SSIM", 0.0, 1.0, [](const ViewAgreement& v) { return v.ssim; });
  return img;
}

// One webcam per scene and camera, made when first asked for: a webcam
// uploads every texture (and makes the procedural ones) when it is built.
class Renderers {
 public:
  const sim::Webcam& Get(const sim::Scene& scene, const PinholeCamera& c, int supersample) {
    char key[160];
    std::snprintf(key, sizeof key, "%p %d %d %.9g %.9g %.9g %.9g %.9g %.9g %d", static_cast<const void*>(&scene), c.width, c.height, c.fx, c.fy,
                  c.cx, c.cy, c.k1, c.k2, supersample);
    auto& w = cams_[key];
    if (!w) w = std::make_unique<sim::Webcam>(scene, c, supersample);
    return *w;
  }

 private:
  std::map<std::string, std::unique_ptr<sim::Webcam>> cams_;
};

}  // namespace

sim::Scene ModelScene(const ReconFolder& recon, const Eigen::Vector3d& untextured, bool with_objects) {
  sim::Scene s;
  s.name = "model";
  sim::Material grey;
  grey.name = "untextured", grey.color = untextured;
  s.materials.push_back(grey);
  for (size_t p = 0; p < recon.planes.size(); ++p) {
    const PlaneRecord& pr = recon.planes[p];
    int material = 0;
    if (pr.texture && pr.texture->width > 0 && pr.texture->height > 0 && pr.texture->pixels_per_m > 0) {
      sim::Material m;
      m.name = "plane" + std::to_string(p), m.color = Eigen::Vector3d::Ones();
      sim::TextureMap t;
      t.image = fs::absolute(recon.dir / pr.texture->file).string();
      t.origin = pr.texture->origin, t.u_axis = pr.texture->u, t.v_axis = pr.texture->v;
      t.size_m = {pr.texture->width / pr.texture->pixels_per_m, pr.texture->height / pr.texture->pixels_per_m};
      m.texture = t;
      material = static_cast<int>(s.materials.size());
      s.materials.push_back(m);
    }
    for (size_t k = 0; k < pr.regions.size(); ++k) {
      PlaneRegion reg = pr.regions[k];
      if (reg.mesh_triangles.empty()) MeshRegion(reg, pr.plane.normal);
      if (reg.mesh_triangles.empty()) continue;
      sim::MeshShape mesh;
      mesh.vertices = reg.mesh_vertices, mesh.triangles = reg.mesh_triangles;
      sim::Object o;
      o.name = "plane" + std::to_string(p) + "_region" + std::to_string(k);
      o.material = material, o.shape = std::move(mesh);
      s.objects.push_back(std::move(o));
    }
  }
  if (!with_objects) return s;
  // One material per spherical mosaic, shared by the objects textured from
  // it: a material per object loaded (and gave the renderer) the station's
  // whole mosaic once per object, 5.6 GB at the peak of a run on a
  // corridor with 10 pieces of clutter.
  // The objects' meshes are the sides their stations saw, counter-clockwise
  // seen from them: drawn from the front only, so a view from behind sees
  // what the model has there (nothing of the object), not the shell's inside.
  std::map<std::string, int> mosaic_material;
  int untextured_object = -1;
  for (const ModelObject& mo : recon.objects) {
    if (mo.triangles.empty()) continue;
    if (untextured_object < 0) {
      sim::Material m = grey;
      m.name = "untextured_object", m.front_only = true;
      untextured_object = static_cast<int>(s.materials.size());
      s.materials.push_back(m);
    }
    int material = untextured_object;
    sim::MeshShape mesh;
    mesh.vertices = mo.vertices, mesh.triangles = mo.triangles;
    if (!mo.corner_st.empty() && !mo.url.empty()) {
      auto [it, added] = mosaic_material.try_emplace(mo.url, static_cast<int>(s.materials.size()));
      if (added) {
        sim::Material m;
        m.name = "sphere:" + mo.url, m.color = Eigen::Vector3d::Ones(), m.front_only = true;
        sim::TextureMap t;
        t.image = fs::absolute(recon.dir / mo.url).string();
        m.texture = t;
        s.materials.push_back(m);
      }
      material = it->second;
      mesh.corner_uv = mo.corner_st;
    }
    sim::Object o;
    o.name = mo.name, o.material = material, o.shape = std::move(mesh);
    s.objects.push_back(std::move(o));
  }
  return s;
}

namespace {

// How far (along the optical axis) the model's object may lie from the
// true surface where its texture is scored: the range noise of two
// stations (5 mm a side in mm mode, 1 cm in cm mode) with margin, less than
// any object's depth front to back.
constexpr double kSurfaceDepthM = 0.03;

ObjectView ScoreObjectView(const sim::Webcam& model, const sim::Webcam& model_objects, const sim::Webcam& planes_only, const sim::Webcam& truth,
                           const sim::Webcam& mask, const Eigen::Isometry3d& pose, double gain, ImageF* model_img = nullptr, ImageF* planes_img = nullptr,
                           ImageF* truth_img = nullptr, const ImageF* photo = nullptr) {
  ObjectView v;
  const cv::Mat obj = MaskOf(mask.Render(pose));
  v.pixels = cv::countNonZero(obj);
  const bool pictures = model_img || planes_img || truth_img;
  if (v.pixels == 0 && !pictures) return v;
  ImageF md, td;  // the model's and the truth's depths, from the same draws
  const ImageF mi = model.Render(pose, 1.0, &md), pi = planes_only.Render(pose), ti = truth.Render(pose, 1.0, &td);
  if (model_img) *model_img = mi;
  if (planes_img) *planes_img = pi;
  if (truth_img) *truth_img = ti;
  if (v.pixels == 0) return v;
  // Covered: the model shows one of its objects there, at the true
  // surface's depth (within kSurfaceDepthM): where it shows an object's far
  // side through a gap, or a surface in front of the true one, the geometry
  // is wrong there, which the F-score and the all-pixels score count.
  cv::Mat covered = MaskOf(model_objects.Render(pose));
  for (int y = 0; y < covered.rows; ++y)
    for (int x = 0; x < covered.cols; ++x)
      if (covered.at<uint8_t>(y, x) && !(std::abs(md.at(x, y, 0) - td.at(x, y, 0)) <= kSurfaceDepthM)) covered.at<uint8_t>(y, x) = 0;
  const ViewAgreement tex = MaskedAgreement(mi, gain, ti, obj, &covered), all = MaskedAgreement(mi, gain, ti, obj, nullptr),
                      flat = MaskedAgreement(pi, gain, ti, obj, nullptr);
  v.coverage = tex.coverage, v.scored_pixels = tex.pixels;
  if (v.Scored()) v.psnr_db = tex.psnr_db, v.ssim = tex.ssim;
  if (v.Scored() && photo && photo->width == ti.width && photo->height == ti.height) {
    const ViewAgreement own = MaskedAgreement(*photo, -1.0, ti, obj, &covered);  // its own brightness scale, fitted
    v.photo_psnr_db = own.psnr_db, v.photo_ssim = own.ssim;
  }
  v.psnr_all_db = all.psnr_db, v.ssim_all = all.ssim;
  v.planes_only_psnr_db = flat.psnr_db, v.planes_only_ssim = flat.ssim;
  return v;
}

// Whether any plane of the model is textured, and the colour of the planes
// without a texture then: black (as a texel no photograph saw) where the
// model is textured, grey where nothing is.
bool Textured(const ReconFolder& r) {
  return std::any_of(r.planes.begin(), r.planes.end(), [](const PlaneRecord& p) { return p.texture.has_value(); });
}
Eigen::Vector3d UntexturedColour(const ReconFolder& r) { return Textured(r) ? Eigen::Vector3d::Zero() : Eigen::Vector3d(0.75, 0.75, 0.75); }

// Each true free-form object from each station's photograph whose optical
// axis points nearest it: scored into `views`; with `crops`, the first six
// as pictures (the truth beside the model). `largest` the object seen by the
// most pixels (truth.objects.size() for none), `eyes` the sum of the
// photographs' centres used, `n_eyes` their number.
void StationObjectViews(const Dataset& ds, const sim::Scene& truth, const sim::Webcam& mw, const sim::Webcam& ow, const sim::Webcam& pw,
                        const sim::Webcam& tw, const ImageSource* photos,
                        double gain, std::vector<ObjectView>& views, std::vector<cv::Mat>* crops, size_t& largest, Eigen::Vector3d& eyes,
                        int& n_eyes) {
  const PinholeCamera& cam = ds.rig.camera->camera;
  largest = truth.objects.size();
  long long largest_pixels = 0;
  eyes = Eigen::Vector3d::Zero();
  n_eyes = 0;
  for (size_t k = 0; k < truth.objects.size(); ++k) {
    const sim::Shape& shape = truth.objects[k].shape;
    if (std::holds_alternative<sim::PolygonShape>(shape) || std::holds_alternative<sim::BoxShape>(shape)) continue;
    const auto [centre, size] = ShapeCentre(shape);
    const sim::Scene mask_scene = ObjectMaskScene(truth, k);
    const sim::Webcam mask(mask_scene, cam, 1);
    for (const Station& st : ds.stations) {
      // The station's photograph whose optical axis points nearest the object.
      double best = -2;
      const CameraShot* best_shot = nullptr;
      Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
      for (const CameraShot& shot : st.shots) {
        const Eigen::Isometry3d p = WorldFromCamera(ds.rig, st, shot);
        const double c = p.linear().col(2).dot((centre - p.translation()).normalized());
        if (c > best) best = c, pose = p, best_shot = &shot;
      }
      if (best < 0.5) continue;
      ImageF mi, ti;
      const bool picture = crops && crops->size() < 6;
      ImageF photo;
      if (photos && best_shot) photo = ToImageF((*photos)(best_shot->file));
      ObjectView v = ScoreObjectView(mw, ow, pw, tw, mask, pose, gain, picture ? &mi : nullptr, nullptr, picture ? &ti : nullptr,
                                     photo.empty() ? nullptr : &photo);
      if (v.pixels < 100) continue;  // too small to score
      if (picture) {  // the object's box in the view, with a margin: the truth beside the model
        const cv::Rect box = cv::boundingRect(MaskOf(mask.Render(pose)));
        const int mx = box.width / 3 + 8, my = box.height / 3 + 8;
        const cv::Rect roi = cv::Rect(box.x - mx, box.y - my, box.width + 2 * mx, box.height + 2 * my) & cv::Rect(0, 0, mi.width, mi.height);
        cv::Mat t = ToMat(ti, 1.0)(roi).clone(), m = ToMat(mi, gain)(roi).clone();
        const double zoom = 240.0 / std::max(1, roi.height);
        cv::resize(t, t, cv::Size(), zoom, zoom, cv::INTER_NEAREST);
        cv::resize(m, m, cv::Size(), zoom, zoom, cv::INTER_NEAREST);
        char cap[160];
        if (v.Scored()) std::snprintf(cap, sizeof cap, "model: %.1f dB", v.psnr_db);
        else std::snprintf(cap, sizeof cap, "model: not scored");
        crops->push_back(SideBySide(t, truth.objects[k].name + " from " + st.name, m, cap));
      }
      v.object = truth.objects[k].name, v.view = st.name, v.angle_deg = std::acos(std::clamp(best, -1.0, 1.0)) / kDeg;
      views.push_back(v);
      if (v.pixels > largest_pixels) largest_pixels = v.pixels, largest = k;
      eyes += pose.translation(), ++n_eyes;
    }
  }
}

void ObjectFigures(const FigureInputs& in, const sim::Scene& model, const sim::Scene& planes_only, double gain, Renderers& gl,
                   const fs::path& dir, const std::string& prefix, ReportFigures& out) {
  const Dataset& ds = *in.dataset;
  const sim::Scene& truth = *in.truth;
  if (!ds.rig.camera) return;
  const PinholeCamera& cam = ds.rig.camera->camera;
  const sim::Webcam& mw = gl.Get(model, cam, 1);
  const sim::Scene model_objects = ModelObjectsMaskScene(model);
  const sim::Webcam& ow = gl.Get(model_objects, cam, 1);
  const sim::Webcam& pw = gl.Get(planes_only, cam, 1);
  const sim::Webcam& tw = gl.Get(truth, cam, 1);
  size_t largest = truth.objects.size();
  std::vector<cv::Mat> crops;
  Eigen::Vector3d eyes = Eigen::Vector3d::Zero();
  int n_eyes = 0;
  StationObjectViews(ds, truth, mw, ow, pw, tw, in.photos, gain, out.object_views, &crops, largest, eyes, n_eyes);
  if (!crops.empty()) {
    int width = 0;
    for (const cv::Mat& c : crops) width = std::max(width, c.cols);
    for (cv::Mat& c : crops)
      if (c.cols < width) cv::copyMakeBorder(c, c, 0, 0, 0, width - c.cols, cv::BORDER_CONSTANT, cv::Scalar(255, 255, 255));
    cv::Mat grid;
    cv::vconcat(crops, grid);
    Write(dir / "objects_views.png", grid);
    out.pictures.emplace_back(prefix + "objects_views.png",
                              "The free-form objects from the stations' photographs that see them best: the truth (left) and the model, "
                              "its objects textured from the spherical mosaics (the texture's PSNR over the pixels it covers).");
  }
  if (largest >= truth.objects.size()) return;
  // Fig. 17 for the largest: level views at three object sizes' distance,
  // frontal (towards the stations' cameras) and 45 deg to each side.
  const auto [centre, size] = ShapeCentre(truth.objects[largest].shape);
  // Frontal: along the normal of the model's nearest wall (within 1 m),
  // towards the cameras; without one, towards the cameras.
  const Eigen::Vector3d eye = eyes / std::max(1, n_eyes);
  Eigen::Vector3d n = eye - centre;
  double nearest = 1.0;
  for (const PlaneRecord& pr : in.recon->planes) {
    if (std::abs(pr.plane.normal.z()) > 0.3) continue;
    const double d = std::abs(pr.plane.normal.dot(centre) - pr.plane.d);
    if (d < nearest) nearest = d, n = pr.plane.normal * (pr.plane.normal.dot(eye - centre) < 0 ? -1.0 : 1.0);
  }
  n.z() = 0;
  if (n.norm() < 1e-6) n = -Eigen::Vector3d::UnitX();
  n.normalize();
  const double dist = std::max(0.8, 3.0 * size);
  const sim::Scene mask_scene = ObjectMaskScene(truth, largest);
  const sim::Webcam mask(mask_scene, cam, 1);
  std::vector<cv::Mat> rows;
  for (const auto& [name, a] : {std::pair{"frontal", 0.0}, {"left lateral", 45.0}, {"right lateral", -45.0}}) {
    const Eigen::Vector3d dir_a = Eigen::AngleAxisd(a * kDeg, Eigen::Vector3d::UnitZ()) * n;
    const Eigen::Isometry3d pose = LookAt(centre + dist * dir_a, centre, Eigen::Vector3d::UnitZ());
    ImageF mi, pi, ti;
    ObjectView v = ScoreObjectView(mw, ow, pw, tw, mask, pose, gain, &mi, &pi, &ti);
    v.object = truth.objects[largest].name, v.view = name, v.angle_deg = a;
    out.fig17_objects.push_back(v);
    char cp[96], cm[96];
    std::snprintf(cp, sizeof cp, "planes only: %.1f dB", v.planes_only_psnr_db);
    std::snprintf(cm, sizeof cm, "with objects: %.1f dB", v.psnr_all_db);
    cv::Mat row = SideBySide(ToMat(ti, 1.0), std::string("true, ") + name, SideBySide(ToMat(pi, gain), cp, ToMat(mi, gain), cm), "");
    rows.push_back(row);
  }
  cv::Mat grid;
  cv::vconcat(rows, grid);
  cv::resize(grid, grid, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
  Write(dir / "fig17_objects.png", grid);
  out.pictures.emplace_back(prefix + "fig17_objects.png",
                            "The paper's Fig. 17 for its extinguisher: the largest free-form object (" + truth.objects[largest].name +
                                ") from frontal, left and right lateral viewpoints: the truth, the planes-only model and the model with its "
                                "objects textured from the spherical mosaics; PSNR over the object's pixels.");
}

}  // namespace

std::vector<ObjectView> ScoreObjectTextures(const Dataset& dataset, const ReconFolder& recon, const sim::Scene& truth, double gain,
                                            const ImageSource* photos) {
  std::vector<ObjectView> views;
  if (!dataset.rig.camera || recon.objects.empty()) return views;
  const Eigen::Vector3d untextured = UntexturedColour(recon);  // as the report's model
  const sim::Scene model = ModelScene(recon, untextured), planes_only = ModelScene(recon, untextured, false);
  Renderers gl;
  const PinholeCamera& cam = dataset.rig.camera->camera;
  size_t largest = 0;
  Eigen::Vector3d eyes;
  int n_eyes = 0;
  const sim::Scene model_objects = ModelObjectsMaskScene(model);
  StationObjectViews(dataset, truth, gl.Get(model, cam, 1), gl.Get(model_objects, cam, 1), gl.Get(planes_only, cam, 1), gl.Get(truth, cam, 1),
                     photos, gain, views, nullptr, largest,
                     eyes, n_eyes);
  return views;
}

ObjectView ScoreObjectViewOf(const sim::Scene& model, const sim::Scene& planes_only, const sim::Scene& truth, size_t object,
                             const PinholeCamera& camera, const Eigen::Isometry3d& pose, double gain) {
  if (object >= truth.objects.size()) throw InputError("ScoreObjectViewOf: no object " + std::to_string(object) + " in the true scene");
  const sim::Scene objects = ModelObjectsMaskScene(model), mask_scene = ObjectMaskScene(truth, object);
  const sim::Webcam mw(model, camera, 1), ow(objects, camera, 1), pw(planes_only, camera, 1), tw(truth, camera, 1), mask(mask_scene, camera, 1);
  ObjectView v = ScoreObjectView(mw, ow, pw, tw, mask, pose, gain);
  v.object = truth.objects[object].name;
  return v;
}

ReportFigures WriteReportFigures(const FigureInputs& in, const fs::path& dir, const std::string& prefix) {
  if (!in.recon) throw InputError("report figures: need the reconstruction");
  fs::create_directories(dir);
  ReportFigures out;
  const ReconFolder& r = *in.recon;
  const int W = std::clamp(in.width, 160, 4096);
  const Eigen::AlignedBox3d box = Extent(r.points);
  const double cut = CutHeight(r, box);
  const double gain = in.evaluation && in.evaluation->texture ? in.evaluation->texture->scale : 1.0;
  const bool textured = Textured(r);
  // Textured: a plane without a texture is as black as a texel no photograph saw.
  const sim::Scene model = ModelScene(r, UntexturedColour(r));
  const sim::Scene model_cut = CutModel(model, cut);
  std::optional<sim::Scene> truth_cut;
  if (in.truth) truth_cut = CutTruth(*in.truth, cut);
  auto add = [&](const std::string& name, const cv::Mat& img, const std::string& caption) {
    Write(dir / name, img);
    out.pictures.emplace_back(prefix + name, caption);
  };
  // The model and the truth, side by side, from each station and from above.
  Renderers gl;
  const std::vector<View> views = Views(in, box, W);
  for (const View& v : views) {
    const cv::Mat m = ToMat(gl.Get(v.cutaway ? model_cut : model, v.camera, 2).Render(v.pose), gain);
    cv::Mat t;
    if (in.truth) t = ToMat(gl.Get(v.cutaway ? *truth_cut : *in.truth, v.camera, 2).Render(v.pose), 1.0);
    add("model_" + v.name + ".png", SideBySide(m, "model", t, "true scene"),
        std::string(textured ? "The textured model" : "The model (untextured)") + (in.truth ? " beside the true scene, " : ", ") + v.title +
            (textured ? " (black: no texture there)" : "") + ".");
  }
  const View ob = Oblique(in, box, W);
  add("cloud_" + ob.name + ".png", Cloud(r, ob, cut), "The points coloured by plane (grey: discarded), " + ob.title + ", the ceiling cut away.");
  for (const View& v : views)
    if (v.name == "above") add("cloud_above.png", Cloud(r, v, cut), "The points coloured by plane, from above, the ceiling cut away.");
  add("contours.png", Contours(r, ob), "The contours of the plane regions (the paper's Fig. 14), each plane's number at its centroid.");
  add("table_i.png", TableIChart(r.stats.table_i), "The paper's Table I as a chart: this run beside the paper's numbers.");

  if (in.truth && in.dataset && !r.objects.empty()) {
    const sim::Scene planes_only = ModelScene(r, UntexturedColour(r), false);
    ObjectFigures(in, model, planes_only, gain, gl, dir, prefix, out);
  }
  // The paper's Fig. 17 (with the truth and the stations): the largest textured wall seen from frontal to lateral.
  if (!in.truth || !textured || !in.dataset) return out;
  int wall = -1;
  long long best = 0;
  for (size_t p = 0; p < r.planes.size(); ++p) {
    const PlaneRecord& pr = r.planes[p];
    if (!pr.texture || std::abs(pr.plane.normal.z()) > 0.3) continue;
    if (pr.texture->texels_seen > best) best = pr.texture->texels_seen, wall = static_cast<int>(p);
  }
  if (wall < 0) return out;
  out.fig17_plane = wall;
  const PlaneRecord& pw = r.planes[wall];
  // Its normal toward the stations; the views look at the point of the wall
  // nearest the middle of the stations' cameras, at their height.
  Eigen::Vector3d n = pw.plane.normal.normalized();
  Eigen::Vector3d eye0 = Eigen::Vector3d::Zero();
  int n_st = 0;
  for (const View& v : views)
    if (v.name != "above") eye0 += v.pose.translation(), ++n_st;
  eye0 /= std::max(1, n_st);
  if (n.dot(eye0 - pw.plane.centroid) < 0) n = -n;
  const Eigen::Vector3d target = eye0 - n * (n.dot(eye0) - n.dot(pw.plane.centroid));
  const double dist = std::max(0.5, std::abs(n.dot(eye0 - target)));
  const Eigen::Vector3d along = Eigen::Vector3d::UnitZ().cross(n).normalized();
  // Through the rig's own camera where it has one (its webcams are built once for these views and the stations').
  const PinholeCamera fcam = in.dataset->rig.camera ? in.dataset->rig.camera->camera : Camera(640, 480, 60 * kDeg);
  const sim::Webcam& mcam = gl.Get(model, fcam, 1);
  const sim::Webcam& tcam = gl.Get(*in.truth, fcam, 1);
  std::vector<ViewAgreement> sweep, stations;
  std::vector<cv::Mat> strip;
  for (int a = 0; a <= 75; a += 15) {
    // On a circle about the target, level, turned `a` from the normal; looking at the target.
    const Eigen::Vector3d eye = target + dist * (std::cos(a * kDeg) * n + std::sin(a * kDeg) * along);
    const Eigen::Isometry3d pose = LookAt(eye, target, Eigen::Vector3d::UnitZ());
    const ImageF mi = mcam.Render(pose), ti = tcam.Render(pose);
    ViewAgreement g = Agreement(mi, gain, ti);
    g.view = a == 0 ? "frontal" : std::to_string(a) + " deg", g.angle_deg = a;
    sweep.push_back(g);
    char cap[96];
    std::snprintf(cap, sizeof cap, "%s: %.1f dB, SSIM %.2f", g.view.c_str(), g.psnr_db, g.ssim);
    strip.push_back(SideBySide(ToMat(mi, gain), cap, ToMat(ti, 1.0), "true"));
  }
  for (const Station& st : in.dataset->stations) {
    // The station's own photographs' viewpoint nearest the wall's normal.
    if (!in.dataset->rig.camera) break;
    double best_cos = -2;
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    for (const CameraShot& s : st.shots) {
      const Eigen::Isometry3d p = WorldFromCamera(in.dataset->rig, st, s);
      const double c = -p.linear().col(2).dot(n);
      if (c > best_cos) best_cos = c, pose = p;
    }
    if (best_cos < 0) continue;
    const PinholeCamera& pc = in.dataset->rig.camera->camera;
    ViewAgreement g = Agreement(gl.Get(model, pc, 1).Render(pose), gain, gl.Get(*in.truth, pc, 1).Render(pose));
    g.view = st.name, g.angle_deg = std::acos(std::clamp(best_cos, -1.0, 1.0)) / kDeg;
    stations.push_back(g);
  }
  out.fig17 = sweep;
  out.fig17.insert(out.fig17.end(), stations.begin(), stations.end());
  add("fig17.png", Fig17Plot(sweep, stations),
      "The paper's Fig. 17 as a measurement: PSNR and SSIM of the textured model rendered against the true scene, plane " + std::to_string(wall) +
          " seen from frontal to lateral (and from the stations' photographs nearest its normal).");
  cv::Mat grid;
  std::vector<cv::Mat> rows;
  for (size_t i = 0; i < strip.size(); i += 2) {
    cv::Mat row = strip[i];
    if (i + 1 < strip.size()) {
      cv::Mat pad(row.rows, 12, CV_8UC3, cv::Scalar(255, 255, 255));
      cv::hconcat(std::vector<cv::Mat>{row, pad, strip[i + 1]}, row);
    }
    rows.push_back(row);
  }
  for (auto& row : rows)
    if (row.cols < rows.front().cols) cv::copyMakeBorder(row, row, 0, 0, 0, rows.front().cols - row.cols, cv::BORDER_CONSTANT, cv::Scalar(255, 255, 255));
  cv::vconcat(rows, grid);
  cv::resize(grid, grid, cv::Size(), 0.5, 0.5, cv::INTER_AREA);  // thumbnails: the measurements are in the table
  add("fig17_views.png", grid, "The views of Fig. 17: the model (left of each pair, black where it has no texture) and the truth.");
  return out;
}

std::optional<std::pair<std::string, std::string>> WriteSphereFigure(const Reconstruction& r, const fs::path& dir,
                                                                     const std::string& prefix) {
  for (size_t k = 0; k < r.object_meshes.size(); ++k) {  // the objects are largest first
    const ObjectMesh& mesh = r.object_meshes[k];
    if (mesh.triangles.empty()) continue;
    const int grid = mesh.stations.front();
    const SphereMosaic* sphere = nullptr;
    for (size_t s = 0; s < r.spheres.size(); ++s)
      if (r.sphere_station[s] == grid) sphere = &r.spheres[s];
    if (!sphere) continue;
    // The object's vertices of that station on the mosaic's grid, and the crop around them.
    std::vector<Eigen::Vector2d> at;
    for (size_t t = 0; t < mesh.triangles.size(); ++t)
      if (mesh.triangle_station[t] == grid)
        for (int c = 0; c < 3; ++c) at.push_back(sphere->GridOf(r.cloud.points[mesh.vertices[mesh.triangles[t][c]]]));
    Eigen::AlignedBox2d box;
    for (const auto& g : at) box.extend(g);
    if (box.isEmpty() || box.sizes().maxCoeff() > sphere->rgb.width / 2.0) continue;  // across the seam: not this one
    const Eigen::Vector2d margin = 0.3 * box.sizes() + Eigen::Vector2d::Constant(8);
    const int x0 = std::max(0, static_cast<int>(box.min().x() - margin.x())), y0 = std::max(0, static_cast<int>(box.min().y() - margin.y()));
    const int x1 = std::min(sphere->rgb.width - 1, static_cast<int>(box.max().x() + margin.x()));
    const int y1 = std::min(sphere->rgb.height - 1, static_cast<int>(box.max().y() + margin.y()));
    if (x1 <= x0 || y1 <= y0) continue;
    // Brightness: the crop's 99th percentile to white, as a display gamma of 2.2.
    std::vector<float> lum;
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x)
        if (sphere->mask.at(x, y)) lum.push_back(std::max({sphere->rgb.at(x, y, 0), sphere->rgb.at(x, y, 1), sphere->rgb.at(x, y, 2)}));
    float white = 1;
    if (!lum.empty()) {
      std::nth_element(lum.begin(), lum.begin() + lum.size() * 99 / 100, lum.end());
      white = std::max(1e-3f, lum[lum.size() * 99 / 100]);
    }
    // Side by side: the mosaic alone, and with the points; each about 560 pixels tall.
    const int cw = x1 - x0 + 1, ch = y1 - y0 + 1;
    const int scale = std::max(2, static_cast<int>(std::ceil(560.0 / std::max(cw, ch))));
    const int gap = 8;
    cv::Mat img(ch * scale, 2 * cw * scale + gap, CV_8UC3, cv::Scalar(255, 255, 255));
    for (int y = 0; y < ch * scale; ++y)
      for (int x = 0; x < cw * scale; ++x) {
        const int sx = x0 + x / scale, sy = y0 + y / scale;
        cv::Vec3b px;
        for (int c = 0; c < 3; ++c)
          px[2 - c] = sphere->mask.at(sx, sy) ? static_cast<uint8_t>(std::lround(255 * std::pow(std::clamp(sphere->rgb.at(sx, sy, c) / white, 0.0f, 1.0f), 1 / 2.2f))) : 0;
        img.at<cv::Vec3b>(y, x) = px;
        img.at<cv::Vec3b>(y, x + cw * scale + gap) = px;
      }
    for (const auto& g : at)
      cv::circle(img, cv::Point(static_cast<int>((g.x() - x0) * scale) + cw * scale + gap, static_cast<int>((g.y() - y0) * scale)),
                 std::max(1, scale / 4), cv::Scalar(255, 255, 0), cv::FILLED);
    fs::create_directories(dir);
    Image8 out(img.cols, img.rows, 3);
    for (int y = 0; y < img.rows; ++y)
      for (int x = 0; x < img.cols; ++x)
        for (int c = 0; c < 3; ++c) out.at(x, y, c) = img.at<cv::Vec3b>(y, x)[2 - c];
    WriteImage(dir / "fig8.png", out);
    char caption[400];
    std::snprintf(caption, sizeof caption,
                  "The paper's Fig. 8: object %zu's image on station %s's sphere (left) and its points on it (right: cyan, %zu vertices of its mesh) "
                  "(the spherical mosaic, theta across, phi up; %.2f mrad a pixel)",
                  k, sphere->station.c_str(), mesh.vertices.size(), 1000 * sphere->dtheta);
    return std::pair{prefix + "fig8.png", std::string(caption)};
  }
  return std::nullopt;
}

std::string FiguresMarkdown(const ReportFigures& f, double psnr_floor_db, double ssim_floor) {
  std::string md = "## Figures\n\n";
  for (const auto& [file, caption] : f.pictures) md += caption + "\n\n![" + caption + "](" + file + ")\n\n";
  if (!f.fig17.empty()) {
    char b[256];
    md += "### The paper's Fig. 17: rendered views against the truth\n\n";
    md += "Plane " + std::to_string(f.fig17_plane) +
          " (the largest textured wall) rendered from the model and from the true scene; PSNR and SSIM over the pixels the model's "
          "texture covers, after the model's one brightness scale.\n\n| view | angle to the normal | coverage | PSNR | SSIM |\n|---|---|---|---|---|\n";
    for (const ViewAgreement& v : f.fig17) {
      std::snprintf(b, sizeof b, "| %s | %.0f deg | %.0f%% | %s%.2f dB%s | %s%.3f%s |\n", v.view.c_str(), v.angle_deg, 100 * v.coverage,
                    v.psnr_db < psnr_floor_db ? "**" : "", v.psnr_db, v.psnr_db < psnr_floor_db ? " (under the floor)**" : "",
                    v.ssim < ssim_floor ? "**" : "", v.ssim, v.ssim < ssim_floor ? " (under the floor)**" : "");
      md += b;
    }
    std::snprintf(b, sizeof b, "\nFloors as for the textures: PSNR at least %.0f dB, SSIM at least %.2f.\n\n", psnr_floor_db, ssim_floor);
    md += b;
  }
  if (!f.object_views.empty()) {
    char b[400];
    md += "### The free-form objects' textures\n\n";
    md += "Each true free-form object rendered from the model (its mesh textured from the spherical mosaic) and from the true scene, "
          "through the webcam from each station's photograph that sees it best; the texture's PSNR and SSIM over the object's interior "
          "(2 pixels in from its true outline) where one of the model's objects covers it at the true surface's depth (within 3 cm; "
          "1 pixel in from their own outlines; the objects' meshes are drawn from their front only, the side their station saw; "
          "floors: PSNR at least 28 dB, SSIM at least 0.85), and over all its pixels (uncovered ones black) against the planes-only model. "
          "The photograph's own: the photograph the view is the pose of, against the truth over the same pixels after its own best "
          "brightness scale (one photograph's sensor noise and antialiasing against the truth's render; the texture, blended from "
          "several, can do better).\n\n"
          "| object | view | pixels | covered | PSNR | SSIM | the photograph's own: PSNR, SSIM | all pixels: with objects | planes only |\n"
          "|---|---|---:|---:|---:|---:|---:|---:|---:|\n";
    int uncovered = 0;
    for (const ObjectView& v : f.object_views) {
      if (!v.Scored()) {  // (almost) nothing of the model's objects there: no texture to score
        ++uncovered;
        std::snprintf(b, sizeof b, "| %s | %s | %lld | %.0f%% | not scored: %lld pixels | | | %.2f dB | %.2f dB |\n", v.object.c_str(),
                      v.view.c_str(), v.pixels, 100 * v.coverage, v.scored_pixels, v.psnr_all_db, v.planes_only_psnr_db);
      } else {
        char own[64] = "";
        if (std::isfinite(v.photo_psnr_db)) std::snprintf(own, sizeof own, "%.2f dB, %.3f", v.photo_psnr_db, v.photo_ssim);
        std::snprintf(b, sizeof b, "| %s | %s | %lld | %.0f%% | %s%.2f dB%s | %s%.3f%s | %s | %.2f dB | %.2f dB |\n", v.object.c_str(), v.view.c_str(),
                      v.pixels, 100 * v.coverage, v.psnr_db < 28 ? "**" : "", v.psnr_db, v.psnr_db < 28 ? " (under the floor)**" : "",
                      v.ssim < 0.85 ? "**" : "", v.ssim, v.ssim < 0.85 ? " (under the floor)**" : "", own, v.psnr_all_db, v.planes_only_psnr_db);
      }
      md += b;
    }
    if (uncovered)
      md += "\n" + std::to_string(uncovered) +
            " of these views show fewer than " + std::to_string(ObjectView::kMinScoredPixels) +
            " pixels of the model's objects at the true object's surface (the scanner did not reach it from the stations, or "
            "only its other side, which the model's one-sided meshes do not show from here): their loss is in the all-pixels "
            "scores and the F-scores, not the texture's.\n";
    md += "\n";
  }
  if (!f.fig17_objects.empty()) {
    char b[400];
    md += "### The paper's Fig. 17 for the extinguisher: the model with objects against the planes-only model\n\n"
          "| object | view | pixels | with objects: PSNR | SSIM | planes only: PSNR | SSIM | better |\n|---|---|---:|---:|---:|---:|---:|---|\n";
    for (const ObjectView& v : f.fig17_objects) {
      const bool better = v.psnr_all_db > v.planes_only_psnr_db;
      std::snprintf(b, sizeof b, "| %s | %s | %lld | %.2f dB | %.3f | %.2f dB | %.3f | %s |\n", v.object.c_str(), v.view.c_str(), v.pixels,
                    v.psnr_all_db, v.ssim_all, v.planes_only_psnr_db, v.planes_only_ssim, better ? "yes" : "**no**");
      md += b;
    }
    md += "\n";
  }
  return md;
}

}  // namespace envrecon::eval
