// The tilt platform under the scanner: an interface a kinematic stepper
// implements here and a MuJoCo-driven platform implements later.
#pragma once

#include <cstdint>
#include <memory>
#include <numbers>
#include <random>

namespace envrecon::sim {

enum class TiltMode { kStopAndGo, kContinuous };

struct TiltOptions {
  int steps = 1000;                                     // scan lines per sweep (the paper: 1000)
  double start_rad = -45.0 * std::numbers::pi / 180.0;  // angle of line 0
  double step_rad = 0.09 * std::numbers::pi / 180.0;    // stepper step (the paper: 0.09 deg)
  TiltMode mode = TiltMode::kStopAndGo;
  double settle_s = 0.1;                                // stop-and-go wait after each move
  double max_rate_rad_s = 30.0 * std::numbers::pi / 180.0;  // slew rate of a move
  // Continuous sweep rate; 0 means one step per scan line.
  double continuous_rate_rad_s = 0.0;
  double encoder_sigma_rad = 0.0;                       // encoder read error (1 sigma)
  void Check() const;  // throws OptionError
};

// A platform whose angle is a function of time once commanded.
class TiltPlatform {
 public:
  virtual ~TiltPlatform() = default;
  // Places the platform at rest at `angle_rad` at time `t_s`.
  virtual void Reset(double angle_rad, double t_s) = 0;
  // Commands a move at `t_s`; returns the time the platform has settled there.
  virtual double MoveTo(double angle_rad, double t_s) = 0;
  // Commands a sweep at constant rate from the current angle, starting at `t_s`.
  virtual void Sweep(double rate_rad_s, double t_s) = 0;
  // True angle at time `t_s` (at or after the last command).
  virtual double TrueAngle(double t_s) const = 0;
  // What the encoder reports at `t_s` (true angle plus read error).
  virtual double ReadEncoder(double t_s) = 0;
};

// An ideal stepper: moves at its slew rate, stands still once there; the
// settle wait is the caller's. Encoder reads add seeded Gaussian error.
class KinematicTilt : public TiltPlatform {
 public:
  KinematicTilt(double max_rate_rad_s, double settle_s, double encoder_sigma_rad, uint64_t seed);
  void Reset(double angle_rad, double t_s) override;
  double MoveTo(double angle_rad, double t_s) override;
  void Sweep(double rate_rad_s, double t_s) override;
  double TrueAngle(double t_s) const override;
  double ReadEncoder(double t_s) override;

 private:
  // Motion since t0_: angle a0_ moving at rate_ until t1_, then still at a1_.
  double t0_ = 0, a0_ = 0, rate_ = 0, t1_ = 0, a1_ = 0;
  bool sweeping_ = false;
  double max_rate_, settle_, encoder_sigma_;
  std::mt19937_64 rng_;
};

std::unique_ptr<TiltPlatform> MakeTilt(const TiltOptions& options, uint64_t seed);

}  // namespace envrecon::sim
