// One scan line of the virtual SICK: every beam ray-cast from its own pose
// (a moving tilt skews the line) and measured as the device would. Shared by
// the batch simulator (sim/simulate.h) and the device emulators (hw/), so
// the emulated scanner answers with exactly the simulator's physics.
#pragma once

#include <Eigen/Geometry>
#include <random>
#include <vector>

#include "recon/data/rig.h"
#include "sim/laser.h"
#include "sim/raycaster.h"

namespace envrecon::sim {

struct LineMeasurement {
  std::vector<uint16_t> raw;      // one device word per beam
  std::vector<BeamResult> beams;  // with the ground truth of each
};

// Scratch buffers for one thread's lines.
class LineCaster {
 public:
  LineCaster(const RayCaster& caster, const ScannerInfo& scanner, const TiltInfo& tilt, const LaserOptions& laser,
             double systematic_phase);
  // Beam j is cast with the tilt at beam_tilt_rad[j] (beams() values) from
  // the robot at world_from_robot; `rng` draws the noise. Returns the seconds
  // spent ray casting.
  double Cast(const Eigen::Isometry3d& world_from_robot, const std::vector<double>& beam_tilt_rad, std::mt19937_64& rng,
              LineMeasurement& out);
  int beams() const { return beams_; }
  size_t rays() const { return hits_.size(); }

 private:
  const RayCaster& caster_;
  ScannerInfo scanner_;
  TiltInfo tilt_;
  LaserOptions laser_;
  double phase_;
  int beams_, n_sub_;
  std::vector<Eigen::Vector3d> pattern_;
  std::vector<float> org_, dir_;
  std::vector<Eigen::Vector3d> dirs_world_;
  std::vector<RayHit> hits_;
};

}  // namespace envrecon::sim
