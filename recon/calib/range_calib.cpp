#include "recon/calib/range_calib.h"

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <numbers>
#include <string>
#include <string_view>

#include "recon/base/error.h"

namespace envrecon {
namespace {

constexpr double kPi = std::numbers::pi;

std::string ViewName(size_t v, const RangeTargetView& view) {
  return "range target view " + std::to_string(v) + " (" + std::to_string(view.distance_m) + " m)";
}

// Direction of the wall's normal (away from the scanner) from the beams
// within max_angle of `around`: the 2D line through them by principal axes.
bool FitWallYaw(const RangeTargetView& view, double around, double max_angle, int min_beams, double& yaw) {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  int n = 0;
  for (size_t j = 0; j < view.angle_rad.size(); ++j)
    if (std::abs(std::remainder(view.angle_rad[j] - around, 2 * kPi)) <= max_angle) {
      mean += view.range_m[j] * Eigen::Vector2d(std::cos(view.angle_rad[j]), std::sin(view.angle_rad[j]));
      ++n;
    }
  if (n < min_beams) return false;
  mean /= n;
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (size_t j = 0; j < view.angle_rad.size(); ++j)
    if (std::abs(std::remainder(view.angle_rad[j] - around, 2 * kPi)) <= max_angle) {
      const Eigen::Vector2d d =
          view.range_m[j] * Eigen::Vector2d(std::cos(view.angle_rad[j]), std::sin(view.angle_rad[j])) - mean;
      cov += d * d.transpose();
    }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
  Eigen::Vector2d normal = es.eigenvectors().col(0);  // smallest variance: across the wall
  if (normal.dot(mean) < 0) normal = -normal;
  yaw = std::atan2(normal.y(), normal.x());
  return true;
}

struct Sample {
  double range, bias;
};

}  // namespace

void RangeCalibOptions::Check() const {
  if (!(max_angle_rad > 0 && max_angle_rad < 1.4)) throw OptionError("range calibration: max_angle must be in (0, 80) deg");
  if (!(knot_spacing_m >= 0.01 && knot_spacing_m <= 10)) throw OptionError("range calibration: knot spacing in [0.01, 10] m");
  if (!(smoothness >= 0 && std::isfinite(smoothness))) throw OptionError("range calibration: smoothness must be finite, not negative");
  if (!(outlier_sigmas > 1 && std::isfinite(outlier_sigmas))) throw OptionError("range calibration: outlier_sigmas above 1");
  if (min_beams_per_view < 3) throw OptionError("range calibration: at least 3 beams a view");
  if (!(max_valid_range_m > 0) || !(truncation_margin_m >= 0 && std::isfinite(truncation_margin_m)))
    throw OptionError("range calibration: max_valid_range must be positive, the margin finite and not negative");
}

RangeCalibration FitRangeCorrection(const std::vector<RangeTargetView>& views, const RangeCalibOptions& o) {
  o.Check();
  if (views.size() < 2) throw InputError("range calibration needs views at two distances at least, got " + std::to_string(views.size()));
  RangeCalibration out;
  std::vector<Sample> samples;
  for (size_t v = 0; v < views.size(); ++v) {
    const RangeTargetView& view = views[v];
    if (!(view.distance_m > 0) || !std::isfinite(view.distance_m))
      throw InputError(ViewName(v, view) + ": the distance must be positive and finite");
    if (view.angle_rad.size() != view.range_m.size())
      throw InputError(ViewName(v, view) + ": " + std::to_string(view.angle_rad.size()) + " angles but " +
                       std::to_string(view.range_m.size()) + " ranges");
    for (size_t j = 0; j < view.range_m.size(); ++j)
      if (!(view.range_m[j] > 0 && view.range_m[j] < 1e4) || !std::isfinite(view.angle_rad[j]))
        throw InputError(ViewName(v, view) + ", beam " + std::to_string(j) + ": range " + std::to_string(view.range_m[j]) +
                         " m at " + std::to_string(view.angle_rad[j]) + " rad is not a measurement");
    // The scanner faces the wall: first about straight ahead, then about the fitted normal.
    double yaw = 0;
    if (!FitWallYaw(view, 0.0, o.max_angle_rad, o.min_beams_per_view, yaw) ||
        !FitWallYaw(view, yaw, o.max_angle_rad, o.min_beams_per_view, yaw))
      throw InputError(ViewName(v, view) + ": fewer than " + std::to_string(o.min_beams_per_view) +
                       " returns within " + std::to_string(o.max_angle_rad * 180 / kPi) + " deg of the wall's normal");
    out.view_yaw_rad.push_back(yaw);
    double sum = 0;
    int n = 0;
    for (size_t j = 0; j < view.angle_rad.size(); ++j) {
      const double off = std::remainder(view.angle_rad[j] - yaw, 2 * kPi);
      if (std::abs(off) > o.max_angle_rad) continue;
      const double truth = view.distance_m / std::cos(off);
      if (truth > o.max_valid_range_m - o.truncation_margin_m) continue;
      samples.push_back({view.range_m[j], view.range_m[j] - truth});
      sum += samples.back().bias;
      ++n;
    }
    if (n == 0)
      throw InputError(ViewName(v, view) + ": every beam's true range is beyond the device's largest valid range");
    out.view_bias_m.push_back(sum / n);
  }
  double lo = samples.front().range, hi = lo;
  for (const Sample& s : samples) lo = std::min(lo, s.range), hi = std::max(hi, s.range);
  out.covered_min_m = lo, out.covered_max_m = hi;
  const double h = o.knot_spacing_m;
  const double first = std::floor(lo / h) * h;
  if ((hi - first) / h > 2000)
    throw InputError("range calibration: the returns span " + std::to_string(lo) + " to " + std::to_string(hi) +
                     " m, more than 2000 knots of " + std::to_string(h) + " m");
  const int knots = std::max(2, static_cast<int>(std::ceil((hi - first) / h - 1e-9)) + 1);
  std::vector<bool> keep(samples.size(), true);
  Eigen::VectorXd bias = Eigen::VectorXd::Zero(knots);
  for (int pass = 0; pass < 2; ++pass) {
    Eigen::MatrixXd N = Eigen::MatrixXd::Zero(knots, knots);
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(knots);
    size_t used = 0;
    for (size_t i = 0; i < samples.size(); ++i) {
      if (!keep[i]) continue;
      const double u = (samples[i].range - first) / h;
      const int k = std::clamp(static_cast<int>(std::floor(u)), 0, knots - 2);
      const double t = u - k, w0 = 1 - t, w1 = t;
      N(k, k) += w0 * w0, N(k, k + 1) += w0 * w1, N(k + 1, k) += w0 * w1, N(k + 1, k + 1) += w1 * w1;
      rhs(k) += w0 * samples[i].bias, rhs(k + 1) += w1 * samples[i].bias;
      ++used;
    }
    // Second differences b[k-1] - 2 b[k] + b[k+1], weighted per sample a knot.
    const double lambda = o.smoothness * static_cast<double>(used) / knots + 1e-9;
    for (int k = 1; k + 1 < knots; ++k) {
      const int idx[3] = {k - 1, k, k + 1};
      const double c[3] = {1, -2, 1};
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) N(idx[a], idx[b]) += lambda * c[a] * c[b];
    }
    bias = N.ldlt().solve(rhs);
    RangeCorrection rc;
    for (int k = 0; k < knots; ++k) rc.range_m.push_back(first + k * h), rc.bias_m.push_back(bias(k));
    double ss = 0;
    size_t n = 0;
    for (size_t i = 0; i < samples.size(); ++i)
      if (keep[i]) {
        const double r = samples[i].bias - rc.Bias(samples[i].range);
        ss += r * r, ++n;
      }
    out.rms_m = std::sqrt(ss / std::max<size_t>(n, 1));
    out.correction = rc;
    out.samples = n;
    if (pass == 0) {
      for (size_t i = 0; i < samples.size(); ++i)
        if (std::abs(samples[i].bias - rc.Bias(samples[i].range)) > o.outlier_sigmas * out.rms_m) keep[i] = false;
    }
  }
  out.rejected = samples.size() - out.samples;
  out.knot_samples.assign(static_cast<size_t>(knots), 0);
  for (size_t i = 0; i < samples.size(); ++i) {
    if (!keep[i]) continue;
    const double u = (samples[i].range - first) / h;
    const int k = std::clamp(static_cast<int>(std::lround(u)), 0, knots - 1);
    ++out.knot_samples[static_cast<size_t>(k)];
  }
  try {
    out.correction.Check();
  } catch (const OptionError& e) {
    // Views that do not pin the curve down (all at one range), or distances
    // that do not belong to their scans.
    throw InputError(std::string("range calibration: the fit is no correction (") + e.what() +
                     "): do the views' distances match their scans, at more than one range?");
  }
  return out;
}

// One view of the range target: the scan lines `envrecon decode` printed
// (counter,time_s,start_angle_deg,step_deg,count,ranges_m...; "nan" where the
// device gave no range).
RangeTargetView ParseDecodedScanCsv(std::string_view text, const std::string& file, double distance_m) {
  RangeTargetView v;
  v.distance_m = distance_m;
  size_t at = 0;
  long line_no = 0, rows = 0;
  constexpr double kDegToRad = std::numbers::pi / 180.0;
  while (at < text.size()) {
    size_t end = text.find('\n', at);
    if (end == std::string_view::npos) end = text.size();
    std::string line(text.substr(at, end - at));
    at = end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || (line_no == 1 && line.rfind("counter,", 0) == 0)) continue;
    std::vector<std::string> f;
    for (size_t b = 0;;) {
      const size_t c = line.find(',', b);
      f.push_back(line.substr(b, c == std::string::npos ? std::string::npos : c - b));
      if (c == std::string::npos) break;
      b = c + 1;
    }
    auto num = [&](size_t i, const char* what) {
      char* e = nullptr;
      const double x = std::strtod(f[i].c_str(), &e);
      if (f[i].empty() || e != f[i].c_str() + f[i].size())
        throw InputError::AtLine(file, line_no, std::string(what) + " (field " + std::to_string(i + 1) + ") is not a number: \"" + f[i] + "\"");
      return x;
    };
    if (f.size() < 6) throw InputError::AtLine(file, line_no, "a scan line has counter,time_s,start_angle_deg,step_deg,count and its ranges");
    const double start = num(2, "start_angle_deg"), step = num(3, "step_deg"), count = num(4, "count");
    if (!std::isfinite(start) || !(step > 0 && step < 10))
      throw InputError::AtLine(file, line_no, "start angle and step (deg) must be finite, the step in (0, 10)");
    if (count != static_cast<double>(f.size() - 5))
      throw InputError::AtLine(file, line_no, "count says " + f[4] + " ranges, the line has " + std::to_string(f.size() - 5));
    for (size_t j = 5; j < f.size(); ++j) {
      if (f[j] == "nan") continue;
      const double r = num(j, "range");
      if (!(r > 0) || !std::isfinite(r)) throw InputError::AtLine(file, line_no, "range " + f[j] + " (field " + std::to_string(j + 1) + ") is not a measurement");
      v.angle_rad.push_back((start + static_cast<double>(j - 5) * step) * kDegToRad);
      v.range_m.push_back(r);
    }
    ++rows;
  }
  if (rows == 0) throw InputError(file + ": no scan lines");
  return v;
}

std::string RangeCalibrationFile(const RangeCalibration& rc, const std::vector<RangeTargetView>& views,
                                 const std::vector<std::string>& files) {
  if (files.size() != views.size() || rc.view_yaw_rad.size() != views.size() || rc.view_bias_m.size() != views.size())
    throw std::invalid_argument("RangeCalibrationFile: one file, yaw and bias per view");
  nlohmann::ordered_json vs = nlohmann::ordered_json::array();
  for (size_t v = 0; v < views.size(); ++v)
    vs.push_back({{"file", files[v]}, {"distance_m", views[v].distance_m}, {"returns", views[v].range_m.size()},
                  {"wall_normal_deg", rc.view_yaw_rad[v] * 180 / kPi}, {"mean_bias_m", rc.view_bias_m[v]}});
  const nlohmann::ordered_json out = {
      {"envrecon_range_calibration", 1},
      {"range_correction", {{"range_m", rc.correction.range_m}, {"bias_m", rc.correction.bias_m}}},
      {"fit", {{"samples", rc.samples}, {"rejected", rc.rejected}, {"residual_rms_m", rc.rms_m},
               {"knots_without_returns", std::count(rc.knot_samples.begin(), rc.knot_samples.end(), 0)},
               {"covered_range_m", {rc.covered_min_m, rc.covered_max_m}}, {"views", vs}}}};
  return out.dump(2) + "\n";
}

}  // namespace envrecon
