// Free-form furniture made here as textured triangle meshes: a chair, a
// plant pot with its plant, a box with rounded edges (issue 19). Each is a
// mesh in its own frame (standing on z = 0, centred on the z axis, its
// front towards +x) with texture coordinates into its own procedural texture
// atlas (the patterns "chair", "plant_pot" and "rounded_box" of
// sim/texture.h). `envrecon scene generate --clutter` places them in the
// corridors it writes (as OBJ files beside the scene), and a scene file can
// use the OBJ text of ObjText() like any other mesh.
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "sim/scene.h"

namespace envrecon::sim {

enum class FurnitureKind { kChair, kPlantPot, kRoundedBox };

// "chair", "plant_pot", "rounded_box" (also the texture pattern's name and
// the OBJ file's stem).
std::string_view FurnitureName(FurnitureKind kind);
// The half extents of its bounding box in its own frame (x, y; z is the height).
Eigen::Vector3d FurnitureSize(FurnitureKind kind);

// The mesh in its own frame (metres): vertices, triangles with outward
// normals (counter-clockwise seen from outside) and texture coordinates of
// every triangle's corners (s across, t down the atlas). No triangle is
// degenerate (the OBJ reader's check); `file` is "objects/NAME.obj".
MeshShape MakeFurniture(FurnitureKind kind);

// The mesh placed in the world: rotated by `yaw` about z, scaled, its
// origin at `position` (vertices transformed; position, rotation and scale
// kept as a scene file's mesh object would have them).
MeshShape PlaceMesh(const MeshShape& local, const Eigen::Vector3d& position, double yaw_rad, double scale);

// Wavefront OBJ text of a mesh in its own frame: v, vt (one per corner, the
// OBJ's v = 1 - t), f v/vt. ParseObj() reads it back to the same mesh.
std::string ObjText(const MeshShape& local, std::string_view comment);

// Writes the OBJ file of every furniture mesh the scene uses (objects whose
// mesh file is "objects/NAME.obj" for a NAME above) under `dir`, so the
// scene's YAML (SceneToYaml) written in `dir` reads back; returns the files
// written (relative to `dir`).
std::vector<std::string> WriteFurnitureFiles(const Scene& scene, const std::filesystem::path& dir);

}  // namespace envrecon::sim
