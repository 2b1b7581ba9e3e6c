#include "recon/normals.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <thread>

#include "recon/error.h"
#include "recon/kdtree.h"

namespace envrecon {
namespace {

// Eq. (3)-(4): sums of the neighbours relative to the centre point c (for
// precision), then the space variance matrix E[(X - E X)(X - E X)^T].
struct Moments {
  double sx = 0, sy = 0, sz = 0, xx = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0;  // the 6 unique second moments
  int n = 0;
  void Add(const Eigen::Vector3d& d) {
    const double x = d.x(), y = d.y(), z = d.z();
    sx += x, sy += y, sz += z;
    xx += x * x, xy += x * y, xz += x * z, yy += y * y, yz += y * z, zz += z * z;
    ++n;
  }
};

struct Fit {
  Eigen::Vector3d mean, normal, lambda;  // lambda ascending
  bool ok = false;
};

Fit Solve(const Moments& m) {
  Fit f;
  if (m.n < 3) return f;
  const double inv = 1.0 / m.n;
  f.mean = Eigen::Vector3d(m.sx, m.sy, m.sz) * inv;
  const Eigen::Vector3d& c = f.mean;
  Eigen::Matrix3d cov;
  cov(0, 0) = m.xx * inv - c.x() * c.x();
  cov(1, 1) = m.yy * inv - c.y() * c.y();
  cov(2, 2) = m.zz * inv - c.z() * c.z();
  cov(0, 1) = cov(1, 0) = m.xy * inv - c.x() * c.y();
  cov(0, 2) = cov(2, 0) = m.xz * inv - c.x() * c.z();
  cov(1, 2) = cov(2, 1) = m.yz * inv - c.y() * c.z();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(cov);  // closed form for 3x3; eigenvalues ascending
  f.normal = eig.eigenvectors().col(0);
  f.lambda = eig.eigenvalues().cwiseMax(0.0);
  f.ok = true;
  return f;
}

// Fits the neighbours (offsets from the centre); refits without the far side
// of a crease when the first fit is not flat.
void FitNeighbours(const Eigen::Vector3d* d, int count, const Eigen::Vector3d& view_dir, const NormalOptions& o,
                   Normals& out, size_t i) {
  Moments m;
  for (int k = 0; k < count; ++k) m.Add(d[k]);
  Fit f = Solve(m);
  for (int it = 0; it < o.refine_iterations && f.ok && f.lambda[1] > 0 && f.lambda[0] > o.refine_flatness * f.lambda[1]; ++it) {
    const double gate = std::max(o.refine_min_gate_m, o.refine_sigmas * std::sqrt(f.lambda[0]));
    Moments kept;
    for (int k = 0; k < count; ++k)
      if (std::abs(f.normal.dot(d[k] - f.mean)) <= gate) kept.Add(d[k]);
    if (kept.n < o.min_neighbours || kept.n == m.n) break;
    const Fit g = Solve(kept);
    if (!g.ok) break;
    f = g;
    m = kept;
  }
  if (m.n < o.min_neighbours || !f.ok || !(f.lambda[1] >= o.min_spread_ratio * f.lambda[2])) {
    out.valid[i] = 0;
    return;
  }
  Eigen::Vector3d n = f.normal;
  if (n.dot(view_dir) < 0) n = -n;  // face the sensor
  out.normal[i] = n.cast<float>();
  out.eigenvalues[i] = f.lambda.cast<float>();
  out.flatness[i] = f.lambda[1] > 0 ? static_cast<float>(f.lambda[0] / f.lambda[1]) : 1.0f;
  out.valid[i] = 1;
}

void OrganisedPoint(const Cloud& cloud, const NormalOptions& o, size_t i, Normals& out) {
  {
    const Grid& g = cloud.grids[cloud.grid_id[i]];
    const Eigen::Vector3d& c = cloud.points[i];
    const Eigen::Vector3d view = cloud.viewpoint[i] - c;
    const double range = view.norm();
    // Equal angular steps along both axes (stride the denser one), widened
    // near the sensor so the box spans at least min_half_extent_m.
    const double step = std::max({g.row_step_rad, g.col_step_rad,
                                  o.min_half_extent_m / (o.half_window * std::max(range, 1e-3))});
    const int rs = std::max(1, static_cast<int>(std::lround(step / g.row_step_rad)));
    const int cs = std::max(1, static_cast<int>(std::lround(step / g.col_step_rad)));
    const double gate = std::max(o.min_gate_m, o.gate_factor * o.half_window * range * step);
    const double gate2 = gate * gate;
    Eigen::Vector3d d[441];  // (2 * 10 + 1)^2, the largest half_window
    int count = 0;
    const int r0 = cloud.row[i], c0 = cloud.col[i];
    for (int dr = -o.half_window; dr <= o.half_window; ++dr) {
      const int r = r0 + dr * rs;
      if (r < 0 || r >= g.rows) continue;
      for (int dc = -o.half_window; dc <= o.half_window; ++dc) {
        const int cc = c0 + dc * cs;
        if (cc < 0 || cc >= g.cols) continue;
        const int32_t j = g.At(r, cc);
        if (j < 0) continue;
        const Eigen::Vector3d q = cloud.points[j] - c;
        if (q.squaredNorm() <= gate2) d[count++] = q;
      }
    }
    FitNeighbours(d, count, view, o, out, i);
  }
}

// Rows between evaluated ones (sub-lattice), or 1 where every row is.
int RowSubsample(const Grid& g, const NormalOptions& o) {
  return o.row_subsample > 1 && g.col_step_rad >= 2 * g.row_step_rad ? o.row_subsample : 1;
}

void OrganisedRange(const Cloud& cloud, const NormalOptions& o, size_t begin, size_t end, bool evaluated, Normals& out) {
  for (size_t i = begin; i < end; ++i) {
    const Grid& g = cloud.grids[cloud.grid_id[i]];
    const int sub = RowSubsample(g, o);
    const int r = cloud.row[i];
    if ((r % sub == 0) != evaluated) continue;
    if (evaluated) {
      OrganisedPoint(cloud, o, i, out);
      continue;
    }
    // Between evaluated rows: the nearer evaluated neighbour in this column.
    const int below = r - r % sub, above = below + sub;
    int32_t best = -1;
    double best_d = o.copy_max_m;
    for (int rr : {below, above}) {
      if (rr >= g.rows) continue;
      const int32_t j = g.At(rr, cloud.col[i]);
      if (j < 0 || !out.valid[j]) continue;
      const double dist = (cloud.points[j] - cloud.points[i]).norm();
      if (dist <= best_d) best_d = dist, best = j;
    }
    if (best < 0) {
      OrganisedPoint(cloud, o, i, out);
      continue;
    }
    out.normal[i] = out.normal[best];
    out.eigenvalues[i] = out.eigenvalues[best];
    out.flatness[i] = out.flatness[best];
    out.valid[i] = 1;
  }
}

void UnorganisedRange(const Cloud& cloud, const KdTree& tree, const NormalOptions& o, size_t begin, size_t end,
                      Normals& out) {
  std::vector<uint32_t> idx(static_cast<size_t>(o.knn));
  std::vector<double> dist2(static_cast<size_t>(o.knn));
  const double r2 = o.knn_max_radius_m * o.knn_max_radius_m;
  std::vector<Eigen::Vector3d> d(static_cast<size_t>(o.knn));
  for (size_t i = begin; i < end; ++i) {
    const Eigen::Vector3d& c = cloud.points[i];
    const size_t found = tree.knnSearch(c.data(), static_cast<size_t>(o.knn), idx.data(), dist2.data());
    int count = 0;
    for (size_t k = 0; k < found; ++k)
      if (dist2[k] <= r2) d[count++] = cloud.points[idx[k]] - c;
    const Eigen::Vector3d view = cloud.viewpoint.empty() ? Eigen::Vector3d(-c) : Eigen::Vector3d(cloud.viewpoint[i] - c);
    FitNeighbours(d.data(), count, view, o, out, i);
  }
}

template <typename F>
void ParallelFor(size_t n, int threads, F f) {
  threads = std::max(1, std::min<int>(threads, static_cast<int>(n / 1024) + 1));
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    const size_t b = n * t / threads, e = n * (t + 1) / threads;
    if (t + 1 == threads) f(b, e);
    else pool.emplace_back(f, b, e);
  }
  for (auto& th : pool) th.join();
}

}  // namespace

void NormalOptions::Check() const {
  if (half_window < 1 || half_window > 10) throw OptionError("normals.half_window must be in [1, 10]");
  if (!(min_half_extent_m >= 0)) throw OptionError("normals.min_half_extent_m must be >= 0");
  if (!(gate_factor > 0) || !(min_gate_m > 0)) throw OptionError("normals.gate_factor and normals.min_gate_m must be positive");
  if (min_neighbours < 3) throw OptionError("normals.min_neighbours must be at least 3");
  if (!(min_spread_ratio >= 0 && min_spread_ratio < 1)) throw OptionError("normals.min_spread_ratio must be in [0, 1)");
  if (!(refine_flatness >= 0) || !(refine_min_gate_m >= 0) || !(refine_sigmas > 0) || refine_iterations < 0 ||
      refine_iterations > 10)
    throw OptionError("normals.refine_*: flatness and gate >= 0, sigmas > 0, iterations in [0, 10]");
  if (row_subsample < 1 || row_subsample > 16 || !(copy_max_m >= 0))
    throw OptionError("normals.row_subsample must be in [1, 16] and normals.copy_max_m >= 0");
  if (knn < 3 || knn > 1000) throw OptionError("normals.knn must be in [3, 1000]");
  if (!(knn_max_radius_m > 0)) throw OptionError("normals.knn_max_radius_m must be positive");
}

Normals ComputeNormals(const Cloud& cloud, const NormalOptions& o, int threads) {
  o.Check();
  Normals out;
  const size_t n = cloud.size();
  out.normal.assign(n, Eigen::Vector3f::Zero());
  out.eigenvalues.assign(n, Eigen::Vector3f::Zero());
  out.flatness.assign(n, 1.0f);
  out.valid.assign(n, 0);
  if (cloud.organised()) {
    // Evaluated rows first; the rows between then copy from them.
    ParallelFor(n, threads, [&](size_t b, size_t e) { OrganisedRange(cloud, o, b, e, true, out); });
    ParallelFor(n, threads, [&](size_t b, size_t e) { OrganisedRange(cloud, o, b, e, false, out); });
  } else {
    PointsAdaptor adaptor{cloud.points};
    KdTree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16));
    tree.buildIndex();
    ParallelFor(n, threads, [&](size_t b, size_t e) { UnorganisedRange(cloud, tree, o, b, e, out); });
  }
  return out;
}

}  // namespace envrecon
