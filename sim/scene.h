// The scene: constant geometry, materials and stations (docs/scenes.md).
// Simulation state lives elsewhere (the laser and tilt keep theirs).
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "recon/data/dataset.h"

namespace envrecon::sim {

// World-space texture mapping for the camera: the image spans size_m metres
// along u and v from origin and repeats.
struct TextureMap {
  std::string image;                       // path as written in the scene (or empty, with a pattern)
  std::string pattern;                     // procedural: plaster, tiles, posters, wood (sim/texture.h)
  uint64_t seed = 1;                       // of the pattern
  Eigen::Vector2i pixels{512, 512};        // the pattern's size
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d u_axis = Eigen::Vector3d::UnitX();
  Eigen::Vector3d v_axis = Eigen::Vector3d::UnitZ();
  Eigen::Vector2d size_m{1.0, 1.0};
  // False when the scene file gave no u, v, size_m: only meshes with their
  // own texture coordinates may use the material then.
  bool world_map = true;
};

struct Material {
  std::string name;
  double reflectivity = 0.5;               // diffuse remission at the laser wavelength, (0, 1]
  Eigen::Vector3d color{0.8, 0.8, 0.8};    // linear RGB in [0, 1]
  std::optional<TextureMap> texture;
  // Drawn by the webcam from the front only (triangles counter-clockwise
  // seen from their outside): an open shell, such as a reconstructed
  // object's mesh of the side a station saw, is not seen from behind.
  bool front_only = false;
};

struct PolygonShape { std::vector<Eigen::Vector3d> vertices; };   // planar, simple, in order
struct BoxShape {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Vector3d size = Eigen::Vector3d::Ones();
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
};
struct CylinderShape {                     // closed by two discs
  Eigen::Vector3d base = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  // unit
  double radius = 0.1;
  double height = 1.0;
};
// A cone or a truncated one, closed by its discs: radius `radius` at the
// base, `top_radius` (0: an apex) at `height` along the axis.
struct ConeShape {
  Eigen::Vector3d base = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  // unit
  double radius = 0.1;
  double top_radius = 0.0;
  double height = 0.3;
};
struct SphereShape { Eigen::Vector3d center = Eigen::Vector3d::Zero(); double radius = 0.1; };
struct CapsuleShape { Eigen::Vector3d p0 = Eigen::Vector3d::Zero(), p1 = Eigen::Vector3d::UnitZ(); double radius = 0.1; };
struct MeshShape {
  std::string file;                        // as written in the scene
  Eigen::Vector3d position = Eigen::Vector3d::Zero();   // the scene's placement of the file
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  double scale = 1.0;
  std::vector<Eigen::Vector3d> vertices;   // world frame, after the scene's transform
  std::vector<Eigen::Vector3i> triangles;
  // Texture coordinates of each triangle's corners (3 per triangle: s
  // across, t down the image; the OBJ's vt with its v flipped), or none.
  // With them, the material's texture image is mapped by them, not by its
  // world map.
  std::vector<Eigen::Vector2d> corner_uv;
};

using Shape = std::variant<PolygonShape, BoxShape, CylinderShape, SphereShape, CapsuleShape, MeshShape, ConeShape>;

struct Object {
  std::string name;
  int material = 0;        // index into Scene::materials
  Shape shape;
  long source_line = 0;    // line in the scene file, for messages
};

struct StationSpec {
  std::string name;
  Eigen::Isometry3d world_from_robot = Eigen::Isometry3d::Identity();
};

struct Scene {
  std::string name;
  std::string description;
  std::vector<Material> materials;
  std::vector<Object> objects;
  std::vector<StationSpec> stations;
  std::filesystem::path source_file;  // where it was read from (empty if embedded)
  std::vector<std::string> asset_files;  // meshes and textures, as written (relative to the scene)
};

// One surface of the ground truth: a planar face (a polygon or a box face)
// with its world polygon, or a whole free-form object.
struct Surface {
  int id = 0;
  int object = 0;
  std::string name;
  bool planar = false;
  std::vector<Eigen::Vector3d> polygon;  // planar faces only
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // planar faces only, outward
};

// Surfaces in a stable order (objects in file order; box faces -x +x -y +y -z +z).
std::vector<Surface> SceneSurfaces(const Scene& scene);

// Ground-truth surfaces and planes: coplanar faces share one plane id
// (ids in order of first appearance, so they are stable for a given scene).
GroundTruth SceneGroundTruth(const Scene& scene);

// Face polygons of a box, outward normals, order -x +x -y +y -z +z.
std::vector<std::vector<Eigen::Vector3d>> BoxFaces(const BoxShape& box);

// Axis-aligned bounds of the whole scene.
Eigen::AlignedBox3d SceneBounds(const Scene& scene);

}  // namespace envrecon::sim
