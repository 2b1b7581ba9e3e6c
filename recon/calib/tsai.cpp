#include "recon/calib/tsai.h"

#include <ceres/ceres.h>
#include <cminpack.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "recon/base/error.h"
#include "recon/base/text_io.h"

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

// Whether the control points are coplanar (every zw 0); InputError for a
// point that is not finite, OptionError for too few points for the method.
bool CheckedCoplanar(const std::vector<ControlPoint>& pts) {
  bool coplanar = true;
  for (const auto& p : pts) {
    if (!p.world.allFinite() || !p.frame.allFinite()) throw InputError("Tsai calibration: a control point is not finite");
    coplanar = coplanar && p.world.z() == 0;
  }
  if (pts.size() < (coplanar ? 5u : 7u) + 4u)
    throw OptionError("Tsai calibration needs at least " + std::to_string((coplanar ? 5 : 7) + 4) + " control points, got " +
                      std::to_string(pts.size()));
  return coplanar;
}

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
  const bool coplanar = CheckedCoplanar(pts);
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

namespace {

// Paul's roll-pitch-yaw angles of R = Rz Ry Rx (R. P. Paul, Robot
// Manipulators, MIT Press 1981, p. 70), as Willson's solve_RPY_transform
// takes them: for the linear stage's not quite orthonormal R they are not
// EulerRad's.
Eigen::Vector3d PaulRpy(const Eigen::Matrix3d& r) {
  const double rz = std::atan2(r(1, 0), r(0, 0)), sg = std::sin(rz), cg = std::cos(rz);
  return {std::atan2(r(0, 2) * sg - r(1, 2) * cg, r(1, 1) * cg - r(0, 1) * sg),
          std::atan2(-r(2, 0), r(0, 0) * cg + r(1, 0) * sg), rz};
}

// One control point's residual as Willson's error functions take it: the
// distance in the undistorted sensor plane (mm) between the projection and
// the observed point with its distortion removed.
double UndistortedDistance(const Eigen::Matrix3d& r, const Eigen::Vector3d& t, double f, double xd, double yd,
                           double kappa1, const Eigen::Vector3d& w) {
  const Eigen::Vector3d xc = r * w + t;
  const double k = 1 + kappa1 * (xd * xd + yd * yd);
  return std::hypot(f * xc.x() / xc.z() - xd * k, f * xc.y() / xc.z() - yd * k);
}

struct Stage {
  const char* name;
  int info = 0;
  int evaluations = 0;
};

// MINPACK's lmdif with the constants of Willson's cal_main.c (REL_SENSOR_
// TOLERANCE_ftol 1e-5, REL_PARAM_TOLERANCE_xtol 1e-7, gtol 0, MAXFEV
// 1000 n, EPSFCN 1e-16, MODE 1, FACTOR 100). `fn(x, err)` fills one residual
// a point; false (or an exception) ends the stage as a failure.
template <class Fn>
void Lmdif(Stage& stage, int m, std::vector<double>& x, Fn fn) {
  const int n = static_cast<int>(x.size());
  std::vector<double> fvec(m), diag(n), fjac(static_cast<size_t>(m) * n), qtf(n), wa1(n), wa2(n), wa3(n), wa4(m);
  std::vector<int> ipvt(n);
  struct Ctx {
    Fn* fn;
    std::string error;
  } ctx{&fn, {}};
  auto call = [](void* p, int, int, const double* xv, double* err, int) -> int {
    Ctx& c = *static_cast<Ctx*>(p);
    try {
      return (*c.fn)(xv, err) ? 0 : -1;
    } catch (const std::exception& e) {
      c.error = e.what();
      return -1;
    }
  };
  stage.info = lmdif(call, &ctx, m, n, x.data(), fvec.data(), 1e-5, 1e-7, 0.0, 1000 * n, 1e-16, diag.data(), 1, 100.0, 0,
                     &stage.evaluations, fjac.data(), m, ipvt.data(), qtf.data(), wa1.data(), wa2.data(), wa3.data(),
                     wa4.data());
  if (stage.info < 0 || !std::all_of(x.begin(), x.end(), [](double v) { return std::isfinite(v); }))
    throw OptionError(std::string("Tsai calibration (Willson's stages): the stage '") + stage.name + "' failed" +
                      (ctx.error.empty() ? std::string(": the control points determine no camera") : ": " + ctx.error));
}

}  // namespace

TsaiResult CalibrateTsaiWillson(const std::vector<ControlPoint>& pts, const TsaiSensor& sensor,
                                const Eigen::Vector2d& center) {
  const bool coplanar = CheckedCoplanar(pts);
  const int m = static_cast<int>(pts.size());
  const double dpx = sensor.dpx(), dpy = sensor.dpy();
  std::vector<Stage> stages;
  TsaiResult res;
  res.coplanar = coplanar;
  TsaiCamera& cam = res.camera;
  cam.sensor = sensor;
  Eigen::Matrix3d r;
  Eigen::Vector3d t;
  double f = 0, kappa1 = 0, sx = 1, cx = center.x(), cy = center.y();

  // Stage 1 (cc_ / ncc_three_parm_optimization): the linear start, then f,
  // Tz and kappa1 with R, Tx and Ty held.
  const Linear l = LinearStart(pts, sensor, center, coplanar);
  r = l.R, t = {l.tx, l.ty, l.tz}, f = l.f, sx = l.sx;
  if (!coplanar) {
    // ncc_compute_better_R: the rotation rebuilt from its angles, and f and
    // Tz approximated again with it.
    r = EulerMatrix(PaulRpy(r).x(), PaulRpy(r).y(), PaulRpy(r).z());
    // His ncc_compute_Tx_and_Ty takes Tx = U4 Ty before sx is known (Tsai's
    // U4 is sx Tx / Ty), and stage 1 holds it: so here too.
    t.x() *= sx;
    Eigen::MatrixXd a(m, 2);
    Eigen::VectorXd b(m);
    for (int i = 0; i < m; ++i) {
      const double yd = dpy * (pts[i].frame.y() - cy);
      a.row(i) << r.row(1).dot(pts[i].world) + t.y(), -yd;
      b(i) = r.row(2).dot(pts[i].world) * yd;
    }
    const Eigen::Vector2d ft = a.colPivHouseholderQr().solve(b);
    if (!(ft(0) > 0)) throw OptionError("Tsai calibration: the control points determine no camera (f <= 0 in stage 2)");
    f = ft(0), t.z() = ft(1);
  }
  {
    Stage s{"f, Tz, kappa1"};
    std::vector<double> x = {f, t.z(), 0.0};
    Lmdif(s, m, x, [&](const double* v, double* err) {
      for (int i = 0; i < m; ++i)
        err[i] = UndistortedDistance(r, {t.x(), t.y(), v[1]}, v[0], dpx * (pts[i].frame.x() - cx) / sx,
                                     dpy * (pts[i].frame.y() - cy), v[2], pts[i].world);
      return true;
    });
    f = x[0], t.z() = x[1], kappa1 = x[2];
    stages.push_back(s);
  }
  if (coplanar) {
    // Stages 2 and 3 (cc_five_parm_optimization_with_late_ / _early_
    // distortion_removal): f, Tz, kappa1, Cx and Cy, the linear stage redone
    // for every Cx, Cy on the observed points, then on the points with
    // their distortion removed.
    for (const bool early : {false, true}) {
      // The linear stage at (Cx, Cy, kappa1): R, Tx, Ty.
      auto linear = [&](double k1, double ccx, double ccy) {
        std::vector<ControlPoint> q = pts;
        if (early)
          for (auto& p : q) {
            const double xd = dpx * (p.frame.x() - ccx), yd = dpy * (p.frame.y() - ccy), k = 1 + k1 * (xd * xd + yd * yd);
            p.frame = {xd * k / dpx + ccx, yd * k / dpy + ccy};
          }
        return std::pair{LinearStart(q, sensor, {ccx, ccy}, true), q};
      };
      Stage s{early ? "f, Tz, kappa1, Cx, Cy (distortion removed early)" : "f, Tz, kappa1, Cx, Cy (distortion removed late)"};
      std::vector<double> x = {f, t.z(), kappa1, cx, cy};
      Lmdif(s, m, x, [&](const double* v, double* err) {
        const auto [lin, q] = linear(v[2], v[3], v[4]);
        for (int i = 0; i < m; ++i)
          err[i] = UndistortedDistance(lin.R, {lin.tx, lin.ty, v[1]}, v[0], dpx * (q[i].frame.x() - v[3]),
                                       dpy * (q[i].frame.y() - v[4]), early ? 0.0 : v[2], q[i].world);
        return true;
      });
      f = x[0], t.z() = x[1], kappa1 = x[2], cx = x[3], cy = x[4];
      const Linear lin = linear(kappa1, cx, cy).first;
      r = lin.R, t.x() = lin.tx, t.y() = lin.ty;
      stages.push_back(s);
    }
  }
  // Stages 4 and 5 (cc_ / ncc_nic_optimization, cc_ / ncc_full_optimization):
  // everything but the principal point, then everything.
  for (const bool with_center : {false, true}) {
    Stage s{with_center ? "all" : "all but Cx, Cy"};
    const Eigen::Vector3d e = PaulRpy(r);
    std::vector<double> x = {e.x(), e.y(), e.z(), t.x(), t.y(), t.z(), kappa1, f};
    if (!coplanar) x.push_back(sx);
    if (with_center) x.push_back(cx), x.push_back(cy);
    Lmdif(s, m, x, [&](const double* v, double* err) {
      const Eigen::Matrix3d rv = EulerMatrix(v[0], v[1], v[2]);
      const double sxv = coplanar ? 1.0 : v[8];
      const double ccx = with_center ? v[x.size() - 2] : cx, ccy = with_center ? v[x.size() - 1] : cy;
      for (int i = 0; i < m; ++i)
        err[i] = UndistortedDistance(rv, {v[3], v[4], v[5]}, v[7], dpx * (pts[i].frame.x() - ccx) / sxv,
                                     dpy * (pts[i].frame.y() - ccy), v[6], pts[i].world);
      return true;
    });
    r = EulerMatrix(x[0], x[1], x[2]), t = {x[3], x[4], x[5]}, kappa1 = x[6], f = x[7];
    if (!coplanar) sx = x[8];
    if (with_center) cx = x[x.size() - 2], cy = x[x.size() - 1];
    stages.push_back(s);
  }
  cam.f = f, cam.kappa1 = kappa1, cam.cx = cx, cam.cy = cy, cam.sx = sx, cam.R = r, cam.T = t;
  // lmdif's info 1-4: a tolerance met; 5: MAXFEV reached; 6-8: tolerances too small to go on.
  res.converged = std::all_of(stages.begin(), stages.end(), [](const Stage& s) { return s.info >= 1 && s.info <= 4; });
  for (const auto& s : stages) {
    res.iterations += s.evaluations;
    if (s.info < 1 || s.info > 4) res.message += std::string(res.message.empty() ? "" : "; ") + "stage '" + s.name +
                                                 "' stopped with MINPACK info " + std::to_string(s.info);
  }
  res.errors = CalibrationErrors(cam, pts);
  return res;
}

}  // namespace envrecon
