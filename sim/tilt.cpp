#include "sim/tilt.h"

#include <cmath>

#include "recon/base/error.h"

namespace envrecon::sim {

void TiltOptions::Check() const {
  if (steps < 1 || steps > 100000) throw OptionError("tilt.steps must be in [1, 100000]");
  if (!(step_rad > 0) || !std::isfinite(step_rad)) throw OptionError("tilt.step_deg must be positive");
  if (!std::isfinite(start_rad) || std::abs(start_rad) > 3.2) throw OptionError("tilt.start_deg must be within +-180 deg");
  if (!(settle_s >= 0) || !std::isfinite(settle_s)) throw OptionError("tilt.settle_s must be >= 0");
  if (!(max_rate_rad_s > 0) || !std::isfinite(max_rate_rad_s)) throw OptionError("tilt.max_rate_deg_s must be positive");
  if (!(continuous_rate_rad_s >= 0) || !std::isfinite(continuous_rate_rad_s))
    throw OptionError("tilt.continuous_rate_deg_s must be >= 0");
  if (!(encoder_sigma_rad >= 0) || !std::isfinite(encoder_sigma_rad))
    throw OptionError("tilt.encoder_sigma_deg must be >= 0");
}

KinematicTilt::KinematicTilt(double max_rate_rad_s, double settle_s, double encoder_sigma_rad, uint64_t seed)
    : max_rate_(max_rate_rad_s), settle_(settle_s), encoder_sigma_(encoder_sigma_rad), rng_(seed) {}

void KinematicTilt::Reset(double angle_rad, double t_s) {
  t0_ = t1_ = t_s;
  a0_ = a1_ = angle_rad;
  rate_ = 0;
  sweeping_ = false;
}

double KinematicTilt::MoveTo(double angle_rad, double t_s) {
  const double from = TrueAngle(t_s);
  t0_ = t_s;
  a0_ = from;
  a1_ = angle_rad;
  const double dist = angle_rad - from;
  rate_ = dist >= 0 ? max_rate_ : -max_rate_;
  t1_ = t_s + std::abs(dist) / max_rate_;
  sweeping_ = false;
  return t1_ + settle_;
}

void KinematicTilt::Sweep(double rate_rad_s, double t_s) {
  a0_ = TrueAngle(t_s);
  t0_ = t_s;
  rate_ = rate_rad_s;
  sweeping_ = true;
}

double KinematicTilt::TrueAngle(double t_s) const {
  if (sweeping_) return a0_ + rate_ * (t_s - t0_);
  if (t_s >= t1_) return a1_;
  if (t_s <= t0_) return a0_;
  return a0_ + rate_ * (t_s - t0_);
}

double KinematicTilt::ReadEncoder(double t_s) {
  const double truth = TrueAngle(t_s);
  if (encoder_sigma_ <= 0) return truth;
  std::normal_distribution<double> noise(0.0, encoder_sigma_);
  return truth + noise(rng_);
}

std::unique_ptr<TiltPlatform> MakeTilt(const TiltOptions& o, uint64_t seed) {
  return std::make_unique<KinematicTilt>(o.max_rate_rad_s, o.settle_s, o.encoder_sigma_rad, seed);
}

}  // namespace envrecon::sim
