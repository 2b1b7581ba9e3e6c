#include "sim/laser.h"

#include <cmath>
#include <numbers>

#include "recon/base/error.h"

namespace envrecon::sim {
namespace {
constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;
}  // namespace

void LaserOptions::Check() const {
  Scanner().Check();
  auto nonneg = [](double v, const char* name) {
    if (!(v >= 0) || !std::isfinite(v)) throw OptionError(std::string(name) + " must be a finite number >= 0");
  };
  nonneg(noise_sigma_m, "laser.noise_sigma_m");
  nonneg(systematic_amplitude_m, "laser.systematic_amplitude_m");
  nonneg(divergence_rad, "laser.divergence_mrad");
  nonneg(min_range_m, "laser.min_range_m");
  nonneg(field_a_m, "laser.field_a_m");
  nonneg(field_b_m, "laser.field_b_m");
  nonneg(mixed_offset_m, "laser.mixed_offset_m");
  if (!(systematic_period_m > 0)) throw OptionError("laser.systematic_period_m must be positive");
  if (sub_rays < 1 || sub_rays > 64) throw OptionError("laser.sub_rays must be in [1, 64]");
  if (!(range_at_10pct_m > 0)) throw OptionError("laser.range_at_10pct_m must be positive");
  if (!(max_incidence_rad > 0 && max_incidence_rad <= 90 * kDeg)) throw OptionError("laser.max_incidence_deg must be in (0, 90]");
  if (!(dropout_probability >= 0 && dropout_probability <= 1)) throw OptionError("laser.dropout_probability must be in [0, 1]");
  if (!(revolution_period_s > 0)) throw OptionError("laser.revolution_period_s must be positive");
  if (range_calibration_distances != 0 && (range_calibration_distances < 2 || range_calibration_distances > 200))
    throw OptionError("laser.range_calibration_distances must be 0 (no range calibration) or in [2, 200]");
  if (!(range_calibration_max_m > 0.5 && range_calibration_max_m <= 80))
    throw OptionError("laser.range_calibration_max_m must be in (0.5, 80]");
}

ScannerInfo LaserOptions::Scanner() const {
  ScannerInfo s;
  s.model = "LMS200";
  s.fov_rad = fov_rad;
  s.resolution_rad = resolution_rad;
  s.units = units;
  s.revolution_period_s = revolution_period_s;
  const double res_deg = resolution_rad / kDeg;
  s.interlace = std::abs(res_deg - 0.25) < 1e-6 ? 4 : (std::abs(res_deg - 0.5) < 1e-6 ? 2 : 1);
  return s;
}

std::vector<Eigen::Vector3d> SubRayPattern(const LaserOptions& o) {
  std::vector<Eigen::Vector3d> dirs;
  if (o.sub_rays == 1 || o.divergence_rad == 0) {
    dirs.assign(static_cast<size_t>(o.sub_rays), Eigen::Vector3d::UnitX());
    return dirs;
  }
  const double golden = kPi * (3.0 - std::sqrt(5.0));
  const double half = 0.5 * o.divergence_rad;
  for (int i = 0; i < o.sub_rays; ++i) {
    // Equal-area rings: each sub-ray stands for the same share of the spot.
    const double r = std::tan(half) * std::sqrt((i + 0.5) / o.sub_rays);
    const double a = i * golden;
    dirs.push_back(Eigen::Vector3d(1.0, r * std::cos(a), r * std::sin(a)).normalized());
  }
  return dirs;
}

double SystematicError(const LaserOptions& o, double range_m, double phase) {
  return o.systematic_amplitude_m * std::sin(2 * kPi * range_m / o.systematic_period_m + phase);
}

BeamResult MeasureBeam(const RayHit* hits, const Eigen::Vector3d* dirs, int n, const LaserOptions& o,
                       double systematic_phase, std::mt19937_64& rng) {
  BeamResult out;
  // Echo energy of each sub-ray: remission * cos(incidence) / r^2; grazing
  // sub-rays and misses send nothing back.
  const double cos_max = std::cos(o.max_incidence_rad);
  double energy = 0, weighted_range = 0;
  bool any_hit = false, any_grazing = false;
  // Energy and energy-weighted range per surface met (at most one per sub-ray).
  struct Acc {
    int surface;
    double energy, range;
  };
  Acc per_surface[64];
  int n_surfaces = 0;
  for (int i = 0; i < n; ++i) {
    if (!hits[i].hit) continue;
    any_hit = true;
    const double cos_inc = std::abs(hits[i].normal.dot(dirs[i]));
    if (cos_inc < cos_max) {
      any_grazing = true;
      continue;
    }
    const double r = std::max(hits[i].t, 1e-3);
    const double e = hits[i].reflectivity * cos_inc / (r * r);
    energy += e;
    weighted_range += e * hits[i].t;
    int slot = 0;
    while (slot < n_surfaces && per_surface[slot].surface != hits[i].surface) ++slot;
    if (slot == n_surfaces) per_surface[n_surfaces++] = {hits[i].surface, 0.0, 0.0};
    per_surface[slot].energy += e;
    per_surface[slot].range += e * hits[i].t;
  }
  if (!any_hit) return out;
  if (energy <= 0) {
    out.outcome = any_grazing ? BeamResult::Outcome::kGrazing : BeamResult::Outcome::kNoHit;
    return out;
  }
  int dominant = -1;
  double best = -1, dominant_range = 0;
  for (int k = 0; k < n_surfaces; ++k)
    if (per_surface[k].energy > best)
      best = per_surface[k].energy, dominant = per_surface[k].surface, dominant_range = per_surface[k].range / best;
  out.surface = dominant;
  const double range = weighted_range / energy;
  out.true_range_m = static_cast<float>(range);
  // A mixed pixel: echoes from several surfaces pull the range off the
  // dominant one (a depth edge). A wide spot on one oblique wall is not one.
  out.mixed = std::abs(range - dominant_range) > o.mixed_offset_m;
  // Detection threshold: the mean echo of the spot against a 10% target at range_at_10pct_m.
  const double threshold = 0.1 / (o.range_at_10pct_m * o.range_at_10pct_m);
  if (energy / n < threshold) {
    out.raw = kCodeLowSignal;
    out.outcome = BeamResult::Outcome::kWeakEcho;
    return out;
  }
  if (o.dropout_probability > 0 && std::uniform_real_distribution<double>(0, 1)(rng) < o.dropout_probability) {
    out.raw = kCodeNoEcho;
    out.outcome = BeamResult::Outcome::kRandomDropout;
    return out;
  }
  double measured = range + SystematicError(o, range, systematic_phase);
  if (o.noise_sigma_m > 0) measured += std::normal_distribution<double>(0, o.noise_sigma_m)(rng);
  if (measured < o.min_range_m) {
    out.raw = kCodeNoEcho;
    out.outcome = BeamResult::Outcome::kTooClose;
    return out;
  }
  const uint16_t counts = QuantiseRange(measured, o.units);
  if (counts >= kFirstErrorCode) {
    out.raw = kCodeOverRange;
    out.outcome = BeamResult::Outcome::kOverRange;
    return out;
  }
  const double q = counts * MetresPerCount(o.units);
  out.raw = EncodeRangeWord(counts, o.field_a_m > 0 && q < o.field_a_m, o.field_b_m > 0 && q < o.field_b_m, false);
  out.outcome = BeamResult::Outcome::kReturn;
  return out;
}

}  // namespace envrecon::sim
