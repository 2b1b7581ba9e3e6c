#include "recon/geometry/normals.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "recon/base/error.h"
#include "recon/base/kdtree.h"
#include "recon/base/parallel.h"

namespace envrecon {
namespace {

// Eq. (3)-(4): sums of the neighbours relative to the centre point c (for
// precision), then the space variance matrix E[(X - E X)(X - E X)^T].
// The sums in pairs, two to a SIMD register (x86-64's SSE2: half the
// additions and multiplications a cell; each sum gets the same operations
// in the same order as one at a time, so the same bits).
struct Moments {
  Eigen::Array2d s_xy = Eigen::Array2d::Zero();          // sum x, sum y
  Eigen::Array2d ss_xx_yy = Eigen::Array2d::Zero();      // sum x^2, sum y^2
  Eigen::Array2d ss_xy_xz = Eigen::Array2d::Zero();      // sum xy, sum xz
  Eigen::Array2d ss_yz_zz = Eigen::Array2d::Zero();      // sum yz, sum z^2
  double sz = 0;
  int n = 0;
  void Add(const Eigen::Vector3d& d) {
    const double x = d.x(), y = d.y(), z = d.z();
    const Eigen::Array2d xy(x, y), yz(y, z);
    s_xy += xy;
    ss_xx_yy += xy * xy;
    ss_xy_xz += Eigen::Array2d(x, x) * yz;
    ss_yz_zz += yz * Eigen::Array2d(z, z);
    sz += z;
    ++n;
  }
  double sx() const { return s_xy[0]; }
  double sy() const { return s_xy[1]; }
  double xx() const { return ss_xx_yy[0]; }
  double yy() const { return ss_xx_yy[1]; }
  double xy() const { return ss_xy_xz[0]; }
  double xz() const { return ss_xy_xz[1]; }
  double yz() const { return ss_yz_zz[0]; }
  double zz() const { return ss_yz_zz[1]; }
};

struct Fit {
  Eigen::Vector3d mean, normal, lambda;  // lambda ascending
  bool ok = false;
};

// The smallest eigenvalue of the symmetric 3 x 3 `cov` with the trace `tr`,
// the sum `c1` of its principal 2 x 2 minors and the determinant `det`, by
// Newton's method on its characteristic polynomial
//   p(l) = det(cov - l I) = det - c1 l + tr l^2 - l^3 = (l0 - l)(l1 - l)(l2 - l)
// from l = 0 (cov is a covariance: l0 >= 0, up to rounding). Below l0 every
// factor is positive, so p is positive, decreasing and convex there (p'' =
// 2 ((l0 - l) + (l1 - l) + (l2 - l)) > 0): the iterates climb to l0 without
// overshooting it, quadratically where l0 lies well apart from l1 (a
// plane's box: mostly three to five steps). False where six steps did not settle
// it to 1e-6 of the trace (l0 near l1: no plane; the caller solves in
// closed form).
bool SmallestEigenvalue(double tr, double c1, double det, double& l0) {
  double l = 0;
  for (int it = 0; it < 6; ++it) {
    const double p = det - l * (c1 - l * (tr - l));
    const double dp = -c1 + l * (2.0 * tr - 3.0 * l);
    if (!(dp < 0)) return false;
    const double step = p / dp;
    l -= step;
    if (std::abs(step) <= 1e-6 * tr) {
      l0 = l;
      return true;
    }
  }
  return false;
}

}  // namespace

CovarianceEigen SolveCovariance(const Eigen::Matrix3d& cov) {
  // The smallest eigenvalue by Newton's method (SmallestEigenvalue), the
  // other two from the quadratic it leaves; where that does not settle, all
  // three in closed form (O. K. Smith, "Eigenvalues of a symmetric 3 x 3
  // matrix", Comm. ACM 4(4):168, 1961: an acos and a cos, twice Newton's
  // cost on a plane's box). The smallest one's eigenvector is the largest
  // cross product of two rows of cov - lambda I (they are all orthogonal to
  // it). Where that is ill-conditioned (the two smallest eigenvalues nearly
  // equal: no plane) Eigen's solver decides.
  CovarianceEigen e;
  const double tr = cov.trace();
  const double c1 = cov(0, 0) * cov(1, 1) + cov(0, 0) * cov(2, 2) + cov(1, 1) * cov(2, 2) - cov(0, 1) * cov(0, 1) -
                    cov(0, 2) * cov(0, 2) - cov(1, 2) * cov(1, 2);
  double l0 = 0, l1 = 0, l2 = 0;
  bool solved = false;
  if (SmallestEigenvalue(tr, c1, cov.determinant(), l0)) {
    // l1 + l2 = tr - l0 and l1 l2 = c1 - l0 (l1 + l2); l1 from the product
    // (no cancellation where l1 << l2).
    const double sum = tr - l0, product = c1 - l0 * sum;
    l2 = 0.5 * sum + std::sqrt(std::max(0.0, 0.25 * sum * sum - product));
    l1 = l2 > 0 ? product / l2 : 0.0;
    solved = true;
  } else {
    const double q = tr / 3.0;
    const double p1 = cov(0, 1) * cov(0, 1) + cov(0, 2) * cov(0, 2) + cov(1, 2) * cov(1, 2);
    const double p2 = (cov(0, 0) - q) * (cov(0, 0) - q) + (cov(1, 1) - q) * (cov(1, 1) - q) +
                      (cov(2, 2) - q) * (cov(2, 2) - q) + 2.0 * p1;
    const double p = std::sqrt(p2 / 6.0);
    if (p > 1e-12 * std::max(q, 1e-300)) {
      const Eigen::Matrix3d b = (cov - q * Eigen::Matrix3d::Identity()) / p;
      const double phi = std::acos(std::clamp(b.determinant() / 2.0, -1.0, 1.0)) / 3.0;
      // cos(phi + 2 pi / 3) = -(cos phi + sqrt(3) sin phi) / 2, with sin phi >= 0
      // for phi in [0, pi / 3]: one cosine instead of two.
      const double cos_phi = std::cos(phi), sin_phi = std::sqrt(std::max(0.0, 1.0 - cos_phi * cos_phi));
      l2 = q + 2.0 * p * cos_phi;
      l0 = q - p * (cos_phi + std::numbers::sqrt3 * sin_phi);
      l1 = 3.0 * q - l2 - l0;
      solved = true;
    }
  }
  if (solved && l1 - l0 > 1e-6 * (l2 - l0)) {
    const Eigen::Matrix3d a = cov - l0 * Eigen::Matrix3d::Identity();
    const Eigen::Vector3d c01 = a.row(0).cross(a.row(1)), c02 = a.row(0).cross(a.row(2)), c12 = a.row(1).cross(a.row(2));
    const double n01 = c01.squaredNorm(), n02 = c02.squaredNorm(), n12 = c12.squaredNorm();
    const double best = std::max({n01, n02, n12});
    if (best > 0) {
      e.vector = (best == n01 ? c01 : best == n02 ? c02 : c12) / std::sqrt(best);
      e.values = Eigen::Vector3d(l0, l1, l2).cwiseMax(0.0);
      return e;
    }
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(cov);  // closed form for 3x3; eigenvalues ascending
  e.vector = eig.eigenvectors().col(0);
  e.values = eig.eigenvalues().cwiseMax(0.0);
  return e;
}

namespace {

Fit Solve(const Moments& m) {
  Fit f;
  if (m.n < 3) return f;
  const double inv = 1.0 / m.n;
  f.mean = Eigen::Vector3d(m.sx(), m.sy(), m.sz) * inv;
  const Eigen::Vector3d& c = f.mean;
  Eigen::Matrix3d cov;
  cov(0, 0) = m.xx() * inv - c.x() * c.x();
  cov(1, 1) = m.yy() * inv - c.y() * c.y();
  cov(2, 2) = m.zz() * inv - c.z() * c.z();
  cov(0, 1) = cov(1, 0) = m.xy() * inv - c.x() * c.y();
  cov(0, 2) = cov(2, 0) = m.xz() * inv - c.x() * c.z();
  cov(1, 2) = cov(2, 1) = m.yz() * inv - c.y() * c.z();
  const CovarianceEigen e = SolveCovariance(cov);
  f.normal = e.vector;
  f.lambda = e.values;
  f.ok = true;
  return f;
}

// Fits the neighbours (offsets from the centre); refits without the far side
// of a crease when the first fit is not flat. ok is false where the
// neighbours are too few or lie on a line.
struct NeighbourFit {
  Fit fit;
  bool ok = false;
  int points = 0;  // the neighbours given
};

// The range noise as the boxes are judged by it (NormalOptions::range_noise_m):
// sigma^2, and (noise_sigmas sigma)^2 where that exceeds shift_rms_m (else
// 0: the crease tests alone judge), with the point's ray u.
struct Noise {
  double sigma2 = 0, judge2 = 0;
  Eigen::Vector3d u = Eigen::Vector3d::Zero();
  // The noise's share of a fit's lambda3 across its plane, at noise_sigmas.
  double Floor(const Fit& f) const {
    const double c = f.normal.dot(u);
    return judge2 * c * c;
  }
};

// `sums`: the moments of d[0, count) where the caller summed them while
// gathering (the same sums in the same order).
NeighbourFit FitNeighbours(const Eigen::Vector3d* d, int count, const NormalOptions& o, const Noise& noise = {},
                           const Moments* sums = nullptr) {
  Moments m;
  if (sums) m = *sums;
  else
    for (int k = 0; k < count; ++k) m.Add(d[k]);
  Fit f = Solve(m);
  // A box as flat as its range noise straddles no crease: it is not refitted.
  for (int it = 0; it < o.refine_iterations && f.ok && f.lambda[1] > 0 && f.lambda[0] > o.refine_flatness * f.lambda[1] &&
                   f.lambda[0] > noise.Floor(f);
       ++it) {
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
  NeighbourFit r;
  r.points = count;
  r.fit = f;
  r.ok = m.n >= o.min_neighbours && f.ok && f.lambda[1] >= o.min_spread_ratio * f.lambda[2];
  return r;
}

// The flatness is the box's beyond its range noise where the noise judges
// (sigma2 > 0): lambda3 less sigma^2 (n . u)^2.
void Store(const NeighbourFit& r, const Eigen::Vector3d& view_dir, double max_incidence_rad, Normals& out, size_t i,
           double sigma2 = 0) {
  if (!r.ok || std::abs(r.fit.normal.dot(view_dir)) < std::cos(max_incidence_rad) * view_dir.norm()) {
    out.valid[i] = 0;
    return;
  }
  const Fit& f = r.fit;
  Eigen::Vector3d n = f.normal;
  if (n.dot(view_dir) < 0) n = -n;  // face the sensor
  out.normal[i] = n.cast<float>();
  if (!out.eigenvalues.empty()) out.eigenvalues[i] = f.lambda.cast<float>();
  const double c = sigma2 > 0 ? n.dot(view_dir) / view_dir.norm() : 0.0;
  const double beyond_noise = std::max(0.0, f.lambda[0] - sigma2 * c * c);
  out.flatness[i] = f.lambda[1] > 0 ? static_cast<float>(beyond_noise / f.lambda[1]) : 1.0f;
  out.valid[i] = 1;
}

// Angle between neighbouring grid cells along (dr, dc) at point i, measured
// from the ray directions of the cells `span` steps away (on either side) so
// range noise does not enter; `fallback` where neither cell has a return.
// A tilting 2D scanner needs it: its scan lines converge at the tilt axis
// (beams pointing along the axis hardly move as the platform tilts), so there
// the rows lie far closer in angle than the nominal tilt step.
double LocalStep(const Cloud& cloud, const Grid& g, size_t i, const Eigen::Vector3d& u, int dr, int dc, int span,
                 double fallback) {
  const int r0 = cloud.row[i], c0 = cloud.col[i];
  for (int side : {1, -1}) {
    const int r = r0 + side * dr * span, c = c0 + side * dc * span;
    if (r < 0 || r >= g.rows || c < 0 || c >= g.cols) continue;
    const int32_t j = g.At(r, c);
    if (j < 0) continue;
    const Eigen::Vector3d v = (cloud.points[j] - cloud.Viewpoint(j)).normalized();
    // The chord between unit vectors: the angle to 1e-4 (relative) below 2 deg.
    return (u - v).norm() / span;
  }
  return fallback;
}

// static_cast<int>(std::lround(x)) for x >= 0: below 2^30 the integer part
// by truncation, plus one from a fraction of a half (x - t is exact), with
// no library call (x86-64's baseline has no rounding instruction; lround
// took 6 M of the normals' 372 M instructions on a generated sweep);
// lround itself beyond.
int RoundNonNegative(double x) {
  if (!(x < 0x1p30)) return static_cast<int>(std::lround(x));
  const int t = static_cast<int>(x);
  return t + static_cast<int>(x - t >= 0.5);
}

// Lattice stride that makes one lattice step span `step` radians, given the
// local angle per cell; at most `max_stride`.
// (Where the local angle is a rounding error, step / per_cell above 2^31,
// lround's value wraps in the int and the stride is usually 1, not
// max_stride: a few points where a tilting SICK's scan lines meet at its
// axis. Kept as it is: capping it there moved cm-mode results, see
// docs/benchmarks.md, session 28.)
int Stride(double step, double per_cell, int max_stride) {
  if (!(per_cell > 0)) return max_stride;
  return std::clamp(RoundNonNegative(step / per_cell), 1, std::max(1, max_stride));
}

// The angular step of point i's lattice: equal along both axes (the denser
// one strided), widened near the sensor so the box spans at least
// min_half_extent_m.
double BoxStep(const Grid& g, const NormalOptions& o, double range) {
  return std::max({g.row_step_rad, g.col_step_rad, o.min_half_extent_m / (o.half_window * std::max(range, 1e-3))});
}

// Rows are fitted every RowsPerFit rows: as many rows as one lattice step
// of the point's box (`step`, BoxStep's) spans (so the rows between are
// never farther from a fitted row than the box's own cells), at most
// row_subsample.
int RowsPerFit(const Grid& g, const NormalOptions& o, double step) {
  if (o.row_subsample <= 1 || !(g.row_step_rad > 0)) return 1;
  const double rows = step / g.row_step_rad + 1e-9;  // positive: its floor by truncation
  return rows >= o.row_subsample ? o.row_subsample : std::max(1, static_cast<int>(rows));
}

// `plane`, where given, tells whether the centred box was whole and fitted a
// plane within shift_rms_m (FillColumns fills from such points).
NeighbourFit OrganisedFit(const Cloud& cloud, const NormalOptions& o, size_t i, const Noise& judge, bool* plane = nullptr) {
  {
    const Grid& g = cloud.grids[cloud.grid_id[i]];
    const Eigen::Vector3d& c = cloud.points[i];
    const Eigen::Vector3d view = cloud.Viewpoint(i) - c;
    const double range = view.norm();
    // The strides come from the local angular spacing of the grid.
    const double step = BoxStep(g, o, range);
    const Eigen::Vector3d u = -view / std::max(range, 1e-12);
    const int nominal_rs = std::max(1, RoundNonNegative(step / g.row_step_rad));
    const int nominal_cs = std::max(1, RoundNonNegative(step / g.col_step_rad));
    const int rs = Stride(step, LocalStep(cloud, g, i, u, 1, 0, nominal_rs * o.half_window, g.row_step_rad),
                          (g.rows - 1) / (2 * o.half_window));
    const int cs = Stride(step, LocalStep(cloud, g, i, u, 0, 1, nominal_cs * o.half_window, g.col_step_rad),
                          (g.cols - 1) / (2 * o.half_window));
    const double gate = std::max(o.min_gate_m, o.gate_factor * o.half_window * range * step);
    const int r0 = cloud.row[i], c0 = cloud.col[i];
    const int h = o.half_window;
    const double shift2 = o.shift_rms_m * o.shift_rms_m;
    Noise noise = judge;
    noise.u = u;
    // A plane within the noise: lambda3 at most shift_rms_m^2, or at most
    // the range noise's share where that judges.
    auto within = [&](const NeighbourFit& f) { return f.fit.lambda[0] <= std::max(shift2, noise.Floor(f.fit)); };
    // The best box of lattice strides (rs, cs), its reach scaled by `scale`
    // for the depth-edge gate; `cut` tells whether the centred box lacked
    // cells (the grid's border, cells without a return, the depth-edge gate).
    auto best_box = [&](int box_rs, int box_cs, double scale, bool& cut, bool& plain) {
      // The lattice cells (r0 + dr * box_rs, c0 + dc * box_cs) for dr in [r_lo, r_hi],
      // dc in [c_lo, c_hi], within the depth-edge gate (scaled with the reach).
      Eigen::Vector3d d[441];  // (2 * 10 + 1)^2: the largest window (half_window 10)
      auto window = [&](int r_lo, int r_hi, int c_lo, int c_hi) {
        const int reach = std::max({-r_lo, r_hi, -c_lo, c_hi});
        const double g2 = gate * gate * scale * scale * reach * reach / (o.half_window * o.half_window);
        // The moments are summed as the cells are gathered, over the
        // lattice rows and columns inside the grid (r0 + dr box_rs in
        // [0, rows), c0 + dc box_cs in [0, cols)), row by row.
        int count = 0;
        Moments m;
        const int dr_lo = std::max(r_lo, -(r0 / box_rs)), dr_hi = std::min(r_hi, (g.rows - 1 - r0) / box_rs);
        const int dc_lo = std::max(c_lo, -(c0 / box_cs)), dc_hi = std::min(c_hi, (g.cols - 1 - c0) / box_cs);
        const Eigen::Vector3d* points = cloud.points.data();
        for (int dr = dr_lo; dr <= dr_hi && dc_lo <= dc_hi; ++dr) {
          const int32_t* cell = g.cell.data() + static_cast<size_t>(r0 + dr * box_rs) * static_cast<size_t>(g.cols) +
                                (c0 + dc_lo * box_cs);
          for (int dc = dc_lo; dc <= dc_hi; ++dc, cell += box_cs) {
            const int32_t j = *cell;
            if (j < 0) continue;
            const Eigen::Vector3d q = points[j] - c;
            if (q.squaredNorm() <= g2) d[count++] = q, m.Add(q);
          }
        }
        return FitNeighbours(d, count, o, noise, &m);
      };
      // The centred box, moved inside the grid where it would reach past its
      // border (NormalOptions::inside_boxes): the lattice steps to the
      // border below and above the point, and the box's first cell.
      auto inside = [&](int at, int stride, int size) {
        const int below = at / stride, above = (size - 1 - at) / stride;
        if (!o.inside_boxes || (below >= h && above >= h) || below + above < 2 * h) return -h;
        return below < h ? -below : -(2 * h - above);
      };
      const int r_lo = inside(r0, box_rs, g.rows), c_lo = inside(c0, box_cs, g.cols);
      NeighbourFit best;
      bool moved = r_lo != -h || c_lo != -h;
      if (moved) {
        best = window(r_lo, r_lo + 2 * h, c_lo, c_lo + 2 * h);
        moved = best.ok && within(best);  // else the centred box and those below decide
      }
      if (!moved) best = window(-h, h, -h, h);
      cut = !moved && best.points < (2 * h + 1) * (2 * h + 1);
      // A whole centred box (not moved, not cut: two neighbours' boxes cut
      // by the same edge fit the same cells and agree, though the point
      // between would fit others) within shift_rms_m (FillColumns).
      plain = !moved && best.points == (2 * h + 1) * (2 * h + 1) && best.ok && best.fit.lambda[0] <= shift2;
      if (o.shift_rms_m > 0 && (!best.ok || !within(best))) {
        // Not a plane within the noise: the box may straddle a crease or lie
        // across a surface narrower than itself (a door jamb a few beams
        // wide). Try boxes with the point on their edge, and thin ones two
        // cells wide and twice as long, and keep the one that fits a plane
        // best (the smallest lambda3) among those through the point, stopping
        // at the first within the noise (the wide shifted boxes come first:
        // more points, a steadier normal).
        const int t = 2 * h;
        const int candidates[8][4] = {{-h, h, -t, 0}, {-h, h, 0, t}, {-t, 0, -h, h}, {0, t, -h, h},
                                      {-t, t, -1, 0}, {-t, t, 0, 1}, {-1, 0, -t, t}, {0, 1, -t, t}};
        for (const auto& w : candidates) {
          const NeighbourFit f = window(w[0], w[1], w[2], w[3]);
          // The plane must pass through the point itself (the origin of the
          // offsets): a box on the neighbouring surface fits that surface.
          const bool through = std::abs(f.fit.normal.dot(f.fit.mean)) <= std::max(o.shift_rms_m, std::sqrt(noise.Floor(f.fit)));
          if (f.ok && through && (!best.ok || f.fit.lambda[0] < best.fit.lambda[0])) best = f;
          if (best.ok && within(best)) break;  // a plane within the noise: good enough
        }
      }
      return best;
    };
    bool cut = false, plain = false;
    NeighbourFit best = best_box(rs, cs, 1.0, cut, plain);
    // Still no plane within the noise where the box was cut short: the
    // surface may be narrower than every box of this size (a sliver at the
    // image's border, a face seen a few pixels wide between missing
    // returns). The same boxes at half the strides are tried too, and kept
    // if they find a plane within the noise. (Only where the box was cut:
    // tried at every crease inside the grid, the smaller boxes changed the
    // crease normals of a tilting-SICK sweep enough to send one of the
    // registration tests' starts into a wrong alignment.)
    if (o.half_boxes && cut && o.shift_rms_m > 0 && (!best.ok || !within(best)) && (rs > 1 || cs > 1)) {
      bool small_cut = false, small_plain = false;
      const NeighbourFit small = best_box(std::max(1, rs / 2), std::max(1, cs / 2), 0.5, small_cut, small_plain);
      if (small.ok && within(small)) best = small;
    }
    if (plane) *plane = plain;
    return best;
  }
}

// Returns OrganisedFit's `plane`.
bool OrganisedPoint(const Cloud& cloud, const NormalOptions& o, size_t i, const Noise& judge, Normals& out) {
  bool plane = false;
  Store(OrganisedFit(cloud, o, i, judge, &plane), cloud.Viewpoint(i) - cloud.points[i], o.max_incidence_rad, out, i,
        judge.sigma2);
  return plane;
}

// Point i takes point j's normal, eigenvalues and flatness (a valid one).
void Take(Normals& out, size_t i, size_t j) {
  out.normal[i] = out.normal[j];
  if (!out.eigenvalues.empty()) out.eigenvalues[i] = out.eigenvalues[j];
  out.flatness[i] = out.flatness[j];
  out.valid[i] = 1;
}

// A point's state in the passes below: not fitted (a row between), fitted
// (its box no whole plane: FillColumns' kFittedPlane), or left for
// FillColumns to fill from the columns 2 (kFill2) or 1 (kFill1) either side.
constexpr uint8_t kFitted = 1, kFittedPlane = 2, kFill1 = 3, kFill2 = 4;

// Beyond the range where min_half_extent_m widens the box, its step (and
// so RowsPerFit) is the grid's own: known per grid without a square root,
// and so are the rows it fits (no division per point).
struct FarRows {
  double range2 = 0;
  int every = 1;
  std::vector<uint8_t> fits;  // per row: a multiple of `every`
};

std::vector<FarRows> FarRowsOf(const Cloud& cloud, const NormalOptions& o) {
  std::vector<FarRows> far(cloud.grids.size());
  for (size_t k = 0; k < far.size(); ++k) {
    const Grid& g = cloud.grids[k];
    const double widest = std::max(g.row_step_rad, g.col_step_rad);
    const double range = widest > 0 ? o.min_half_extent_m / (o.half_window * widest) : HUGE_VAL;
    far[k].range2 = std::max(range, 1e-3) * std::max(range, 1e-3) * (1 + 1e-9);
    far[k].every = RowsPerFit(g, o, widest);
    far[k].fits.resize(static_cast<size_t>(g.rows));
    for (int r = 0; r < g.rows; ++r) far[k].fits[static_cast<size_t>(r)] = r % far[k].every == 0;
  }
  return far;
}

// The first pass: the points of every RowsPerFit-th row fitted.
void FitEvaluatedRows(const Cloud& cloud, const NormalOptions& o, const Noise& judge, const std::vector<FarRows>& far,
                      size_t begin, size_t end, std::vector<uint8_t>& fitted, Normals& out) {
  for (size_t i = begin; i < end; ++i) {
    const int32_t gi = cloud.grid_id[i];
    const FarRows& f = far[static_cast<size_t>(gi)];
    const double range2 = (cloud.Viewpoint(i) - cloud.points[i]).squaredNorm();
    if (range2 >= f.range2) {
      if (!f.fits[static_cast<size_t>(cloud.row[i])]) continue;
    } else {
      const Grid& g = cloud.grids[static_cast<size_t>(gi)];
      if (cloud.row[i] % RowsPerFit(g, o, BoxStep(g, o, std::sqrt(range2))) != 0) continue;
    }
    if (o.column_copy_max_rad > 0 && (cloud.col[i] & 3) != 0) {
      fitted[i] = cloud.col[i] & 1 ? kFill1 : kFill2;  // FillColumns decides
      continue;
    }
    fitted[i] = OrganisedPoint(cloud, o, i, judge, out) ? kFittedPlane : kFitted;
  }
}

// The columns of the fitted rows FitEvaluatedRows left (all but every 4th),
// those marked `pending`, filled from the columns `off` either side (2,
// then 1): a point whose two neighbours there both fitted a whole centred
// box (not cut, not moved) within shift_rms_m (or were so filled), with
// normals within column_copy_max_rad of each other, and that lies on both
// planes (within three times the larger of shift_rms_m and the range noise
// across the plane, `sigma` |n . u|), takes their mean normal and the
// flatness (and eigenvalues) of the less flat; else its own fit. Inside a
// plane that saves three boxes in four. Across a crease, a depth edge or a
// curved surface the neighbours disagree (a cylinder of 0.3 m radius turns
// its normals by 3 deg between columns 0.5 deg apart at 1 m, by 17 deg at
// 5 m) or their boxes are cut or not flat enough, and the point fits its
// own. A box merely within a larger range noise does not count: under an
// LMS200's cm mode (1 cm of noise) the boxes on a cylinder of 0.2 m radius
// 7 m off, narrower than the box, all fit one flat face, and filled from
// them it grew into a plane (a third of its returns on it).
void FillColumns(const Cloud& cloud, const NormalOptions& o, const Noise& judge, double sigma, size_t begin, size_t end,
                 std::vector<uint8_t>& fitted, Normals& out, uint8_t pending, int off) {
  const double cos_max = std::cos(o.column_copy_max_rad);
  const double shift2 = o.shift_rms_m * o.shift_rms_m, sigma2 = sigma * sigma;
  const double cos_incidence = std::cos(o.max_incidence_rad);
  for (size_t i = begin; i < end; ++i) {
    if (fitted[i] != pending) continue;
    const Grid& g = cloud.grids[static_cast<size_t>(cloud.grid_id[i])];
    const int r = cloud.row[i], c = cloud.col[i];
    const int32_t a = c >= off ? g.At(r, c - off) : -1, b = c + off < g.cols ? g.At(r, c + off) : -1;
    if (a >= 0 && b >= 0 && fitted[a] == kFittedPlane && fitted[b] == kFittedPlane && out.valid[a] && out.valid[b]) {
      const Eigen::Vector3d na = out.normal[a].cast<double>(), nb = out.normal[b].cast<double>();
      if (na.dot(nb) >= cos_max) {
        const Eigen::Vector3d& p = cloud.points[i];
        const Eigen::Vector3d view = cloud.Viewpoint(i) - p;
        const double range = view.norm();
        auto on = [&](int32_t j, const Eigen::Vector3d& n) {
          const double dist = n.dot(p - cloud.points[j]), cu = range > 0 ? n.dot(view) / range : 1.0;
          return dist * dist <= 9.0 * std::max(shift2, sigma2 * cu * cu);
        };
        const Eigen::Vector3d n = (na + nb).normalized();
        if (on(a, na) && on(b, nb) && std::abs(n.dot(view)) >= cos_incidence * range) {
          Take(out, i, out.flatness[a] >= out.flatness[b] ? a : b);
          out.normal[i] = n.cast<float>();
          fitted[i] = kFittedPlane;
          continue;
        }
      }
    }
    fitted[i] = OrganisedPoint(cloud, o, i, judge, out) ? kFittedPlane : kFitted;
  }
}

// The second pass, over rows [r_begin, r_end) of grid g: each point
// between fitted rows takes the normal of the nearer of the nearest fitted
// points above and below it in its column (within row_subsample rows and
// copy_max_m), else its own fit. One sweep down the rows finds the fitted
// points above, one up those below (each starting row_subsample rows
// outside the block, so a block sees what the whole grid's sweep would);
// row by row, the memory is read in order.
void CopyBetweenFittedRows(const Cloud& cloud, const Grid& g, const NormalOptions& o, const Noise& judge, int r_begin,
                           int r_end, const std::vector<uint8_t>& fitted, Normals& out) {
  const size_t w = static_cast<size_t>(g.cols);
  std::vector<int32_t> above(static_cast<size_t>(r_end - r_begin) * w, -1);
  std::vector<int32_t> last(w, -1);
  constexpr int kNever = -(1 << 30);
  std::vector<int> last_row(w, kNever);
  for (int r = std::max(0, r_begin - o.row_subsample); r < r_end; ++r) {
    const int32_t* row = g.cell.data() + static_cast<size_t>(r) * w;
    for (size_t k = 0; k < w; ++k) {
      const int32_t j = row[k];
      if (j < 0) continue;
      if (fitted[j]) last[k] = j, last_row[k] = r;
      else if (r >= r_begin && r - last_row[k] <= o.row_subsample) above[static_cast<size_t>(r - r_begin) * w + k] = last[k];
    }
  }
  std::fill(last.begin(), last.end(), -1);
  std::fill(last_row.begin(), last_row.end(), -kNever);
  for (int r = std::min(g.rows, r_end + o.row_subsample) - 1; r >= r_begin; --r) {
    const int32_t* row = g.cell.data() + static_cast<size_t>(r) * w;
    for (size_t k = 0; k < w; ++k) {
      const int32_t i = row[k];
      if (i < 0) continue;
      if (fitted[i]) {
        last[k] = i, last_row[k] = r;
        continue;
      }
      if (r >= r_end) continue;
      // Above first, then below (a tie goes below).
      int32_t best = -1;
      double best_d = o.copy_max_m;
      for (const int32_t j : {above[static_cast<size_t>(r - r_begin) * w + k], last_row[k] - r <= o.row_subsample ? last[k] : -1}) {
        if (j < 0 || !out.valid[j]) continue;
        const double dist = (cloud.points[j] - cloud.points[i]).norm();
        if (dist <= best_d) best_d = dist, best = j;
      }
      if (best < 0) {
        OrganisedPoint(cloud, o, static_cast<size_t>(i), judge, out);
        continue;
      }
      Take(out, static_cast<size_t>(i), static_cast<size_t>(best));
    }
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
    const Eigen::Vector3d view = cloud.viewpoint_of.empty() ? Eigen::Vector3d(-c) : Eigen::Vector3d(cloud.Viewpoint(i) - c);
    Store(FitNeighbours(d.data(), count, o), view, o.max_incidence_rad, out, i);
  }
}


}  // namespace

double EstimateRangeNoise(const Cloud& cloud, const NormalOptions& o) {
  if (!cloud.organised() || !cloud.HasViewpoints()) return 0.0;
  NormalOptions plain = o;
  plain.refine_iterations = 0, plain.shift_rms_m = 0, plain.half_boxes = false, plain.inside_boxes = false;
  constexpr size_t kSample = 1024;
  const size_t n = cloud.size(), every = std::max<size_t>(1, n / kSample);
  std::vector<double> v;
  v.reserve(kSample + 1);
  for (size_t i = every / 2; i < n; i += every) {
    const NeighbourFit f = OrganisedFit(cloud, plain, i, Noise{});
    const int k = f.points;
    if (!f.ok || k < 8) continue;
    const double c = f.fit.normal.dot((cloud.points[i] - cloud.Viewpoint(i)).normalized());
    if (c * c < 0.25) continue;  // beyond 60 deg
    v.push_back(f.fit.lambda[0] * k / (k - 3) / (c * c));
  }
  if (v.size() < 100) return 0.0;
  const auto mid = v.begin() + static_cast<ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return std::sqrt(*mid / 0.97);
}

void NormalOptions::Check() const {
  if (half_window < 1 || half_window > 10) throw OptionError("normals.half_window must be in [1, 10]");
  if (!(min_half_extent_m >= 0)) throw OptionError("normals.min_half_extent_m must be >= 0");
  if (!(gate_factor > 0) || !(min_gate_m > 0)) throw OptionError("normals.gate_factor and normals.min_gate_m must be positive");
  if (min_neighbours < 3) throw OptionError("normals.min_neighbours must be at least 3");
  if (!(max_incidence_rad > 0 && max_incidence_rad <= std::numbers::pi / 2))
    throw OptionError("normals.max_incidence_deg must be in (0, 90]");
  if (!(min_spread_ratio >= 0 && min_spread_ratio < 1)) throw OptionError("normals.min_spread_ratio must be in [0, 1)");
  if (!(refine_flatness >= 0) || !(refine_min_gate_m >= 0) || !(refine_sigmas > 0) || refine_iterations < 0 ||
      refine_iterations > 10)
    throw OptionError("normals.refine_*: flatness and gate >= 0, sigmas > 0, iterations in [0, 10]");
  if (!(column_copy_max_rad >= 0 && column_copy_max_rad < std::numbers::pi / 2))
    throw OptionError("normals.column_copy_max_deg must be in [0, 90)");
  if (row_subsample < 1 || row_subsample > 16 || !(copy_max_m >= 0))
    throw OptionError("normals.row_subsample must be in [1, 16] and normals.copy_max_m >= 0");
  if (!(shift_rms_m >= 0)) throw OptionError("normals.shift_rms_m must be >= 0");
  if (!(range_noise_m < 1) || !(noise_sigmas >= 0))
    throw OptionError("normals.range_noise_m must be under 1 m (negative: estimated) and normals.noise_sigmas >= 0");
  if (knn < 3 || knn > 1000) throw OptionError("normals.knn must be in [3, 1000]");
  if (!(knn_max_radius_m > 0)) throw OptionError("normals.knn_max_radius_m must be positive");
}

// Points a worker takes at a time (the normals of one point do not depend on
// another's, so the schedule changes no result).
constexpr size_t kChunk = 4096;

Normals ComputeNormals(const Cloud& cloud, const NormalOptions& o, int threads) {
  o.Check();
  Normals out;
  const size_t n = cloud.size();
  out.normal.assign(n, Eigen::Vector3f::Zero());
  if (o.eigenvalues) out.eigenvalues.assign(n, Eigen::Vector3f::Zero());
  out.flatness.assign(n, 1.0f);
  out.valid.assign(n, 0);
  if (!cloud.viewpoint_of.empty() && !cloud.HasViewpoints())
    throw InputError("normals: " + std::to_string(cloud.viewpoint_of.size()) + " viewpoints for " + std::to_string(n) + " points");
  if (cloud.organised()) {
    if (!cloud.HasViewpoints()) throw InputError("normals: an organised cloud needs its points' viewpoints");
    out.range_noise_m = o.range_noise_m >= 0 ? o.range_noise_m : EstimateRangeNoise(cloud, o);
    Noise judge;
    if (o.noise_sigmas * out.range_noise_m > o.shift_rms_m) {
      judge.sigma2 = out.range_noise_m * out.range_noise_m;
      judge.judge2 = o.noise_sigmas * o.noise_sigmas * judge.sigma2;
      out.noise_judged = true;
    }
    // Evaluated rows first; the rows between then copy from them, in blocks
    // of kRows rows.
    std::vector<uint8_t> fitted(n, 0);
    const std::vector<FarRows> far = FarRowsOf(cloud, o);
    ParallelFor(n, threads, kChunk, [&](size_t b, size_t e, int) { FitEvaluatedRows(cloud, o, judge, far, b, e, fitted, out); });
    if (o.column_copy_max_rad > 0)
      for (const int off : {2, 1}) {
        const uint8_t pending = off == 2 ? kFill2 : kFill1;
        ParallelFor(n, threads, kChunk, [&](size_t b, size_t e, int) {
          FillColumns(cloud, o, judge, out.range_noise_m, b, e, fitted, out, pending, off);
        });
      }
    constexpr size_t kRows = 64;
    for (const Grid& g : cloud.grids)
      ParallelFor(static_cast<size_t>(g.rows), threads, kRows, [&](size_t b, size_t e, int) {
        CopyBetweenFittedRows(cloud, g, o, judge, static_cast<int>(b), static_cast<int>(e), fitted, out);
      });
  } else {
    PointsAdaptor adaptor{cloud.points};
    KdTree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16));
    tree.buildIndex();
    ParallelFor(n, threads, kChunk, [&](size_t b, size_t e, int) { UnorganisedRange(cloud, tree, o, b, e, out); });
  }
  return out;
}

}  // namespace envrecon
