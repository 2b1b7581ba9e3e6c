#include "recon/texture/view_refine.h"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <numbers>

#include "recon/base/error.h"
#include "recon/base/parallel.h"
#include "recon/texture/mosaic.h"

namespace envrecon {

void ViewRefineOptions::Check() const {
  if (!(max_centre_distance_m >= 0) || !(min_overlap > 0 && min_overlap <= 1))
    throw OptionError("view refinement: max_centre_distance_m >= 0 and min_overlap in (0, 1]");
  if (!(prior_sigma_rad > 0) || !(pair_sigma_rad > 0) || !(max_pair_correction_rad > 0))
    throw OptionError("view refinement: the sigmas and max_pair_correction_rad must be positive");
  if (threads < 0 || threads > 256) throw OptionError("view refinement: threads in [0, 256]");
}

namespace {

Eigen::Vector3d Log(const Eigen::Matrix3d& r) {
  const Eigen::AngleAxisd aa(r);
  return aa.angle() * aa.axis();
}

Eigen::Matrix3d Exp(const Eigen::Vector3d& w) {
  const double a = w.norm();
  return a > 0 ? Eigen::AngleAxisd(a, w / a).toRotationMatrix() : Eigen::Matrix3d::Identity();
}

struct Pair {
  int a, b;
  Eigen::Matrix3d turn;  // measured: camera B from camera A
};

// A pair the poses make neighbours: a shared centre, and enough of A's grid
// inside B.
struct Candidate {
  int a, b;
  Eigen::Matrix3d r_ba;  // camera B from camera A, by the poses
};

std::vector<Candidate> NeighbourPairs(const std::vector<TextureView>& views, const Eigen::Matrix3d& k,
                                      const ViewRefineOptions& o) {
  const PinholeCamera& cam = views[0].camera;
  const Eigen::Matrix3d kinv = k.inverse();
  std::vector<Candidate> candidates;
  const int n = static_cast<int>(views.size());
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b) {
      const Eigen::Isometry3d &wa = views[a].world_from_camera, &wb = views[b].world_from_camera;
      if ((wa.translation() - wb.translation()).norm() > o.max_centre_distance_m) continue;
      const Eigen::Matrix3d r_ba = wb.linear().transpose() * wa.linear();
      int inside = 0, total = 0;
      for (int gy = 0; gy < 12; ++gy)
        for (int gx = 0; gx < 16; ++gx) {
          ++total;
          const Eigen::Vector3d q = k * r_ba * kinv * Eigen::Vector3d((gx + 0.5) * cam.width / 16.0, (gy + 0.5) * cam.height / 12.0, 1);
          if (q.z() <= 0) continue;
          const double x = q.x() / q.z(), y = q.y() / q.z();
          inside += x >= 0 && y >= 0 && x <= cam.width - 1 && y <= cam.height - 1;
        }
      if (inside >= o.min_overlap * total) candidates.push_back({a, b, r_ba});
    }
  return candidates;
}

// One pair's turn measured by the luminance alignment (eq. 11-13, the
// camera-turn model), or why it was refused.
struct Outcome {
  bool used = false;
  Eigen::Matrix3d turn;
  std::string refused;
};

Outcome MeasureTurn(const Candidate& c, const GrayImage& ia, const GrayImage& ib, const std::string& name,
                    const PinholeCamera& cam, const Eigen::Matrix3d& k, const ViewRefineOptions& o) {
  Outcome out;
  Eigen::Matrix3d start = k * c.r_ba * k.inverse();
  start /= start(2, 2);
  // Exposure: B scaled to A's mean luminance over the overlap (the
  // texturing's gain compensation comes later; the alignment needs it now).
  double ma = 0, mb = 0;
  for (int y = 0; y < cam.height; y += 4)
    for (int x = 0; x < cam.width; x += 4) {
      const Eigen::Vector3d q = start * Eigen::Vector3d(x, y, 1);
      double va = 0, vb = 0;
      if (q.z() > 0 && SampleBilinear(ib, q.x() / q.z(), q.y() / q.z(), vb) && std::isfinite(vb) && std::isfinite(va = ia.at(x, y)))
        ma += va, mb += vb;
    }
  GrayImage bs = ib;
  if (mb > 0)
    for (float& v : bs.pixels) v = static_cast<float>(v * ma / mb);
  AlignOptions ao;
  ao.rotation_k = k;
  ao.start_check_px = 2.0;
  ao.threads = 1;
  const AlignResult r = AlignImages(ia, bs, start, ao);
  if (!r.converged) {
    out.refused = name + ": " + r.message;
    return out;
  }
  try {
    out.turn = TurnFromHomography(r.m, k);
  } catch (const OptionError& e) {
    out.refused = name + ": " + e.what();
    return out;
  }
  const double off = Log(c.r_ba.transpose() * out.turn).norm();
  if (off > o.max_pair_correction_rad) {
    out.refused = name + ": the turn it measures is " + std::to_string(off * 180 / std::numbers::pi) + " deg from the poses'";
    return out;
  }
  out.used = true;
  return out;
}

// The adjustment: R_i' = exp([w_i]) R_i (world frame). A pair's turn
// M ~ R_b'^T R_a' gives, to first order, w_a - w_b = log(R_b' M R_a'^T);
// each view is drawn to w_i = 0 (its pose) with prior_sigma. The
// components decouple: one n x n system (a graph Laplacian plus the
// prior) for the three right-hand sides; relinearised a few times.
void AdjustOrientations(const std::vector<TextureView>& views, const std::vector<Pair>& pairs, const ViewRefineOptions& o,
                        ViewRefineResult& res) {
  const int n = static_cast<int>(views.size());
  std::vector<Eigen::Matrix3d> rot(n);
  for (int i = 0; i < n; ++i) rot[i] = views[i].world_from_camera.linear();
  const double wp = 1.0 / (o.prior_sigma_rad * o.prior_sigma_rad), wq = 1.0 / (o.pair_sigma_rad * o.pair_sigma_rad);
  std::vector<Eigen::Vector3d> total(n, Eigen::Vector3d::Zero());  // the correction so far
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i) a(i, i) = wp;
  for (const Pair& p : pairs) a(p.a, p.a) += wq, a(p.b, p.b) += wq, a(p.a, p.b) -= wq, a(p.b, p.a) -= wq;
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(a);
  for (int iter = 0; iter < 5; ++iter) {
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n, 3);
    // The prior on the whole correction: -wp * total_i (so the fixed point is w_i = 0 overall).
    for (int i = 0; i < n; ++i) rhs.row(i) = -wp * total[i].transpose();
    for (const Pair& p : pairs) {
      const Eigen::Vector3d e = Log(rot[p.b] * p.turn * rot[p.a].transpose());
      rhs.row(p.a) += wq * e.transpose(), rhs.row(p.b) -= wq * e.transpose();
    }
    const Eigen::MatrixXd w = ldlt.solve(rhs);
    double step = 0;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d wi = w.row(i).transpose();
      rot[i] = Exp(wi) * rot[i];
      total[i] = Log(rot[i] * views[i].world_from_camera.linear().transpose());
      step = std::max(step, wi.norm());
    }
    if (step < 1e-9) break;
  }
  std::vector<char> used(n, 0);
  double sse = 0;
  for (const Pair& p : pairs) {
    used[p.a] = used[p.b] = 1;
    sse += Log((rot[p.b].transpose() * rot[p.a]).transpose() * p.turn).squaredNorm();
  }
  res.residual_rms_rad = std::sqrt(sse / static_cast<double>(pairs.size()));
  for (int i = 0; i < n; ++i) {
    if (!used[i]) continue;
    ++res.views_refined;
    res.world_from_camera[i].linear() = rot[i];
    res.correction_rad[i] = total[i].norm();
  }
}

}  // namespace

ViewRefineResult RefineViewOrientations(const std::vector<TextureView>& views, const ViewRefineOptions& o) {
  o.Check();
  const auto t0 = std::chrono::steady_clock::now();
  const int n = static_cast<int>(views.size());
  ViewRefineResult res;
  res.correction_rad.assign(n, 0.0);
  for (const auto& v : views) res.world_from_camera.push_back(v.world_from_camera);
  if (!o.enabled || n < 2) return res;
  const PinholeCamera& cam = views[0].camera;
  for (const auto& v : views) {
    if (!v.image) throw OptionError("view refinement: a view without its image");
    if (v.camera.fx != cam.fx || v.camera.fy != cam.fy || v.camera.cx != cam.cx || v.camera.cy != cam.cy ||
        v.camera.k1 != cam.k1 || v.camera.k2 != cam.k2 || v.camera.width != cam.width || v.camera.height != cam.height)
      throw OptionError("view refinement: the views' cameras differ (" + v.name + "); one webcam is assumed");
  }
  Eigen::Matrix3d k;
  k << cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1;
  const std::vector<Candidate> candidates = NeighbourPairs(views, k, o);
  res.pairs_tried = static_cast<int>(candidates.size());
  // The work, spread over the threads a pair (or an image) at a time, each
  // alignment on one thread: the results do not depend on the core count.
  const int threads = ThreadCount(o.threads);
  std::vector<char> needed(n, 0);
  for (const Candidate& c : candidates) needed[c.a] = needed[c.b] = 1;
  std::vector<GrayImage> lum(n);
  ParallelFor(static_cast<size_t>(n), threads, 1, [&](size_t i, size_t, int) {
    if (needed[i]) lum[i] = UndistortedLuminance(*views[i].image, cam);
  });
  std::vector<Outcome> outcome(candidates.size());
  ParallelFor(candidates.size(), threads, 1, [&](size_t ci, size_t, int) {
    const Candidate& c = candidates[ci];
    outcome[ci] = MeasureTurn(c, lum[c.a], lum[c.b], views[c.a].name + " - " + views[c.b].name, cam, k, o);
  });
  std::vector<Pair> pairs;
  for (size_t ci = 0; ci < candidates.size(); ++ci) {
    if (outcome[ci].used) pairs.push_back({candidates[ci].a, candidates[ci].b, outcome[ci].turn});
    else res.refused.push_back(outcome[ci].refused);
  }
  res.pairs_used = static_cast<int>(pairs.size());
  if (!pairs.empty()) AdjustOrientations(views, pairs, o, res);
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace envrecon
