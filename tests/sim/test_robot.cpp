#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "recon/base/error.h"
#include "recon/data/rig.h"
#include "sim/robot.h"
#include "sim/scene_io.h"
#include "sim/simulate.h"

namespace envrecon::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

const Scene& Corridor() {
  static const Scene s = ParseScene(std::string(EmbeddedCartifCorridor()), "cartif_corridor.yaml", ".");
  return s;
}

double Yaw(const Eigen::Isometry3d& p) { return std::atan2(p.linear()(1, 0), p.linear()(0, 0)); }

// The model loads in the corridor, stands on its wheels, and MuJoCo's
// scanner site is where the rig's kinematics put it at the joint's angle.
TEST(Robot, ModelLoadsAndItsScannerSiteMatchesTheRigKinematics) {
  RobotOptions ro;
  const RobotMount mount;
  TiltOptions to;
  Robot robot(Corridor(), ro, mount, to, OdometryOptions{}, Corridor().stations[0].world_from_robot);
  robot.Rest(1.0);
  const Eigen::Isometry3d p = robot.TruePose();
  EXPECT_NEAR(p.translation().x(), 0.5, 0.002);
  EXPECT_NEAR(p.translation().y(), 0.0, 0.002);
  EXPECT_NEAR(p.translation().z(), 0.0, 0.003);  // on the floor (contact softness: millimetres)
  EXPECT_LT(Eigen::AngleAxisd(p.linear()).angle(), 0.2 * kDeg);
  MountOptions mo;
  const TiltInfo tilt = mo.Tilt(to.step_rad);
  const Eigen::Isometry3d expect = p * RobotFromScanner(tilt, robot.TiltAngle());
  const Eigen::Isometry3d got = robot.WorldFromScanner();
  EXPECT_LT((expect.translation() - got.translation()).norm(), 1e-9);
  EXPECT_LT(Eigen::AngleAxisd(expect.linear().transpose() * got.linear()).angle(), 1e-9);
  // The webcam's site on the pan-tilt unit: the rig's chain at every pose of a grid.
  CameraOptions co;
  const PanTiltInfo ptu = co.PanTilt();
  for (double pan : {-2.5, -0.4, 0.0, 1.1, 3.0})
    for (double ptilt : {-0.7, 0.0, 0.7}) {
      const Eigen::Isometry3d cam = robot.WorldFromCamera(pan, ptilt);
      const Eigen::Isometry3d want = robot.TruePose() * RobotFromScanner(tilt, robot.TiltAngle()) * ScannerFromCamera(ptu, pan, ptilt);
      EXPECT_LT((cam.translation() - want.translation()).norm(), 1e-9) << pan << " " << ptilt;
      EXPECT_LT(Eigen::AngleAxisd(cam.linear().transpose() * want.linear()).angle(), 1e-9) << pan << " " << ptilt;
    }
}

// The stepper reaches each commanded angle within its resolution once the
// settle wait is over, and rings as a second-order system of the model's
// frequency and damping: the overshoot of a step is exp(-pi zeta / sqrt(1 - zeta^2))
// of it for a step set point (here, an acceleration-limited profile: less).
TEST(Robot, StepperReachesCommandedAnglesAndSettlesAsModelled) {
  RobotOptions ro;
  TiltOptions to;
  Robot robot(Corridor(), ro, RobotMount{}, to, OdometryOptions{}, Corridor().stations[0].world_from_robot);
  auto tilt = robot.Tilt(1);
  tilt->Reset(0.0, 0.0);
  double t = 0.0;
  for (int k = 1; k <= 20; ++k) {
    const double target = k * to.step_rad;
    t = tilt->MoveTo(target, t);
    EXPECT_NEAR(tilt->TrueAngle(t), target, 0.5 * to.step_rad) << "step " << k;
    EXPECT_NEAR(tilt->ReadEncoder(t), target, 1e-12);  // the step count
  }
  // A large move (10 deg), then its ringing: the error after the profile
  // ends decays at the rate zeta * omega.
  const double start = tilt->TrueAngle(t), target = start + 10 * kDeg;
  const double settled = tilt->MoveTo(target, t);
  const double t_end = settled - to.settle_s;  // the set point arrives
  double peak = 0;
  for (double s = t_end; s < t_end + 0.3; s += 0.001) peak = std::max(peak, std::abs(tilt->TrueAngle(s) - target));
  EXPECT_GT(peak, 1e-5);  // it does lag and ring
  const double zeta_omega = ro.tilt_damping_ratio * 2 * std::numbers::pi * ro.tilt_natural_hz;
  // One settle wait later the error is within the envelope exp(-zeta omega t).
  const double err = std::abs(tilt->TrueAngle(t_end + 0.15) - target);
  EXPECT_LT(err, 1.5 * peak * std::exp(-zeta_omega * 0.15) + 1e-6);
  EXPECT_LT(std::abs(tilt->TrueAngle(settled + 0.5) - target), 0.01 * to.step_rad);
}

// A sweep steps the platform alone on a still base. The whole robot, base
// on its wheels, barely moves when the platform swings (the reaction of a
// 4.5 kg scanner on a 25 kg base), and hands its state over both ways.
TEST(Robot, TheBaseStandsStillWhileThePlatformMovesAndStateCarriesOver) {
  RobotOptions ro;
  TiltOptions to;
  Robot robot(Corridor(), ro, RobotMount{}, to, OdometryOptions{}, Corridor().stations[0].world_from_robot);
  robot.Rest(1.0);
  const double moved = robot.MoveTilt(45 * kDeg, 5.0);  // the whole sweep's range (-45 to 45 deg) in one move
  EXPECT_LT(moved, 2e-4);  // metres or radians: 0.2 mm, 0.01 deg
  EXPECT_NEAR(robot.TiltAngle(), 45 * kDeg, 1e-4);
  {
    auto tilt = robot.Tilt(3);
    EXPECT_NEAR(tilt->TrueAngle(0.0), 45 * kDeg, 1e-4);  // starts where the robot's tilt was
    tilt->Reset(10 * kDeg, 0.0);
    const double t = tilt->MoveTo(12 * kDeg, 0.0);
    EXPECT_NEAR(tilt->TrueAngle(t + 1.0), 12 * kDeg, 1e-5);
  }
  EXPECT_NEAR(robot.TiltAngle(), 12 * kDeg, 1e-5);  // and the robot takes it back
  EXPECT_NO_THROW(robot.Rest(0.1));
}

// Starting the scan before the platform has settled shows in the angles.
TEST(Robot, ScanningBeforeSettlingLeavesTiltErrors) {
  auto worst = [](double settle) {
    RobotOptions ro;
    ro.tilt_damping_ratio = 0.1;
    TiltOptions to;
    to.settle_s = settle;
    Robot robot(Corridor(), ro, RobotMount{}, to, OdometryOptions{}, Corridor().stations[0].world_from_robot);
    auto tilt = robot.Tilt(1);
    tilt->Reset(0.0, 0.0);
    double t = 0, w = 0;
    for (int k = 1; k <= 30; ++k) {
      t = tilt->MoveTo(k * to.step_rad, t);
      w = std::max(w, std::abs(tilt->TrueAngle(t) - tilt->ReadEncoder(t)));
    }
    return w;
  };
  EXPECT_GT(worst(0.0), 5 * worst(0.3));
}

// It drives from the first station to the second, stops within its
// tolerance, and wheel odometry with the floor's errors (5% of distance,
// 2 deg of heading over 4 m) is off by at least that.
TEST(Robot, DrivesBetweenStationsAndOdometryErrsAsConfigured) {
  RobotOptions ro;
  OdometryOptions odo;
  odo.enabled = true;
  const Scene& sc = Corridor();
  Robot robot(sc, ro, RobotMount{}, TiltOptions{}, odo, sc.stations[0].world_from_robot);
  robot.Rest(0.5);
  robot.DriveTo(sc.stations[1].world_from_robot, "s1");
  const Eigen::Isometry3d p = robot.TruePose(), e = robot.OdometryPose();
  EXPECT_LT((p.translation() - sc.stations[1].world_from_robot.translation()).head<2>().norm(), 0.02);
  EXPECT_NEAR(Yaw(p), 0.0, 0.5 * kDeg);
  const double driven = (p.translation() - sc.stations[0].world_from_robot.translation()).head<2>().norm();
  const double est = (e.translation() - sc.stations[0].world_from_robot.translation()).head<2>().norm();
  // Distance: 5% long from the assumed wheel radius, plus what the wheels
  // slip in MuJoCo's contacts (turning on the spot, accelerating): a little more.
  EXPECT_GT(est / driven - 1.0, 0.045);
  EXPECT_LT(est / driven - 1.0, 0.08);
  EXPECT_NEAR(std::abs(Yaw(e) - Yaw(p)), 2.0 * kDeg, 0.5 * kDeg);  // heading 2 deg off
}

// The scene's walls stop it: a goal behind the corridor's end wall is never reached.
TEST(Robot, CannotDriveThroughWalls) {
  RobotOptions ro;
  ro.max_drive_s = 20;
  const Scene& sc = Corridor();
  Robot robot(sc, ro, RobotMount{}, TiltOptions{}, OdometryOptions{}, sc.stations[0].world_from_robot);
  Eigen::Isometry3d goal = sc.stations[0].world_from_robot;
  goal.translation() = Eigen::Vector3d(-2.0, 0.0, 0.0);  // behind the back wall at x = -0.5
  try {
    robot.DriveTo(goal, "outside");
    ADD_FAILURE() << "drove through the wall";
  } catch (const SimulationError& e) {
    EXPECT_NE(std::string(e.what()).find("did not reach station outside"), std::string::npos) << e.what();
  }
  EXPECT_GT(robot.TruePose().translation().x(), -0.5);
}

TEST(Robot, OptionsRejectNonsense) {
  RobotOptions o;
  o.timestep_s = 0.0;
  EXPECT_THROW(o.Check(), envrecon::OptionError);
  o = {};
  o.tilt_natural_hz = 200;  // the step could not resolve it
  EXPECT_THROW(o.Check(), envrecon::OptionError);
  o = {};
  o.track_m = std::nan("");
  EXPECT_THROW(o.Check(), envrecon::OptionError);
}

}  // namespace
}  // namespace envrecon::sim
