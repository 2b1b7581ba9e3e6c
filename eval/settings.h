// The user-facing settings: every key `--set` and `--config` accept (and a
// sweep's axes), converted into the option structs (whose defaults are the
// single source of truth). Degrees and millimetres live only here.
#pragma once

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "recon/pipeline.h"
#include "sim/simulate.h"

namespace envrecon::eval {

// Every option a command line can set, simulation and reconstruction.
struct Options {
  sim::SimOptions sim;
  ReconOptions recon;
};

// Which commands a key belongs to.
enum Scope : unsigned { kSimulation = 1, kReconstruction = 2 };

struct ConfigKey {
  std::string key;    // "laser.fov_deg"
  std::string help;   // one line, with the unit
  unsigned scope;     // Scope bits
  std::function<void(Options&, const std::string&)> set;  // throws OptionError
  std::function<nlohmann::json(const Options&)> get;
};

const std::vector<ConfigKey>& ConfigKeys();

// "key=value" for a command whose settings are `scope`; throws OptionError
// naming the key and what was expected.
void ApplySetting(Options& options, const std::string& key_equals_value, unsigned scope);

// A YAML file of nested maps (laser: {fov_deg: 100}); throws InputError with line numbers.
void ApplyConfigFile(Options& options, const std::filesystem::path& path, unsigned scope);
// The same from the file's text (`file` names it in messages).
void ApplyConfigText(Options& options, const std::string& text, const std::string& file, unsigned scope);

// The option structs' Check() of `scope`, its OptionError naming the keys
// the user types (laser.noise_sigma_mm, not the member laser.noise_sigma_m).
void CheckOptions(const Options& options, unsigned scope);

// Every key of `scope` with its effective value.
nlohmann::json EffectiveConfig(const Options& options, unsigned scope);

// The help text that lists every key of `scope` with its default.
std::string ConfigKeysHelp(unsigned scope);

}  // namespace envrecon::eval
