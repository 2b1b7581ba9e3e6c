#include "recon/texture/texture.h"

#include <Eigen/Dense>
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

// The model's depth (camera z) over one photograph's field of view, on a
// grid in undistorted normalised coordinates (x/z, y/z): a pinhole image,
// where the model's triangles stay triangles, `div` times coarser than the
// photograph at its centre.
struct DepthBuffer {
  int w = 0, h = 0;
  double x0 = 0, y0 = 0, step = 1;
  std::vector<float> z;
  float At(const Eigen::Vector3d& pc) const {
    const int x = static_cast<int>(std::floor((pc.x() / pc.z() - x0) / step)), y = static_cast<int>(std::floor((pc.y() / pc.z() - y0) / step));
    if (x < 0 || y < 0 || x >= w || y >= h) return std::numeric_limits<float>::infinity();
    return z[static_cast<size_t>(y) * w + x];
  }
};

constexpr double kNear = 0.05;  // m: geometry nearer than this to the camera is clipped away

// Rasterises every region triangle of the model, clipped at z = kNear,
// depth interpolated as 1/z (linear on a pinhole image).
DepthBuffer BuildDepth(const std::vector<PlaneRegions>& regions, const std::vector<Eigen::Vector3d>& occluders,
                       double occluder_radius, const TextureView& view, int div) {
  const PinholeCamera& cam = view.camera;
  DepthBuffer d;
  double xmin = 1e9, xmax = -1e9, ymin = 1e9, ymax = -1e9;
  auto extend = [&](double px, double py) {
    const Eigen::Vector3d r = cam.Ray({px, py});
    xmin = std::min(xmin, r.x()), xmax = std::max(xmax, r.x()), ymin = std::min(ymin, r.y()), ymax = std::max(ymax, r.y());
  };
  for (int x = 0; x <= cam.width; x += 8) extend(x - 0.5, -0.5), extend(x - 0.5, cam.height - 0.5);
  for (int y = 0; y <= cam.height; y += 8) extend(-0.5, y - 0.5), extend(cam.width - 0.5, y - 0.5);
  d.step = div / cam.fx;
  d.x0 = xmin - d.step, d.y0 = ymin - d.step;
  d.w = static_cast<int>(std::ceil((xmax - xmin) / d.step)) + 2;
  d.h = static_cast<int>(std::ceil((ymax - ymin) / d.step)) + 2;
  d.z.assign(static_cast<size_t>(d.w) * d.h, std::numeric_limits<float>::infinity());
  const Eigen::Isometry3d camera_from_world = view.world_from_camera.inverse();
  std::vector<Eigen::Vector3d> poly, clipped, s;
  for (const PlaneRegions& pr : regions)
    for (const PlaneRegion& r : pr.regions)
      for (const Eigen::Vector3i& t : r.mesh_triangles) {
        poly = {camera_from_world * r.mesh_vertices[t[0]], camera_from_world * r.mesh_vertices[t[1]],
                camera_from_world * r.mesh_vertices[t[2]]};
        // Sutherland-Hodgman against z >= kNear.
        clipped.clear();
        for (size_t k = 0; k < poly.size(); ++k) {
          const Eigen::Vector3d &a = poly[k], &b = poly[(k + 1) % poly.size()];
          const bool ia = a.z() >= kNear, ib = b.z() >= kNear;
          if (ia) clipped.push_back(a);
          if (ia != ib) clipped.push_back(a + (b - a) * ((kNear - a.z()) / (b.z() - a.z())));
        }
        if (clipped.size() < 3) continue;
        s.clear();  // (column, row, 1/z) on the buffer
        for (const auto& p : clipped) s.emplace_back((p.x() / p.z() - d.x0) / d.step - 0.5, (p.y() / p.z() - d.y0) / d.step - 0.5, 1.0 / p.z());
        for (size_t k = 1; k + 1 < s.size(); ++k) {
          const Eigen::Vector3d &a = s[0], &b = s[k], &c = s[k + 1];
          const double area = (b.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (b.y() - a.y());
          if (std::abs(area) < 1e-12) continue;
          const int x0 = std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}))));
          const int x1 = std::min(d.w - 1, static_cast<int>(std::ceil(std::max({a.x(), b.x(), c.x()}))));
          const int y0 = std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}))));
          const int y1 = std::min(d.h - 1, static_cast<int>(std::ceil(std::max({a.y(), b.y(), c.y()}))));
          for (int y = y0; y <= y1; ++y)
            for (int x = x0; x <= x1; ++x) {
              const double w0 = ((b.x() - x) * (c.y() - y) - (c.x() - x) * (b.y() - y)) / area;
              const double w1 = ((c.x() - x) * (a.y() - y) - (a.x() - x) * (c.y() - y)) / area;
              const double w2 = 1 - w0 - w1;
              if (w0 < 0 || w1 < 0 || w2 < 0) continue;
              const double inv_z = std::max(1e-6, w0 * a.z() + w1 * b.z() + w2 * c.z());
              float& z = d.z[static_cast<size_t>(y) * d.w + x];
              z = std::min(z, static_cast<float>(1.0 / inv_z));
            }
        }
      }
  // Occluding points: discs facing the camera.
  for (const Eigen::Vector3d& q : occluders) {
    const Eigen::Vector3d p = camera_from_world * q;
    if (p.z() < kNear) continue;
    const double cx = (p.x() / p.z() - d.x0) / d.step, cy = (p.y() / p.z() - d.y0) / d.step;
    const double rad = occluder_radius / p.z() / d.step;
    const int x0 = std::max(0, static_cast<int>(std::floor(cx - rad))), x1 = std::min(d.w - 1, static_cast<int>(std::ceil(cx + rad)));
    const int y0 = std::max(0, static_cast<int>(std::floor(cy - rad))), y1 = std::min(d.h - 1, static_cast<int>(std::ceil(cy + rad)));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        if ((x + 0.5 - cx) * (x + 0.5 - cx) + (y + 0.5 - cy) * (y + 0.5 - cy) > (rad + 0.5) * (rad + 0.5)) continue;
        float& z = d.z[static_cast<size_t>(y) * d.w + x];
        z = std::min(z, static_cast<float>(p.z()));
      }
  }
  return d;
}

// The texel grid of one plane over its regions' bounding box, with the
// texels inside a region (outer ring minus holes, even-odd rule).
struct TexelGrid {
  PlaneTexture tex;
  Eigen::Vector3d normal;
  double d = 0;
  std::vector<uint8_t> inside;
};

TexelGrid MakeGrid(int p, const Plane& plane, const PlaneRegions& pr, const TextureOptions& o) {
  TexelGrid g;
  g.normal = plane.normal;
  g.d = plane.d;
  Eigen::Vector3d u, v;
  PlaneBasis(plane.normal, u, v);
  // Rows run down a wall: v downward where the plane is not horizontal.
  if (v.z() > 0) v = -v, u = -u;
  std::vector<std::vector<Eigen::Vector2d>> rings;
  Eigen::Vector2d lo(1e18, 1e18), hi(-1e18, -1e18);
  const Eigen::Vector3d c = plane.normal * plane.d;
  for (const PlaneRegion& r : pr.regions) {
    rings.emplace_back();
    for (const auto& q : r.outer) rings.back().emplace_back((q - c).dot(u), (q - c).dot(v));
    for (const auto& hole : r.holes) {
      rings.emplace_back();
      for (const auto& q : hole) rings.back().emplace_back((q - c).dot(u), (q - c).dot(v));
    }
  }
  for (const auto& ring : rings)
    for (const auto& q : ring) lo = lo.cwiseMin(q), hi = hi.cwiseMax(q);
  double ppm = o.pixels_per_m;
  const double side = std::max(hi.x() - lo.x(), hi.y() - lo.y());
  if (side * ppm > o.max_side_px) ppm = o.max_side_px / side;
  const int w = std::max(1, static_cast<int>(std::ceil((hi.x() - lo.x()) * ppm))),
            h = std::max(1, static_cast<int>(std::ceil((hi.y() - lo.y()) * ppm)));
  PlaneTexture& t = g.tex;
  t.plane = p;
  t.u = u, t.v = v;
  t.origin = c + lo.x() * u + lo.y() * v;
  t.pixels_per_m = ppm;
  t.rgb = ImageF(w, h, 3);
  t.mask = Image8(w, h, 1);
  g.inside.assign(static_cast<size_t>(w) * h, 0);
  std::vector<double> xs;
  for (int j = 0; j < h; ++j) {
    const double y = lo.y() + (j + 0.5) / ppm;
    xs.clear();
    for (const auto& ring : rings)
      for (size_t k = 0; k < ring.size(); ++k) {
        const Eigen::Vector2d &a = ring[k], &b = ring[(k + 1) % ring.size()];
        if ((a.y() <= y) != (b.y() <= y)) xs.push_back(a.x() + (y - a.y()) / (b.y() - a.y()) * (b.x() - a.x()));
      }
    std::sort(xs.begin(), xs.end());
    for (size_t k = 0; k + 1 < xs.size(); k += 2) {
      const int i0 = std::max(0, static_cast<int>(std::ceil((xs[k] - lo.x()) * ppm - 0.5)));
      const int i1 = std::min(w - 1, static_cast<int>(std::floor((xs[k + 1] - lo.x()) * ppm - 0.5)));
      for (int i = i0; i <= i1; ++i) g.inside[static_cast<size_t>(j) * w + i] = 1;
    }
  }
  t.texels_in_regions = std::count(g.inside.begin(), g.inside.end(), uint8_t{1});
  return g;
}

struct Sample {
  int view;
  Eigen::Vector3f rgb;
  float weight;
};

Eigen::Vector3f Bilinear(const Image8& img, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const float ax = static_cast<float>(x - x0), ay = static_cast<float>(y - y0);
  Eigen::Vector3f out;
  for (int k = 0; k < 3; ++k) {
    const int c = std::min(k, img.channels - 1);
    auto at = [&](int px, int py) { return static_cast<float>(img.at(px, py, c)); };
    const float a = at(x0, y0) + ax * (at(x0 + 1, y0) - at(x0, y0));
    const float b = at(x0, y0 + 1) + ax * (at(x0 + 1, y0 + 1) - at(x0, y0 + 1));
    out[k] = (a + ay * (b - a)) / 255.0f;
  }
  return out;
}

// The photographs' samples of one texel: position through each view's
// camera, inside the image, not too oblique, not occluded.
void SamplesAt(const Eigen::Vector3d& x, const Eigen::Vector3d& normal, const std::vector<int>& candidates,
               const std::vector<TextureView>& views, const std::vector<Eigen::Isometry3d>& camera_from_world,
               const std::vector<DepthBuffer>& depth, const TextureOptions& o, std::vector<Sample>& out) {
  out.clear();
  for (int k : candidates) {
    const TextureView& v = views[k];
    const Eigen::Vector3d pc = camera_from_world[k] * x;
    if (pc.z() < kNear) continue;
    const Eigen::Vector3d ray = x - v.world_from_camera.translation();
    const double cosine = std::abs(normal.dot(ray)) / ray.norm();
    if (cosine < std::cos(o.max_view_incidence_rad)) continue;
    Eigen::Vector2d px;
    if (!v.camera.Project(pc, px)) continue;
    if (px.x() < o.border_px || px.y() < o.border_px || px.x() > v.camera.width - 1 - o.border_px ||
        px.y() > v.camera.height - 1 - o.border_px)
      continue;
    const double range = pc.norm();
    if (pc.z() > depth[k].At(pc) + o.depth_tolerance_m + 0.01 * range) continue;
    // Eq. 14's pyramidal weight, times how squarely and how closely the view sees the texel.
    const double w = PyramidWeight(px.x(), px.y(), v.camera.width, v.camera.height) * cosine / std::max(1.0, range * range);
    if (!(w > 0)) continue;
    out.push_back({k, Bilinear(*v.image, px.x(), px.y()), static_cast<float>(w)});
  }
}

// Rows on the library's parallel loop, one at a time: row j on worker
// j % threads, whose partial sums are added in worker order.
template <typename F>
void ParallelRows(int rows, int threads, F f) {
  ParallelFor(static_cast<size_t>(std::max(rows, 0)), threads, 1,
              [&](size_t j, size_t, int worker) { f(static_cast<int>(j), worker); });
}

}  // namespace

Image8 PlaneTexture::Rgba() const { return ToRgba8(rgb, mask); }

void TextureOptions::Check() const {
  if (!(pixels_per_m > 0 && pixels_per_m <= 10000)) throw OptionError("texture.pixels_per_m must be in (0, 10000]");
  if (max_side_px < 16 || max_side_px > 16384) throw OptionError("texture.max_side_px must be in [16, 16384]");
  if (!(max_view_incidence_rad > 0 && max_view_incidence_rad < std::numbers::pi / 2))
    throw OptionError("texture.max_view_incidence_deg must be in (0, 90)");
  if (!(border_px >= 0) || !(depth_tolerance_m >= 0)) throw OptionError("texture.border_px and depth_tolerance_m must be >= 0");
  if (depth_buffer_divisor < 1 || depth_buffer_divisor > 32) throw OptionError("texture.depth_buffer_divisor must be in [1, 32]");
  if (!(occluder_radius_m >= 0 && occluder_radius_m < 1)) throw OptionError("texture.occluder_radius_m must be in [0, 1)");
  if (!(offset_search_m >= 0 && offset_search_m <= 0.5) || !(offset_step_m > 0) || offset_search_m / offset_step_m > 200)
    throw OptionError("texture.offset_search_m in [0, 0.5], texture.offset_step_m > 0, at most 200 steps each way");
  if (!(gain_prior_sigma > 0) || !(intensity_sigma > 0)) throw OptionError("texture gain sigmas must be positive");
  if (threads < 0 || threads > 256) throw OptionError("texture threads must be in [0, 256]");
}

TextureResult TexturePlanes(const std::vector<Plane>& planes, const std::vector<PlaneRegions>& regions,
                            const std::vector<TextureView>& views, const TextureOptions& o,
                            const std::vector<Eigen::Vector3d>& occluders) {
  o.Check();
  const auto t0 = std::chrono::steady_clock::now();
  if (planes.size() != regions.size()) throw OptionError("TexturePlanes: planes and regions differ in count");
  for (const TextureView& v : views) {
    v.camera.Check();
    if (!v.image || v.image->width != v.camera.width || v.image->height != v.camera.height || v.image->channels < 1)
      throw InputError(v.name + ": image of " + (v.image ? std::to_string(v.image->width) + " x " + std::to_string(v.image->height) : "nothing") +
                       " where the camera has " + std::to_string(v.camera.width) + " x " + std::to_string(v.camera.height));
  }
  const int threads = ThreadCount(o.threads);
  const int n = static_cast<int>(views.size());
  TextureResult result;
  result.gains.assign(views.size(), 1.0);
  std::vector<Eigen::Isometry3d> camera_from_world;
  std::vector<DepthBuffer> depth(views.size());
  for (const TextureView& v : views) camera_from_world.push_back(v.world_from_camera.inverse());
  ParallelRows(n, threads, [&](int k, int) { depth[k] = BuildDepth(regions, occluders, o.occluder_radius_m, views[k], o.depth_buffer_divisor); });

  std::vector<TexelGrid> grids;
  std::vector<std::vector<int>> candidates;  // per grid: views in front of its plane
  for (size_t p = 0; p < planes.size(); ++p) {
    if (regions[p].regions.empty()) continue;
    grids.push_back(MakeGrid(static_cast<int>(p), planes[p], regions[p], o));
    candidates.emplace_back();
    for (int k = 0; k < n; ++k) {
      const Eigen::Vector3d c = views[k].world_from_camera.translation();
      if (planes[p].normal.dot(c) - planes[p].d > kNear) candidates.back().push_back(k);
    }
  }
  // Gain compensation: per pair of views, their mean luminance over the
  // texels both see (Brown and Lowe's N_ij, I_ij, I_ji).
  if (o.gain_compensation && n > 1) {
    std::vector<Eigen::MatrixXd> count(threads, Eigen::MatrixXd::Zero(n, n)), sum(threads, Eigen::MatrixXd::Zero(n, n));
    for (size_t g = 0; g < grids.size(); ++g) {
      const PlaneTexture& t = grids[g].tex;
      std::vector<std::vector<Sample>> scratch(threads);
      ParallelRows(t.rgb.height, threads, [&](int j, int th) {
        for (int i = 0; i < t.rgb.width; i += 2) {  // every other texel is plenty for means
          if (!grids[g].inside[static_cast<size_t>(j) * t.rgb.width + i]) continue;
          SamplesAt(t.Texel(i + 0.5, j + 0.5), grids[g].normal, candidates[g], views, camera_from_world, depth, o, scratch[th]);
          const auto& s = scratch[th];
          for (size_t a = 0; a < s.size(); ++a)
            for (size_t b = 0; b < s.size(); ++b) {
              // A clipped channel says nothing of the gain.
              if (a == b || s[a].rgb.maxCoeff() > 0.985f || s[b].rgb.maxCoeff() > 0.985f) continue;
              count[th](s[a].view, s[b].view) += 1;
              sum[th](s[a].view, s[b].view) += s[a].rgb.mean();  // view a's luminance where it overlaps b
            }
        }
      });
    }
    Eigen::MatrixXd N = Eigen::MatrixXd::Zero(n, n), I = Eigen::MatrixXd::Zero(n, n);
    for (int th = 0; th < threads; ++th) N += count[th], I += sum[th];
    // e = sum_ij N_ij ((g_i I_ij - g_j I_ji)^2 / sN^2 + (1 - g_i)^2 / sg^2): its normal equations.
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
    Eigen::VectorXd b = Eigen::VectorXd::Zero(n);
    const double sn2 = o.intensity_sigma * o.intensity_sigma, sg2 = o.gain_prior_sigma * o.gain_prior_sigma;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        if (i == j || N(i, j) <= 0) continue;
        const double Iij = I(i, j) / N(i, j), Iji = I(j, i) / N(j, i);
        A(i, i) += N(i, j) * (Iij * Iij / sn2 + 1 / sg2);
        A(j, j) += N(i, j) * Iji * Iji / sn2;
        A(i, j) -= N(i, j) * Iij * Iji / sn2;
        A(j, i) -= N(i, j) * Iij * Iji / sn2;
        b(i) += N(i, j) / sg2;
        if (i < j) ++result.overlap_pairs;
      }
    for (int i = 0; i < n; ++i) A(i, i) += 1e-9, b(i) += 1e-9;  // a view that overlaps nothing keeps gain 1
    // Brown and Lowe's g_i multiplies view i to equalise it: the reciprocal of its exposure gain.
    const Eigen::VectorXd g = A.ldlt().solve(b);
    // A view that shares (almost) nothing with the others keeps the median
    // gain of those that do, not the prior's 1.
    constexpr double kMinOverlap = 200;
    std::vector<double> linked;
    for (int i = 0; i < n; ++i)
      if (N.row(i).sum() >= kMinOverlap && g(i) > 0.05 && std::isfinite(g(i))) linked.push_back(1.0 / g(i));
    double median = 1.0;
    if (!linked.empty()) {
      std::nth_element(linked.begin(), linked.begin() + static_cast<long>(linked.size() / 2), linked.end());
      median = linked[linked.size() / 2];
    }
    for (int i = 0; i < n; ++i)
      result.gains[i] = N.row(i).sum() >= kMinOverlap && g(i) > 0.05 && std::isfinite(g(i)) ? 1.0 / g(i) : median;
  }
  // Photometric offset: the laser's plane can sit millimetres off (its
  // systematic range error), and oblique photographs then disagree by a
  // texel or more (parallax). Sweep the texture plane along its normal and
  // keep the offset where the gain-compensated views agree best (least
  // weighted variance across views, over every fourth texel each way; a
  // plane sweep as in multi-view stereo, Collins 1996), refined by a parabola.
  if (o.offset_search_m > 0 && n > 1) {
    const int steps = std::max(1, static_cast<int>(std::lround(o.offset_search_m / o.offset_step_m)));
    for (size_t g = 0; g < grids.size(); ++g) {
      PlaneTexture& t = grids[g].tex;
      std::vector<double> cost(2 * steps + 1, 0.0);
      std::vector<std::vector<double>> part(threads, std::vector<double>(cost.size(), 0.0));
      std::vector<std::vector<Sample>> scratch(threads);
      const int rows = (t.rgb.height + 3) / 4;
      ParallelRows(rows, threads, [&](int jj, int th) {
        const int j = 4 * jj;
        for (int i = 0; i < t.rgb.width; i += 4) {
          if (!grids[g].inside[static_cast<size_t>(j) * t.rgb.width + i]) continue;
          const Eigen::Vector3d x = t.Texel(i + 0.5, j + 0.5);
          for (int k = 0; k <= 2 * steps; ++k) {
            const Eigen::Vector3d xs = x + ((k - steps) * o.offset_step_m) * grids[g].normal;
            SamplesAt(xs, grids[g].normal, candidates[g], views, camera_from_world, depth, o, scratch[th]);
            if (scratch[th].size() < 2) continue;
            double w = 0, m = 0, m2 = 0;
            for (const Sample& smp : scratch[th]) {
              const double l = smp.rgb.mean() / result.gains[smp.view];
              w += smp.weight, m += smp.weight * l, m2 += smp.weight * l * l;
            }
            part[th][k] += m2 / w - (m / w) * (m / w);
          }
        }
      });
      for (const auto& pc : part)
        for (size_t k = 0; k < cost.size(); ++k) cost[k] += pc[k];
      const size_t best = static_cast<size_t>(std::min_element(cost.begin(), cost.end()) - cost.begin());
      double delta = (static_cast<double>(best) - steps) * o.offset_step_m;
      if (best > 0 && best + 1 < cost.size()) {
        const double a = cost[best - 1], b = cost[best], c = cost[best + 1], den = a - 2 * b + c;
        if (den > 0) delta += 0.5 * (a - c) / den * o.offset_step_m;
      }
      // Views from one centre (or too few overlapping) cannot tell the
      // offset: their disagreement does not grow away from the right plane.
      // Keep the laser's plane unless the sweep shows a clear valley inside
      // the range (rising at least 3-fold toward its ends) well below it.
      const double worst = *std::max_element(cost.begin(), cost.end());
      const bool valley = best > 0 && best + 1 < cost.size() && worst > 3 * cost[best] && cost[best] < 0.8 * cost[steps];
      if (!valley) delta = 0;
      t.offset_m = delta;
      t.origin += delta * grids[g].normal;
    }
  }
  // Blend: the weighted mean of the gain-compensated samples.
  for (size_t g = 0; g < grids.size(); ++g) {
    PlaneTexture& t = grids[g].tex;
    std::vector<std::vector<Sample>> scratch(threads);
    std::vector<long long> seen(threads, 0);
    ParallelRows(t.rgb.height, threads, [&](int j, int th) {
      for (int i = 0; i < t.rgb.width; ++i) {
        if (!grids[g].inside[static_cast<size_t>(j) * t.rgb.width + i]) continue;
        SamplesAt(t.Texel(i + 0.5, j + 0.5), grids[g].normal, candidates[g], views, camera_from_world, depth, o, scratch[th]);
        double wsum = 0;
        Eigen::Vector3d c = Eigen::Vector3d::Zero();
        for (const Sample& s : scratch[th]) {
          c += s.weight * s.rgb.cast<double>() / result.gains[s.view];
          wsum += s.weight;
        }
        if (!(wsum > 0)) continue;
        for (int k = 0; k < 3; ++k) t.rgb.at(i, j, k) = static_cast<float>(c[k] / wsum);
        t.mask.at(i, j) = 255;
        ++seen[th];
      }
    });
    for (long long s : seen) t.texels_seen += s;
    result.planes.push_back(std::move(t));
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace envrecon
