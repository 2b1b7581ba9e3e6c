// Reading and writing scene files (YAML, docs/scenes.md) and OBJ meshes.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "sim/scene.h"

namespace envrecon::sim {

inline constexpr int kSceneFormatVersion = 1;

// Parses a scene. `file` names it in errors ("file:line: message");
// `base_dir` resolves relative mesh and texture paths. Throws InputError.
Scene ParseScene(std::string_view yaml_text, const std::string& file, const std::filesystem::path& base_dir);
Scene LoadScene(const std::filesystem::path& path);

// Writes a scene as YAML that ParseScene reads back to the same scene.
std::string SceneToYaml(const Scene& scene);

// Reads vertices (v) and faces (f, polygons fanned into triangles) of an OBJ file.
MeshShape ParseObj(std::string_view text, const std::string& file);

// Throws InputError unless the polygon is planar, simple and not degenerate.
void CheckPolygon(const std::vector<Eigen::Vector3d>& vertices, const std::string& file, long line);

// The paper's corridor, compiled into the program (scenes/cartif_corridor.yaml).
std::string_view EmbeddedCartifCorridor();

// A scene file, or the embedded corridor when `path` is empty.
Scene LoadSceneOrEmbedded(const std::filesystem::path& path);

// Copies the scene's file (and the meshes and textures it names, which must
// lie inside its folder) to `dataset_dir`/ground_truth/scene/; the embedded
// corridor is written out. Returns the copy's path relative to the dataset.
std::string CopySceneInto(const Scene& scene, const std::filesystem::path& dataset_dir);

}  // namespace envrecon::sim
