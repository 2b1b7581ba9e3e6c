// The model files with textures: VRML (ImageTexture, TextureCoordinate),
// OBJ/MTL (vt, map_Kd) and glTF binary, read back by hand (the GLB container
// of the glTF 2.0 specification, section 4.4) rather than by the writer's
// own library.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <nlohmann/json.hpp>

#include "recon/io/gltf.h"
#include "recon/base/error.h"
#include "recon/io/image_io.h"
#include "recon/base/module.h"
#include "recon/io/recon_files.h"
#include "recon/io/vrml.h"
#include "tests/support/test_support.h"

namespace envrecon {
namespace {

// A 2 x 1 m wall x = 3 facing -x, one region, its texture 200 x 100 texels.
struct TexturedWall {
  std::vector<PlaneRegions> planes{1};
  PlaneTexture tex;
  TexturedWall() {
    PlaneRegion r;
    r.outer = {{3, 1, 0}, {3, -1, 0}, {3, -1, 1}, {3, 1, 1}};
    r.mesh_vertices = r.outer;
    r.mesh_triangles = {{0, 1, 2}, {0, 2, 3}};
    planes[0].regions.push_back(r);
    tex.plane = 0;
    tex.origin = {3, 1, 1};
    tex.u = {0, -1, 0};
    tex.v = {0, 0, -1};
    tex.pixels_per_m = 100;
    tex.rgb = ImageF(200, 100, 3, 0.5f);
    tex.mask = Image8(200, 100, 1, 255);
    tex.texels_seen = 200 * 100;
  }
};

uint32_t U32(const std::string& b, size_t at) {
  uint32_t v;
  std::memcpy(&v, b.data() + at, 4);
  return v;  // little-endian machine, as the format
}

TEST(ModelExport, GlbCarriesTheMeshItsTextureCoordinatesAndTheEmbeddedPng) {
  test::TempDir tmp;
  TexturedWall w;
  std::filesystem::create_directories(tmp / "textures");
  WriteImage(tmp / "textures/plane_0.png", w.tex.Rgba());
  WriteGlb(tmp / "model.glb", w.planes, {{&w.tex, "textures/plane_0.png"}});
  const std::string b = test::ReadFile(tmp / "model.glb");
  ASSERT_GE(b.size(), 28u);
  EXPECT_EQ(b.substr(0, 4), "glTF");
  EXPECT_EQ(U32(b, 4), 2u);
  EXPECT_EQ(U32(b, 8), b.size());
  const uint32_t json_len = U32(b, 12);
  EXPECT_EQ(b.substr(16, 4), "JSON");
  const nlohmann::json j = nlohmann::json::parse(b.substr(20, json_len));
  const size_t bin = 20 + json_len;
  EXPECT_EQ(b.substr(bin + 4, 4), std::string("BIN\0", 4));
  const size_t data = bin + 8;
  EXPECT_EQ(j["asset"]["version"], "2.0");
  ASSERT_EQ(j["meshes"].size(), 1u);
  const auto& prim = j["meshes"][0]["primitives"][0];
  auto floats = [&](int accessor) {
    const auto& a = j["accessors"][accessor];
    const auto& v = j["bufferViews"][a["bufferView"].get<int>()];
    const size_t n = a["count"].get<size_t>() * (a["type"] == "VEC3" ? 3 : 2);
    std::vector<float> out(n);
    std::memcpy(out.data(), b.data() + data + v.value("byteOffset", 0), n * 4);
    return out;
  };
  const std::vector<float> pos = floats(prim["attributes"]["POSITION"]), uv = floats(prim["attributes"]["TEXCOORD_0"]);
  ASSERT_EQ(pos.size(), 12u);
  ASSERT_EQ(uv.size(), 8u);
  for (size_t k = 0; k < 4; ++k) {
    const Eigen::Vector3d p(pos[3 * k], pos[3 * k + 1], pos[3 * k + 2]);
    EXPECT_LT((p - w.planes[0].regions[0].mesh_vertices[k]).norm(), 1e-6);
    const Eigen::Vector2d st = w.tex.St(p);  // glTF's t runs down the image, as ours
    EXPECT_NEAR(uv[2 * k], st.x(), 1e-6);
    EXPECT_NEAR(uv[2 * k + 1], st.y(), 1e-6);
  }
  EXPECT_NEAR(uv[0], 0.0, 1e-6);  // the corner at the texture's origin
  EXPECT_NEAR(uv[1], 1.0, 1e-6);  // (3, 1, 0): the bottom-left texel corner
  // The embedded image is the PNG file, byte for byte.
  const auto& img = j["images"][0];
  EXPECT_EQ(img["mimeType"], "image/png");
  const auto& iv = j["bufferViews"][img["bufferView"].get<int>()];
  EXPECT_EQ(b.substr(data + iv.value("byteOffset", 0), iv["byteLength"].get<size_t>()), test::ReadFile(tmp / "textures/plane_0.png"));
  // z-up to y-up: -90 deg about x at the root.
  EXPECT_NEAR(j["nodes"].back()["rotation"][0].get<double>(), -std::sqrt(0.5), 1e-12);
}

TEST(ModelExport, VrmlAndObjMapTheTexture) {
  test::TempDir tmp;
  TexturedWall w;
  const std::vector<ModelTexture> t = {{&w.tex, "textures/plane_0.png"}};
  const std::string vrml = ModelToVrml(w.planes, t);
  EXPECT_NE(vrml.find("ImageTexture { url \"textures/plane_0.png\""), std::string::npos);
  EXPECT_NE(vrml.find("texCoord TextureCoordinate"), std::string::npos);
  EXPECT_NE(vrml.find("0 0,"), std::string::npos);  // (3, 1, 0): s 0, VRML's t 0 at the image bottom
  WriteObj(tmp / "model.obj", w.planes, t);
  const std::string obj = test::ReadFile(tmp / "model.obj"), mtl = test::ReadFile(tmp / "model.mtl");
  EXPECT_NE(obj.find("mtllib model.mtl"), std::string::npos);
  EXPECT_NE(obj.find("vt 0 0\n"), std::string::npos);
  EXPECT_NE(obj.find("f 1/1 2/2 3/3"), std::string::npos);
  EXPECT_NE(mtl.find("map_Kd textures/plane_0.png"), std::string::npos);
  // Without textures: flat colours, no texture coordinates.
  const std::string plain = ModelToVrml(w.planes);
  EXPECT_EQ(plain.find("ImageTexture"), std::string::npos);
}

// A free-form object's mesh with each corner's texture coordinate on a
// station's spherical mosaic: in all three formats beside the planes, and
// a triangle across the mosaic's seam keeps its corners on one side.
TEST(ModelExport, ObjectsCarryTheirCornersTextureCoordinatesOnTheSphere) {
  test::TempDir tmp;
  Reconstruction r;
  // Three points behind the station (theta about pi), one triangle.
  r.cloud.points = {{-2, 0.05, 0}, {-2, -0.05, 0}, {-2, 0, 0.1}};
  r.object_meshes.resize(1);
  r.object_meshes[0].vertices = {0, 1, 2};
  r.object_meshes[0].triangles = {{0, 1, 2}};
  r.object_meshes[0].triangle_station = {0};
  r.object_meshes[0].stations = {0};
  SphereMosaic m;
  m.station = "s0";
  m.rgb = ImageF(64, 32, 3, 0.5f);
  m.mask = Image8(64, 32, 1, 255);
  m.theta_max = std::numbers::pi, m.dtheta = 2 * std::numbers::pi / 64, m.phi_max = 0.8, m.dphi = 0.05;
  r.spheres = {m};
  r.sphere_station = {0};
  const std::vector<ModelObject> objects = ObjectModels(r);
  ASSERT_EQ(objects.size(), 1u);
  const ModelObject& o = objects[0];
  ASSERT_EQ(o.triangles.size(), 1u);
  ASSERT_EQ(o.corner_st.size(), 3u);
  EXPECT_EQ(o.url, SphereTextureFile(r, 0));
  // Column 0 is theta = pi: (-2, 0.05) at theta = pi - 0.025 is s = 0.004, moved to 1.004 beside
  // (-2, -0.05) at theta = -pi + 0.025, s = 0.996.
  const double ds = 0.05 / 2 / (2 * std::numbers::pi);
  EXPECT_NEAR(o.corner_st[0].x(), 1 + std::atan(0.025) / (2 * std::numbers::pi), 1e-9);
  EXPECT_NEAR(o.corner_st[1].x(), 1 - std::atan(0.025) / (2 * std::numbers::pi), 1e-9);
  EXPECT_LT(std::abs(o.corner_st[1].x() - o.corner_st[0].x()), 4 * ds);
  EXPECT_NEAR(o.corner_st[2].x(), 1.0, 1e-9);
  EXPECT_NEAR(o.corner_st[0].y(), 0.8 / (32 * 0.05), 1e-9);  // phi 0: 16 rows of 32 down
  // VRML: its own ImageTexture, repeating in s, and texCoordIndex per corner.
  const std::string vrml = ModelToVrml({}, {}, objects);
  EXPECT_NE(vrml.find("DEF object0 Shape"), std::string::npos);
  EXPECT_NE(vrml.find("url \"" + o.url + "\" repeatS TRUE"), std::string::npos);
  EXPECT_NE(vrml.find("texCoordIndex [\n0 1 2 -1,"), std::string::npos);
  WriteObj(tmp / "model.obj", {}, {}, objects);
  const std::string obj = test::ReadFile(tmp / "model.obj"), mtl = test::ReadFile(tmp / "model.mtl");
  EXPECT_NE(obj.find("o object0\nusemtl object0"), std::string::npos);
  EXPECT_NE(obj.find("f 1/1 2/2 3/3"), std::string::npos);
  EXPECT_NE(mtl.find("map_Kd " + o.url), std::string::npos);
  std::filesystem::create_directories(tmp / "textures");
  WriteImage(tmp / o.url, m.Rgba());
  WriteGlb(tmp / "model.glb", {}, {}, objects);
  const std::string b = test::ReadFile(tmp / "model.glb");
  const nlohmann::json j = nlohmann::json::parse(b.substr(20, U32(b, 12)));
  ASSERT_EQ(j["meshes"].size(), 1u);
  EXPECT_EQ(j["meshes"][0]["name"], "object0");
  const auto& prim = j["meshes"][0]["primitives"][0];
  EXPECT_EQ(j["accessors"][prim["attributes"]["TEXCOORD_0"].get<int>()]["count"], 3);
  EXPECT_EQ(j["samplers"][j["textures"][0]["sampler"].get<int>()]["wrapS"], 10497);  // REPEAT
}

// A triangle its own station's camera cannot see (the scan has a nearer
// point along that camera's ray: an object in front, which the camera,
// not where the scanner is, sees instead) takes its texture from another
// station's mosaic that sees it; one that both see keeps its own station's;
// one that no other sees either keeps its own station's.
// A whole sphere's mosaic of one degree a texel, every direction seen,
// nothing in front.
SphereMosaic WholeSphere(const std::string& name, const Eigen::Vector3d& centre) {
  SphereMosaic m;
  m.station = name;
  m.world_from_sphere.translation() = centre;
  m.rgb = ImageF(360, 180, 3, 0.5f);
  m.mask = Image8(360, 180, 1, 255);
  m.theta_max = std::numbers::pi, m.dtheta = 2 * std::numbers::pi / 360, m.phi_max = std::numbers::pi / 2, m.dphi = std::numbers::pi / 180;
  m.depth = ImageF(360, 180, 1, std::numeric_limits<float>::infinity());
  return m;
}

TEST(ModelExport, AnObjectHiddenFromItsStationsCameraIsTexturedFromAnotherStation) {
  const auto sphere = WholeSphere;
  Reconstruction r;
  // Two triangles 3 m ahead of station 0 (at the origin), seen from station 1 at (5, 3, 0) too.
  r.cloud.points = {{3, 0.05, 0}, {3, -0.05, 0}, {3, 0, 0.1}, {3, 0.55, 0}, {3, 0.45, 0}, {3, 0.5, 0.1}};
  ObjectMesh& mesh = r.object_meshes.emplace_back();
  mesh.vertices = {0, 1, 2, 3, 4, 5};
  mesh.triangles = {{0, 1, 2}, {3, 4, 5}};
  mesh.triangle_station = {0, 0};
  mesh.stations = {0};
  r.spheres = {sphere("s0", Eigen::Vector3d::Zero()), sphere("s1", Eigen::Vector3d(5, 3, 0))};
  r.sphere_station = {0, 1};
  // Station 0's scan has a point 1 m ahead along its ray to the first triangle's corners.
  for (int c = 0; c < 3; ++c) {
    const Eigen::Vector2d g = r.spheres[0].GridOf(r.cloud.points[c]);
    r.spheres[0].depth.at(static_cast<int>(g.x()), static_cast<int>(g.y())) = 1.0f;
  }
  ASSERT_TRUE(r.spheres[0].Occluded(r.cloud.points[0], 0.05));
  ASSERT_FALSE(r.spheres[0].Occluded(r.cloud.points[3], 0.05));
  std::vector<ModelObject> objects = ObjectModels(r);
  ASSERT_EQ(objects.size(), 2u);
  EXPECT_EQ(objects[0].name, "object0_station0");
  EXPECT_EQ(objects[0].url, SphereTextureFile(r, 0));
  EXPECT_EQ(objects[1].name, "object0_station1");
  EXPECT_EQ(objects[1].url, SphereTextureFile(r, 1));
  ASSERT_EQ(objects[0].triangles.size(), 1u);
  ASSERT_EQ(objects[1].triangles.size(), 1u);
  EXPECT_NEAR(objects[0].vertices[0].y(), 0.55, 1e-12);  // the second triangle stays with its station
  EXPECT_NEAR(objects[1].vertices[0].y(), 0.05, 1e-12);  // the first, hidden from it, moves
  ASSERT_EQ(objects[1].corner_st.size(), 3u);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR((objects[1].corner_st[c] - r.spheres[1].St(r.cloud.points[c])).norm(), 0.0, 1e-12);
  // Hidden from station 1 as well: it keeps its own station's texture.
  for (int c = 0; c < 3; ++c) {
    const Eigen::Vector2d g = r.spheres[1].GridOf(r.cloud.points[c]);
    r.spheres[1].depth.at(static_cast<int>(g.x()), static_cast<int>(g.y())) = 1.0f;
  }
  objects = ObjectModels(r);
  ASSERT_EQ(objects.size(), 1u);
  EXPECT_EQ(objects[0].name, "object0");
  EXPECT_EQ(objects[0].triangles.size(), 2u);
  // No photograph of station 0 took the first triangle, station 1's did: station 1's.
  r.spheres[1].depth = ImageF();
  for (int c = 0; c < 3; ++c) {
    const Eigen::Vector2d g = r.spheres[0].GridOf(r.cloud.points[c]);
    r.spheres[0].depth.at(static_cast<int>(g.x()), static_cast<int>(g.y())) = std::numeric_limits<float>::infinity();
    r.spheres[0].mask.at(static_cast<int>(g.x()), static_cast<int>(g.y())) = 0;
  }
  objects = ObjectModels(r);
  ASSERT_EQ(objects.size(), 2u);
  EXPECT_EQ(objects[1].url, SphereTextureFile(r, 1));
  EXPECT_NEAR(objects[1].vertices[0].y(), 0.05, 1e-12);
}

// A triangle its own station's camera sees edge-on (84 deg from its
// normal, where the texture slides along the surface by the mesh's
// distance from it times the tangent, and the mosaic's texels are a tenth
// as fine) takes its texture from a station that sees it face-on; one that
// both see about as well (35 and 45 deg, about as near) keeps its own
// station's, so the texture stays in one piece.
TEST(ModelExport, ATriangleItsStationSeesEdgeOnIsTexturedFromAStationThatSeesItFaceOn) {
  Reconstruction r;
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  auto add = [&](const Eigen::Vector3d& centre, const Eigen::Vector3d& normal) {
    // Counter-clockwise seen from outside (along `normal`), as the meshes make them.
    const Eigen::Vector3d along = up.cross(normal).normalized();
    const int32_t first = static_cast<int32_t>(r.cloud.points.size());
    r.cloud.points.push_back(centre - 0.05 * along);
    r.cloud.points.push_back(centre + 0.05 * along);
    r.cloud.points.push_back(centre + 0.1 * up);
    const Eigen::Vector3d& a = r.cloud.points[first];
    ASSERT_GT((r.cloud.points[first + 1] - a).cross(r.cloud.points[first + 2] - a).dot(normal), 0.0);
  };
  add({3, 0, 0}, Eigen::Vector3d(-0.1, -1, 0).normalized());    // station 0 at 84 deg, station 1 at 6 deg
  add({3, 0.5, 0}, Eigen::Vector3d(-1, -1, 0).normalized());     // 35 and 45 deg
  ObjectMesh& mesh = r.object_meshes.emplace_back();
  mesh.vertices = {0, 1, 2, 3, 4, 5};
  mesh.triangles = {{0, 1, 2}, {3, 4, 5}};
  mesh.triangle_station = {0, 0};
  mesh.stations = {0};
  r.spheres = {WholeSphere("s0", Eigen::Vector3d::Zero()), WholeSphere("s1", Eigen::Vector3d(3, -2, 0))};
  r.sphere_station = {0, 1};
  const std::vector<ModelObject> objects = ObjectModels(r);
  ASSERT_EQ(objects.size(), 2u);
  EXPECT_EQ(objects[0].name, "object0_station0");
  EXPECT_EQ(objects[1].name, "object0_station1");
  ASSERT_EQ(objects[0].triangles.size(), 1u);
  ASSERT_EQ(objects[1].triangles.size(), 1u);
  EXPECT_NEAR(objects[0].vertices[2].y(), 0.5, 1e-12);  // the one both see well stays with its station
  EXPECT_NEAR(objects[1].vertices[2].y(), 0.0, 1e-12);  // the edge-on one moves
  ASSERT_EQ(objects[1].corner_st.size(), 3u);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR((objects[1].corner_st[c] - r.spheres[1].St(r.cloud.points[c])).norm(), 0.0, 1e-12);
  // Station 1 where it sees the first triangle as station 0 does (as far,
  // the mirror image of station 0's line of sight in its normal): no
  // better, so both stay with station 0 (the second faces away from it).
  const Eigen::Vector3d n = Eigen::Vector3d(-0.1, -1, 0).normalized(), to0 = -Eigen::Vector3d::UnitX();
  r.spheres[1].world_from_sphere.translation() = Eigen::Vector3d(3, 0, 0) + 3.0 * (2 * to0.dot(n) * n - to0);
  const std::vector<ModelObject> kept = ObjectModels(r);
  ASSERT_EQ(kept.size(), 1u);
  EXPECT_EQ(kept[0].triangles.size(), 2u);
}

}  // namespace
}  // namespace envrecon

namespace envrecon {
namespace {

// Images go through the module that holds OpenImageIO (loaded on first
// use): values come back as written, and a file that is not an image is an
// InputError naming it.
TEST(Modules, ImagesRoundTripThroughTheImageModule) {
  test::TempDir tmp;
  Image8 img(3, 2, 3);
  for (size_t i = 0; i < img.data.size(); ++i) img.data[i] = static_cast<uint8_t>(40 * i + 7);
  WriteImage(tmp / "small.png", img);
  const Image8 back = ReadImage8(tmp / "small.png");
  EXPECT_EQ(back.width, 3);
  EXPECT_EQ(back.height, 2);
  EXPECT_EQ(back.channels, 3);
  EXPECT_EQ(back.data, img.data);
  const ImageF f = ReadImageF(tmp / "small.png");
  EXPECT_FLOAT_EQ(f.at(2, 1, 2), img.at(2, 1, 2) / 255.0f);
  test::WriteFile(tmp / "not_an_image.png", "plain text\n");
  try {
    ReadImage8(tmp / "not_an_image.png");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not_an_image.png"), std::string::npos) << e.what();
  }
}

// A module that is not where the build put it, nor beside the executable,
// is a loud error that names both places.
TEST(Modules, AMissingModuleIsAnErrorNamingWhereItWasLookedFor) {
  try {
    ModuleSymbol("/nonexistent/libenvrecon_nothing.so", "recon", "libenvrecon_nothing.so", "f");
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("/nonexistent/libenvrecon_nothing.so"), std::string::npos) << what;
    EXPECT_NE(what.find("recon/libenvrecon_nothing.so"), std::string::npos) << what;
  }
}

}  // namespace
}  // namespace envrecon
