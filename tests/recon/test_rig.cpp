#include <gtest/gtest.h>
#include <numbers>

#include "recon/base/error.h"
#include "recon/data/rig.h"

namespace envrecon {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

ScannerInfo Scanner(double fov_deg, double res_deg, int interlace) {
  ScannerInfo s;
  s.fov_rad = fov_deg * kDeg;
  s.resolution_rad = res_deg * kDeg;
  s.interlace = interlace;
  return s;
}

TEST(Rig, BeamCountsOfTheLms2xxModes) {
  EXPECT_EQ(Scanner(180, 1, 1).Beams(), 181);
  EXPECT_EQ(Scanner(180, 0.5, 2).Beams(), 361);
  EXPECT_EQ(Scanner(100, 1, 1).Beams(), 101);
  EXPECT_EQ(Scanner(100, 0.5, 2).Beams(), 201);
  EXPECT_EQ(Scanner(100, 0.25, 4).Beams(), 401);
}

TEST(Rig, RejectsModesTheDeviceDoesNotHave) {
  EXPECT_THROW(Scanner(180, 0.25, 4).Check(), OptionError);  // 0.25 deg only at 100 deg
  EXPECT_THROW(Scanner(90, 1, 1).Check(), OptionError);
  EXPECT_THROW(Scanner(180, 0.5, 1).Check(), OptionError);   // 0.5 deg is two interlaced revolutions
  EXPECT_NO_THROW(Scanner(100, 0.25, 4).Check());
}

TEST(Rig, BeamTimesFollowTheMirrorAndTheInterlace) {
  const ScannerInfo s1 = Scanner(180, 1, 1);
  const double T = s1.revolution_period_s;
  // 1 deg mode: beam 180 (straight left) fires half a revolution after beam 0.
  EXPECT_NEAR(s1.BeamTimeOffset(180), 0.5 * T, 1e-12);
  EXPECT_NEAR(s1.BeamAngle(90), 0.0, 1e-12);
  // 0.5 deg: odd beams come one revolution later, at their own mirror angle.
  const ScannerInfo s2 = Scanner(180, 0.5, 2);
  EXPECT_NEAR(s2.BeamTimeOffset(2), 1.0 / 360.0 * T, 1e-12);
  EXPECT_NEAR(s2.BeamTimeOffset(1), T + 0.5 / 360.0 * T, 1e-12);
  EXPECT_NEAR(s2.LineDuration(), 2 * T, 1e-15);
  // 0.25 deg: four revolutions.
  const ScannerInfo s4 = Scanner(100, 0.25, 4);
  EXPECT_NEAR(s4.BeamTimeOffset(7), 3 * T + 1.75 / 360.0 * T, 1e-12);
}

TEST(Rig, TiltRotatesTheScanPlaneAboutTheAxisOffsetByTheMount) {
  TiltInfo t;
  t.robot_from_tilt.translation() = Eigen::Vector3d(0, 0, 0.5);
  t.tilt_from_scanner.translation() = Eigen::Vector3d(0, 0, 0.1);
  // +30 deg about +y pitches the forward beam down by 30 deg; the scanner
  // origin swings forward on its 0.1 m arm.
  const Eigen::Isometry3d p = RobotFromScanner(t, 30 * kDeg);
  const Eigen::Vector3d fwd = p.linear() * BeamDirectionInScanner(0.0);
  EXPECT_NEAR(fwd.z(), -std::sin(30 * kDeg), 1e-12);
  EXPECT_NEAR(p.translation().x(), 0.1 * std::sin(30 * kDeg), 1e-12);
  EXPECT_NEAR(p.translation().z(), 0.5 + 0.1 * std::cos(30 * kDeg), 1e-12);
  // The beam along the axis does not move.
  EXPECT_NEAR((p.linear() * BeamDirectionInScanner(90 * kDeg) - Eigen::Vector3d::UnitY()).norm(), 0.0, 1e-12);
}

}  // namespace
}  // namespace envrecon
