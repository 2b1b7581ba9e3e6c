// The envrecon subcommands, callable from main() and from tests.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "sim/scene.h"
#include "sim/scene_generate.h"
#include "sim/simulate.h"

namespace envrecon::app {

struct CommonSimArgs {
  std::string scene;                 // path, or empty for the embedded cartif corridor
  std::filesystem::path out;
  uint64_t seed = 1;
  std::vector<std::string> settings; // --set key=value, in order
  std::string config_file;           // --config
  bool quiet = false;
};

// Loads a scene file, or the embedded corridor when `path` is empty.
sim::Scene LoadSceneArg(const std::string& path);

// Options from defaults, then the config file, then --set (later wins).
sim::SimOptions BuildSimOptions(const CommonSimArgs& args);

int RunSimulate(const CommonSimArgs& args);
int RunExperiment(const CommonSimArgs& args);   // `envrecon run`
int RunSceneGenerate(const sim::CorridorSpec& spec, uint64_t seed, const std::filesystem::path& out);
int RunSceneCheck(const std::string& path);

std::string VersionString();

}  // namespace envrecon::app
