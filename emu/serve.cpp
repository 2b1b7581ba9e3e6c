#include "emu/serve.h"

#include <chrono>
#include <cmath>
#include <memory>
#include <thread>

#include "hw/rig_file.h"
#include "hw/transport.h"
#include "recon/base/error.h"
#include "recon/base/json_io.h"
#include "sim/target.h"

namespace envrecon::emu {

void ServeOptions::Check() const {
  if (devices.empty()) throw OptionError("emulate: name at least one device (sick-lms2xx, sick-cola, tmcl, ptu)");
  for (const std::string& d : devices)
    if (d != "sick-lms2xx" && d != "sick-cola" && d != "tmcl" && d != "ptu")
      throw OptionError("emulate: unknown device '" + d + "' (sick-lms2xx, sick-cola, tmcl, ptu)");
  if (microsteps_per_step < 1 || microsteps_per_step > 256) throw OptionError("emulate: --microsteps must be in [1, 256]");
  if (!(pace >= 0 && pace <= 100)) throw OptionError("emulate: --pace must be in [0, 100]");
  if (port < 0 || port > 65535) throw OptionError("emulate: --port must be in [0, 65535]");
  if (!(duration_s >= 0) || !std::isfinite(duration_s)) throw OptionError("emulate: --duration must be >= 0");
  if (!(timeout_scale > 0.001 && timeout_scale <= 100)) throw OptionError("emulate: --timeout-scale must be in (0.001, 100]");
  if (!(replug_s >= 0 && replug_s <= 60)) throw OptionError("emulate: --replug-s must be in [0, 60] s");
  if (replug_after >= 0 && write_rig.empty())
    throw OptionError("emulate: --replug-after needs --write-rig (the ports' stable links are made beside the rig file)");
  faults.Check();
}

std::vector<ServedDevice> ServeDevices(const sim::Scene& scene, const sim::SimOptions& o, const ServeOptions& a,
                                       const std::atomic<bool>& stop,
                                       const std::function<void(const std::string&, const std::string&)>& ready) {
  a.Check();
  o.Check();
  if (scene.stations.empty()) throw InputError("emulate: the scene has no stations");
  size_t si = 0;
  if (!a.station.empty()) {
    while (si < scene.stations.size() && scene.stations[si].name != a.station) ++si;
    if (si == scene.stations.size()) throw OptionError("emulate: no station '" + a.station + "' in the scene");
  }
  const sim::StationSpec& station = scene.stations[si];
  EmulatorFaults faults = a.faults;
  faults.seed = a.seed;
  const TiltInfo tilt = o.mount.Tilt(o.tilt.step_rad);
  TiltState tilt_state(o.tilt.step_rad / a.microsteps_per_step);
  PtuState ptu_state;
  // The simulated camera's grid pans a whole turn and tilts +-40 deg: the
  // emulated unit has the limits of a continuous-pan model (the D46's own
  // are +-3090 pan and -907..604 tilt positions).
  ptu_state.pan_min = -3600, ptu_state.pan_max = 3600, ptu_state.tilt_min = -907, ptu_state.tilt_max = 907;
  std::atomic<bool> halt{false};
  std::vector<std::thread> threads;
  std::vector<std::unique_ptr<hw::PtyPair>> ptys;
  std::vector<std::unique_ptr<SerialLine>> lines;
  std::vector<PluggableLine*> pluggable;
  std::vector<std::unique_ptr<EmulatorStats>> stats;
  std::unique_ptr<hw::TcpListener> listener;
  std::vector<ServedDevice> served;
  hw::RigFile rig;
  rig.scanner_protocol.clear();
  auto finish = [&] {
    halt = true;
    for (auto& t : threads) t.join();
    threads.clear();
  };
  try {
    for (const std::string& d : a.devices) {
      stats.push_back(std::make_unique<EmulatorStats>());
      EmulatorStats& s = *stats.back();
      std::string address;
      if (d == "sick-cola") {
        listener = std::make_unique<hw::TcpListener>(a.port);
        ColaEmulatorOptions co;
        co.laser = o.laser, co.tilt = tilt, co.world_from_robot = station.world_from_robot, co.seed = a.seed;
        co.station_index = si, co.sweep_start_rad = o.tilt.start_rad, co.sweep_steps = o.tilt.steps;
        co.faults = faults;
        co.Check();  // here, not in the thread, where a throw would end the process
        threads.emplace_back([&, co] { ServeCola(*listener, scene, co, tilt_state, halt, s); });
        address = "127.0.0.1:" + std::to_string(listener->port());
        rig.scanner_protocol = "cola-b", rig.scanner_host = "127.0.0.1", rig.scanner_tcp_port = listener->port();
      } else {
        if (!a.write_rig.empty()) {
          // A stable name, as udev gives a USB adapter: <rig>-<device>.tty beside the rig file.
          std::filesystem::path link = a.write_rig;
          link.replace_filename(a.write_rig.stem().string() + "-" + d + ".tty");
          auto p = std::make_unique<PluggableLine>(std::filesystem::absolute(link));
          address = p->link().string();
          pluggable.push_back(p.get());
          lines.push_back(std::move(p));
        } else {
          ptys.push_back(std::make_unique<hw::PtyPair>());
          lines.push_back(std::make_unique<FixedLine>(ptys.back()->master()));
          address = ptys.back()->slave_path();
        }
        SerialLine& fd = *lines.back();
        if (d == "sick-lms2xx") {
          Lms2xxEmulatorOptions lo;
          lo.laser = o.laser, lo.tilt = tilt, lo.world_from_robot = station.world_from_robot, lo.seed = a.seed;
          lo.station_index = si, lo.sweep_start_rad = o.tilt.start_rad, lo.sweep_steps = o.tilt.steps;
          lo.pace = a.pace, lo.faults = faults;
          lo.Check();
          threads.emplace_back([&, lo] { ServeLms2xx(fd, scene, lo, tilt_state, halt, s); });
          rig.scanner_protocol = "lms2xx", rig.scanner_port = address, rig.scanner_baud = 500000;
        } else if (d == "tmcl") {
          TmclEmulatorOptions to;
          to.pace = a.pace, to.faults = faults;
          to.faults.reset_after = -1;  // resets are the scanner's fault here
          to.Check();
          threads.emplace_back([&, to] { ServeTmcl(fd, to, tilt_state, halt, s); });
          rig.tilt_port = address, rig.tilt_baud = to.baud, rig.microsteps_per_step = a.microsteps_per_step;
          rig.max_speed = 200000;
        } else {
          PtuEmulatorOptions po;
          po.pace = a.pace, po.faults = faults;
          po.faults.reset_after = -1;
          po.positions_per_s = 20000;
          po.Check();
          threads.emplace_back([&, po] { ServePtu(fd, po, ptu_state, halt, s); });
          rig.ptu_port = address, rig.ptu_baud = po.baud;
          rig.camera_device = "emulated";
        }
      }
      served.push_back({d, address});
      if (ready) ready(d, address);
    }
    if (!a.write_rig.empty()) {
      // The emulated scanner is the simulator's device of this seed: its range
      // calibration is the one `envrecon run` makes for it.
      if (!rig.scanner_protocol.empty() && o.laser.range_calibration_distances > 0)
        rig.range_correction = sim::CalibrateSimulatedRange(o.laser, a.seed).correction;
      if (rig.scanner_protocol.empty()) rig.scanner_protocol = "lms2xx";
      rig.stations.push_back({station.name, station.world_from_robot});
      rig.emulated = true, rig.emulated_scene = a.scene_file, rig.emulation_seed = a.seed;
      rig.timeout_scale = a.timeout_scale;
      WriteFileAtomic(a.write_rig, hw::RigFileText(rig, a.settings));  // JSON is YAML: acquire reads it as a rig file
    }
    // What the re-plug waits for: the scanner's scans, else the first device's requests.
    const EmulatorStats* counter = stats.front().get();
    bool by_scans = false;
    for (size_t i = 0; i < a.devices.size(); ++i)
      if (a.devices[i] == "sick-lms2xx" || a.devices[i] == "sick-cola") counter = stats[i].get(), by_scans = true;
    bool replugged = false;
    const auto t0 = std::chrono::steady_clock::now();
    while (!stop && (a.duration_s <= 0 || std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < a.duration_s)) {
      if (!replugged && a.replug_after >= 0 &&
          (by_scans ? counter->scans.load() : counter->requests.load()) >= a.replug_after) {
        replugged = true;
        for (PluggableLine* l : pluggable) l->Unplug(a.replug_s);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  } catch (...) {
    finish();
    throw;
  }
  finish();
  for (size_t i = 0; i < served.size(); ++i) {
    const EmulatorStats& s = *stats[i];
    served[i].requests = s.requests.load(), served[i].replies = s.replies.load(), served[i].scans = s.scans.load();
    served[i].resets = s.resets.load(), served[i].stalls = s.stalls.load();
    for (PluggableLine* l : pluggable)
      if (l->link().string() == served[i].address) served[i].replugs = l->replugs();
  }
  return served;
}

}  // namespace envrecon::emu
