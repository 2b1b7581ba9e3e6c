#include "app/config.h"

#include <yaml-cpp/yaml.h>

#include <charconv>
#include <cmath>
#include <sstream>

#include "recon/error.h"
#include "recon/json_io.h"

namespace envrecon::app {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;
using sim::SimOptions;

double ParseNumber(const std::string& key, const std::string& text) {
  double v = 0;
  auto res = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || res.ec != std::errc() || res.ptr != text.data() + text.size() || !std::isfinite(v))
    throw OptionError(key + ": expected a number, got '" + text + "'");
  return v;
}

int ParseInt(const std::string& key, const std::string& text) {
  long long v = 0;
  auto res = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || res.ec != std::errc() || res.ptr != text.data() + text.size() || v < -1000000000 || v > 1000000000)
    throw OptionError(key + ": expected an integer, got '" + text + "'");
  return static_cast<int>(v);
}

Eigen::Vector3d ParseVec3(const std::string& key, const std::string& text) {
  Eigen::Vector3d v;
  std::stringstream ss(text);
  std::string part;
  int i = 0;
  while (std::getline(ss, part, ',')) {
    if (i >= 3) throw OptionError(key + ": expected x,y,z, got '" + text + "'");
    v[i++] = ParseNumber(key, part);
  }
  if (i != 3) throw OptionError(key + ": expected x,y,z, got '" + text + "'");
  return v;
}

// Key builders over an accessor `member(options) -> field&` (const or not).
// Scaled: the user's value times `scale` is stored (deg -> rad, mm -> m).
template <typename Get>
ConfigKey Scaled(std::string key, std::string help, Get member, double scale) {
  return {key, std::move(help),
          [=](SimOptions& o, const std::string& v) { member(o) = ParseNumber(key, v) * scale; },
          [=](const SimOptions& o) { return nlohmann::json(member(o) / scale); }};
}

template <typename Get>
ConfigKey Integer(std::string key, std::string help, Get member) {
  return {key, std::move(help), [=](SimOptions& o, const std::string& v) { member(o) = ParseInt(key, v); },
          [=](const SimOptions& o) { return nlohmann::json(member(o)); }};
}

template <typename Get>
ConfigKey Vector(std::string key, std::string help, Get member) {
  return {key, std::move(help), [=](SimOptions& o, const std::string& v) { member(o) = ParseVec3(key, v); },
          [=](const SimOptions& o) { const Eigen::Vector3d v = member(o); return nlohmann::json::array({v.x(), v.y(), v.z()}); }};
}

std::vector<ConfigKey> BuildKeys() {
  std::vector<ConfigKey> k;
#define M(path) [](auto& o) -> auto& { return o.path; }
  k.push_back(Scaled("laser.fov_deg", "field of view, deg (180 or 100)", M(laser.fov_rad), kDeg));
  k.push_back(Scaled("laser.resolution_deg", "angular resolution, deg (1, 0.5; 0.25 at 100 deg fov)", M(laser.resolution_rad), kDeg));
  k.push_back({"laser.units", "range units: mm (8.191 m max) or cm (81.91 m max)",
               [](SimOptions& o, const std::string& v) {
                 auto u = ParseRangeUnits(v);
                 if (!u) throw OptionError("laser.units: expected mm or cm, got '" + v + "'");
                 o.laser.units = *u;
               },
               [](const SimOptions& o) { return nlohmann::json(ToString(o.laser.units)); }});
  k.push_back(Scaled("laser.noise_sigma_mm", "random range error, 1 sigma, mm", M(laser.noise_sigma_m), 1e-3));
  k.push_back(Scaled("laser.systematic_mm", "systematic range error amplitude, mm", M(laser.systematic_amplitude_m), 1e-3));
  k.push_back(Scaled("laser.systematic_period_m", "range period of the systematic error, m", M(laser.systematic_period_m), 1.0));
  k.push_back(Scaled("laser.divergence_mrad", "full beam divergence, mrad", M(laser.divergence_rad), 1e-3));
  k.push_back(Integer("laser.sub_rays", "rays per beam across its spot (1 = no divergence)", M(laser.sub_rays)));
  k.push_back(Scaled("laser.range_at_10pct_m", "detection range for 10% remission at normal incidence, m", M(laser.range_at_10pct_m), 1.0));
  k.push_back(Scaled("laser.max_incidence_deg", "incidence angle beyond which no echo returns, deg", M(laser.max_incidence_rad), kDeg));
  k.push_back(Scaled("laser.min_range_m", "closest valid range, m", M(laser.min_range_m), 1.0));
  k.push_back(Scaled("laser.dropout_probability", "extra random dropout probability per beam", M(laser.dropout_probability), 1.0));
  k.push_back(Scaled("laser.field_a_m", "field-A flag radius, m (0: off)", M(laser.field_a_m), 1.0));
  k.push_back(Scaled("laser.field_b_m", "field-B flag radius, m (0: off)", M(laser.field_b_m), 1.0));
  k.push_back(Scaled("laser.mixed_offset_m", "return displaced this far from its dominant surface is a mixed pixel in the truth, m", M(laser.mixed_offset_m), 1.0));
  k.push_back(Scaled("laser.revolution_period_ms", "mirror revolution period, ms", M(laser.revolution_period_s), 1e-3));
  k.push_back(Integer("tilt.steps", "scan lines (tilt positions) per sweep", M(tilt.steps)));
  k.push_back(Scaled("tilt.start_deg", "tilt angle of the first line, deg (+ pitches the scan plane down)", M(tilt.start_rad), kDeg));
  k.push_back(Scaled("tilt.step_deg", "stepper step, deg", M(tilt.step_rad), kDeg));
  k.push_back({"tilt.mode", "stop_and_go or continuous",
               [](SimOptions& o, const std::string& v) {
                 if (v == "stop_and_go") o.tilt.mode = sim::TiltMode::kStopAndGo;
                 else if (v == "continuous") o.tilt.mode = sim::TiltMode::kContinuous;
                 else throw OptionError("tilt.mode: expected stop_and_go or continuous, got '" + v + "'");
               },
               [](const SimOptions& o) {
                 return nlohmann::json(o.tilt.mode == sim::TiltMode::kStopAndGo ? "stop_and_go" : "continuous");
               }});
  k.push_back(Scaled("tilt.settle_s", "stop-and-go settle wait after each step, s", M(tilt.settle_s), 1.0));
  k.push_back(Scaled("tilt.max_rate_deg_s", "slew rate of a move, deg/s", M(tilt.max_rate_rad_s), kDeg));
  k.push_back(Scaled("tilt.continuous_rate_deg_s", "continuous sweep rate, deg/s (0: one step per line)", M(tilt.continuous_rate_rad_s), kDeg));
  k.push_back(Scaled("tilt.encoder_sigma_deg", "encoder read error, 1 sigma, deg", M(tilt.encoder_sigma_rad), kDeg));
  k.push_back(Vector("mount.tilt_position_m", "tilt axis origin in the robot frame, x,y,z m", M(mount.tilt_position_m)));
  k.push_back(Vector("mount.tilt_axis", "tilt axis direction in the robot frame, x,y,z", M(mount.tilt_axis)));
  k.push_back(Vector("mount.scanner_offset_m", "scanner origin in the tilt frame, x,y,z m", M(mount.scanner_offset_m)));
  k.push_back(Integer("threads", "worker threads (0: all cores)", M(threads)));
#undef M
  return k;
}

const ConfigKey* FindKey(const std::string& key) {
  for (const ConfigKey& k : SimConfigKeys())
    if (k.key == key) return &k;
  return nullptr;
}

void ApplyYaml(SimOptions& o, const YAML::Node& node, const std::string& prefix, const std::string& file) {
  for (auto it = node.begin(); it != node.end(); ++it) {
    const std::string name = prefix.empty() ? it->first.as<std::string>() : prefix + "." + it->first.as<std::string>();
    const long line = it->first.Mark().line + 1;
    if (it->second.IsMap()) {
      ApplyYaml(o, it->second, name, file);
      continue;
    }
    const ConfigKey* key = FindKey(name);
    if (!key) throw InputError::AtLine(file, line, "unknown setting '" + name + "' (see envrecon simulate --help)");
    std::string value;
    if (it->second.IsSequence()) {
      for (size_t i = 0; i < it->second.size(); ++i) value += (i ? "," : "") + it->second[i].as<std::string>();
    } else if (it->second.IsScalar()) {
      value = it->second.Scalar();
    } else {
      throw InputError::AtLine(file, line, name + ": expected a value");
    }
    try {
      key->set(o, value);
    } catch (const OptionError& e) {
      throw InputError::AtLine(file, line, e.what());
    }
  }
}

}  // namespace

const std::vector<ConfigKey>& SimConfigKeys() {
  static const std::vector<ConfigKey> keys = BuildKeys();
  return keys;
}

void ApplySetting(SimOptions& o, const std::string& kv) {
  const size_t eq = kv.find('=');
  if (eq == std::string::npos || eq == 0) throw OptionError("--set expects key=value, got '" + kv + "'");
  const std::string key = kv.substr(0, eq), value = kv.substr(eq + 1);
  const ConfigKey* k = FindKey(key);
  if (!k) throw OptionError("--set: unknown key '" + key + "' (see envrecon simulate --help for the list)");
  k->set(o, value);
}

void ApplyConfigFile(SimOptions& o, const std::filesystem::path& path) {
  const std::string text = ReadWholeFile(path);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError::AtLine(path.string(), e.mark.line + 1, "invalid YAML: " + e.msg);
  }
  if (root.IsNull()) return;
  if (!root.IsMap()) throw InputError::AtLine(path.string(), 1, "a config file is a mapping of settings");
  ApplyYaml(o, root, "", path.string());
}

nlohmann::json EffectiveConfig(const SimOptions& o) {
  nlohmann::json j = nlohmann::json::object();
  for (const ConfigKey& k : SimConfigKeys()) j[k.key] = k.get(o);
  return j;
}

std::string ConfigKeysHelp() {
  const SimOptions defaults;
  std::string out = "Settings (--set KEY=VALUE, or nested in a --config YAML file):\n";
  for (const ConfigKey& k : SimConfigKeys()) {
    std::string def = k.get(defaults).dump();
    out += "  " + k.key + std::string(k.key.size() < 28 ? 28 - k.key.size() : 1, ' ') + k.help + " [" + def + "]\n";
  }
  return out;
}

}  // namespace envrecon::app
