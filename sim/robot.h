// The robot in MuJoCo: a differential-drive base on two wheels and a
// caster, the tilt platform under the scanner as a hinge driven by a
// stepper (a stiff position servo whose set point follows the stepper's
// acceleration-limited profile), standing in the scene's static geometry so
// it cannot drive through walls. It drives between stations under a simple
// controller, integrates wheel odometry, and serves as a TiltPlatform.
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "recon/data/camera.h"
#include "sim/odometry.h"
#include "sim/scene.h"
#include "sim/tilt.h"

namespace envrecon::sim {

// The simulated robot could not do what it was asked (a leg not driven).
class SimulationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct RobotOptions {
  bool enabled = false;            // false: the kinematic tilt at the scene's station poses
  double timestep_s = 0.002;       // MuJoCo's step (implicit integration)
  // Base.
  double wheel_radius_m = 0.08;
  double track_m = 0.40;           // distance between the wheels
  double base_mass_kg = 25.0;
  // Drive controller (unicycle: turn toward the goal, drive, turn to its heading).
  double drive_speed_m_s = 0.3;
  double turn_rate_rad_s = 0.8;
  double goal_tolerance_m = 0.005;  // reached; the final turn may then leave it up to 4x this
  double goal_tolerance_rad = 0.002;
  double max_drive_s = 120.0;      // a leg not done by then: the robot is stuck
  // Tilt platform: the scanner (an LMS200: 4.5 kg, 156 x 155 x 210 mm,
  // datasheet) on a hinge whose stepper holds it like a spring of natural
  // frequency tilt_natural_hz and damping ratio tilt_damping_ratio; the set
  // point moves with the stepper's acceleration limit.
  double scanner_mass_kg = 4.5;
  Eigen::Vector3d scanner_size_m{0.156, 0.155, 0.210};
  double scanner_com_offset_m = 0.0;  // centre of mass above the axis (0: balanced platform)
  double tilt_natural_hz = 12.0;
  double tilt_damping_ratio = 0.5;
  double tilt_accel_rad_s2 = 4.0;
  void Check() const;              // throws OptionError
};

// Where the robot's parts sit (the mount the kinematic simulation uses too).
struct RobotMount {
  Eigen::Vector3d tilt_position_m{0.0, 0.0, 0.5};
  Eigen::Vector3d tilt_axis{0.0, 1.0, 0.0};
  Eigen::Vector3d scanner_offset_m{0.0, 0.0, 0.06};
  // The webcam's pan-tilt unit on the scanner (recon/data/camera.h's PanTiltInfo).
  Eigen::Vector3d ptu_position_m{0.0, 0.0, 0.12};  // its base in the scanner frame
  Eigen::Isometry3d head_from_camera = PanTiltInfo::DefaultHeadFromCamera();
};

// The MJCF text of the robot at `start` in the scene's static geometry.
std::string RobotMjcf(const Scene& scene, const RobotOptions& options, const RobotMount& mount,
                      const Eigen::Isometry3d& start);
// The MJCF of the tilt platform alone on a base standing at world_from_robot
// (what a sweep steps while the robot stands: no contacts), and its step.
std::string PlatformMjcf(const RobotOptions& options, const RobotMount& mount, const Eigen::Isometry3d& world_from_robot);
double PlatformTimestep(const RobotOptions& options);

// One simulated robot (the MuJoCo model and its state).
class Robot {
 public:
  Robot(const Scene& scene, const RobotOptions& options, const RobotMount& mount, const TiltOptions& tilt,
        const OdometryOptions& odometry, const Eigen::Isometry3d& start);
  ~Robot();
  Robot(const Robot&) = delete;
  Robot& operator=(const Robot&) = delete;

  // Lets the robot come to rest (wheels stopped, tilt held) for `seconds`.
  void Rest(double seconds);
  // Moves the tilt with the whole robot simulated (the base on its wheels
  // feels the platform's reaction) for `seconds`; returns how far the base
  // moved meanwhile (the larger of metres and radians).
  double MoveTilt(double angle_rad, double seconds);
  // Drives to `goal` (x, y and heading; the floor gives z, pitch, roll).
  // Throws SimulationError if the leg is not done within max_drive_s
  // (blocked by the scene, or unreachable).
  void DriveTo(const Eigen::Isometry3d& goal, const std::string& name);
  // The base's true pose now (MuJoCo's), and wheel odometry's estimate.
  Eigen::Isometry3d TruePose() const;
  Eigen::Isometry3d OdometryPose() const { return odometry_pose_; }
  // The tilt platform for a sweep while the robot stands: the hinge stepped
  // in a model of the platform alone on the base where it stands (the sweep's
  // clock starts at its Reset); `seed` draws its encoder's read error. One
  // at a time; the robot takes the platform's state back when it is dropped.
  std::unique_ptr<TiltPlatform> Tilt(uint64_t seed);
  // The tilt joint's angle now, and the scanner site's world pose (MuJoCo's
  // forward kinematics).
  double TiltAngle() const;
  Eigen::Isometry3d WorldFromScanner() const;
  // The camera's world pose with the pan-tilt unit at (pan, tilt) (its
  // joints set, MuJoCo's forward kinematics; the unit is light enough to
  // leave the platform's dynamics alone).
  Eigen::Isometry3d WorldFromCamera(double pan_rad, double tilt_rad);
  double time_s() const;
  long long steps() const { return steps_; }

  struct Impl;

 private:
  void Step();
  std::unique_ptr<Impl> impl_;
  RobotOptions options_;
  RobotMount mount_;
  TiltOptions tilt_;
  OdometryOptions odo_;
  Eigen::Isometry3d odometry_pose_;
  double wheel_l_ = 0, wheel_r_ = 0;  // last wheel angles seen by the odometry
  long long steps_ = 0;
  friend class MujocoTilt;
};

}  // namespace envrecon::sim
