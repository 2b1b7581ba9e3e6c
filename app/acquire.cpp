// envrecon acquire and envrecon emulate: the real-robot acquisition through
// the device drivers, and the device emulators it can run against.
#include <signal.h>

#include <atomic>
#include <cstdio>
#include <filesystem>

#include "app/commands.h"
#include "emu/acquisition.h"
#include "emu/serve.h"
#include "hw/acquire.h"
#include "hw/rig_file.h"
#include "recon/base/error.h"
#include "recon/base/json_io.h"
#include "recon/base/version.h"
#include "sim/scene_io.h"
#include "sim/simulate_dataset.h"

namespace envrecon::app {
namespace fs = std::filesystem;
using json = nlohmann::json;

std::atomic<bool> g_stop{false};
namespace {
extern "C" void OnSignal(int) { g_stop = true; }
}  // namespace

void CatchStopSignals() {
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
}

namespace {

json Counters(const hw::DriverCounters& c) {
  return json{{"requests", c.requests}, {"retries", c.retries}, {"timeouts", c.timeouts},
              {"bad_frames", c.bad_frames}, {"recoveries", c.recoveries}, {"reconnects", c.reconnects},
              {"waited_s", c.waited_s}};
}

}  // namespace

int RunAcquire(const AcquireArgs& a) {
  const hw::RigFile rig = hw::ReadRigFile(a.rig);
  Options o;
  for (const std::string& s : rig.settings) ApplySetting(o, s, kSimulation);
  if (!a.common.config_file.empty()) ApplyConfigFile(o, a.common.config_file, kSimulation);
  for (const std::string& s : a.common.settings) ApplySetting(o, s, kSimulation);
  CheckOptions(o, kSimulation);
  const hw::AcquisitionPlan plan = emu::AcquisitionPlanFor(o.sim, rig);
  hw::AcquisitionRequest req;
  req.station = a.station.empty() ? rig.stations.front().name : a.station;
  req.resume = a.resume;
  req.dir = a.common.out;
  req.created_by = std::string("envrecon ") + Version() + " acquire";
  auto say = [&](const std::string& m) {
    if (!a.common.quiet) std::fprintf(stderr, "envrecon: %s\n", m.c_str());
  };
  CatchStopSignals();
  hw::AcquisitionOutcome x = hw::AcquireWithRig(rig, plan, req, emu::EmulatedCamera(rig, o.sim.camera), g_stop,
                                                MakeProgress(a.common.quiet), say);
  Dataset& ds = x.dataset;
  if (x.complete && rig.emulated && std::all_of(ds.stations.begin(), ds.stations.end(), [](const Station& s) { return !s.acquiring; }))
    emu::AnnotateTruth(ds, sim::LoadSceneOrEmbedded(rig.emulated_scene), o.sim, rig.emulation_seed, req.dir);
  json run = {{"command", "acquire"}, {"utc", UtcNow()}, {"rig_file", rig.file}, {"station", req.station},
              {"resumed", a.resume}, {"seed", rig.emulation_seed}, {"config", EffectiveConfig(o, kSimulation)},
              {"versions", sim::Versions()}, {"lines_before", x.report.lines_before},
              {"lines_written", x.report.lines_written}, {"photographs_written", x.report.shots_written},
              {"complete", x.complete}, {"seconds", x.report.seconds},
              {"lines_reached", ds.stations[x.station].lines.size()},
              {"drivers", {{"scanner", Counters(x.scanner)}, {"tilt", Counters(x.tilt)}}}};
  if (x.ptu) run["drivers"]["ptu"] = Counters(*x.ptu);
  if (!x.error.empty()) run["error"] = x.error;
  WriteFileAtomic(req.dir / "run.json", RunJsonText(run));
  const Station& st = ds.stations[x.station];
  const bool lms = rig.scanner_protocol == "lms2xx";
  if (!x.error.empty()) std::fprintf(stderr, "envrecon: error: %s\n", x.error.c_str());
  std::printf("%s %s: station %s, %zu lines, %zu photographs in %.1f s (scanner: %ld retries, %ld recoveries)\n",
              x.complete ? "acquired" : "stopped", req.dir.string().c_str(), req.station.c_str(), st.lines.size(), st.shots.size(),
              x.report.seconds, x.scanner.retries, lms ? x.scanner.recoveries : x.scanner.reconnects);
  if (!x.complete) {
    // Whatever stopped it (a signal, a device that stopped answering), the
    // committed lines stay and --resume continues from them.
    std::printf("the dataset is valid up to line %zu; envrecon acquire --rig %s -o %s --station %s --resume continues it\n",
                st.lines.size(), rig.file.c_str(), req.dir.string().c_str(), req.station.c_str());
    return x.error.empty() ? 130 : 3;
  }
  return 0;
}

int RunEmulate(const EmulateArgs& a) {
  const sim::Scene scene = sim::LoadSceneOrEmbedded(a.common.input);
  const Options o = BuildOptions(a.common, kSimulation);
  CheckOptions(o, kSimulation);
  emu::ServeOptions s;
  s.devices = a.devices, s.station = a.station, s.microsteps_per_step = a.microsteps_per_step, s.pace = a.pace;
  s.port = a.port, s.seed = a.common.seed, s.duration_s = a.duration_s;
  s.faults.corrupt_probability = a.corrupt, s.faults.burst_s = a.burst_ms / 1000.0, s.faults.drop_probability = a.drop;
  s.faults.stall_probability = a.stall, s.faults.stall_s = a.stall_s;
  s.faults.reset_after = a.reset_after, s.faults.disconnect_after = a.reset_after;
  s.replug_after = a.replug_after, s.replug_s = a.replug_s;
  s.write_rig = a.write_rig;
  s.scene_file = a.common.input.empty() ? "" : fs::absolute(a.common.input).string();
  s.settings = EffectiveConfig(o, kSimulation);
  s.timeout_scale = a.timeout_scale;
  CatchStopSignals();
  const std::vector<emu::ServedDevice> served = emu::ServeDevices(scene, o.sim, s, g_stop, [](const std::string& d, const std::string& at) {
    std::printf("%s %s\n", d.c_str(), at.c_str());
    std::fflush(stdout);
  });
  if (!a.common.quiet)
    for (const emu::ServedDevice& d : served)
      std::fprintf(stderr, "envrecon: emulate: %s: %ld requests, %ld replies, %ld scans, %ld resets, %ld stalls, %ld re-plugs\n",
                   d.device.c_str(), d.requests, d.replies, d.scans, d.resets, d.stalls, d.replugs);
  return 0;
}

}  // namespace envrecon::app
