// Range calibration of a 2D scanner against a flat target at known distances.
//
// The procedure (as in Ye and Borenstein 2002, "Characterization of a 2-D
// laser scanner for mobile robot obstacle negotiation", who measured the
// LMS200's range error against distance): the scanner stands level in front
// of a flat wall, at several distances measured from the scanner's origin
// along the wall's normal (tape, laser distance meter, a rail), and records a
// few scan lines at each. For each view the wall's direction is fitted to the
// beams near its normal (the bias varies slowly with range, so it leaves the
// direction alone), the known distance fixes the wall, and every beam gives a
// sample of the bias, measured minus true range, at its measured range. A
// piecewise-linear bias curve (knots every knot_spacing_m, a small
// second-difference penalty so that knots between views stay smooth) is the
// least-squares fit to all samples.
//
// A constant bias (an error in where the distances were measured from)
// cancels in registration; what the calibration removes is the part that
// varies with range, which stretches each station's cloud about its own
// origin and moves the registered distance between stations.
#pragma once

#include <numbers>
#include <string>
#include <string_view>
#include <vector>

#include "recon/data/rig.h"

namespace envrecon {

// One view of the wall: the beams of its scan lines (valid returns only).
struct RangeTargetView {
  double distance_m = 0;           // known: scanner origin to the wall, along its normal
  std::vector<double> angle_rad;   // beam angle in the scanner frame
  std::vector<double> range_m;     // measured range of that beam
};

struct RangeCalibOptions {
  double max_angle_rad = 30.0 * std::numbers::pi / 180.0;  // beams this close to the wall's normal
  double knot_spacing_m = 0.25;
  double smoothness = 1e-3;        // second-difference penalty, relative to the samples per knot
  double outlier_sigmas = 4.0;     // samples this many residual RMS off the first fit are dropped
  int min_beams_per_view = 20;
  // The device's largest valid range (LMS2xx mm mode: 8.182 m): returns
  // beyond it are not reported, so near it only the short ones are, which
  // would bias the fit; beams whose true range is within the margin of it are
  // left out (infinity: no limit).
  double max_valid_range_m = 1e300;
  double truncation_margin_m = 0.03;  // 6 sigma of the LMS200's 5 mm noise
  void Check() const;              // throws OptionError
};

struct RangeCalibration {
  RangeCorrection correction;
  std::vector<double> view_yaw_rad;  // the wall normal's direction in each view's scanner frame
  std::vector<double> view_bias_m;   // each view's mean bias
  std::vector<int> knot_samples;     // kept samples nearest each knot
  double covered_min_m = 0, covered_max_m = 0;  // measured ranges the samples span
  size_t samples = 0, rejected = 0;
  double rms_m = 0;                  // residual of the kept samples about the fitted curve
};

// One view from the CSV `envrecon decode` prints (counter,time_s,
// start_angle_deg,step_deg,count,ranges_m...; "nan" where the device gave no
// range; a header line first is skipped): every range with its beam angle.
// InputError naming the file and line for a malformed one.
RangeTargetView ParseDecodedScanCsv(std::string_view text, const std::string& file, double distance_m);

// InputError naming the view for too few beams or a bad distance; NaN or
// non-positive ranges are refused likewise.
RangeCalibration FitRangeCorrection(const std::vector<RangeTargetView>& views, const RangeCalibOptions& options = {});

// The file `envrecon calibrate --range-target` writes (JSON, which is YAML:
// a rig file's scanner.range_correction names it; RangeCorrectionFromJson
// reads its range_correction): the correction, and the fit with each view
// (`files` parallel to `views`).
std::string RangeCalibrationFile(const RangeCalibration& calibration, const std::vector<RangeTargetView>& views,
                                 const std::vector<std::string>& files);

}  // namespace envrecon
