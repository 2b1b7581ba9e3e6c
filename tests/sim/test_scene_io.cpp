#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <variant>

#include "recon/base/error.h"
#include "sim/furniture.h"
#include "sim/scene_generate.h"
#include "sim/scene_io.h"
#include "tests/support/test_support.h"

namespace envrecon::sim {
namespace {

using test::SceneFromYaml;
using test::SceneHeader;
using test::TempDir;
using test::WallAt;
using test::WriteFile;

void ExpectSceneError(const std::string& yaml, const std::string& location, const std::string& what) {
  try {
    SceneFromYaml(yaml);
    ADD_FAILURE() << "accepted a bad scene; expected " << location << " " << what;
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("inline.yaml:" + location + ":"), std::string::npos) << msg;
    EXPECT_NE(msg.find(what), std::string::npos) << msg;
  }
}

const std::string kStations = "stations:\n  - {name: s0, position: [0, 0, 0]}\n";

TEST(SceneIo, RejectsMalformedScenesWithTheirLineNumbers) {
  // Lines: 1 envrecon_scene, 2 name, 3 materials, 4 material, 5 objects, 6 first object.
  ExpectSceneError(SceneHeader() + "  - {type: polygon, name: p, material: nope, vertices: [[0,0,0],[1,0,0],[0,1,0]]}\n" + kStations,
                   "6", "unknown material 'nope'");
  ExpectSceneError(SceneHeader() + "  - {type: polygon, name: p, material: m, vertices: [[0,0,0],[1,0,0],[0,1,0.5],[0,1,0]]}\n" + kStations,
                   "6", "off the plane");
  ExpectSceneError(SceneHeader() + "  - {type: polygon, name: p, material: m, vertices: [[0,1,0],[-0.588,-0.809,0],[0.951,0.309,0],[-0.951,0.309,0],[0.588,-0.809,0]]}\n" + kStations,
                   "6", "must be simple");
  ExpectSceneError(SceneHeader() + "  - {type: polygon, name: p, material: m, vertices: [[0,0,0],[1,0,0],[2,0,0]]}\n" + kStations,
                   "6", "no area");
  // A vertex far beyond any room: its cross products overflowed, and the
  // polygon passed as a plane with normal (0, 0, 0).
  ExpectSceneError(SceneHeader() + "  - {type: polygon, name: p, material: m, vertices: [[0,0,0],[1e300,0,0],[0,1,0]]}\n" + kStations,
                   "6", "vertex 1 is not a finite coordinate within 1e6 m");
  ExpectSceneError(SceneHeader() + "  - {type: torus, name: p, material: m}\n" + kStations, "6", "unknown object type 'torus'");
  ExpectSceneError(SceneHeader() + "  - {type: sphere, name: p, material: m, center: [0, 0, 0], radius: -1}\n" + kStations,
                   "6", "must be positive");
  ExpectSceneError(SceneHeader() + "  - {type: sphere, name: p, material: m, center: [0, zero, 0], radius: 1}\n" + kStations,
                   "6", "expected a finite number, found 'zero'");
  ExpectSceneError(SceneHeader() + "  - {type: sphere, name: p, material: m, centre: [0, 0, 0], radius: 1}\n" + kStations,
                   "6", "unknown key 'centre'");
  ExpectSceneError(SceneHeader() + "  - {type: sphere, name: p, material: m, center: [0, 0], radius: 1}\n" + kStations,
                   "6", "expected [x, y, z]");
  ExpectSceneError(SceneHeader() + WallAt(1) + "  - {type: sphere, name: wall, material: m, center: [0, 0, 0], radius: 1}\n" +
                       kStations,
                   "7", "duplicate object name 'wall'");
  ExpectSceneError(SceneHeader() + WallAt(1) + "stations:\n  - {name: 's 0', position: [0, 0, 0]}\n", "8",
                   "station names");
  ExpectSceneError(SceneHeader() + WallAt(1) + "stations: []\n", "7", "at least one station");
  ExpectSceneError("envrecon_scene: 1\nname: t\nmaterials:\n  - {name: m, reflectivity: 1.5}\n", "4", "must be in (0, 1]");
  ExpectSceneError("envrecon_scene: 2\nname: t\n", "1", "scene format version must be 1");
  ExpectSceneError("envrecon_scene: 1\nname: t\nmaterials:\n  - name: m\n    texture: {image: none.png, u: [1, 0, 0], v: [0, 0, 1], size_m: [1, 1]}\n",
                   "5", "texture image");
  ExpectSceneError("envrecon_scene: 1\nname: t\nmaterials:\n  - name: m\n    texture: {image: " ENVRECON_SOURCE_DIR "/scenes/cartif_corridor.yaml, u: [1, 0, 0], v: [1, 0, 1], size_m: [1, 1]}\n",
                   "5", "must be perpendicular to u");
  ExpectSceneError("envrecon_scene: 1\nname: [unclosed\n", "3", "invalid YAML");
  ExpectSceneError(SceneHeader() + WallAt(1) + kStations + "extra_key: 1\n", "9", "unknown key 'extra_key'");
  // Bytes that are not UTF-8 text, in a name and in a key: named, never echoed raw.
  ExpectSceneError(SceneHeader() + "  - {type: sphere, name: p\xff\xfe, material: m, center: [0, 0, 0], radius: 1}\n" + kStations,
                   "6", "is not UTF-8 text");
  ExpectSceneError(SceneHeader() + WallAt(1) + kStations + "k\xc3: 1\n", "9", "a key is not UTF-8 text");
}

TEST(SceneIo, ReadsObjMeshesAndRejectsBadIndicesByLine) {
  TempDir tmp;
  WriteFile(tmp / "m.obj", "# a quad and a triangle\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\n"
                           "f 1/1 2/1 3/1 4/1\nf -1 -2 -3\n");
  WriteFile(tmp / "scene.yaml", SceneHeader() +
                                    "  - {type: mesh, name: obj, material: m, file: m.obj, position: [5, 0, 0], scale: 2}\n"
                                    "stations:\n  - {name: s0, position: [0, 0, 0]}\n");
  const Scene scene = LoadScene(tmp / "scene.yaml");
  const auto& mesh = std::get<MeshShape>(scene.objects[0].shape);
  EXPECT_EQ(mesh.vertices.size(), 4u);
  EXPECT_EQ(mesh.triangles.size(), 3u);
  EXPECT_TRUE(mesh.vertices[2].isApprox(Eigen::Vector3d(7, 2, 0)));
  EXPECT_EQ(scene.asset_files, std::vector<std::string>{"m.obj"});
  try {
    ParseObj("v 0 0 0\nv 1 0 0\nf 1 2 3\n", "bad.obj");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.obj:3:"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ParseObj("v 0 0\n", "short.obj"), InputError);
  // Texture coordinates: each triangle's corners from the faces' vt
  // indices, OBJ's v flipped to our t (down the image); where some faces
  // have none, the mesh has none (the material's world map textures it).
  const MeshShape uv = ParseObj("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n", "uv.obj");
  ASSERT_EQ(uv.triangles.size(), 2u);
  ASSERT_EQ(uv.corner_uv.size(), 6u);
  EXPECT_TRUE(uv.corner_uv[0].isApprox(Eigen::Vector2d(0, 1)));
  EXPECT_TRUE(uv.corner_uv[2].isApprox(Eigen::Vector2d(1, 0)));
  EXPECT_TRUE(uv.corner_uv[5].isApprox(Eigen::Vector2d(0, 0)));
  EXPECT_TRUE(ParseObj("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\nf 1 3 4\n", "mixed.obj").corner_uv.empty());
  EXPECT_THROW(ParseObj("v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nf 1/1 2/2 3/1\n", "vt_range.obj"), InputError);
  // Degenerate triangles: a repeated vertex, three vertices on a line.
  for (const char* text : {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 2\n", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n"}) {
    try {
      ParseObj(text, "flat.obj");
      ADD_FAILURE() << text;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("flat.obj:4:"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("degenerate"), std::string::npos) << e.what();
    }
  }
}

TEST(SceneIo, CorridorPlanesAreStableAndCoplanarPiecesShareOne) {
  const Scene scene = ParseScene(EmbeddedCartifCorridor(), "cartif.yaml", ".");
  const GroundTruth gt = SceneGroundTruth(scene);
  EXPECT_EQ(gt.planes.size(), 19u);  // 18 in view plus the wall behind the start station
  auto plane_of = [&](const std::string& name) {
    for (const auto& s : gt.surfaces)
      if (s.name == name) return s.plane_id;
    return -2;
  };
  EXPECT_EQ(plane_of("floor"), 0);
  EXPECT_EQ(plane_of("left_wall_0"), plane_of("left_wall_4"));
  EXPECT_EQ(plane_of("floor"), plane_of("door_l1_floor"));
  EXPECT_EQ(plane_of("door_l1_lintel"), plane_of("door_r1_lintel"));
  EXPECT_EQ(plane_of("door_l1_panel"), plane_of("door_l2_panel"));
  EXPECT_NE(plane_of("door_l1_panel"), plane_of("door_r1_panel"));
  EXPECT_EQ(plane_of("cabinet.-y"), plane_of("right_wall"));  // its back against the wall
  EXPECT_EQ(plane_of("extinguisher_body"), -1);
  EXPECT_EQ(scene.stations.size(), 2u);
  EXPECT_NEAR((scene.stations[1].world_from_robot.translation() - scene.stations[0].world_from_robot.translation()).norm(), 4.0, 1e-12);
  // The committed file and the embedded copy are the same scene.
  const GroundTruth file_gt = SceneGroundTruth(LoadScene(std::string(ENVRECON_SOURCE_DIR) + "/scenes/cartif_corridor.yaml"));
  ASSERT_EQ(file_gt.planes.size(), gt.planes.size());
  for (size_t i = 0; i < gt.planes.size(); ++i) EXPECT_EQ(file_gt.planes[i].d, gt.planes[i].d);
}

TEST(SceneGenerate, SameSeedSameSceneAndItReadsBack) {
  CorridorSpec spec;
  spec.doors = 4;
  spec.pillars = 2;
  spec.clutter = 5;
  const std::string a = SceneToYaml(GenerateCorridor(spec, 7)), b = SceneToYaml(GenerateCorridor(spec, 7));
  EXPECT_EQ(a, b);
  EXPECT_NE(a, SceneToYaml(GenerateCorridor(spec, 8)));
  const Scene original = GenerateCorridor(spec, 7);
  TempDir dir;  // the furniture among the clutter reads its OBJ files from beside the scene
  WriteFurnitureFiles(original, dir.path());
  const Scene back = ParseScene(a, (dir / "gen.yaml").string(), dir.path());
  const GroundTruth g1 = SceneGroundTruth(original), g2 = SceneGroundTruth(back);
  ASSERT_EQ(g1.planes.size(), g2.planes.size());
  ASSERT_EQ(g1.surfaces.size(), g2.surfaces.size());
  for (size_t i = 0; i < g1.planes.size(); ++i) {
    EXPECT_LT((g1.planes[i].normal - g2.planes[i].normal).norm(), 1e-12);
    EXPECT_NEAR(g1.planes[i].d, g2.planes[i].d, 1e-12);
  }
  int free_form = 0;
  for (const auto& s : g2.surfaces) free_form += !s.planar;
  EXPECT_EQ(free_form, 5);
  EXPECT_EQ(back.stations.size(), 2u);
  spec.doors = 100;
  EXPECT_THROW(GenerateCorridor(spec, 1), OptionError);
}

// --round: cylinders standing on the floor up past the scanner (no cap in
// view) and spheres, 0.1-0.3 m in radius, 1-10 cm off the wall, on neither
// the clutter nor each other; everything else the same as without them.
TEST(SceneGenerate, RoundObjectsStandNearTheWallsAndChangeNothingElse) {
  CorridorSpec spec;
  spec.pillars = 1, spec.clutter = 3;
  const Scene bare = GenerateCorridor(spec, 4);
  spec.round = 8;
  const Scene with = GenerateCorridor(spec, 4);
  ASSERT_EQ(with.objects.size(), bare.objects.size() + 8);
  for (size_t k = 0; k < bare.objects.size(); ++k) EXPECT_EQ(with.objects[k].name, bare.objects[k].name);
  const double w = 0.5 * spec.width_m;
  int cylinders = 0, spheres = 0;
  std::vector<std::pair<double, double>> spans;  // along x, per wall side sign
  for (size_t k = bare.objects.size(); k < with.objects.size(); ++k) {
    const Object& ob = with.objects[k];
    EXPECT_EQ(ob.name.rfind("round_", 0), 0u);
    Eigen::Vector3d c;
    double r = 0;
    if (const auto* cy = std::get_if<CylinderShape>(&ob.shape)) {
      ++cylinders, c = cy->base, r = cy->radius;
      EXPECT_EQ(cy->base.z(), 0.0);
      EXPECT_EQ(cy->axis, Eigen::Vector3d::UnitZ());
      EXPECT_GE(cy->height, 1.5);
      EXPECT_LE(cy->height, spec.height_m - 0.1 + 1e-12);
    } else if (const auto* sp = std::get_if<SphereShape>(&ob.shape)) {
      ++spheres, c = sp->center, r = sp->radius;
      EXPECT_GE(c.z() - r, -1e-12);
      EXPECT_LE(c.z() - r, 1.5 + 1e-12);
    } else {
      ADD_FAILURE() << ob.name << " is neither a cylinder nor a sphere";
      continue;
    }
    EXPECT_GE(r, 0.1);
    EXPECT_LE(r, 0.3);
    const double gap = w - (std::abs(c.y()) + r);
    EXPECT_GE(gap, 0.01 - 1e-12) << ob.name;
    EXPECT_LE(gap, 0.10 + 1e-12) << ob.name;
    spans.push_back({std::copysign(1.0, c.y()) * 100 + c.x() - r, std::copysign(1.0, c.y()) * 100 + c.x() + r});
  }
  EXPECT_GT(cylinders, 0);
  EXPECT_GT(spheres, 0);
  std::sort(spans.begin(), spans.end());
  for (size_t k = 1; k < spans.size(); ++k) EXPECT_LT(spans[k - 1].second, spans[k].first) << "round objects overlap";
  spec.width_m = 1.2;
  EXPECT_THROW(GenerateCorridor(spec, 1), OptionError);
}

}  // namespace
}  // namespace envrecon::sim
