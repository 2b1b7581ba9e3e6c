// envrecon acquire and envrecon emulate: the real-robot acquisition through
// the device drivers, and the device emulators it can run against.
#include <signal.h>
#include <yaml-cpp/yaml.h>

#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

#include "app/commands.h"
#include "hw/acquire.h"
#include "hw/drivers.h"
#include "hw/emulators.h"
#include "hw/transport.h"
#include "recon/error.h"
#include "recon/json_io.h"
#include "recon/range_word.h"
#include "sim/scene_io.h"
#include "sim/target.h"

namespace envrecon::app {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

std::atomic<bool> g_stop{false};
extern "C" void OnSignal(int) { g_stop = true; }

// Ctrl-C and SIGTERM end the current line cleanly instead of killing the process.
void CatchStopSignals() {
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, nullptr);
  ::sigaction(SIGTERM, &sa, nullptr);
}

// YAML (or JSON, which is YAML) to JSON: numbers and booleans where the
// scalar reads as one, so JsonIn's messages name the field.
json YamlToJson(const YAML::Node& n) {
  if (n.IsMap()) {
    json o = json::object();
    for (const auto& kv : n) o[kv.first.as<std::string>()] = YamlToJson(kv.second);
    return o;
  }
  if (n.IsSequence()) {
    json a = json::array();
    for (const auto& v : n) a.push_back(YamlToJson(v));
    return a;
  }
  if (n.IsNull()) return nullptr;
  const std::string s = n.as<std::string>();
  if (s == "true") return true;
  if (s == "false") return false;
  long long i = 0;
  const auto ri = std::from_chars(s.data(), s.data() + s.size(), i);
  if (ri.ec == std::errc() && ri.ptr == s.data() + s.size() && !s.empty()) return i;
  double d = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), d);
  if (r.ec == std::errc() && r.ptr == s.data() + s.size() && !s.empty()) return d;
  return s;
}

// The devices and stations of a rig file (docs/hardware.md).
struct RigFile {
  std::string file;
  std::string scanner_protocol = "lms2xx", scanner_port, scanner_host;
  int scanner_baud = 500000, scanner_tcp_port = 2112;
  std::string tilt_port;
  int tilt_baud = 9600, tilt_address = 1, microsteps_per_step = 16, max_speed = 20000, max_accel = 5000;
  bool reference_search = false;
  double reference_deg = 0;
  std::string ptu_port;
  int ptu_baud = 9600;
  std::string camera_device;  // "emulated", /dev/videoN, or empty: no camera
  double timeout_scale = 1.0;
  std::vector<sim::StationSpec> stations;
  bool emulated = false;
  std::string emulated_scene;  // empty with `emulated`: the embedded corridor
  uint64_t emulation_seed = 1;
  std::vector<std::string> settings;  // key=value, applied before --config and --set
  RangeCorrection range_correction;   // scanner.range_correction: the scanner's range calibration
};

std::string SettingText(const json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_array()) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : ",") + SettingText(x);
    return s;
  }
  return v.dump();
}

RigFile ReadRigFile(const fs::path& path) {
  RigFile r;
  r.file = path.string();
  YAML::Node root;
  try {
    root = YAML::Load(ReadWholeFile(path));
  } catch (const YAML::Exception& e) {
    throw InputError::AtLine(r.file, e.mark.line + 1, std::string("invalid YAML: ") + e.msg);
  }
  const json j = YamlToJson(root);
  const JsonIn in(j, r.file);
  if (!j.is_object()) in.Fail("a rig file is a mapping with envrecon_rig, scanner, tilt, stations");
  if (in["envrecon_rig"].Int(0, 100) != 1) in["envrecon_rig"].Fail("rig file version 1 expected");
  for (const auto& [key, value] : j.items())
    if (key != "envrecon_rig" && key != "scanner" && key != "tilt" && key != "ptu" && key != "camera" && key != "stations" &&
        key != "timeout_scale" && key != "emulation" && key != "settings")
      in.Fail("unknown key '" + key + "' (envrecon_rig, scanner, tilt, ptu, camera, stations, timeout_scale, emulation, settings)");
  auto int_of = [](const JsonIn& o, const char* k, int def, int lo, int hi) {
    return o.Has(k) ? static_cast<int>(o[k].Int(lo, hi)) : def;
  };
  const JsonIn sc = in["scanner"];
  if (sc.Has("protocol")) r.scanner_protocol = sc["protocol"].Str();
  if (r.scanner_protocol == "lms2xx") {
    r.scanner_port = sc["port"].Str();
    r.scanner_baud = int_of(sc, "baud", r.scanner_baud, 9600, 500000);
  } else if (r.scanner_protocol == "cola-a" || r.scanner_protocol == "cola-b") {
    r.scanner_host = sc["host"].Str();
    r.scanner_tcp_port = int_of(sc, "port", r.scanner_tcp_port, 1, 65535);
  } else {
    sc["protocol"].Fail("lms2xx (serial), cola-a or cola-b (TCP)");
  }
  if (sc.Has("range_correction")) {
    // The file `envrecon calibrate --range-target` writes (relative to the rig
    // file), or its range_correction mapping inline.
    json loaded;
    std::optional<JsonIn> from_file;
    if (sc["range_correction"].raw().is_string()) {
      fs::path f = sc["range_correction"].Str();
      if (f.is_relative()) f = fs::path(r.file).parent_path() / f;
      loaded = ReadJsonFile(f);
      from_file.emplace(loaded, f.string());
    }
    r.range_correction = RangeCorrectionFromJson(from_file ? (*from_file)["range_correction"] : sc["range_correction"]);
  }
  const JsonIn t = in["tilt"];
  r.tilt_port = t["port"].Str();
  r.tilt_baud = int_of(t, "baud", r.tilt_baud, 9600, 500000);
  r.tilt_address = int_of(t, "address", r.tilt_address, 0, 255);
  r.microsteps_per_step = int_of(t, "microsteps_per_step", r.microsteps_per_step, 1, 256);
  r.max_speed = int_of(t, "max_speed", r.max_speed, 1, 2047 * 1000);
  r.max_accel = int_of(t, "max_accel", r.max_accel, 1, 2047 * 1000);
  if (t.Has("reference_search")) r.reference_search = t["reference_search"].Bool();
  if (t.Has("reference_deg")) r.reference_deg = t["reference_deg"].Num();
  if (in.Has("ptu")) {
    r.ptu_port = in["ptu"]["port"].Str();
    r.ptu_baud = int_of(in["ptu"], "baud", r.ptu_baud, 9600, 500000);
  }
  if (in.Has("camera")) r.camera_device = in["camera"]["device"].Str();
  if (!r.camera_device.empty() && r.ptu_port.empty()) in["camera"].Fail("a camera needs the pan-tilt unit (ptu.port)");
  if (in.Has("timeout_scale")) r.timeout_scale = in["timeout_scale"].Num();
  if (!(r.timeout_scale > 0.001 && r.timeout_scale <= 100)) in["timeout_scale"].Fail("must be in (0.001, 100]");
  const JsonIn st = in["stations"];
  for (size_t i = 0; i < st.Size(); ++i) {
    const JsonIn s = st.At(i);
    sim::StationSpec spec;
    spec.name = s["name"].Str();
    const Eigen::Vector3d p = s.Has("position") ? s["position"].Vec3() : Eigen::Vector3d::Zero();
    const double yaw = s.Has("yaw_deg") ? s["yaw_deg"].Num() * kDeg : 0.0;
    spec.world_from_robot = Eigen::Translation3d(p) * Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ());
    for (const auto& other : r.stations)
      if (other.name == spec.name) s["name"].Fail("duplicate station " + spec.name);
    r.stations.push_back(spec);
  }
  if (r.stations.empty()) st.Fail("at least one station");
  if (in.Has("emulation")) {
    r.emulated = true;
    const JsonIn e = in["emulation"];
    if (e.Has("scene")) r.emulated_scene = e["scene"].Str();
    if (e.Has("seed")) r.emulation_seed = static_cast<uint64_t>(e["seed"].Int(0, 1ll << 53));
  }
  if (r.camera_device == "emulated" && !r.emulated) in["camera"].Fail("an emulated camera needs the emulation section");
  if (in.Has("settings")) {
    if (!j["settings"].is_object()) in["settings"].Fail("a mapping of settings, as --set takes them");
    for (const auto& [k, v] : j["settings"].items()) r.settings.push_back(k + "=" + SettingText(v));
  }
  return r;
}

hw::Millis Scaled(hw::Millis m, double s) { return hw::Millis(std::max<long long>(1, std::llround(m.count() * s))); }

bool SameRig(const Rig& a, const Rig& b) {
  return a.scanner.Beams() == b.scanner.Beams() && std::abs(a.scanner.fov_rad - b.scanner.fov_rad) < 1e-12 &&
         a.scanner.units == b.scanner.units && std::abs(a.tilt.step_rad - b.tilt.step_rad) < 1e-15 &&
         a.tilt.robot_from_tilt.isApprox(b.tilt.robot_from_tilt, 1e-12) &&
         a.tilt.tilt_from_scanner.isApprox(b.tilt.tilt_from_scanner, 1e-12) && a.camera.has_value() == b.camera.has_value() &&
         a.scanner.range_correction.range_m == b.scanner.range_correction.range_m &&
         a.scanner.range_correction.bias_m == b.scanner.range_correction.bias_m;
}

// The ground truth of a dataset acquired from emulated devices: the scene's
// planes and, per station, what the noise-free beams hit at the measured
// tilts and where each photograph really was.
void AnnotateTruth(Dataset& ds, const sim::Scene& scene, const sim::SimOptions& o, uint64_t seed, const fs::path& dir) {
  GroundTruth gt = sim::SceneGroundTruth(scene);
  gt.scene_file = CopyScene(scene, dir);
  gt.camera = ds.rig.camera;
  for (Station& st : ds.stations) {
    size_t si = 0;
    while (si < scene.stations.size() && scene.stations[si].name != st.name) ++si;
    if (si == scene.stations.size()) throw InputError(dir.string() + ": station " + st.name + " is not in the emulated scene");
    const Eigen::Isometry3d& pose = scene.stations[si].world_from_robot;
    // The emulated scanner stands exactly where the scene puts it: a rig
    // pose equal to that is the true one (not registered by default).
    if (st.world_from_robot.isApprox(pose, 1e-12)) st.pose_source = PoseSource::kGroundTruth;
    StationTruth t = sim::TruthOfLines(scene, ds.rig, o.laser, pose, st.lines);
    for (const CameraShot& c : st.shots) {
      const int pi = static_cast<int>(std::lround((c.pan_rad - o.camera.pan_start_rad) / o.camera.pan_step_rad));
      const int ti = static_cast<int>(std::lround((c.tilt_rad - o.camera.tilt_start_rad) / o.camera.tilt_step_rad));
      t.shots.push_back({pose * RobotFromScanner(ds.rig.tilt, c.scanner_tilt_rad) * ScannerFromCamera(*ds.rig.camera, c.pan_rad, c.tilt_rad),
                         sim::ShotGain(o.camera, seed, si, ti, pi)});
    }
    gt.stations.push_back(std::move(t));
  }
  ds.truth = std::move(gt);
  fs::create_directories(dir / "ground_truth");
  WriteDataset(ds, dir);
}

}  // namespace

int RunAcquire(const AcquireArgs& a) {
  const RigFile rig = ReadRigFile(a.rig);
  Options o;
  for (const std::string& s : rig.settings) ApplySetting(o, s, kSimulation);
  if (!a.common.config_file.empty()) ApplyConfigFile(o, a.common.config_file, kSimulation);
  for (const std::string& s : a.common.settings) ApplySetting(o, s, kSimulation);
  o.sim.Check();
  const bool camera = !rig.camera_device.empty() && o.sim.camera.enabled;
  const std::string station_name = a.station.empty() ? rig.stations.front().name : a.station;
  auto spec = std::find_if(rig.stations.begin(), rig.stations.end(), [&](const auto& s) { return s.name == station_name; });
  if (spec == rig.stations.end()) throw OptionError("acquire: no station '" + station_name + "' in " + rig.file);
  const fs::path& dir = a.common.out;

  // The dataset: new, or the one being added to or resumed.
  Rig want;
  want.scanner = o.sim.laser.Scanner();
  want.scanner.range_correction = rig.range_correction;
  want.tilt = o.sim.mount.Tilt(o.sim.tilt.step_rad);
  if (camera) want.camera = o.sim.camera.PanTilt();
  Dataset ds;
  const bool exists = fs::exists(dir / "manifest.json");
  if (exists) {
    ds = ReadDataset(dir);
    if (!SameRig(ds.rig, want)) throw InputError(dir.string() + ": the dataset's rig differs from this acquisition's settings");
    ds.truth.reset();  // rewritten when the station is complete
  } else {
    if (a.resume) throw InputError(dir.string() + ": nothing to resume (no manifest.json)");
    if (fs::exists(dir) && !fs::is_empty(dir)) throw InputError(dir.string() + ": exists and is not a dataset; choose another -o");
    fs::create_directories(dir);
    ds.rig = want;
    ds.format_version = 2;
  }
  ds.created_by = "envrecon " + std::string(ENVRECON_VERSION) + " acquire";
  auto it = std::find_if(ds.stations.begin(), ds.stations.end(), [&](const Station& s) { return s.name == station_name; });
  if (it != ds.stations.end() && !a.resume)
    throw InputError(dir.string() + ": station " + station_name + (it->acquiring ? " was interrupted: --resume continues it" : " is already acquired"));
  if (it == ds.stations.end()) {
    if (a.resume) throw InputError(dir.string() + ": station " + station_name + " was never started; run without --resume");
    Station st;
    st.name = station_name;
    st.world_from_robot = spec->world_from_robot;
    st.pose_source = PoseSource::kManual;
    st.acquiring = true;
    ds.stations.push_back(st);
    it = ds.stations.end() - 1;
  }
  const size_t si = static_cast<size_t>(it - ds.stations.begin());

  // The devices.
  const double ts = rig.timeout_scale;
  auto say = [&](const std::string& m) {
    if (!a.common.quiet) std::fprintf(stderr, "envrecon: %s\n", m.c_str());
  };
  std::unique_ptr<hw::ByteLink> scan_link;
  std::unique_ptr<hw::Lms2xxDriver> lms;
  std::unique_ptr<hw::ColaDriver> cola;
  std::function<std::vector<uint16_t>()> scan;
  if (rig.scanner_protocol == "lms2xx") {
    scan_link = std::make_unique<hw::SerialPort>(rig.scanner_port, 9600);
    hw::Lms2xxDriverOptions lo;
    lo.baud = rig.scanner_baud;
    lo.fov_deg = static_cast<int>(std::lround(o.sim.laser.fov_rad / kDeg));
    lo.resolution_deg = o.sim.laser.resolution_rad / kDeg;
    lo.reply_timeout = Scaled(lo.reply_timeout, ts), lo.mode_timeout = Scaled(lo.mode_timeout, ts);
    lo.config_timeout = Scaled(lo.config_timeout, ts), lo.ack_timeout = Scaled(lo.ack_timeout, ts);
    lo.find_timeout = Scaled(lo.find_timeout, ts);
    lms = std::make_unique<hw::Lms2xxDriver>(*scan_link, lo, say);
    lms->Connect();
    scan = [&] { return lms->RequestScan().raw; };
  } else {
    scan_link = std::make_unique<hw::TcpLink>(rig.scanner_host, rig.scanner_tcp_port, Scaled(hw::Millis(3000), ts));
    hw::ColaDriverOptions co;
    co.flavour = rig.scanner_protocol == "cola-a" ? hw::ColaFlavour::kA : hw::ColaFlavour::kB;
    co.reply_timeout = Scaled(co.reply_timeout, ts);
    cola = std::make_unique<hw::ColaDriver>(*scan_link, co, say);
    const RangeUnits units = o.sim.laser.units;
    const int beams = want.scanner.Beams();
    scan = [&cola, units, beams] {
      const hw::ColaScanData d = cola->RequestScan();
      if (static_cast<int>(d.scan.ranges_m.size()) != beams)
        throw hw::DeviceError("CoLa scanner sent " + std::to_string(d.scan.ranges_m.size()) + " values, the rig has " +
                              std::to_string(beams) + " beams");
      // As LMS2xx words: the dataset's one range format.
      std::vector<uint16_t> w(d.scan.ranges_m.size());
      for (size_t j = 0; j < w.size(); ++j)
        w[j] = std::isfinite(d.scan.ranges_m[j]) ? QuantiseRange(d.scan.ranges_m[j], units) : kCodeNoEcho;
      return w;
    };
  }
  hw::SerialPort tilt_port(rig.tilt_port, rig.tilt_baud);
  hw::TmclDriverOptions to;
  to.address = static_cast<uint8_t>(rig.tilt_address);
  to.max_speed = rig.max_speed, to.max_accel = rig.max_accel;
  to.reply_timeout = Scaled(to.reply_timeout, ts);
  hw::TmclDriver tmcl(tilt_port, to, say);
  tmcl.Configure();
  if (rig.reference_search) tmcl.ReferenceSearch();
  std::unique_ptr<hw::SerialPort> ptu_port;
  std::unique_ptr<hw::PtuDriver> ptu;
  std::unique_ptr<hw::CameraBackend> cam;
  if (camera) {
    ptu_port = std::make_unique<hw::SerialPort>(rig.ptu_port, rig.ptu_baud);
    hw::PtuDriverOptions po;
    po.reply_timeout = Scaled(po.reply_timeout, ts);
    ptu = std::make_unique<hw::PtuDriver>(*ptu_port, po, say);
    ptu->Connect();
    if (rig.camera_device == "emulated") {
      const sim::Scene scene = LoadSceneArg(rig.emulated_scene);
      size_t scene_si = 0;
      while (scene_si < scene.stations.size() && scene.stations[scene_si].name != station_name) ++scene_si;
      if (scene_si == scene.stations.size()) throw InputError(rig.file + ": station " + station_name + " is not in the emulated scene");
      hw::SimulatedCameraOptions co;
      co.camera = o.sim.camera;
      co.tilt = ds.rig.tilt;
      co.world_from_robot = scene.stations[scene_si].world_from_robot;
      co.seed = rig.emulation_seed;
      co.station_index = scene_si;
      cam = hw::MakeSimulatedCamera(scene, co);
    } else {
      cam = hw::OpenV4l2Camera(rig.camera_device, o.sim.camera.camera.width, o.sim.camera.camera.height);
    }
  }

  hw::SweepPlan sweep;
  sweep.start_rad = o.sim.tilt.start_rad;
  sweep.steps = o.sim.tilt.steps;
  sweep.microsteps_per_step = rig.microsteps_per_step;
  sweep.reference_rad = rig.reference_deg * kDeg;
  sweep.settle_s = o.sim.tilt.settle_s;
  hw::ShotPlan shots;
  if (camera) {
    const sim::CameraOptions& c = o.sim.camera;
    shots = {c.pans, c.tilts, c.pan_start_rad, c.pan_step_rad, c.tilt_start_rad, c.tilt_step_rad, c.scanner_tilt_rad};
  }
  CatchStopSignals();
  const hw::AcquireReport rep = hw::AcquireStation(ds, si, dir, sweep, shots, {scan, &tmcl, ptu.get(), cam.get()}, g_stop,
                                                   MakeProgress(a.common.quiet));
  const bool complete = !rep.stopped;
  if (complete && rig.emulated && std::all_of(ds.stations.begin(), ds.stations.end(), [](const Station& s) { return !s.acquiring; }))
    AnnotateTruth(ds, LoadSceneArg(rig.emulated_scene), o.sim, rig.emulation_seed, dir);
  auto counters = [](const hw::DriverCounters& c) {
    return json{{"requests", c.requests}, {"retries", c.retries}, {"timeouts", c.timeouts},
                {"bad_frames", c.bad_frames}, {"recoveries", c.recoveries}, {"reconnects", c.reconnects}};
  };
  json run = {{"command", "acquire"},
              {"utc", UtcNow()},
              {"rig_file", rig.file},
              {"station", station_name},
              {"resumed", a.resume},
              {"seed", rig.emulation_seed},
              {"config", EffectiveConfig(o, kSimulation)},
              {"versions", Versions()},
              {"lines_before", rep.lines_before},
              {"lines_written", rep.lines_written},
              {"photographs_written", rep.shots_written},
              {"complete", complete},
              {"seconds", rep.seconds},
              {"drivers", {{"scanner", counters(lms ? lms->counters() : cola->counters())}, {"tilt", counters(tmcl.counters())}}}};
  if (ptu) run["drivers"]["ptu"] = counters(ptu->counters());
  WriteFileAtomic(dir / "run.json", run.dump(2) + "\n");
  const Station& st = ds.stations[si];
  std::printf("%s %s: station %s, %zu lines, %zu photographs in %.1f s (scanner: %ld retries, %ld recoveries)\n",
              complete ? "acquired" : "stopped", dir.string().c_str(), station_name.c_str(), st.lines.size(), st.shots.size(),
              rep.seconds, (lms ? lms->counters() : cola->counters()).retries,
              lms ? lms->counters().recoveries : cola->counters().reconnects);
  if (!complete) {
    std::printf("the dataset is valid up to line %zu; envrecon acquire --rig %s -o %s --station %s --resume continues it\n",
                st.lines.size(), rig.file.c_str(), dir.string().c_str(), station_name.c_str());
    return 130;
  }
  return 0;
}

int RunEmulate(const EmulateArgs& a) {
  const sim::Scene scene = LoadSceneArg(a.common.input);
  Options o = BuildOptions(a.common, kSimulation);
  o.sim.Check();
  size_t si = 0;
  if (!a.station.empty()) {
    while (si < scene.stations.size() && scene.stations[si].name != a.station) ++si;
    if (si == scene.stations.size()) throw OptionError("emulate: no station '" + a.station + "' in the scene");
  }
  if (scene.stations.empty()) throw InputError("emulate: the scene has no stations");
  const sim::StationSpec& station = scene.stations[si];
  hw::EmulatorFaults faults;
  faults.corrupt_fraction = a.corrupt, faults.burst_bytes = a.burst, faults.drop_fraction = a.drop;
  faults.stall_probability = a.stall, faults.stall_s = a.stall_s, faults.reset_after = a.reset_after, faults.disconnect_after = a.reset_after;
  faults.seed = a.common.seed;
  faults.Check();
  const TiltInfo tilt = o.sim.mount.Tilt(o.sim.tilt.step_rad);
  hw::TiltState tilt_state(o.sim.tilt.step_rad / a.microsteps_per_step);
  hw::PtuState ptu_state;
  // The simulated camera's grid pans a whole turn and tilts +-40 deg: the
  // emulated unit has the limits of a continuous-pan model (the D46's own
  // are +-3090 pan and -907..604 tilt positions).
  ptu_state.pan_min = -3600, ptu_state.pan_max = 3600, ptu_state.tilt_min = -907, ptu_state.tilt_max = 907;
  std::atomic<bool> stop{false};
  std::vector<std::thread> threads;
  std::vector<std::unique_ptr<hw::PtyPair>> ptys;
  std::vector<std::unique_ptr<hw::EmulatorStats>> stats;
  std::unique_ptr<hw::TcpListener> listener;
  json devices = json::object();
  for (const std::string& d : a.devices) {
    stats.push_back(std::make_unique<hw::EmulatorStats>());
    hw::EmulatorStats& s = *stats.back();
    if (d == "sick-cola") {
      listener = std::make_unique<hw::TcpListener>(a.port);
      hw::ColaEmulatorOptions co;
      co.laser = o.sim.laser, co.tilt = tilt, co.world_from_robot = station.world_from_robot, co.seed = a.common.seed;
      co.station_index = si, co.sweep_start_rad = o.sim.tilt.start_rad, co.sweep_steps = o.sim.tilt.steps;
      co.faults = faults;
      threads.emplace_back([&, co] { hw::ServeCola(*listener, scene, co, tilt_state, stop, s); });
      std::printf("sick-cola 127.0.0.1:%d\n", listener->port());
      devices["scanner"] = {{"protocol", "cola-b"}, {"host", "127.0.0.1"}, {"port", listener->port()}};
      continue;
    }
    ptys.push_back(std::make_unique<hw::PtyPair>());
    const int fd = ptys.back()->master();
    const std::string path = ptys.back()->slave_path();
    if (d == "sick-lms2xx") {
      hw::Lms2xxEmulatorOptions lo;
      lo.laser = o.sim.laser, lo.tilt = tilt, lo.world_from_robot = station.world_from_robot, lo.seed = a.common.seed;
      lo.station_index = si, lo.sweep_start_rad = o.sim.tilt.start_rad, lo.sweep_steps = o.sim.tilt.steps;
      lo.pace = a.pace, lo.faults = faults;
      threads.emplace_back([&, fd, lo] { hw::ServeLms2xx(fd, scene, lo, tilt_state, stop, s); });
      devices["scanner"] = {{"protocol", "lms2xx"}, {"port", path}, {"baud", 500000}};
    } else if (d == "tmcl") {
      hw::TmclEmulatorOptions to;
      to.pace = a.pace, to.faults = faults;
      to.faults.reset_after = -1;  // resets are the scanner's fault here
      threads.emplace_back([&, fd, to] { hw::ServeTmcl(fd, to, tilt_state, stop, s); });
      devices["tilt"] = {{"port", path}, {"baud", to.baud}, {"microsteps_per_step", a.microsteps_per_step}, {"max_speed", 200000}};
    } else if (d == "ptu") {
      hw::PtuEmulatorOptions po;
      po.pace = a.pace, po.faults = faults;
      po.faults.reset_after = -1;
      po.positions_per_s = 20000;
      threads.emplace_back([&, fd, po] { hw::ServePtu(fd, po, ptu_state, stop, s); });
      devices["ptu"] = {{"port", path}, {"baud", po.baud}};
    } else {
      throw OptionError("emulate: unknown device '" + d + "' (sick-lms2xx, sick-cola, tmcl, ptu)");
    }
    std::printf("%s %s\n", d.c_str(), path.c_str());
  }
  std::fflush(stdout);
  if (!a.write_rig.empty()) {
    json rig = {{"envrecon_rig", 1}};
    for (const char* k : {"scanner", "tilt", "ptu"})
      if (devices.contains(k)) rig[k] = devices[k];
    // The emulated scanner is the simulator's device of this seed: its range
    // calibration is the one `envrecon run` makes for it.
    if (devices.contains("scanner") && o.sim.laser.range_calibration_distances > 0) {
      const RangeCorrection rc = sim::CalibrateSimulatedRange(o.sim.laser, a.common.seed).correction;
      rig["scanner"]["range_correction"] = {{"range_m", rc.range_m}, {"bias_m", rc.bias_m}};
    }
    if (devices.contains("ptu")) rig["camera"] = {{"device", "emulated"}};
    rig["stations"] = json::array({{{"name", station.name},
                                    {"position", {station.world_from_robot.translation().x(), station.world_from_robot.translation().y(),
                                                  station.world_from_robot.translation().z()}},
                                    {"yaw_deg", std::atan2(station.world_from_robot.linear()(1, 0), station.world_from_robot.linear()(0, 0)) / kDeg}}});
    rig["emulation"] = {{"scene", a.common.input.empty() ? "" : fs::absolute(a.common.input).string()}, {"seed", a.common.seed}};
    rig["settings"] = EffectiveConfig(o, kSimulation);
    rig["timeout_scale"] = a.timeout_scale;
    WriteFileAtomic(a.write_rig, rig.dump(2) + "\n");  // JSON is YAML: acquire reads it as a rig file
  }
  CatchStopSignals();
  const auto t0 = std::chrono::steady_clock::now();
  while (!g_stop && (a.duration_s <= 0 || std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < a.duration_s))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  stop = true;
  for (auto& t : threads) t.join();
  for (size_t i = 0; i < a.devices.size() && !a.common.quiet; ++i)
    std::fprintf(stderr, "envrecon: emulate: %s: %ld requests, %ld replies, %ld scans, %ld resets, %ld stalls\n", a.devices[i].c_str(),
                 stats[i]->requests.load(), stats[i]->replies.load(), stats[i]->scans.load(), stats[i]->resets.load(),
                 stats[i]->stalls.load());
  return 0;
}

}  // namespace envrecon::app
