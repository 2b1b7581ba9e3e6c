#include "eval/texture_metrics.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/quality/qualityssim.hpp>

#include <cmath>
#include <map>

#include "recon/geometry/regions.h"
#include "sim/texture.h"

namespace envrecon::eval {
namespace {

// Even-odd point in polygon, in the plane's 2D frame.
bool Inside(const std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& q) {
  bool in = false;
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++)
    if ((poly[i].y() > q.y()) != (poly[j].y() > q.y()) &&
        q.x() < (poly[j].x() - poly[i].x()) * (q.y() - poly[i].y()) / (poly[j].y() - poly[i].y()) + poly[i].x())
      in = !in;
  return in;
}

double Psnr(double mse) { return mse > 0 ? 10.0 * std::log10(1.0 / mse) : 99.0; }

}  // namespace

TextureScore ScoreTextures(const sim::Scene& scene, const GroundTruth& gt, const HooverScore& score,
                           const std::vector<PlaneTexture>& textures) {
  TextureScore out;
  const sim::SceneTextures truth_tex(scene);
  std::map<std::string, int> material_index;
  for (size_t m = 0; m < scene.materials.size(); ++m) material_index[scene.materials[m].name] = static_cast<int>(m);
  std::map<int, int> true_of;  // estimated plane -> true plane
  for (const PlaneMatch& m : score.matches) true_of[m.est_plane] = m.true_plane;
  // Pass 1: the true texture on each recovered grid, and the global scale.
  struct Work {
    const PlaneTexture* tex;
    PlaneTextureScore s;
    std::vector<uint8_t> valid;
  };
  std::vector<Work> work;
  double num = 0, den = 0;
  for (const PlaneTexture& t : textures) {
    auto it = true_of.find(t.plane);
    if (it == true_of.end() || t.texels_seen == 0) continue;
    const PlaneTruth& tp = gt.planes[it->second];
    Eigen::Vector3d u, v;
    PlaneBasis(tp.normal, u, v);
    std::vector<std::vector<Eigen::Vector2d>> pieces;
    std::vector<int> piece_material;
    bool textured = false;
    for (size_t k = 0; k < tp.polygons.size() && k < tp.surfaces.size(); ++k) {
      pieces.emplace_back();
      for (const auto& q : tp.polygons[k]) pieces.back().emplace_back(q.dot(u), q.dot(v));
      const auto mi = material_index.find(gt.surfaces[tp.surfaces[k]].material);
      piece_material.push_back(mi == material_index.end() ? -1 : mi->second);
      textured = textured || (piece_material.back() >= 0 && scene.materials[piece_material.back()].texture.has_value());
    }
    Work w{&t, {}, std::vector<uint8_t>(static_cast<size_t>(t.rgb.width) * t.rgb.height, 0)};
    w.s.plane = t.plane, w.s.true_plane = it->second, w.s.true_textured = textured;
    w.s.truth = ImageF(t.rgb.width, t.rgb.height, 3);
    for (int j = 0; j < t.rgb.height; ++j)
      for (int i = 0; i < t.rgb.width; ++i) {
        if (!t.mask.at(i, j)) continue;
        // The texel's point, on the true plane.
        Eigen::Vector3d x = t.Texel(i + 0.5, j + 0.5);
        x -= (tp.normal.dot(x) - tp.d) * tp.normal;
        const Eigen::Vector2d q(x.dot(u), x.dot(v));
        int m = -1;
        for (size_t k = 0; k < pieces.size() && m < 0; ++k)
          if (Inside(pieces[k], q)) m = piece_material[k];
        if (m < 0) continue;
        const Eigen::Vector3d a = truth_tex.Albedo(m, x, 1.0 / t.pixels_per_m);
        for (int k = 0; k < 3; ++k) {
          w.s.truth.at(i, j, k) = static_cast<float>(a[k]);
          num += a[k] * t.rgb.at(i, j, k);
          den += static_cast<double>(t.rgb.at(i, j, k)) * t.rgb.at(i, j, k);
        }
        w.valid[static_cast<size_t>(j) * t.rgb.width + i] = 1;
        ++w.s.texels;
      }
    if (w.s.texels > 0) work.push_back(std::move(w));
  }
  out.scale = den > 0 ? num / den : 1.0;
  // Pass 2: PSNR and SSIM of the scaled textures.
  double sq_textured = 0, ssim_textured = 0;
  long long n_textured = 0;
  for (Work& w : work) {
    const PlaneTexture& t = *w.tex;
    cv::Mat rec(t.rgb.height, t.rgb.width, CV_32FC3), tru(t.rgb.height, t.rgb.width, CV_32FC3),
        valid(t.rgb.height, t.rgb.width, CV_8U);
    double sq = 0;
    for (int j = 0; j < t.rgb.height; ++j)
      for (int i = 0; i < t.rgb.width; ++i) {
        const bool ok = w.valid[static_cast<size_t>(j) * t.rgb.width + i];
        valid.at<uint8_t>(j, i) = ok ? 255 : 0;
        for (int k = 0; k < 3; ++k) {
          // Outside the valid texels both images hold the truth, so SSIM's
          // window sees no false edge at the mask's border.
          const float r = ok ? std::clamp(static_cast<float>(out.scale * t.rgb.at(i, j, k)), 0.0f, 1.0f) : w.s.truth.at(i, j, k);
          rec.at<cv::Vec3f>(j, i)[k] = 255.0f * r;
          tru.at<cv::Vec3f>(j, i)[k] = 255.0f * w.s.truth.at(i, j, k);
          if (ok) sq += (r - w.s.truth.at(i, j, k)) * (r - w.s.truth.at(i, j, k));
        }
      }
    const double mse = sq / (3.0 * w.s.texels);
    w.s.psnr_db = Psnr(mse);
    cv::Mat map;
    cv::quality::QualitySSIM::compute(tru, rec, map);
    std::vector<cv::Mat> ch;
    cv::split(map, ch);
    const cv::Mat mean_map = (ch[0] + ch[1] + ch[2]) / 3.0;
    w.s.ssim = cv::mean(mean_map, valid)[0];
    if (w.s.true_textured) {
      sq_textured += sq;
      ssim_textured += w.s.ssim * static_cast<double>(w.s.texels);
      n_textured += w.s.texels;
    }
    out.planes.push_back(std::move(w.s));
  }
  out.texels = n_textured;
  if (n_textured > 0) {
    out.psnr_db = Psnr(sq_textured / (3.0 * n_textured));
    out.ssim = ssim_textured / static_cast<double>(n_textured);
  }
  return out;
}

}  // namespace envrecon::eval
