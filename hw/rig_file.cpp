#include "hw/rig_file.h"

#include <yaml-cpp/yaml.h>

#include <charconv>
#include <cmath>
#include <numbers>
#include <optional>

#include "recon/base/error.h"
#include "recon/base/json_io.h"
#include "recon/base/text_io.h"
#include "recon/data/dataset.h"

namespace envrecon::hw {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// YAML (or JSON, which is YAML) to JSON: numbers and booleans where the
// scalar reads as one, so JsonIn's messages name the field. A key that is
// not a scalar (YAML's "? [a, b]: x") is an InputError at its line.
json YamlToJson(const YAML::Node& n, const std::string& file) {
  if (n.IsMap()) {
    json o = json::object();
    for (const auto& kv : n) {
      if (!kv.first.IsScalar())
        throw InputError::AtLine(file, kv.first.Mark().line + 1, "a mapping's keys must be names, not lists or mappings");
      if (!IsValidUtf8(kv.first.Scalar())) throw InputError::AtLine(file, kv.first.Mark().line + 1, "a key is not UTF-8 text");
      o[kv.first.Scalar()] = YamlToJson(kv.second, file);
    }
    return o;
  }
  if (n.IsSequence()) {
    json a = json::array();
    for (const auto& v : n) a.push_back(YamlToJson(v, file));
    return a;
  }
  if (n.IsNull() || !n.IsScalar()) return nullptr;
  const std::string s = n.Scalar();
  if (!IsValidUtf8(s)) throw InputError::AtLine(file, n.Mark().line + 1, "a value is not UTF-8 text");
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


std::string SettingText(const json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_array()) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : ",") + SettingText(x);
    return s;
  }
  return v.dump();
}

}  // namespace

RigFile ParseRigFile(const std::string& text, const std::string& file, const fs::path& base_dir) {
  RigFile r;
  r.file = file;
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError::AtLine(r.file, e.mark.line + 1, std::string("invalid YAML: ") + e.msg);
  }
  const json j = YamlToJson(root, r.file);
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
      if (f.is_relative()) f = base_dir / f;
      if (!fs::is_regular_file(f)) sc["range_correction"].Fail(f.string() + " is not a file (a range calibration, as calibrate --range-target writes)");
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
  if (t.Has("reference_deg")) r.reference_rad = t["reference_deg"].Num() * kDeg;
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
    RigStation spec;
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

RigFile ReadRigFile(const fs::path& path) { return ParseRigFile(ReadWholeFile(path), path.string(), path.parent_path()); }

const RigStation* RigFile::Station(const std::string& name) const {
  if (name.empty()) return stations.empty() ? nullptr : &stations.front();
  for (const RigStation& s : stations)
    if (s.name == name) return &s;
  return nullptr;
}

std::string RigFileText(const RigFile& r, const json& settings) {
  json rig = {{"envrecon_rig", 1}};
  if (r.scanner_protocol == "lms2xx" && !r.scanner_port.empty())
    rig["scanner"] = {{"protocol", "lms2xx"}, {"port", r.scanner_port}, {"baud", r.scanner_baud}};
  else if (r.scanner_protocol != "lms2xx" && !r.scanner_host.empty())
    rig["scanner"] = {{"protocol", r.scanner_protocol}, {"host", r.scanner_host}, {"port", r.scanner_tcp_port}};
  if (rig.contains("scanner") && !r.range_correction.range_m.empty())
    rig["scanner"]["range_correction"] = {{"range_m", r.range_correction.range_m}, {"bias_m", r.range_correction.bias_m}};
  if (!r.tilt_port.empty())
    rig["tilt"] = {{"port", r.tilt_port}, {"baud", r.tilt_baud}, {"microsteps_per_step", r.microsteps_per_step},
                   {"max_speed", r.max_speed}};
  if (!r.ptu_port.empty()) rig["ptu"] = {{"port", r.ptu_port}, {"baud", r.ptu_baud}};
  if (!r.camera_device.empty()) rig["camera"] = {{"device", r.camera_device}};
  json stations = json::array();
  for (const RigStation& s : r.stations) {
    const Eigen::Vector3d p = s.world_from_robot.translation();
    stations.push_back({{"name", s.name},
                        {"position", {p.x(), p.y(), p.z()}},
                        {"yaw_deg", std::atan2(s.world_from_robot.linear()(1, 0), s.world_from_robot.linear()(0, 0)) / kDeg}});
  }
  rig["stations"] = stations;
  if (r.emulated) rig["emulation"] = {{"scene", r.emulated_scene}, {"seed", r.emulation_seed}};
  rig["settings"] = settings;
  rig["timeout_scale"] = r.timeout_scale;
  return rig.dump(2) + "\n";
}

}  // namespace envrecon::hw
