// The simulated rig calibrated as a real one would be, before its sweeps:
// the webcam from rendered photographs of the chessboard target (Zhang's
// method, recon/calib/planar_calib.h) and the scanner's range against a flat
// wall at known distances (recon/calib/range_calib.h), each with a report of
// its errors against the simulator's truth.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>

#include "recon/calib/range_calib.h"
#include "recon/data/camera.h"
#include "sim/laser.h"
#include "sim/simulate.h"

namespace envrecon::sim {

struct SimulatedCameraCalibration {
  PinholeCamera camera;   // the calibrated intrinsics at the true image size
  nlohmann::json report;  // method, views used, reprojection RMS, errors against the true camera, seconds
};
// camera.calibration_views photographs of the target (seeded from `seed`);
// InputError where the chessboard is found in fewer than 3.
SimulatedCameraCalibration CalibrateSimulatedCamera(const CameraOptions& camera, uint64_t seed);

struct SimulatedRangeCalibration {
  RangeCorrection correction;
  nlohmann::json report;  // distances, fit, the fitted curve against the device's true systematic error
};
// The procedure of CalibrateSimulatedRange (sim/target.h), scored.
SimulatedRangeCalibration CalibrateAndScoreSimulatedRange(const LaserOptions& laser, uint64_t seed);

}  // namespace envrecon::sim
