// Which envrecon this is: its version, the source commit it was built from,
// and the versions of the libraries it was built with (run.json's
// "versions", so every result names what made it).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace envrecon {

// The project version (CMake's project(VERSION)).
const char* Version();
// The commit the build was made from (cmake/git_commit.cmake writes it at
// every build; "-modified" when tracked files differed from it).
const char* GitCommit();
// "envrecon 0.1.0 (abc1234)".
std::string VersionLine();
// {"envrecon", "git_commit", "eigen", "nlohmann_json", "compiler"}: the
// recon library's; sim::Versions() adds the simulator's.
nlohmann::json LibraryVersions();
// The time now as ISO 8601 UTC, to the second ("2026-12-18T10:31:52Z").
std::string UtcNow();

}  // namespace envrecon
