// The simulation's user-facing settings: every key `--set` and `--config`
// accept, converted into the option structs (whose defaults are the single
// source of truth). Degrees and millimetres live only here.
#pragma once

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sim/simulate.h"

namespace envrecon::app {

struct ConfigKey {
  std::string key;    // "laser.fov_deg"
  std::string help;   // one line, with the unit
  std::function<void(sim::SimOptions&, const std::string&)> set;  // throws OptionError
  std::function<nlohmann::json(const sim::SimOptions&)> get;
};

const std::vector<ConfigKey>& SimConfigKeys();

// "key=value"; throws OptionError naming the key and what was expected.
void ApplySetting(sim::SimOptions& options, const std::string& key_equals_value);

// A YAML file of nested maps (laser: {fov_deg: 100}); throws InputError with line numbers.
void ApplyConfigFile(sim::SimOptions& options, const std::filesystem::path& path);

// Every key with its effective value.
nlohmann::json EffectiveConfig(const sim::SimOptions& options);

// The help text that lists every key with its default.
std::string ConfigKeysHelp();

}  // namespace envrecon::app
