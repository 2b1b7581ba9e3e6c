#include "recon/texture/mosaic.h"

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>
#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>
#include <vector>

#include "recon/base/error.h"

namespace envrecon {
namespace {

GrayImage Half(const GrayImage& in) {
  GrayImage out(std::max(1, in.width / 2), std::max(1, in.height / 2));
  for (int y = 0; y < out.height; ++y)
    for (int x = 0; x < out.width; ++x) {
      const int x0 = std::min(2 * x, in.width - 1), x1 = std::min(2 * x + 1, in.width - 1);
      const int y0 = std::min(2 * y, in.height - 1), y1 = std::min(2 * y + 1, in.height - 1);
      out.at(x, y) = 0.25f * (in.at(x0, y0) + in.at(x1, y0) + in.at(x0, y1) + in.at(x1, y1));
    }
  return out;
}

// Normalised coordinates of level-L pixels: x_n = ((x + 0.5) 2^L - 0.5 - c) / s,
// c the level-0 centre, s half the level-0 larger side; as an affine 3 x 3.
Eigen::Matrix3d ToNormalised(int width0, int height0, int level) {
  const double k = std::ldexp(1.0, level), s = 0.5 * std::max(width0, height0);
  Eigen::Matrix3d t = Eigen::Matrix3d::Identity();
  t(0, 0) = t(1, 1) = k / s;
  t(0, 2) = (0.5 * k - 0.5 - 0.5 * (width0 - 1)) / s;
  t(1, 2) = (0.5 * k - 0.5 - 0.5 * (height0 - 1)) / s;
  return t;
}

struct System {
  Eigen::Matrix<double, 8, 8> a = Eigen::Matrix<double, 8, 8>::Zero();
  Eigen::Matrix<double, 8, 1> b = Eigen::Matrix<double, 8, 1>::Zero();
  double cost = 0;  // mean squared error
  long n = 0;
};

// Eq. 11-13 over rows [y0, y1) of B at one pyramid level; `nn` maps
// normalised B coordinates to normalised A coordinates (the inverse of M).
// The normal matrix is summed as its 36 upper-triangle entries (plain
// multiply-adds the compiler keeps in registers), unscaled.
System AccumulateRows(const GrayImage& a, const GrayImage& b, const Eigen::Matrix3d& nn, const Eigen::Matrix3d& ta,
                      const Eigen::Matrix3d& tb, bool with_jacobian, int y0, int y1) {
  System s;
  double h[36] = {0};
  const Eigen::Matrix3d ta_inv = ta.inverse();
  const double to_a_pixels = ta_inv(0, 0);  // level-L A pixels per normalised unit
  for (int y = y0; y < y1; ++y)
    for (int x = 0; x < b.width; ++x) {
      const double xn = tb(0, 0) * x + tb(0, 2), yn = tb(1, 1) * y + tb(1, 2);
      const double u = nn(0, 0) * xn + nn(0, 1) * yn + nn(0, 2), v = nn(1, 0) * xn + nn(1, 1) * yn + nn(1, 2);
      const double d = nn(2, 0) * xn + nn(2, 1) * yn + nn(2, 2);
      if (!(d > 1e-9)) continue;
      const double wx = u / d, wy = v / d;
      const double ax = ta_inv(0, 0) * wx + ta_inv(0, 2), ay = ta_inv(1, 1) * wy + ta_inv(1, 2);
      double va;
      Eigen::Vector2d g;
      const float vb = b.at(x, y);
      if (!std::isfinite(vb)) continue;  // no data here
      if (!SampleBilinear(a, ax, ay, va, with_jacobian ? &g : nullptr) || !std::isfinite(va)) continue;
      const double e = va - vb;
      s.cost += e * e;
      ++s.n;
      if (!with_jacobian) continue;
      const double gx = g.x() * to_a_pixels / d, gy = g.y() * to_a_pixels / d;
      const double sw = -(gx * wx + gy * wy);
      const double j[8] = {gx * xn, gx * yn, gx, gy * xn, gy * yn, gy, sw * xn, sw * yn};
      int k = 0;
      for (int r = 0; r < 8; ++r)
        for (int q = r; q < 8; ++q) h[k++] += j[r] * j[q];
      for (int r = 0; r < 8; ++r) s.b[r] -= e * j[r];
    }
  int k = 0;
  for (int r = 0; r < 8; ++r)
    for (int q = r; q < 8; ++q) s.a(r, q) = s.a(q, r) = h[k++];
  return s;
}

// The whole level, its rows split over `threads`, then normalised by the
// overlap (eq. 13).
System Accumulate(const GrayImage& a, const GrayImage& b, const Eigen::Matrix3d& nn, const Eigen::Matrix3d& ta,
                  const Eigen::Matrix3d& tb, bool with_jacobian, int threads) {
  const int parts = std::clamp(std::min(threads, b.height / 64), 1, 16);
  System s;
  if (parts == 1) {
    s = AccumulateRows(a, b, nn, ta, tb, with_jacobian, 0, b.height);
  } else {
    std::vector<System> part(static_cast<size_t>(parts));
    std::vector<std::thread> pool;
    auto rows = [&](int p) { return static_cast<int>(static_cast<long>(b.height) * p / parts); };
    for (int p = 1; p < parts; ++p)
      pool.emplace_back([&, p] { part[p] = AccumulateRows(a, b, nn, ta, tb, with_jacobian, rows(p), rows(p + 1)); });
    part[0] = AccumulateRows(a, b, nn, ta, tb, with_jacobian, 0, rows(1));
    for (auto& t : pool) t.join();
    for (const System& q : part) s.a += q.a, s.b += q.b, s.cost += q.cost, s.n += q.n;
  }
  if (s.n > 0) s.a /= static_cast<double>(s.n), s.b /= static_cast<double>(s.n), s.cost /= static_cast<double>(s.n);
  return s;
}

Eigen::Matrix3d FromParams(const Eigen::Matrix<double, 8, 1>& p) {
  Eigen::Matrix3d m;
  m << p(0), p(1), p(2), p(3), p(4), p(5), p(6), p(7), 1.0;
  return m;
}

Eigen::Matrix<double, 8, 1> ToParams(Eigen::Matrix3d m) {
  m /= m(2, 2);
  Eigen::Matrix<double, 8, 1> p;
  p << m(0, 0), m(0, 1), m(0, 2), m(1, 0), m(1, 1), m(1, 2), m(2, 0), m(2, 1);
  return p;
}

// The rotation model: N (A from B, normalised coordinates) of the camera
// turn R_t (= R^T, B's camera to A's) through K and the normalisations.
struct RotationModel {
  Eigen::Matrix3d left, right;  // N = left * R_t * right
  Eigen::Matrix3d N(const Eigen::Matrix3d& rt) const {
    Eigen::Matrix3d n = left * rt * right;
    return n / n(2, 2);
  }
  // d ToParams(N(exp([w]x) rt)) / dw at w = 0, by central differences.
  Eigen::Matrix<double, 8, 3> Tangent(const Eigen::Matrix3d& rt) const {
    Eigen::Matrix<double, 8, 3> d;
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d w = Eigen::Vector3d::Zero();
      w[k] = 1e-6;
      const Eigen::Matrix3d rp = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() * rt;
      const Eigen::Matrix3d rm = Eigen::AngleAxisd(w.norm(), -w.normalized()).toRotationMatrix() * rt;
      d.col(k) = (ToParams(N(rp)) - ToParams(N(rm))) / 2e-6;
    }
    return d;
  }
};

// The rotation nearest K^-1 M^-1 K (M: A to B, so this is B's camera to A's), det +1.

}  // namespace

bool SampleBilinear(const GrayImage& img, double x, double y, double& value, Eigen::Vector2d* gradient) {
  if (!(x >= 0 && y >= 0 && x <= img.width - 1 && y <= img.height - 1)) return false;
  const int x0 = std::min(static_cast<int>(x), std::max(0, img.width - 2)), y0 = std::min(static_cast<int>(y), std::max(0, img.height - 2));
  const int x1 = std::min(x0 + 1, img.width - 1), y1 = std::min(y0 + 1, img.height - 1);
  const double fx = x - x0, fy = y - y0;
  const double p00 = img.at(x0, y0), p10 = img.at(x1, y0), p01 = img.at(x0, y1), p11 = img.at(x1, y1);
  value = (1 - fy) * ((1 - fx) * p00 + fx * p10) + fy * ((1 - fx) * p01 + fx * p11);
  if (gradient) *gradient = {(1 - fy) * (p10 - p00) + fy * (p11 - p01), (1 - fx) * (p01 - p00) + fx * (p11 - p10)};
  return true;
}

Eigen::Vector2d Apply(const Eigen::Matrix3d& m, const Eigen::Vector2d& p) {
  const Eigen::Vector3d q = m * Eigen::Vector3d(p.x(), p.y(), 1.0);
  return q.head<2>() / q.z();
}

Eigen::Matrix3d HomographyFrom4(const std::array<Eigen::Vector2d, 4>& a, const std::array<Eigen::Vector2d, 4>& b) {
  for (int i = 0; i < 4; ++i)
    for (int j = i + 1; j < 4; ++j)
      for (int k = j + 1; k < 4; ++k) {
        const Eigen::Vector2d u = a[j] - a[i], v = a[k] - a[i], s = b[j] - b[i], t = b[k] - b[i];
        if (std::abs(u.x() * v.y() - u.y() * v.x()) < 1e-9 * (u.squaredNorm() + v.squaredNorm()) ||
            std::abs(s.x() * t.y() - s.y() * t.x()) < 1e-9 * (s.squaredNorm() + t.squaredNorm()))
          throw OptionError("homography: three of the four points are collinear");
      }
  Eigen::Matrix<double, 8, 8> m;
  Eigen::Matrix<double, 8, 1> p;
  for (int k = 0; k < 4; ++k) {
    const double x = a[k].x(), y = a[k].y(), xp = b[k].x(), yp = b[k].y();
    m.row(2 * k) << x, y, 1, 0, 0, 0, -x * xp, -y * xp;
    m.row(2 * k + 1) << 0, 0, 0, x, y, 1, -x * yp, -y * yp;
    p(2 * k) = xp, p(2 * k + 1) = yp;
  }
  const Eigen::Matrix<double, 8, 1> h = m.jacobiSvd(Eigen::ComputeFullU | Eigen::ComputeFullV).solve(p);
  return FromParams(h);
}

namespace {

AlignResult AlignOnce(const GrayImage& a, const GrayImage& b, const Eigen::Matrix3d& initial, const AlignOptions& o) {
  const int threads = o.threads > 0 ? o.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::vector<GrayImage> pa{a}, pb{b};
  for (int l = 1; l < o.levels && pa.back().width >= 32 && pb.back().width >= 32; ++l) pa.push_back(Half(pa.back())), pb.push_back(Half(pb.back()));
  // The unknown: N = M^-1 in normalised coordinates.
  const Eigen::Matrix3d ta0 = ToNormalised(a.width, a.height, 0), tb0 = ToNormalised(b.width, b.height, 0);
  Eigen::Matrix3d nn = ta0 * initial.inverse() * tb0.inverse();
  nn /= nn(2, 2);
  // The rotation model's state: R_t with N = ta0 K R_t K^-1 tb0^-1.
  const bool rotation = !o.rotation_k.isZero();
  RotationModel model;
  Eigen::Matrix3d rt = Eigen::Matrix3d::Identity();
  if (rotation) {
    const Eigen::Matrix3d& k = o.rotation_k;
    if (!k.allFinite() || !(k(0, 0) > 0 && k(1, 1) > 0) || k(2, 0) != 0 || k(2, 1) != 0 || k(2, 2) != 1)
      throw OptionError("align: rotation_k must be a camera matrix [fx s cx; 0 fy cy; 0 0 1]");
    model.left = ta0 * k, model.right = k.inverse() * tb0.inverse();
    Eigen::Matrix3d m = k.inverse() * initial.inverse() * k;
    m /= std::cbrt(m.determinant());
    rt = NearestRotation(m);
    nn = model.N(rt);
  }
  AlignResult r;
  const std::array<Eigen::Vector2d, 4> corners = {Eigen::Vector2d(0, 0), Eigen::Vector2d(b.width - 1.0, 0),
                                                   Eigen::Vector2d(0, b.height - 1.0), Eigen::Vector2d(b.width - 1.0, b.height - 1.0)};
  for (int level = static_cast<int>(pa.size()) - 1; level >= 0; --level) {
    const Eigen::Matrix3d ta = ToNormalised(a.width, a.height, level), tb = ToNormalised(b.width, b.height, level);
    double lambda = o.lambda0;
    System s = Accumulate(pa[level], pb[level], nn, ta, tb, true, threads);
    for (int it = 0; it < o.max_iterations; ++it) {
      ++r.iterations;
      if (s.n < o.min_overlap * pb[level].width * pb[level].height) {
        r.message = "the images overlap too little";
        r.m = (ta0.inverse() * nn * tb0).inverse();
        return r;
      }
      bool improved = false;
      const Eigen::Matrix<double, 8, 3> tangent = rotation ? model.Tangent(rt) : Eigen::Matrix<double, 8, 3>::Zero();
      for (int tries = 0; tries < 8 && !improved; ++tries) {
        Eigen::Matrix3d trial, trial_rt = rt;
        if (rotation) {
          // J_w = J_p D: the normal equations D^T A D, D^T b.
          Eigen::Matrix3d damped = tangent.transpose() * s.a * tangent;
          damped.diagonal() *= 1.0 + lambda;
          const Eigen::Vector3d w = damped.ldlt().solve(tangent.transpose() * s.b);
          if (w.norm() > 0) trial_rt = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() * rt;
          trial = model.N(trial_rt);
        } else {
          Eigen::Matrix<double, 8, 8> damped = s.a;
          damped.diagonal() *= 1.0 + lambda;
          const Eigen::Matrix<double, 8, 1> step = damped.ldlt().solve(s.b);
          trial = FromParams(ToParams(nn) + step);
        }
        // The trial's system is accumulated with its Jacobian: accepted (the
        // common case), it is the next iteration's, one pass per iteration.
        System t = Accumulate(pa[level], pb[level], trial, ta, tb, true, threads);
        if (t.n > 0 && t.cost < s.cost) {
          // How far B's corners move in A (level-0 pixels).
          double moved = 0;
          for (const auto& c : corners) {
            const Eigen::Vector2d cn = Apply(tb0, c);
            moved = std::max(moved, (Apply(ta0.inverse() * trial, cn) - Apply(ta0.inverse() * nn, cn)).norm());
          }
          nn = trial;
          rt = trial_rt;
          lambda = std::max(1e-9, lambda / 10);
          improved = true;
          s = std::move(t);
          if (moved < o.step_tolerance * std::ldexp(1.0, level)) it = o.max_iterations;  // this level is done
        } else {
          lambda *= 10;
        }
      }
      if (!improved) break;  // no step lowers the error: a minimum at this level
    }
    if (level == 0) {
      r.rms = std::sqrt(s.cost);
      r.overlap = s.n;
      // How well the images pin the homography down: the parameters'
      // covariance sigma^2 (sum J^T J)^-1 (sigma^2 the mean squared
      // residual) carried to B's corners in A (1 sigma, pixels).
      if (s.n > 8) {
        Eigen::Matrix<double, 8, 8> cov;
        if (rotation) {
          // The angles' covariance carried back to the 8 entries: D C_w D^T.
          const Eigen::Matrix<double, 8, 3> d = model.Tangent(rt);
          const Eigen::Matrix3d aw = d.transpose() * s.a * d;
          cov = d * (s.cost / static_cast<double>(s.n) * aw.inverse()) * d.transpose();
        } else {
          cov = s.cost / static_cast<double>(s.n) * s.a.inverse();
        }
        const Eigen::Matrix<double, 8, 1> p0 = ToParams(nn);
        for (const auto& c : corners) {
          const Eigen::Vector2d cn = Apply(tb0, c), at = Apply(ta0.inverse() * nn, cn);
          Eigen::Matrix<double, 2, 8> jc;
          for (int k = 0; k < 8; ++k) {
            Eigen::Matrix<double, 8, 1> pk = p0;
            pk[k] += 1e-7;
            jc.col(k) = (Apply(ta0.inverse() * FromParams(pk), cn) - at) / 1e-7;
          }
          const double var = (jc * cov * jc.transpose()).trace();
          r.corner_sigma_px = std::max(r.corner_sigma_px, std::isfinite(var) && var >= 0 ? std::sqrt(var) : 1e9);
        }
      }
    }
  }
  r.m = (ta0.inverse() * nn * tb0).inverse();
  r.m /= r.m(2, 2);
  r.converged = r.overlap >= o.min_overlap * b.width * b.height;
  if (!r.converged && r.message.empty()) r.message = "the images overlap too little";
  if (r.converged && r.corner_sigma_px > o.max_corner_sigma_px) {
    r.converged = false;
    r.message = "too little texture to align: the corners are uncertain by " + std::to_string(r.corner_sigma_px) + " px";
  }
  return r;
}

// Gaussian smoothing for the alignment. A pixel keeps a value only where
// the kernel's support (3 sigma) lies on data inside the image: elsewhere
// (the image's border band, around NaN pixels) the smoothed value would mix
// in what the other photograph shows differently, so it becomes NaN, no data.
GrayImage SmoothForAlignment(const GrayImage& in, double sigma) {
  cv::Mat v(in.height, in.width, CV_32F), m(in.height, in.width, CV_8U);
  for (int y = 0; y < in.height; ++y)
    for (int x = 0; x < in.width; ++x) {
      const float p = in.at(x, y);
      const bool ok = std::isfinite(p);
      v.at<float>(y, x) = ok ? p : 0.0f, m.at<uchar>(y, x) = ok ? 1 : 0;
    }
  cv::GaussianBlur(v, v, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
  const int r = static_cast<int>(std::ceil(3 * sigma));
  cv::erode(m, m, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * r + 1, 2 * r + 1)), cv::Point(-1, -1), 1,
            cv::BORDER_CONSTANT, cv::Scalar(0));
  GrayImage out(in.width, in.height);
  for (int y = 0; y < in.height; ++y)
    for (int x = 0; x < in.width; ++x)
      out.at(x, y) = m.at<uchar>(y, x) ? v.at<float>(y, x) : std::numeric_limits<float>::quiet_NaN();
  return out;
}

AlignResult AlignPrepared(const GrayImage& a, const GrayImage& b, const Eigen::Matrix3d& initial, const AlignOptions& o) {
  if (o.levels < 1 || o.levels > 8 || o.max_iterations < 1) throw OptionError("align: levels in [1, 8], iterations >= 1");
  if (o.threads < 0 || o.threads > 256) throw OptionError("align: threads in [0, 256]");
  if (!(o.start_check_px >= 0 && o.start_check_px <= 50) || !(o.max_start_disagreement_px > 0))
    throw OptionError("align: start_check_px in [0, 50], max_start_disagreement_px positive");
  AlignResult r = AlignOnce(a, b, initial, o);
  if (!r.converged || o.start_check_px == 0) return r;
  // Again from a start whose B corners are moved by start_check_px (a fixed
  // pattern, so the check is repeatable): a minimum the texture really
  // defines is found from both; in a flat valley the two end apart.
  const std::array<Eigen::Vector2d, 4> cb = {Eigen::Vector2d(0.25 * b.width, 0.25 * b.height), Eigen::Vector2d(0.75 * b.width, 0.25 * b.height),
                                             Eigen::Vector2d(0.75 * b.width, 0.75 * b.height), Eigen::Vector2d(0.25 * b.width, 0.75 * b.height)};
  const double d = o.start_check_px;
  const std::array<Eigen::Vector2d, 4> shift = {Eigen::Vector2d(d, -d), Eigen::Vector2d(d, d), Eigen::Vector2d(-d, d), Eigen::Vector2d(-d, -d)};
  const Eigen::Matrix3d inv = initial.inverse();
  std::array<Eigen::Vector2d, 4> ca, cb2;
  for (int i = 0; i < 4; ++i) ca[i] = Apply(inv, cb[i]), cb2[i] = cb[i] + shift[i];
  const AlignResult r2 = AlignOnce(a, b, HomographyFrom4(ca, cb2), o);
  r.start_disagreement_px = 1e9;
  if (r2.converged) {
    r.start_disagreement_px = 0;
    for (const auto& c : cb) r.start_disagreement_px = std::max(r.start_disagreement_px, (Apply(r.m, Apply(inv, c)) - Apply(r2.m, Apply(inv, c))).norm());
  }
  if (r.start_disagreement_px > o.max_start_disagreement_px) {
    r.converged = false;
    r.message = r2.converged ? "too little texture to align: from a start " + std::to_string(d) + " px off the alignment ends " +
                                   std::to_string(r.start_disagreement_px) + " px elsewhere"
                             : "too little texture to align: from a start " + std::to_string(d) + " px off it fails (" + r2.message + ")";
  }
  return r;
}

}  // namespace

void AlignOptions::Check() const {
  if (max_iterations < 1 || max_iterations > 100000) throw OptionError("align: max_iterations in [1, 100000]");
  if (levels < 1 || levels > 12) throw OptionError("align: levels in [1, 12]");
  if (!(min_overlap > 0 && min_overlap <= 1)) throw OptionError("align: min_overlap in (0, 1]");
  if (!(step_tolerance > 0) || !std::isfinite(step_tolerance)) throw OptionError("align: step_tolerance must be positive");
  if (!(lambda0 > 0) || !std::isfinite(lambda0)) throw OptionError("align: lambda0 must be positive");
  if (threads < 0 || threads > 256) throw OptionError("align: threads in [0, 256]");
  if (!(max_corner_sigma_px > 0)) throw OptionError("align: max_corner_sigma_px must be positive");
  if (!rotation_k.allFinite() || (!rotation_k.isZero() && !(rotation_k(0, 0) > 0 && rotation_k(1, 1) > 0 && rotation_k(2, 2) == 1)))
    throw OptionError("align: rotation_k must be zero or a camera matrix (fx, fy > 0, K(2, 2) = 1)");
  if (!(start_check_px >= 0 && start_check_px <= 100)) throw OptionError("align: start_check_px in [0, 100]");
  if (!(max_start_disagreement_px > 0)) throw OptionError("align: max_start_disagreement_px must be positive");
  if (!(prefilter_sigma_px >= 0 && prefilter_sigma_px <= 20)) throw OptionError("align: prefilter_sigma_px in [0, 20]");
}

AlignResult AlignImages(const GrayImage& a_in, const GrayImage& b_in, const Eigen::Matrix3d& initial, const AlignOptions& o) {
  o.Check();
  if (a_in.width < 2 || a_in.height < 2 || b_in.width < 2 || b_in.height < 2) throw OptionError("align: images must be at least 2 x 2");
  const bool smooth = o.prefilter_sigma_px > 0;
  const GrayImage a = smooth ? SmoothForAlignment(a_in, o.prefilter_sigma_px) : GrayImage(),
                  b = smooth ? SmoothForAlignment(b_in, o.prefilter_sigma_px) : GrayImage();
  return AlignPrepared(smooth ? a : a_in, smooth ? b : b_in, initial, o);
}


Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d r = svd.matrixU() * svd.matrixV().transpose();
  if (r.determinant() < 0) {
    Eigen::Matrix3d u = svd.matrixU();
    u.col(2) = -u.col(2);
    r = u * svd.matrixV().transpose();
  }
  return r;
}

Eigen::Matrix3d TurnFromHomography(const Eigen::Matrix3d& m, const Eigen::Matrix3d& k) {
  Eigen::Matrix3d q = k.inverse() * m * k;
  const double det = q.determinant();
  if (!std::isfinite(det) || det == 0) throw OptionError("align: the homography is singular");
  return NearestRotation(q / std::cbrt(det));
}

GrayImage UndistortedLuminance(const Image8& img, const PinholeCamera& cam) {
  GrayImage lum(img.width, img.height);
  const int channels = std::min(img.channels, 3);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      double v = 0;
      for (int c = 0; c < channels; ++c) v += img.at(x, y, c);
      lum.at(x, y) = static_cast<float>(v / (255.0 * channels));
    }
  GrayImage out(img.width, img.height, std::numeric_limits<float>::quiet_NaN());
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const Eigen::Vector2d d = cam.Distort({(x - cam.cx) / cam.fx, (y - cam.cy) / cam.fy});
      double v = 0;
      if (SampleBilinear(lum, cam.fx * d.x() + cam.cx, cam.fy * d.y() + cam.cy, v)) out.at(x, y) = static_cast<float>(v);
    }
  return out;
}

double PyramidWeight(double x, double y, int width, int height) {
  if (width < 1 || height < 1) return 0.0;
  // Eq. 14 on pixel centres: invX in [0, width - 1] maps to [0, 1] at the centre and back.
  const double wx = width > 1 ? 1 - std::abs(1 - 2 * x / (width - 1)) : 1.0;
  const double wy = height > 1 ? 1 - std::abs(1 - 2 * y / (height - 1)) : 1.0;
  return std::max(0.0, wx) * std::max(0.0, wy);
}

}  // namespace envrecon
