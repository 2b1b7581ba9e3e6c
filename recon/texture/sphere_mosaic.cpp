#include "recon/texture/sphere_mosaic.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>

#include "recon/base/error.h"
#include "recon/base/parallel.h"
#include "recon/texture/mosaic.h"

namespace envrecon {

namespace {

constexpr double kPi = std::numbers::pi;

double Wrap2Pi(double a) {  // into [0, 2 pi)
  a = std::fmod(a, 2 * kPi);
  return a < 0 ? a + 2 * kPi : a;
}

double WrapPi(double a) {  // into (-pi, pi]
  a = Wrap2Pi(a + kPi) - kPi;
  return a <= -kPi ? a + 2 * kPi : a;
}

Eigen::Vector3f Bilinear(const Image8& img, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const int x1 = std::min(x0 + 1, img.width - 1), y1 = std::min(y0 + 1, img.height - 1);
  const float ax = static_cast<float>(x - x0), ay = static_cast<float>(y - y0);
  Eigen::Vector3f out;
  for (int k = 0; k < 3; ++k) {
    const int c = std::min(k, img.channels - 1);
    const float a = img.at(x0, y0, c) + ax * (img.at(x1, y0, c) - img.at(x0, y0, c));
    const float b = img.at(x0, y1, c) + ax * (img.at(x1, y1, c) - img.at(x0, y1, c));
    out[k] = (a + ay * (b - a)) / 255.0f;
  }
  return out;
}

// Where one photograph lies on the grid: its rows and (wrapping) columns.
struct Footprint {
  double phi_lo = 0, phi_hi = 0;
  int row0 = 0, row1 = -1;            // phi_hi's row to phi_lo's
  double theta_lo = 0, theta_hi = 0;  // an arc, theta_lo <= theta_hi (unwrapped)
  bool all_theta = false;             // it holds a pole
};

}  // namespace

void SphereMosaicOptions::Check() const {
  if (!(radius_px >= 0 && radius_px <= 1e6)) throw OptionError("sphere.radius_px must be in [0, 1e6] (0: the focal length)");
  if (!(theta_step > 0 && theta_step <= 1000) || !(phi_step > 0 && phi_step <= 1000))
    throw OptionError("sphere.theta_step and sphere.phi_step must be in (0, 1000]");
  if (!(border_px >= 0 && border_px < 100)) throw OptionError("sphere.border_px must be in [0, 100)");
  if (max_side_px < 16 || max_side_px > 32768) throw OptionError("sphere.max_side_px must be in [16, 32768]");
  if (threads < 0 || threads > 256) throw OptionError("sphere.threads must be in [0, 256]");
}

Eigen::Vector2d SphereAngles(const Eigen::Vector3d& d) {
  return {std::atan2(d.y(), d.x()), std::atan2(d.z(), std::hypot(d.x(), d.y()))};
}

Eigen::Vector3d SphereDirection(double theta, double phi) {
  return {std::cos(phi) * std::cos(theta), std::cos(phi) * std::sin(theta), std::sin(phi)};
}

Eigen::Vector3d SphereMosaic::Direction(double i, double j) const {
  return world_from_sphere.linear() * SphereDirection(theta_max - i * dtheta, phi_max - j * dphi);
}

Eigen::Vector2d SphereMosaic::GridOf(const Eigen::Vector3d& x) const {
  const Eigen::Vector2d a = SphereAngles(world_from_sphere.inverse() * x);
  return {Wrap2Pi(theta_max - a.x()) / dtheta, (phi_max - a.y()) / dphi};
}

Eigen::Vector2d SphereMosaic::St(const Eigen::Vector3d& x) const {
  const Eigen::Vector2d g = GridOf(x);
  return {g.x() / rgb.width, g.y() / rgb.height};
}

bool SphereMosaic::Sample(const Eigen::Vector3d& d, Eigen::Vector3f& out) const {
  const Eigen::Vector2d a = SphereAngles(world_from_sphere.linear().transpose() * d);
  const double gx = Wrap2Pi(theta_max - a.x()) / dtheta - 0.5, gy = (phi_max - a.y()) / dphi - 0.5;  // pixel centres at integers
  const int x0 = static_cast<int>(std::floor(gx)), y0 = static_cast<int>(std::floor(gy));
  const bool full = FullCircle();
  if (y0 < 0 || y0 + 1 >= rgb.height || (!full && (x0 < 0 || x0 + 1 >= rgb.width))) return false;
  const auto col = [&](int x) { return full ? (x % rgb.width + rgb.width) % rgb.width : x; };
  const int xa = col(x0), xb = col(x0 + 1);
  if (!mask.at(xa, y0) || !mask.at(xb, y0) || !mask.at(xa, y0 + 1) || !mask.at(xb, y0 + 1)) return false;
  const float ax = static_cast<float>(gx - x0), ay = static_cast<float>(gy - y0);
  for (int c = 0; c < 3; ++c) {
    const float top = rgb.at(xa, y0, c) + ax * (rgb.at(xb, y0, c) - rgb.at(xa, y0, c));
    const float bottom = rgb.at(xa, y0 + 1, c) + ax * (rgb.at(xb, y0 + 1, c) - rgb.at(xa, y0 + 1, c));
    out[c] = top + ay * (bottom - top);
  }
  return true;
}

bool SphereMosaic::Occluded(const Eigen::Vector3d& x, double tolerance) const {
  if (depth.empty()) return false;
  const double r = (x - world_from_sphere.translation()).norm();
  const Eigen::Vector2d g = GridOf(x);
  if (!(g.y() >= 0) || !(g.x() >= 0)) return false;
  const int i = static_cast<int>(g.x()) / depth_factor, j = static_cast<int>(g.y()) / depth_factor;
  if (j >= depth.height) return false;
  if (i >= depth.width) return FullCircle() && depth.at(i % depth.width, j) < r - tolerance;
  return depth.at(i, j) < r - tolerance;
}

bool SphereMosaic::Seen(const Eigen::Vector3d& x) const {
  const Eigen::Vector2d g = GridOf(x);
  if (!(g.y() >= 0) || !(g.x() >= 0)) return false;
  const int i = static_cast<int>(g.x()), j = static_cast<int>(g.y());
  if (j >= mask.height) return false;
  if (i >= mask.width) return FullCircle() && mask.at(i % mask.width, j);
  return mask.at(i, j) != 0;
}

Image8 SphereMosaic::Rgba() const { return ToRgba8(rgb, mask); }

SphereMosaic StitchSphere(const std::vector<TextureView>& views, const std::vector<int>& station_views,
                          const std::vector<double>& gains, const Eigen::Vector3d& forward,
                          const SphereMosaicOptions& o, const std::vector<Eigen::Vector3d>& scene_points,
                          const std::string& station) {
  o.Check();
  const auto start = std::chrono::steady_clock::now();
  const std::string where = "spherical mosaic" + (station.empty() ? std::string() : " of station " + station);
  if (station_views.empty()) throw OptionError(where + ": no photographs");
  for (int k : station_views)
    if (k < 0 || static_cast<size_t>(k) >= views.size() || !views[k].image)
      throw OptionError(where + ": photograph " + std::to_string(k) + " is not among the " + std::to_string(views.size()) + " given");
  if (!gains.empty() && gains.size() != views.size()) throw OptionError(where + ": " + std::to_string(gains.size()) + " gains for " + std::to_string(views.size()) + " photographs");
  SphereMosaic m;
  m.station = station;
  m.views = station_views;
  // The frame: centred on the optical centres, z up, x the forward axis made horizontal.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (int k : station_views) centre += views[k].world_from_camera.translation();
  centre /= static_cast<double>(station_views.size());
  Eigen::Vector3d x = forward - forward.z() * Eigen::Vector3d::UnitZ();
  if (!(x.norm() > 1e-9)) x = Eigen::Vector3d::UnitX();
  x.normalize();
  Eigen::Matrix3d rot;
  rot.col(0) = x, rot.col(2) = Eigen::Vector3d::UnitZ(), rot.col(1) = Eigen::Vector3d::UnitZ().cross(x);
  m.world_from_sphere.linear() = rot;
  m.world_from_sphere.translation() = centre;
  const PinholeCamera& cam0 = views[station_views.front()].camera;
  m.radius_px = o.radius_px > 0 ? o.radius_px : cam0.fx;
  double dtheta = o.theta_step / m.radius_px, dphi = o.phi_step / m.radius_px;

  // Each photograph's extent on the sphere, from its border.
  std::vector<Eigen::Matrix3d> sphere_to_camera(views.size());
  std::vector<Footprint> feet(views.size());
  double phi_lo = kPi / 2, phi_hi = -kPi / 2;
  constexpr int kBins = 720;
  std::vector<uint8_t> covered(kBins, 0);
  for (int k : station_views) {
    const TextureView& v = views[k];
    sphere_to_camera[k] = v.world_from_camera.linear().transpose() * rot;
    const Eigen::Matrix3d cam_to_sphere = sphere_to_camera[k].transpose();
    Footprint& f = feet[k];
    double lo = kPi / 2, hi = -kPi / 2, tmin = 0, tmax = 0;
    const Eigen::Vector2d centre_angles = SphereAngles(cam_to_sphere * Eigen::Vector3d::UnitZ());
    constexpr int kSide = 32;
    for (int s = 0; s <= 4 * kSide; ++s) {
      const int e = s / kSide, q = s % kSide;
      const double t = double(q) / kSide, W = v.camera.width - 1, H = v.camera.height - 1;
      const Eigen::Vector2d px = e == 0 ? Eigen::Vector2d(t * W, 0) : e == 1 ? Eigen::Vector2d(W, t * H)
                               : e == 2 ? Eigen::Vector2d((1 - t) * W, H) : Eigen::Vector2d(0, (1 - t) * H);
      const Eigen::Vector2d a = SphereAngles(cam_to_sphere * v.camera.Ray(px));
      lo = std::min(lo, a.y()), hi = std::max(hi, a.y());
      const double rel = WrapPi(a.x() - centre_angles.x());
      tmin = std::min(tmin, rel), tmax = std::max(tmax, rel);
    }
    // A pole inside the photograph: every theta, and phi to the pole.
    for (int pole : {1, -1}) {
      Eigen::Vector2d px;
      if (v.camera.Project(sphere_to_camera[k] * Eigen::Vector3d(0, 0, pole), px) && px.x() >= 0 && px.y() >= 0 &&
          px.x() <= v.camera.width - 1 && px.y() <= v.camera.height - 1) {
        f.all_theta = true;
        (pole > 0 ? hi : lo) = pole * kPi / 2;
      }
    }
    const double margin = 2 * std::max(dtheta, dphi);
    f.theta_lo = centre_angles.x() + tmin - margin, f.theta_hi = centre_angles.x() + tmax + margin;
    if (f.theta_hi - f.theta_lo >= 2 * kPi) f.all_theta = true;
    lo -= margin, hi += margin;
    phi_lo = std::min(phi_lo, lo), phi_hi = std::max(phi_hi, hi);
    // Mark the theta bins it covers.
    if (f.all_theta) std::fill(covered.begin(), covered.end(), 1);
    else
      for (double t = f.theta_lo; t <= f.theta_hi; t += 2 * kPi / kBins / 2)
        covered[std::min(kBins - 1, static_cast<int>(Wrap2Pi(t) / (2 * kPi) * kBins))] = 1;
    f.phi_lo = lo, f.phi_hi = hi;
  }
  phi_lo = std::max(phi_lo, -kPi / 2), phi_hi = std::min(phi_hi, kPi / 2);
  // theta: the covered arc, the complement of the widest gap (the whole circle without one).
  int gap_start = -1, gap_len = 0;
  const int first = static_cast<int>(std::find(covered.begin(), covered.end(), 1) - covered.begin());
  for (int b = first + 1, len = 0; b <= first + kBins; ++b) {  // circularly, from a covered bin
    if (!covered[b % kBins]) {
      ++len;
      continue;
    }
    if (len > gap_len) gap_len = len, gap_start = (b - len) % kBins;
    len = 0;
  }
  const bool full = gap_len == 0;
  double theta_span;
  if (full) {
    theta_span = 2 * kPi;
    m.theta_max = kPi;
  } else {
    // The arc runs from the gap's end to its start (increasing theta).
    const double arc_lo = (gap_start + gap_len) * 2 * kPi / kBins;
    theta_span = (kBins - gap_len) * 2 * kPi / kBins;
    m.theta_max = WrapPi(arc_lo + theta_span);
    if (m.theta_max <= -kPi + 1e-12) m.theta_max = kPi;
  }
  m.phi_max = phi_hi;
  int w = std::max(1, static_cast<int>(std::ceil(theta_span / dtheta)));
  int h = std::max(1, static_cast<int>(std::ceil((phi_hi - phi_lo) / dphi)));
  if (std::max(w, h) > o.max_side_px) {
    const double s = double(std::max(w, h)) / o.max_side_px;
    dtheta *= s, dphi *= s;
    w = std::max(1, static_cast<int>(std::ceil(theta_span / dtheta)));
    h = std::max(1, static_cast<int>(std::ceil((phi_hi - phi_lo) / dphi)));
  }
  if (full) dtheta = 2 * kPi / w;  // the columns close the circle exactly
  m.dtheta = dtheta, m.dphi = dphi;
  for (int k : station_views) {
    Footprint& f = feet[k];
    f.row0 = std::max(0, static_cast<int>(std::floor((m.phi_max - f.phi_hi) / dphi)));
    f.row1 = std::min(h - 1, static_cast<int>(std::ceil((m.phi_max - f.phi_lo) / dphi)));
  }

  // The depth of each direction, from the scan's points: their least range
  // on a grid of cells about half a degree, holes filled from their
  // neighbours, then the median.
  const int factor = std::max(1, static_cast<int>(std::lround((0.5 * kPi / 180) / std::max(dtheta, dphi))));
  const int dw = (w + factor - 1) / factor, dh = (h + factor - 1) / factor;
  std::vector<float> depth;
  if (!scene_points.empty()) {
    constexpr float kNone = std::numeric_limits<float>::infinity();
    depth.assign(static_cast<size_t>(dw) * dh, kNone);
    for (const Eigen::Vector3d& p : scene_points) {
      const Eigen::Vector3d q = p - centre;
      const double r = q.norm();
      if (!(r > 1e-6) || !std::isfinite(r)) continue;
      const Eigen::Vector2d g = m.GridOf(p);
      const int ci = static_cast<int>(g.x()) / factor, cj = static_cast<int>(std::floor(g.y())) / factor;
      if (g.y() < 0 || ci < 0 || ci >= dw || cj >= dh) continue;
      float& d = depth[static_cast<size_t>(cj) * dw + ci];
      d = std::min(d, static_cast<float>(r));
    }
    m.depth = ImageF(dw, dh, 1);
    m.depth.data = depth;
    m.depth_factor = factor;
    std::vector<float> filled = depth;
    for (int pass = 0; pass < 8; ++pass) {
      bool any = false;
      for (int j = 0; j < dh; ++j)
        for (int i = 0; i < dw; ++i) {
          if (depth[static_cast<size_t>(j) * dw + i] != kNone) continue;
          float best = kNone;
          for (int b = -1; b <= 1; ++b)
            for (int a = -1; a <= 1; ++a) {
              int ii = i + a;
              const int jj = j + b;
              if (jj < 0 || jj >= dh) continue;
              if (full) ii = (ii + dw) % dw;
              else if (ii < 0 || ii >= dw) continue;
              best = std::min(best, depth[static_cast<size_t>(jj) * dw + ii]);
            }
          filled[static_cast<size_t>(j) * dw + i] = best;
          any = any || best != kNone;
        }
      depth = filled;
      if (!any) break;
    }
    std::vector<float> known;
    for (float d : depth)
      if (d != kNone) known.push_back(d);
    if (known.empty()) depth.clear();
    else {
      std::nth_element(known.begin(), known.begin() + known.size() / 2, known.end());
      const float median = known[known.size() / 2];
      for (float& d : depth)
        if (d == kNone) d = median;
    }
  }

  m.rgb = ImageF(w, h, 3);
  m.mask = Image8(w, h, 1);
  const double W = cam0.width, H = cam0.height;
  auto row = [&](int j) {
    std::vector<int> rows_views;
    for (int k : station_views)
      if (j >= feet[k].row0 && j <= feet[k].row1) rows_views.push_back(k);
    const double phi = m.phi_max - (j + 0.5) * dphi;
    for (int i = 0; i < w; ++i) {
      const double theta = m.theta_max - (i + 0.5) * dtheta;
      const Eigen::Vector3d ds = SphereDirection(theta, phi);
      const double range = depth.empty() ? 0.0 : depth[static_cast<size_t>(j / factor) * dw + i / factor];
      Eigen::Vector3f sum = Eigen::Vector3f::Zero();
      double wsum = 0;
      for (int k : rows_views) {
        const Footprint& f = feet[k];
        if (!f.all_theta) {
          const double rel = Wrap2Pi(theta - f.theta_lo);
          if (rel > f.theta_hi - f.theta_lo) continue;
        }
        const TextureView& v = views[k];
        Eigen::Vector3d pc;
        if (range > 0) pc = v.world_from_camera.inverse() * (centre + range * (rot * ds));
        else pc = sphere_to_camera[k] * ds;
        Eigen::Vector2d px;
        if (pc.z() <= 1e-9 || !v.camera.Project(pc, px)) continue;
        if (px.x() < o.border_px || px.y() < o.border_px || px.x() > W - 1 - o.border_px || px.y() > H - 1 - o.border_px) continue;
        const double wt = PyramidWeight(px.x(), px.y(), v.camera.width, v.camera.height);  // eq. 14
        if (!(wt > 0)) continue;
        const double gain = gains.empty() ? 1.0 : gains[k];
        sum += static_cast<float>(wt / gain) * Bilinear(*v.image, px.x(), px.y());
        wsum += wt;
      }
      if (wsum > 0) {
        for (int c = 0; c < 3; ++c) m.rgb.at(i, j, c) = static_cast<float>(sum[c] / wsum);
        m.mask.at(i, j) = 255;
      }
    }
  };
  ParallelFor(static_cast<size_t>(h), ThreadCount(o.threads), 4, [&](size_t begin, size_t end, int) {
    for (size_t j = begin; j < end; ++j) row(static_cast<int>(j));
  });
  m.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return m;
}

}  // namespace envrecon
