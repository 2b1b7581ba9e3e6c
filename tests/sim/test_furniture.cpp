// The furniture meshes made here (sim/furniture.h, issue 19 deliverable 1):
// valid meshes that read back from their OBJ text, the rounded box against
// its analytic (Steiner) volume, the chair's seat where the ray caster finds
// it, their texture atlases, and `scene generate --clutter` placing them
// without overlaps in scenes that read back.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "recon/base/error.h"
#include "sim/analytic.h"
#include "sim/furniture.h"
#include "sim/raycaster.h"
#include "sim/scene_generate.h"
#include "sim/scene_io.h"
#include "sim/texture.h"
#include "tests/support/test_support.h"

namespace envrecon::sim {
namespace {

constexpr FurnitureKind kKinds[] = {FurnitureKind::kChair, FurnitureKind::kPlantPot, FurnitureKind::kRoundedBox};

TEST(Furniture, MeshesAreValidFitTheirSizeAndReadBackFromTheirObjText) {
  for (FurnitureKind k : kKinds) {
    const MeshShape m = MakeFurniture(k);
    const std::string name(FurnitureName(k));
    ASSERT_GT(m.triangles.size(), 500u) << name;
    ASSERT_EQ(m.corner_uv.size(), 3 * m.triangles.size()) << name;
    EXPECT_EQ(m.file, "objects/" + name + ".obj");
    for (const Eigen::Vector2d& uv : m.corner_uv) {
      EXPECT_GE(uv.minCoeff(), 0.0) << name;
      EXPECT_LE(uv.maxCoeff(), 1.0) << name;
    }
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
    for (const Eigen::Vector3d& v : m.vertices) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
    const Eigen::Vector3d size = FurnitureSize(k);
    EXPECT_NEAR(lo.z(), 0.0, 1e-12) << name;  // standing on the floor
    EXPECT_LE(hi.z(), size.z() + 1e-9) << name;
    EXPECT_GE(hi.z(), size.z() - 0.02) << name;
    for (int a = 0; a < 2; ++a) {
      EXPECT_LE(std::max(-lo[a], hi[a]), size[a] + 1e-9) << name << " axis " << a;
      EXPECT_GE(std::max(-lo[a], hi[a]), size[a] - 0.02) << name << " axis " << a;
    }
    // The OBJ text reads back (through the same reader as a scene's meshes,
    // which refuses degenerate faces) to the same mesh.
    const MeshShape back = ParseObj(ObjText(m, name), name + ".obj");
    ASSERT_EQ(back.vertices.size(), m.vertices.size());
    ASSERT_EQ(back.triangles.size(), m.triangles.size());
    ASSERT_EQ(back.corner_uv.size(), m.corner_uv.size());
    for (size_t i = 0; i < m.vertices.size(); ++i) EXPECT_LT((back.vertices[i] - m.vertices[i]).norm(), 1e-8);
    for (size_t i = 0; i < m.triangles.size(); ++i) EXPECT_EQ(back.triangles[i], m.triangles[i]);
    for (size_t i = 0; i < m.corner_uv.size(); ++i) EXPECT_LT((back.corner_uv[i] - m.corner_uv[i]).norm(), 1e-8);
  }
}

TEST(Furniture, TheRoundedBoxHasItsSteinerVolumeAndFacesOutwards) {
  const MeshShape m = MakeFurniture(FurnitureKind::kRoundedBox);
  // A closed mesh's volume by the divergence theorem: positive only if
  // every face turns outwards.
  double volume = 0;
  const Eigen::Vector3d centre(0, 0, 0.10);
  int inward = 0;
  for (const Eigen::Vector3i& t : m.triangles) {
    const Eigen::Vector3d &a = m.vertices[t[0]], &b = m.vertices[t[1]], &c = m.vertices[t[2]];
    volume += a.dot(b.cross(c)) / 6.0;
    inward += (b - a).cross(c - a).dot((a + b + c) / 3.0 - centre) <= 0;
  }
  EXPECT_EQ(inward, 0);
  // The inner box (0.20 x 0.12 x 0.10 m) grown by a ball of r = 5 cm
  // (Steiner's formula): V + S r + pi (a + b + c) r^2 + 4/3 pi r^3.
  const double a = 0.20, b = 0.12, c = 0.10, r = 0.05, pi = std::numbers::pi;
  const double steiner = a * b * c + 2 * (a * b + b * c + c * a) * r + pi * (a + b + c) * r * r + 4.0 / 3.0 * pi * r * r * r;
  EXPECT_NEAR(volume, steiner, 0.01 * steiner);
  EXPECT_LT(volume, steiner);  // a polyhedron inscribed in the rounded surface
}

TEST(Furniture, TheRayCasterFindsTheChairsCushionAndTheBoxsTopWhereTheyAre) {
  Scene scene;
  scene.materials.push_back({"m", 0.5, {1, 1, 1}, std::nullopt});
  scene.objects.push_back({"chair", 0, PlaceMesh(MakeFurniture(FurnitureKind::kChair), {1, 2, 0}, std::numbers::pi / 2, 1.0), 0});
  scene.objects.push_back({"box", 0, PlaceMesh(MakeFurniture(FurnitureKind::kRoundedBox), {4, 0, 0}, 0.3, 2.0), 0});
  const RayCaster rc(scene);
  const Eigen::Vector3d down(0, 0, -1);
  RayHit hit = rc.Cast({1.001, 2.001, 3}, down, 10);
  ASSERT_EQ(hit.surface, 0);
  EXPECT_NEAR(3 - hit.t, 0.495, 1e-4);  // the cushion's dome: 0.47 m + 2.5 cm (on its facets)
  // Between the legs, below the cushion: the cushion's underside at 0.43 - 1 cm.
  hit = rc.Cast({1.05, 2.05, 0.1}, Eigen::Vector3d(0, 0, 1), 10);
  ASSERT_EQ(hit.surface, 0);
  EXPECT_NEAR(0.1 + hit.t, 0.42, 2e-3);
  // The box, scaled twice: its flat top at 0.40 m.
  hit = rc.Cast({4, 0, 3}, down, 10);
  ASSERT_EQ(hit.surface, 1);
  EXPECT_NEAR(3 - hit.t, 0.40, 1e-5);
}

// The grid's distances are the brute force's, at points near and far.
TEST(Furniture, MeshDistanceIsExactlyTheDistanceOverEveryTriangle) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  for (FurnitureKind k : kKinds) {
    const MeshShape m = PlaceMesh(MakeFurniture(k), {2, -1, 0}, 0.4, 1.0);
    const MeshDistance grid(m.vertices, m.triangles);
    for (int i = 0; i < 400; ++i) {
      const double reach = i < 300 ? 0.3 : 3.0;  // mostly near the surface, some far outside
      const Eigen::Vector3d p(2 + reach * u(rng), -1 + reach * u(rng), 0.4 + reach * u(rng));
      EXPECT_NEAR(grid(p), DistanceToShape(m, p), 1e-12) << FurnitureName(k) << " " << p.transpose();
    }
  }
}

TEST(Furniture, TheAtlasesHaveTheirMaterialsWhereTheChartsAre) {
  auto mean = [](const ImageF& img, double s0, double t0, double s1, double t1) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int n = 0;
    for (int y = static_cast<int>(t0 * img.height); y < static_cast<int>(t1 * img.height); ++y)
      for (int x = static_cast<int>(s0 * img.width); x < static_cast<int>(s1 * img.width); ++x, ++n)
        for (int c = 0; c < 3; ++c) sum[c] += img.at(x, y, c);
    return Eigen::Vector3d(sum / n);
  };
  const ImageF chair = MakePattern("chair", 3, 256, 256);
  const Eigen::Vector3d wood = mean(chair, 0, 0, 0.5, 1), fabric = mean(chair, 0.5, 0, 1, 1);
  EXPECT_GT(wood.x(), wood.y());
  EXPECT_GT(wood.y(), wood.z());                 // brown
  EXPECT_GT(fabric.z(), wood.z() + 0.1);         // the fabric's blue-green
  const ImageF pot = MakePattern("plant_pot", 3, 256, 256);
  const Eigen::Vector3d clay = mean(pot, 0, 0, 1, 0.5), soil = mean(pot, 0, 0.5, 0.5, 1), leaves = mean(pot, 0.5, 0.5, 1, 1);
  EXPECT_GT(clay.x(), clay.z() + 0.15);          // terracotta
  EXPECT_LT(soil.sum(), clay.sum());             // dark soil
  EXPECT_GT(leaves.y(), std::max(leaves.x(), leaves.z()));  // green
  const ImageF box = MakePattern("rounded_box", 3, 256, 256);
  EXPECT_GT(mean(box, 0, 0, 0.05, 1).x(), mean(box, 0, 0, 0.05, 1).z() + 0.3);  // orange plastic at the charts' rims
  EXPECT_GT(mean(box, 0.12, 0.2, 0.2, 0.3).minCoeff(), 0.3);                       // a label inside the first chart
  EXPECT_TRUE(IsPatternKind("chair") && IsPatternKind("plant_pot") && IsPatternKind("rounded_box"));
}

TEST(Furniture, GeneratedClutterPlacesThemApartAndTheScenesReadBack) {
  CorridorSpec spec;
  spec.clutter = 10;
  spec.pillars = 2;
  int furniture[3] = {0, 0, 0};
  for (uint64_t seed = 1; seed <= 12; ++seed) {
    const Scene scene = GenerateCorridor(spec, seed);
    // Each piece of clutter's footprint (a circle round it in plan) is clear of the others.
    std::vector<std::pair<Eigen::Vector2d, double>> spots;
    for (const Object& o : scene.objects) {
      if (o.name.rfind("clutter_", 0) != 0) continue;
      Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
      if (const auto* mesh = std::get_if<MeshShape>(&o.shape)) {
        for (FurnitureKind k : kKinds) furniture[static_cast<int>(k)] += mesh->file == MakeFurniture(k).file;
        for (const Eigen::Vector3d& v : mesh->vertices) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
        EXPECT_GT(lo.y(), -0.5 * spec.width_m) << o.name;  // inside the corridor
        EXPECT_LT(hi.y(), 0.5 * spec.width_m) << o.name;
      } else {
        continue;
      }
      const Eigen::Vector2d c = 0.5 * (lo + hi).head<2>();
      const double reach = 0.5 * (hi - lo).head<2>().norm();
      for (const auto& [other, r] : spots) EXPECT_GT((other - c).norm(), std::min(reach, r)) << "seed " << seed << " " << o.name;
      spots.push_back({c, reach});
    }
    // The YAML and the furniture's OBJ files, written together, read back to the same meshes.
    test::TempDir dir;
    const std::vector<std::string> files = WriteFurnitureFiles(scene, dir.path());
    const Scene back = ParseScene(SceneToYaml(scene), (dir.path() / "scene.yaml").string(), dir.path());
    ASSERT_EQ(back.objects.size(), scene.objects.size());
    for (size_t i = 0; i < scene.objects.size(); ++i) {
      const auto* a = std::get_if<MeshShape>(&scene.objects[i].shape);
      const auto* b = std::get_if<MeshShape>(&back.objects[i].shape);
      ASSERT_EQ(a == nullptr, b == nullptr);
      if (!a) continue;
      ASSERT_EQ(a->vertices.size(), b->vertices.size());
      for (size_t v = 0; v < a->vertices.size(); ++v) EXPECT_LT((a->vertices[v] - b->vertices[v]).norm(), 1e-6);
      EXPECT_EQ(b->corner_uv.size(), a->corner_uv.size());
      EXPECT_FALSE(back.materials[back.objects[i].material].texture->world_map);
    }
  }
  EXPECT_GT(furniture[0], 0);
  EXPECT_GT(furniture[1], 0);
  EXPECT_GT(furniture[2], 0);
}

TEST(Furniture, AMaterialWithoutAWorldMapOnASurfaceWithoutTextureCoordinatesIsAnError) {
  const std::string yaml =
      "envrecon_scene: 1\nname: t\nmaterials:\n  - {name: m, reflectivity: 0.5, texture: {pattern: chair}}\n"
      "objects:\n  - {type: polygon, name: wall, material: m, vertices: [[0, 0, 0], [1, 0, 0], [1, 0, 1]]}\n"
      "stations:\n  - {name: s0, position: [0, -1, 0]}\n";
  try {
    ParseScene(yaml, "t.yaml", ".");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("t.yaml:6"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("no world map"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace envrecon::sim
