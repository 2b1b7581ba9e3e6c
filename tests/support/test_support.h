// Shared helpers for the test suites: temporary folders, tiny inline scenes.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <stdexcept>
#include <string>

#include "recon/base/error.h"
#include "sim/scene_io.h"

namespace envrecon::test {

// A fresh folder under the system temp dir, removed when the object dies.
class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = std::filesystem::temp_directory_path() / ("envrecon_test_" + std::to_string(rd()) + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

inline void WriteFile(const std::filesystem::path& p, const std::string& text) {
  std::filesystem::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << text;
}

// Reads a whole file; a missing one is an error, never an empty string.
inline std::string ReadFile(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw std::runtime_error("test data missing: cannot open " + p.string());
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// Expects `parse()` to throw InputError whose message contains `where`.
template <typename F>
void ExpectInputError(F parse, const std::string& where) {
  try {
    parse();
    ADD_FAILURE() << "accepted input that should fail with: " << where;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(where), std::string::npos) << e.what();
  }
}

// A scene from YAML text written inline in a test.
inline sim::Scene SceneFromYaml(const std::string& yaml) { return sim::ParseScene(yaml, "inline.yaml", "."); }

// The header of an inline scene: one material "m" of the given reflectivity.
inline std::string SceneHeader(double reflectivity = 0.5) {
  return "envrecon_scene: 1\nname: t\nmaterials:\n  - {name: m, reflectivity: " + std::to_string(reflectivity) +
         "}\nobjects:\n";
}

// A large wall facing -x at x = `x` (normal toward the origin).
inline std::string WallAt(double x, const std::string& name = "wall", double half = 20.0) {
  const std::string X = std::to_string(x), H = std::to_string(half);
  return "  - {type: polygon, name: " + name + ", material: m, vertices: [[" + X + ", -" + H + ", -" + H + "], [" + X +
         ", " + H + ", -" + H + "], [" + X + ", " + H + ", " + H + "], [" + X + ", -" + H + ", " + H + "]]}\n";
}

inline std::string OneStation(double x = 0, double y = 0, double z = 0) {
  return "stations:\n  - {name: s0, position: [" + std::to_string(x) + ", " + std::to_string(y) + ", " +
         std::to_string(z) + "]}\n";
}

// Two stations before a floor, a front wall and a free-form post: the small
// scene of the end-to-end tests (seconds to simulate and reconstruct).
inline const std::string kSmallScene =
    "envrecon_scene: 1\nname: small\nmaterials:\n  - {name: m, reflectivity: 0.6}\nobjects:\n"
    "  - {type: polygon, name: floor, material: m, vertices: [[-1, -2, 0], [6, -2, 0], [6, 2, 0], [-1, 2, 0]]}\n"
    "  - {type: polygon, name: front, material: m, vertices: [[5, -2, 0], [5, 2, 0], [5, 2, 3], [5, -2, 3]]}\n"
    "  - {type: cylinder, name: post, material: m, base: [3, 1, 0], radius: 0.1, height: 1.5}\n"
    "stations:\n  - {name: a, position: [0, 0, 0]}\n  - {name: b, position: [1, 0, 0], yaw_deg: 10}\n";

}  // namespace envrecon::test
