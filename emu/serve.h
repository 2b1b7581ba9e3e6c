// `envrecon emulate`: the devices of a rig served on pseudo-terminals (CoLa
// on TCP), answering from the simulator at a station of a scene, until
// stopped; optionally a rig file naming them, for `envrecon acquire`.
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "emu/emulators.h"
#include "sim/scene.h"
#include "sim/simulate.h"

namespace envrecon::emu {

struct ServeOptions {
  std::vector<std::string> devices;  // sick-lms2xx, sick-cola, tmcl, ptu (several share one tilt)
  std::string station;               // the scene's station the robot stands at (empty: the first)
  int microsteps_per_step = 16;
  double pace = 1.0;                 // 1: the real baud rates; 0: as fast as possible
  int port = 0;                      // CoLa's TCP port (0: any free one)
  EmulatorFaults faults;             // every device's; resets are the scanner's only
  // A USB re-plug: every serial line (each a pty behind a stable link beside
  // the rig file, PluggableLine) is unplugged for `replug_s` once the scanner
  // has made `replug_after` scans (without a scanner: the first device's
  // requests); -1: never. Needs write_rig.
  long replug_after = -1;
  double replug_s = 2.0;
  double duration_s = 0;             // serve this long (0: until stopped)
  uint64_t seed = 1;                 // the simulator's noise (and the device's systematic error)
  // The rig file to write (empty: none), naming the devices, the station,
  // the scene (`scene_file`, absolute; empty: the embedded corridor), the
  // settings (a mapping of --set keys) and the drivers' timeout scale.
  std::filesystem::path write_rig;
  std::string scene_file;
  nlohmann::json settings = nlohmann::json::object();
  double timeout_scale = 1.0;
  void Check() const;                // throws OptionError
};

// What each device served, when it stopped.
struct ServedDevice {
  std::string device;
  std::string address;  // its pty's path (with write_rig: a stable link to it), or host:port
  long requests = 0, replies = 0, scans = 0, resets = 0, stalls = 0, replugs = 0;
};

// Serves until `stop` is set (or the duration is over); `ready(device, address)` is called as each
// device starts (and the rig file is written once they all have).
std::vector<ServedDevice> ServeDevices(const sim::Scene& scene, const sim::SimOptions& options, const ServeOptions& serve,
                                       const std::atomic<bool>& stop,
                                       const std::function<void(const std::string&, const std::string&)>& ready = {});

}  // namespace envrecon::emu
