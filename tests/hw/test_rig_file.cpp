// Rig files (hw/rig_file.h): the documented example reads as written, what
// RigFileText writes reads back, and bad files are refused naming the file
// and the line or field.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "hw/rig_file.h"
#include "tests/support/test_support.h"

namespace envrecon::hw {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// docs/hardware.md's example.
const std::string kRig =
    "envrecon_rig: 1\n"
    "scanner: {protocol: lms2xx, port: /dev/ttyUSB0, baud: 500000}\n"
    "tilt: {port: /dev/ttyUSB1, baud: 9600, address: 1, microsteps_per_step: 16, max_speed: 20000,\n"
    "       max_accel: 5000, reference_search: true, reference_deg: 2}\n"
    "ptu: {port: /dev/ttyUSB2, baud: 9600}\n"
    "camera: {device: /dev/video0}\n"
    "timeout_scale: 1.5\n"
    "stations:\n"
    "  - {name: s0, position: [0.5, 0, 0], yaw_deg: 0}\n"
    "  - {name: s1, position: [4.5, 0, 0], yaw_deg: 90}\n"
    "settings: {tilt.steps: 1000, tilt.step_deg: 0.09, laser.resolution_deg: 0.5}\n";

TEST(RigFile, TheDocumentedExampleReadsAsWritten) {
  const RigFile r = ParseRigFile(kRig, "rig.yaml", ".");
  EXPECT_EQ(r.scanner_protocol, "lms2xx");
  EXPECT_EQ(r.scanner_port, "/dev/ttyUSB0");
  EXPECT_EQ(r.scanner_baud, 500000);
  EXPECT_EQ(r.tilt_port, "/dev/ttyUSB1");
  EXPECT_TRUE(r.reference_search);
  EXPECT_NEAR(r.reference_rad, 2 * kDeg, 1e-15);
  EXPECT_EQ(r.camera_device, "/dev/video0");
  EXPECT_DOUBLE_EQ(r.timeout_scale, 1.5);
  ASSERT_EQ(r.stations.size(), 2u);
  EXPECT_EQ(r.Station("")->name, "s0");
  ASSERT_NE(r.Station("s1"), nullptr);
  EXPECT_TRUE(r.Station("s1")->world_from_robot.translation().isApprox(Eigen::Vector3d(4.5, 0, 0)));
  EXPECT_NEAR(r.Station("s1")->world_from_robot.linear()(1, 0), 1.0, 1e-12);  // yawed 90 deg
  EXPECT_EQ(r.Station("s9"), nullptr);
  EXPECT_EQ(r.settings, (std::vector<std::string>{"laser.resolution_deg=0.5", "tilt.step_deg=0.09", "tilt.steps=1000"}));
  EXPECT_FALSE(r.emulated);
}

TEST(RigFile, WhatIsWrittenReadsBack) {
  RigFile r;
  r.scanner_protocol = "cola-b", r.scanner_host = "127.0.0.1", r.scanner_tcp_port = 40123;
  r.range_correction.range_m = {0.5, 2.0, 8.0}, r.range_correction.bias_m = {0.004, -0.002, 0.006};
  r.tilt_port = "/dev/pts/7", r.microsteps_per_step = 32, r.max_speed = 200000;
  r.ptu_port = "/dev/pts/8", r.camera_device = "emulated";
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(30 * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(1, 2, 0);
  r.stations = {{"a", pose}};
  r.emulated = true, r.emulated_scene = "/scenes/x.yaml", r.emulation_seed = 9, r.timeout_scale = 2;
  const RigFile b = ParseRigFile(RigFileText(r, {{"camera.enabled", true}, {"tilt.steps", 10}}), "rig.json", ".");
  EXPECT_EQ(b.scanner_protocol, "cola-b");
  EXPECT_EQ(b.scanner_host, "127.0.0.1");
  EXPECT_EQ(b.scanner_tcp_port, 40123);
  EXPECT_EQ(b.range_correction.bias_m, r.range_correction.bias_m);
  EXPECT_EQ(b.tilt_port, "/dev/pts/7");
  EXPECT_EQ(b.microsteps_per_step, 32);
  EXPECT_EQ(b.camera_device, "emulated");
  ASSERT_EQ(b.stations.size(), 1u);
  EXPECT_TRUE(b.stations[0].world_from_robot.isApprox(pose, 1e-12));
  EXPECT_TRUE(b.emulated);
  EXPECT_EQ(b.emulated_scene, "/scenes/x.yaml");
  EXPECT_EQ(b.emulation_seed, 9u);
  EXPECT_EQ(b.settings, (std::vector<std::string>{"camera.enabled=true", "tilt.steps=10"}));
}

TEST(RigFile, BadFilesAreRefusedNamingWhere) {
  auto refused = [](const std::string& text, const std::string& where) {
    test::ExpectInputError([&] { ParseRigFile(text, "rig.yaml", "/nonexistent"); }, where);
  };
  const std::string head = "envrecon_rig: 1\nscanner: {port: /dev/ttyUSB0}\ntilt: {port: /dev/ttyUSB1}\n";
  refused("envrecon_rig: [1\n", "rig.yaml:");
  refused("- 1\n- 2\n", "rig.yaml");
  refused(head, "stations");
  refused(head + "stations: [{name: a}, {name: a}]\n", "duplicate station a");
  refused(head + "stations: [{name: a}]\nwheels: 4\n", "unknown key 'wheels'");
  refused(head + "stations: [{name: a}]\ncamera: {device: /dev/video0}\n", "needs the pan-tilt unit");
  refused("envrecon_rig: 1\nscanner: {protocol: lms9, port: x}\ntilt: {port: y}\nstations: [{name: a}]\n", "scanner.protocol");
  refused(head + "stations: [{name: a}]\ntimeout_scale: 0\n", "timeout_scale");
  // A range correction must name a file (a device would never end the read).
  refused("envrecon_rig: 1\nscanner: {port: x, range_correction: /dev/zero}\ntilt: {port: y}\nstations: [{name: a}]\n",
          "/dev/zero is not a file");
  // The fuzzer's find: a key that is a list ("? - ...") was an uncaught
  // YAML exception; it is an error at its line.
  refused("envrecon_rig: 1\nstations:\n ? - {name: a}\n", "rig.yaml:3: a mapping's keys must be names");
  // ... and a byte that is not UTF-8 text, which JSON cannot carry.
  refused(head + "stations: [{name: a}]\nsettings: {tilt.steps: [\x9e]}\n", "rig.yaml:5: a value is not UTF-8 text");
}

}  // namespace
}  // namespace envrecon::hw
