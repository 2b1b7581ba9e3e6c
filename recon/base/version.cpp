#include "recon/base/version.h"

#include <Eigen/Core>
#include <ctime>

#ifndef ENVRECON_VERSION
#error "ENVRECON_VERSION (the project version) must be defined by the build"
#endif

namespace envrecon {

const char* Version() { return ENVRECON_VERSION; }

std::string UtcNow() {
  const std::time_t t = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&t, &utc);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return buf;
}

std::string VersionLine() { return std::string("envrecon ") + Version() + " (" + GitCommit() + ")"; }

nlohmann::json LibraryVersions() {
  return {{"envrecon", Version()},
          {"git_commit", GitCommit()},
          {"eigen", std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) + "." +
                        std::to_string(EIGEN_MINOR_VERSION)},
          {"nlohmann_json", std::to_string(NLOHMANN_JSON_VERSION_MAJOR) + "." +
                                std::to_string(NLOHMANN_JSON_VERSION_MINOR) + "." +
                                std::to_string(NLOHMANN_JSON_VERSION_PATCH)},
          {"compiler", __VERSION__}};
}

}  // namespace envrecon
