#include "eval/mosaic_metrics.h"

#include <cmath>
#include <limits>
#include <random>

#include "recon/data/camera.h"
#include "recon/base/error.h"
#include "recon/texture/mosaic.h"

namespace envrecon::eval {


MosaicScore ScoreMosaics(const Dataset& ds, const std::function<Image8(const std::string&)>& image, double start_error_px,
                         uint64_t seed, int max_pairs, bool rotation_model) {
  if (!ds.truth || !ds.truth->camera) throw InputError("mosaic metrics need the dataset's truth with its camera");
  const PinholeCamera& cam = ds.truth->camera->camera;
  Eigen::Matrix3d K;
  K << cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1;
  std::mt19937_64 rng(seed ^ 0x3051A1Cull);
  std::uniform_real_distribution<double> jitter(-start_error_px, start_error_px);
  MosaicScore score;
  double sse = 0, sse0 = 0, sse_all = 0;
  long samples = 0, samples_all = 0;
  for (size_t si = 0; si < ds.stations.size(); ++si) {
    const Station& st = ds.stations[si];
    const StationTruth& tr = ds.truth->stations[si];
    for (size_t k = 0; k + 1 < st.shots.size(); ++k) {
      if (max_pairs > 0 && static_cast<int>(score.pairs.size()) >= max_pairs) break;
      const CameraShot &sa = st.shots[k], &sb = st.shots[k + 1];
      if (sa.tilt_rad != sb.tilt_rad) continue;  // neighbours within a tilt row
      // B point = H (A point): the rotation from camera A to camera B.
      const Eigen::Matrix3d r_ba = tr.shots[k + 1].world_from_camera.linear().transpose() * tr.shots[k].world_from_camera.linear();
      Eigen::Matrix3d h_true = K * r_ba * K.inverse();
      h_true /= h_true(2, 2);
      const GrayImage a = UndistortedLuminance(image(sa.file), cam), b = UndistortedLuminance(image(sb.file), cam);
      // The overlap: A's samples (a grid) that land inside B.
      std::vector<Eigen::Vector2d> grid;
      for (int gy = 0; gy < 24; ++gy)
        for (int gx = 0; gx < 32; ++gx) {
          const Eigen::Vector2d p((gx + 0.5) * a.width / 32.0, (gy + 0.5) * a.height / 24.0);
          const Eigen::Vector2d q = Apply(h_true, p);
          if (q.x() >= 0 && q.y() >= 0 && q.x() <= b.width - 1 && q.y() <= b.height - 1) grid.push_back(p);
        }
      if (grid.size() < 20) continue;
      // Four correspondences spread over the overlap, each placed up to
      // start_error_px off.
      Eigen::Vector2d lo = grid.front(), hi = grid.front();
      for (const auto& p : grid) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
      const std::array<Eigen::Vector2d, 4> pa = {lo, Eigen::Vector2d(hi.x(), lo.y()), hi, Eigen::Vector2d(lo.x(), hi.y())};
      std::array<Eigen::Vector2d, 4> pb;
      for (int i = 0; i < 4; ++i) pb[i] = Apply(h_true, pa[i]) + Eigen::Vector2d(jitter(rng), jitter(rng));
      const Eigen::Matrix3d start = HomographyFrom4(pa, pb);
      // The exposure gains differ: B scaled to A's mean over the overlap.
      double ma = 0, mb = 0;
      for (const auto& p : grid) {
        double va = 0, vb = 0;
        const Eigen::Vector2d q = Apply(start, p);
        if (SampleBilinear(a, p.x(), p.y(), va) && SampleBilinear(b, q.x(), q.y(), vb) && std::isfinite(va) && std::isfinite(vb))
          ma += va, mb += vb;
      }
      GrayImage bs = b;
      if (mb > 0)
        for (float& v : bs.pixels) v = static_cast<float>(v * ma / mb);
      AlignOptions ao;
      if (rotation_model) ao.rotation_k = K;
      ao.start_check_px = 2.0;
      const AlignResult r = AlignImages(a, bs, start, ao);
      MosaicPairScore ps;
      ps.a = sa.file, ps.b = sb.file, ps.converged = r.converged, ps.overlap_px = r.overlap;
      ps.corner_sigma_px = r.corner_sigma_px, ps.message = r.message;
      double e = 0, e0 = 0;
      for (const auto& p : grid) {
        const Eigen::Vector2d t = Apply(h_true, p);
        e += (Apply(r.m, p) - t).squaredNorm();
        e0 += (Apply(start, p) - t).squaredNorm();
      }
      ps.rms_px = std::sqrt(e / static_cast<double>(grid.size()));
      ps.start_rms_px = std::sqrt(e0 / static_cast<double>(grid.size()));
      sse_all += e, samples_all += static_cast<long>(grid.size());
      if (r.converged) {
        sse += e, sse0 += e0, samples += static_cast<long>(grid.size());
        score.max_pair_rms_px = std::max(score.max_pair_rms_px, ps.rms_px);
      } else {
        ++score.failed;
      }
      score.pairs.push_back(ps);
    }
  }
  if (samples_all > 0) score.all_rms_px = std::sqrt(sse_all / static_cast<double>(samples_all));
  if (samples > 0) score.rms_px = std::sqrt(sse / static_cast<double>(samples)), score.start_rms_px = std::sqrt(sse0 / static_cast<double>(samples));
  return score;
}

}  // namespace envrecon::eval
