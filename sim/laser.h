// The virtual SICK LMS2xx: beam geometry, divergence sub-rays and the
// measurement model that turns sub-ray hits into one raw range word.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <numbers>
#include <random>
#include <vector>

#include "recon/data/range_word.h"
#include "recon/data/rig.h"
#include "sim/raycaster.h"

namespace envrecon::sim {

struct LaserOptions {
  double fov_rad = std::numbers::pi;                 // 180 or 100 deg
  double resolution_rad = 0.5 * std::numbers::pi / 180.0;  // 1, 0.5 or 0.25 deg (0.25 only at 100)
  RangeUnits units = RangeUnits::kMillimetre;              // mm: 8.191 m max, cm: 81.91 m max
  double noise_sigma_m = 0.005;                            // random range error, 1 sigma (LMS200: 5 mm)
  // Systematic range error: amplitude * sin(2 pi r / period + phase), phase
  // drawn from the seed once per run (one device). LMS200: up to 15 mm in mm
  // mode (datasheet). The period is our assumption: twice the 8 m scale, a
  // slowly varying calibration-like bias rather than a ripple.
  double systematic_amplitude_m = 0.015;
  double systematic_period_m = 16.0;
  double divergence_rad = 0.0044;                          // full beam divergence (assumed, about 0.25 deg)
  int sub_rays = 4;                                        // rays sampled across the beam's spot
  // Detection: a 10%-remission target at normal incidence is seen to this
  // range (LMS2xx datasheet: 30 m at 10%); the echo falls as remission * cos / r^2.
  double range_at_10pct_m = 30.0;
  double max_incidence_rad = 86.0 * std::numbers::pi / 180.0;  // beyond: no echo (grazing)
  double min_range_m = 0.05;                               // closer: no valid measurement
  double dropout_probability = 0.0;                        // extra random dropouts per beam
  double field_a_m = 0.5;                                  // field-A flag for returns closer than this (0: off)
  double field_b_m = 1.0;                                  // field-B flag likewise
  double mixed_offset_m = 0.02;                            // return this far off its dominant surface: a mixed pixel
  double revolution_period_s = 1.0 / 75.0;                 // 13.33 ms (75 Hz)
  // The range calibration `simulate` runs before the sweeps (sim/target.h,
  // recon/calib/range_calib.h): this many distances of a flat wall from 0.5 m to
  // range_calibration_max_m in equal ratios (0: none; the rig's ranges are
  // used as measured).
  int range_calibration_distances = 24;
  double range_calibration_max_m = 8.0;

  void Check() const;                                      // throws OptionError
  ScannerInfo Scanner() const;                             // the dataset's description of this scanner
};

// Unit sub-ray directions for a beam along +x in the scanner frame, spread
// over the divergence cone by a Vogel (sunflower) pattern; one ray = centre.
std::vector<Eigen::Vector3d> SubRayPattern(const LaserOptions& options);

struct BeamResult {
  uint16_t raw = kCodeNoEcho;  // the device word
  int32_t surface = -1;        // dominant surface (ground truth)
  float true_range_m = 0;      // noise-free range of the return
  bool mixed = false;
  enum class Outcome { kReturn, kNoHit, kWeakEcho, kGrazing, kTooClose, kOverRange, kRandomDropout } outcome = Outcome::kNoHit;
};

// The measurement model for one beam given its sub-ray hits (Cast results
// with unit directions, so t is the range) and the ray directions.
BeamResult MeasureBeam(const RayHit* hits, const Eigen::Vector3d* dirs_world, int n, const LaserOptions& options,
                       double systematic_phase, std::mt19937_64& rng);

// Systematic error at range r for a device with the given phase.
double SystematicError(const LaserOptions& options, double range_m, double phase);

}  // namespace envrecon::sim
