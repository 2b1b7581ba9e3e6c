#include "recon/tsai.h"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "recon/error.h"
#include "recon/text_io.h"

namespace envrecon {
namespace {

template <typename T>
Eigen::Matrix<T, 3, 3> EulerMatrix(const T& rx, const T& ry, const T& rz) {
  // Willson's cc_full_optimization_error: R = Rz Ry Rx.
  using std::cos;
  using std::sin;
  const T sa = sin(rx), ca = cos(rx), sb = sin(ry), cb = cos(ry), sg = sin(rz), cg = cos(rz);
  Eigen::Matrix<T, 3, 3> r;
  r << cb * cg, cg * sa * sb - ca * sg, sa * sg + ca * cg * sb,  //
      cb * sg, sa * sb * sg + ca * cg, ca * sb * sg - cg * sa,   //
      -sb, cb * sa, ca * cb;
  return r;
}

// Residual of one control point in the undistorted sensor plane (mm), as
// Willson's full optimisation measures it: the projection of the world
// point against the observed pixel with its distortion removed.
struct UndistortedError {
  Eigen::Vector3d w;
  Eigen::Vector2d frame;
  double dpx, dpy;
  template <typename T>
  bool operator()(const T* f, const T* kappa1, const T* c, const T* sx, const T* euler, const T* t, T* res) const {
    const Eigen::Matrix<T, 3, 3> r = EulerMatrix(euler[0], euler[1], euler[2]);
    const Eigen::Matrix<T, 3, 1> xc = r * w.cast<T>() + Eigen::Matrix<T, 3, 1>(t[0], t[1], t[2]);
    const T xu1 = f[0] * xc.x() / xc.z(), yu1 = f[0] * xc.y() / xc.z();
    const T xd = T(dpx) * (T(frame.x()) - c[0]) / sx[0], yd = T(dpy) * (T(frame.y()) - c[1]);
    const T k = T(1) + kappa1[0] * (xd * xd + yd * yd);
    res[0] = xu1 - xd * k;
    res[1] = yu1 - yd * k;
    return true;
  }
};

struct Stats {
  double sum = 0, sum2 = 0, max = 0;
  int n = 0;
  void Add(double e) { sum += e, sum2 += e * e, max = std::max(max, e), ++n; }
  ErrorStats Get() const {
    ErrorStats s;
    if (n == 0) return s;
    s.mean = sum / n;
    s.stddev = n > 1 ? std::sqrt(std::max(0.0, (sum2 - sum * sum / n) / (n - 1))) : 0.0;
    s.max = max;
    s.sse = sum2;
    return s;
  }
};

struct Linear {
  Eigen::Matrix3d R;
  double tx = 0, ty = 0, sx = 1, f = 0, tz = 0;
};

// Tsai's stage 1 and the start of stage 2, after Willson's cc_compute_U,
// cc_compute_Tx_and_Ty, cc_compute_R, cc_compute_approximate_f_and_Tz and
// their ncc_ counterparts.
Linear LinearStart(const std::vector<ControlPoint>& pts, const TsaiSensor& s, const Eigen::Vector2d& c, bool coplanar) {
  const int n = static_cast<int>(pts.size());
  std::vector<double> xd(n), yd(n);
  for (int i = 0; i < n; ++i) xd[i] = s.dpx() * (pts[i].frame.x() - c.x()), yd[i] = s.dpy() * (pts[i].frame.y() - c.y());
  const int m = coplanar ? 5 : 7;
  Eigen::MatrixXd a(n, m);
  Eigen::VectorXd b(n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d& w = pts[i].world;
    if (coplanar) a.row(i) << yd[i] * w.x(), yd[i] * w.y(), yd[i], -xd[i] * w.x(), -xd[i] * w.y();
    else a.row(i) << yd[i] * w.x(), yd[i] * w.y(), yd[i] * w.z(), yd[i], -xd[i] * w.x(), -xd[i] * w.y(), -xd[i] * w.z();
    b(i) = xd[i];
  }
  const Eigen::VectorXd u = a.colPivHouseholderQr().solve(b);
  if (!u.allFinite()) throw OptionError("Tsai calibration: the control points determine no camera (stage 1)");
  Linear l;
  double ty2;
  if (coplanar) {
    const double r1 = u(0), r2 = u(1), r4 = u(3), r5 = u(4);
    const double sr = r1 * r1 + r2 * r2 + r4 * r4 + r5 * r5, det = r1 * r5 - r4 * r2;
    if (std::abs(det) > 1e-12 * sr) ty2 = (sr - std::sqrt(std::max(0.0, sr * sr - 4 * det * det))) / (2 * det * det);
    else ty2 = 1.0 / std::max({r1 * r1 + r2 * r2, r4 * r4 + r5 * r5, r1 * r1 + r4 * r4, r2 * r2 + r5 * r5});
  } else {
    ty2 = 1.0 / (u(4) * u(4) + u(5) * u(5) + u(6) * u(6));
  }
  // The sign of Ty: the point farthest from the image centre must project
  // on its own side of it.
  int far = 0;
  for (int i = 1; i < n; ++i)
    if (xd[i] * xd[i] + yd[i] * yd[i] > xd[far] * xd[far] + yd[far] * yd[far]) far = i;
  double r[9];
  for (double sign : {1.0, -1.0}) {
    l.ty = sign * std::sqrt(ty2);
    if (coplanar) {
      l.sx = 1;
      r[0] = u(0) * l.ty, r[1] = u(1) * l.ty, l.tx = u(2) * l.ty, r[3] = u(3) * l.ty, r[4] = u(4) * l.ty;
      r[2] = r[5] = 0;
    } else {
      l.sx = std::sqrt(u(0) * u(0) + u(1) * u(1) + u(2) * u(2)) * std::abs(l.ty);
      r[0] = u(0) * l.ty / l.sx, r[1] = u(1) * l.ty / l.sx, r[2] = u(2) * l.ty / l.sx, l.tx = u(3) * l.ty / l.sx;
      r[3] = u(4) * l.ty, r[4] = u(5) * l.ty, r[5] = u(6) * l.ty;
    }
    const Eigen::Vector3d& w = pts[far].world;
    const double x = r[0] * w.x() + r[1] * w.y() + r[2] * w.z() + l.tx, y = r[3] * w.x() + r[4] * w.y() + r[5] * w.z() + l.ty;
    if ((x >= 0) == (xd[far] >= 0) && (y >= 0) == (yd[far] >= 0)) break;
  }
  if (coplanar) {
    r[2] = std::sqrt(std::max(0.0, 1 - r[0] * r[0] - r[1] * r[1]));
    r[5] = std::sqrt(std::max(0.0, 1 - r[3] * r[3] - r[4] * r[4]));
    if (r[0] * r[3] + r[1] * r[4] > 0) r[5] = -r[5];  // rows 1 and 2 orthogonal
  }
  Eigen::Vector3d row1(r[0], r[1], r[2]), row2(r[3], r[4], r[5]);
  for (int attempt = 0; attempt < 2; ++attempt) {
    const Eigen::Vector3d row3 = row1.cross(row2);
    l.R.row(0) = row1, l.R.row(1) = row2, l.R.row(2) = row3;
    // Approximate f and Tz from the y equations, distortion ignored.
    Eigen::MatrixXd a2(n, 2);
    Eigen::VectorXd b2(n);
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d& w = pts[i].world;
      const double yi = row2.dot(w) + l.ty, wi = row3.dot(w);
      a2.row(i) << yi, -yd[i];
      b2(i) = wi * yd[i];
    }
    const Eigen::Vector2d ft = a2.colPivHouseholderQr().solve(b2);
    l.f = ft(0), l.tz = ft(1);
    if (l.f >= 0 || !coplanar) break;
    // Tsai: a negative f means the other sign of r3 and r6 (coplanar case).
    row1.z() = -row1.z(), row2.z() = -row2.z();
  }
  if (!(l.f > 0) || !std::isfinite(l.tz))
    throw OptionError("Tsai calibration: the control points determine no camera (f <= 0 in stage 2)");
  return l;
}

}  // namespace

Eigen::Vector3d TsaiCamera::EulerRad() const {
  // R = Rz Ry Rx: r7 = -sin(Ry), r8 = cos(Ry) sin(Rx), r9 = cos(Ry) cos(Rx), r4 = cos(Ry) sin(Rz), r1 = cos(Ry) cos(Rz).
  return {std::atan2(R(2, 1), R(2, 2)), std::asin(std::clamp(-R(2, 0), -1.0, 1.0)), std::atan2(R(1, 0), R(0, 0))};
}

Eigen::Matrix3d TsaiCamera::FromEuler(const Eigen::Vector3d& e) { return EulerMatrix(e.x(), e.y(), e.z()); }

bool TsaiCamera::Project(const Eigen::Vector3d& world, Eigen::Vector2d& frame) const {
  const Eigen::Vector3d xc = R * world + T;
  if (!(xc.z() > 0)) return false;
  const double xu = f * xc.x() / xc.z(), yu = f * xc.y() / xc.z();
  // Undistorted to distorted: solve kappa1 Rd^3 + Rd - Ru = 0 for Rd (Newton from Rd = Ru).
  const double ru = std::hypot(xu, yu);
  double rd = ru;
  for (int it = 0; it < 20 && kappa1 != 0 && ru > 0; ++it) {
    const double g = kappa1 * rd * rd * rd + rd - ru, dg = 3 * kappa1 * rd * rd + 1;
    if (dg <= 0) return false;  // beyond the distortion's fold
    const double step = g / dg;
    rd -= step;
    if (std::abs(step) < 1e-15 * std::max(1.0, ru)) break;
  }
  const double s = ru > 0 ? rd / ru : 1.0;
  frame = {sx * xu * s / sensor.dpx() + cx, yu * s / sensor.dpy() + cy};
  return true;
}

Eigen::Matrix<double, 3, 4> TsaiCamera::Matrix() const {
  Eigen::Matrix3d k;
  k << f * sx / sensor.dpx(), 0, cx, 0, f / sensor.dpy(), cy, 0, 0, 1;
  Eigen::Matrix<double, 3, 4> rt;
  rt.leftCols<3>() = R;
  rt.col(3) = T;
  return k * rt;
}

std::vector<ControlPoint> ParseControlPoints(std::string_view text, const std::string& file) {
  std::vector<ControlPoint> out;
  TextCursor cur(text, file);
  while (cur.NextLine()) {
    ControlPoint p;
    p.world.x() = cur.Double("xw");
    p.world.y() = cur.Double("yw");
    p.world.z() = cur.Double("zw");
    p.frame.x() = cur.Double("Xf");
    p.frame.y() = cur.Double("Yf");
    cur.ExpectEndOfLine();
    out.push_back(p);
  }
  if (out.empty()) throw InputError(file + ": no control points");
  return out;
}

TsaiErrors CalibrationErrors(const TsaiCamera& cam, const std::vector<ControlPoint>& pts) {
  Stats dist, undist, obj;
  const double dpx = cam.sensor.dpx(), dpy = cam.sensor.dpy();
  for (const auto& p : pts) {
    Eigen::Vector2d proj;
    if (cam.Project(p.world, proj)) dist.Add((proj - p.frame).norm());
    const Eigen::Vector3d xc = cam.R * p.world + cam.T;
    const double xu1 = cam.f * xc.x() / xc.z(), yu1 = cam.f * xc.y() / xc.z();
    const double xd = dpx * (p.frame.x() - cam.cx) / cam.sx, yd = dpy * (p.frame.y() - cam.cy);
    const double k = 1 + cam.kappa1 * (xd * xd + yd * yd);
    const double xu2 = xd * k, yu2 = yd * k;
    undist.Add(std::hypot(cam.sx * (xu1 - xu2) / dpx, (yu1 - yu2) / dpy));
    const Eigen::Vector3d ray(xu2, yu2, cam.f);
    obj.Add(xc.cross(ray).norm() / ray.norm());
  }
  return {dist.Get(), undist.Get(), obj.Get()};
}

TsaiResult CalibrateTsai(const std::vector<ControlPoint>& pts, const TsaiSensor& sensor, const Eigen::Vector2d& center,
                         int max_iterations) {
  bool coplanar = true;
  for (const auto& p : pts) {
    if (!p.world.allFinite() || !p.frame.allFinite()) throw InputError("Tsai calibration: a control point is not finite");
    coplanar = coplanar && p.world.z() == 0;
  }
  if (pts.size() < (coplanar ? 5u : 7u) + 4u)
    throw OptionError("Tsai calibration needs at least " + std::to_string((coplanar ? 5 : 7) + 4) + " control points, got " +
                      std::to_string(pts.size()));
  const Linear l = LinearStart(pts, sensor, center, coplanar);
  TsaiResult res;
  res.coplanar = coplanar;
  TsaiCamera& cam = res.camera;
  cam.sensor = sensor;
  cam.sx = l.sx;
  cam.cx = center.x(), cam.cy = center.y();
  cam.R = l.R;
  // The full optimisation, as Willson's cc_ / ncc_full_optimization: f,
  // kappa1, Cx, Cy, (sx), R and T together, from the linear start with no
  // distortion.
  double f = l.f, kappa1 = 0, c[2] = {center.x(), center.y()}, sx = l.sx, t[3] = {l.tx, l.ty, l.tz};
  Eigen::Vector3d euler = cam.EulerRad();
  double e[3] = {euler.x(), euler.y(), euler.z()};
  ceres::Problem problem;
  for (const auto& p : pts)
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<UndistortedError, 2, 1, 1, 2, 1, 3, 3>(
                                 new UndistortedError{p.world, p.frame, sensor.dpx(), sensor.dpy()}),
                             nullptr, &f, &kappa1, c, &sx, e, t);
  ceres::Solver::Options opt;
  opt.linear_solver_type = ceres::DENSE_QR;
  opt.max_num_iterations = std::max(1, max_iterations);
  opt.function_tolerance = 1e-15;
  opt.parameter_tolerance = 1e-15;
  opt.gradient_tolerance = 1e-15;
  ceres::Solver::Summary summary;
  if (coplanar) problem.SetParameterBlockConstant(&sx);
  ceres::Solve(opt, &problem, &summary);
  res.converged = summary.IsSolutionUsable() && summary.termination_type == ceres::CONVERGENCE;
  res.iterations = static_cast<int>(summary.iterations.size());
  if (!res.converged) res.message = summary.message;
  cam.f = f, cam.kappa1 = kappa1, cam.cx = c[0], cam.cy = c[1], cam.sx = sx;
  cam.R = TsaiCamera::FromEuler({e[0], e[1], e[2]});
  cam.T = {t[0], t[1], t[2]};
  res.errors = CalibrationErrors(cam, pts);
  return res;
}

}  // namespace envrecon
