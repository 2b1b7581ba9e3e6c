// Rig files (docs/hardware.md): the real robot's devices (the scanner's
// serial port or TCP address, the tilt stepper's port and motion limits,
// the pan-tilt unit and the webcam), its stations, and settings as `--set`
// takes them. YAML (JSON is YAML: `envrecon emulate --write-rig` writes
// JSON), read and written here only.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "recon/data/rig.h"

namespace envrecon::hw {

struct RigStation {
  std::string name;
  Eigen::Isometry3d world_from_robot = Eigen::Isometry3d::Identity();  // position, yaw_deg
};

struct RigFile {
  std::string file;                               // where it was read from (messages)
  std::string scanner_protocol = "lms2xx";        // lms2xx (serial), cola-a or cola-b (TCP)
  std::string scanner_port, scanner_host;
  int scanner_baud = 500000, scanner_tcp_port = 2112;
  std::string tilt_port;
  int tilt_baud = 9600, tilt_address = 1, microsteps_per_step = 16, max_speed = 20000, max_accel = 5000;
  bool reference_search = false;
  double reference_rad = 0;                       // the tilt at microstep 0 (reference_deg in the file)
  std::string ptu_port;
  int ptu_baud = 9600;
  std::string camera_device;                      // "emulated", /dev/videoN, or empty: no camera
  double timeout_scale = 1.0;                     // the drivers' timeouts times this
  std::vector<RigStation> stations;               // at least one
  bool emulated = false;                          // the emulation section: devices of `envrecon emulate`
  std::string emulated_scene;                     // empty with `emulated`: the embedded corridor
  uint64_t emulation_seed = 1;
  std::vector<std::string> settings;              // key=value, applied before --config and --set
  RangeCorrection range_correction;               // scanner.range_correction: the scanner's range calibration
  // The station named `name` (the first for an empty name); nullptr if none.
  const RigStation* Station(const std::string& name) const;
};

// InputError naming the file and the line (YAML) or the field for anything
// malformed; `base_dir` resolves a range_correction file named relative to it.
RigFile ParseRigFile(const std::string& text, const std::string& file, const std::filesystem::path& base_dir);
RigFile ReadRigFile(const std::filesystem::path& path);

// A rig file's text (JSON) for `rig`'s devices (those with a port or host)
// and stations, its emulation section when rig.emulated, and `settings` (a
// mapping of --set keys).
std::string RigFileText(const RigFile& rig, const nlohmann::json& settings);

}  // namespace envrecon::hw
