// The reconstruction's output folder (recon/io/recon_files.h): what the
// library writes reads back to what it computed, and every malformed file
// is refused naming the file and the field.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "recon/base/json_io.h"
#include "recon/io/recon_files.h"
#include "recon/pipeline.h"
#include "sim/simulate.h"
#include "tests/support/test_support.h"

namespace envrecon {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// A corner of a room (floor and two walls), swept from one station.
Reconstruction CornerReconstruction(Dataset* dataset = nullptr) {
  const std::string yaml = test::SceneHeader() +
                           "  - {type: polygon, name: floor, material: m, vertices: [[-1, -3, 0], [4, -3, 0], [4, 3, 0], [-1, 3, 0]]}\n"
                           "  - {type: polygon, name: front, material: m, vertices: [[4, -3, 0], [4, -3, 2.5], [4, 3, 2.5], [4, 3, 0]]}\n"
                           "  - {type: polygon, name: left, material: m, vertices: [[-1, 3, 0], [4, 3, 0], [4, 3, 2.5], [-1, 3, 2.5]]}\n" +
                           test::OneStation(0, 0, 0);
  sim::SimOptions o;
  o.tilt.steps = 200;
  o.tilt.step_rad = 0.4 * kDeg;
  o.camera.enabled = false;
  o.laser.range_calibration_distances = 0;
  Dataset ds = sim::Simulate(test::SceneFromYaml(yaml), o, 3).dataset;
  Reconstruction r = ReconstructDataset(ds, std::filesystem::path("."), ReconOptions{});
  if (dataset) *dataset = std::move(ds);
  return r;
}

TEST(ReconFiles, AReconstructionReadsBackAsItWasComputed) {
  Reconstruction r = CornerReconstruction();
  ASSERT_TRUE(r.success) << r.message;
  ASSERT_EQ(r.segmentation.planes.size(), 3u);
  // Registration and view poses, as a dataset with odometry and photographs has them.
  StationPose st{"s0", PoseSource::kOdometry, Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity(), {}};
  st.registered.translation() = Eigen::Vector3d(0.1, -0.2, 0.0);
  st.registered.linear() = Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  st.registration.success = true, st.registration.message = "converged", st.registration.iterations = 7;
  st.registration.covariance(2, 3) = 1e-6;
  r.stations.push_back(st);
  ViewRefineResult v;
  v.pairs_tried = 3, v.pairs_used = 2, v.views_refined = 2, v.residual_rms_rad = 0.01 * kDeg;
  v.refused = {"b - c: too little texture"};
  Eigen::Isometry3d turned = Eigen::Isometry3d::Identity();
  turned.linear() = Eigen::AngleAxisd(0.2 * kDeg, Eigen::Vector3d::UnitY()).toRotationMatrix();
  r.views = {{"images/a.png", Eigen::Isometry3d::Identity(), turned, 0.2 * kDeg}, {"images/b.png", turned, turned, 0.0}};
  r.view_refine = v;

  test::TempDir tmp;
  const double write_s = WriteReconstruction(r, tmp.path());
  EXPECT_GT(write_s, 0.0);
  for (const char* f : {"labels.ply", "planes.json", "stats.json", "model.wrl", "model.obj", "model.mtl", "model.glb",
                        "views.json", "registration.json"})
    EXPECT_TRUE(std::filesystem::exists(tmp / f)) << f;
  const ReconFolder f = ReadReconstruction(tmp.path());
  // Points at float precision, labels and planes exactly.
  ASSERT_EQ(f.points.size(), r.cloud.size());
  EXPECT_EQ(f.labels, r.segmentation.label);
  for (size_t i = 0; i < f.points.size(); i += 97)
    EXPECT_LT((f.points[i] - r.cloud.points[i]).norm(), 1e-6 * (1 + r.cloud.points[i].norm()));
  ASSERT_EQ(f.planes.size(), r.segmentation.planes.size());
  for (size_t p = 0; p < f.planes.size(); ++p) {
    const Plane& a = f.planes[p].plane;
    const Plane& b = r.segmentation.planes[p];
    EXPECT_EQ(a.normal, b.normal);
    EXPECT_EQ(a.d, b.d);
    EXPECT_EQ(a.count, b.count);
    EXPECT_EQ(f.planes[p].regions.size(), r.regions[p].regions.size());
    EXPECT_DOUBLE_EQ(f.planes[p].area_m2, r.regions[p].area_m2);
    EXPECT_FALSE(f.planes[p].texture);
  }
  // Table I and the times.
  const SegmentStats& s = r.segmentation.stats;
  EXPECT_EQ(f.stats.table_i.points, s.points);
  EXPECT_EQ(f.stats.table_i.initial_planes, s.initial_planes);
  EXPECT_EQ(f.stats.table_i.final_planes, s.final_planes);
  EXPECT_EQ(f.stats.table_i.final_discarded, s.final_discarded);
  EXPECT_EQ(f.stats.table_i.curved_regions, s.curved_regions);
  EXPECT_EQ(f.stats.table_i.edge_on_planes, s.edge_on_planes);
  EXPECT_EQ(f.stats.table_i.unoccupied_final_planes, s.unoccupied_final_planes);
  EXPECT_DOUBLE_EQ(f.stats.times_s.at("write"), write_s);
  EXPECT_DOUBLE_EQ(f.stats.times_s.at("normals"), r.times.normals_s);
  // Views and stations.
  ASSERT_TRUE(f.views);
  EXPECT_EQ(f.views->pairs_used, 2);
  EXPECT_EQ(f.views->refused, v.refused);
  ASSERT_EQ(f.views->views.size(), 2u);
  EXPECT_EQ(f.views->views[0].file, "images/a.png");
  EXPECT_TRUE(f.views->views[0].used.isApprox(turned, 1e-12));
  EXPECT_NEAR(f.views->views[0].correction_rad, 0.2 * kDeg, 1e-15);
  ASSERT_EQ(f.stations.size(), 1u);
  EXPECT_EQ(f.stations[0].pose_source, PoseSource::kOdometry);
  EXPECT_TRUE(f.stations[0].registered.isApprox(st.registered, 1e-12));
  EXPECT_EQ(f.stations[0].registration.iterations, 7);
  EXPECT_DOUBLE_EQ(f.stations[0].registration.covariance(2, 3), 1e-6);
}

TEST(ReconFiles, MalformedFilesAreRefusedNamingTheFileAndTheField) {
  const std::string good_plane =
      R"({"id": 0, "normal": [0, 0, 1], "d": 0.5, "point_count": 10, "area_m2": 1, "rms_m": 0.001,
          "centroid": [0, 0, 0.5], "edge_limit_m": 0.1, "regions": [{"area_m2": 1, "outer": [[0,0,0.5],[1,0,0.5],[1,1,0.5]], "holes": []}]})";
  auto planes = [](const std::string& list) {
    return R"({"format": "envrecon-recon-planes", "version": 1, "planes": [)" + list + "]}";
  };
  EXPECT_EQ(ParsePlanesJson(planes(good_plane), "p.json").size(), 1u);
  test::ExpectInputError([&] { ParsePlanesJson(R"({"format": "x", "version": 1, "planes": []})", "p.json"); }, "p.json: format");
  test::ExpectInputError([&] { ParsePlanesJson(R"({"format": "envrecon-recon-planes", "version": 2, "planes": []})", "p.json"); },
                         "version");
  std::string bent = good_plane;
  bent.replace(bent.find("[0, 0, 1]"), 9, "[0, 0, 2]");
  test::ExpectInputError([&] { ParsePlanesJson(planes(bent), "p.json"); }, "planes[0].normal");
  std::string no_d = good_plane;
  no_d.replace(no_d.find("\"d\": 0.5, "), 10, "");
  test::ExpectInputError([&] { ParsePlanesJson(planes(no_d), "p.json"); }, "planes[0].d");
  std::string shifted = good_plane;
  shifted.replace(shifted.find("\"id\": 0"), 7, "\"id\": 3");
  test::ExpectInputError([&] { ParsePlanesJson(planes(shifted), "p.json"); }, "planes[0].id");
  std::string textured = good_plane;
  textured.insert(textured.size() - 1, R"(, "texture": {"file": "../../etc/passwd", "origin": [0,0,0], "u": [1,0,0], "v": [0,1,0],
      "pixels_per_m": 100, "width": 4, "height": 4, "texels_seen": 3, "photometric_offset_m": 0})");
  test::ExpectInputError([&] { ParsePlanesJson(planes(textured), "p.json"); }, "planes[0].texture.file");
  test::ExpectInputError([&] { ParsePlanesJson("{\"format\": ", "p.json"); }, "p.json");
  test::ExpectInputError([&] { ParsePlanesJson("[]", "p.json"); }, "p.json");

  test::ExpectInputError([&] { ParseStatsJson(R"({"table_i": {"scene_points": 5}, "times_s": {}})", "s.json"); },
                         "s.json: table_i.initial_planes");
  test::ExpectInputError(
      [&] {
        ParseStatsJson(R"({"table_i": {"scene_points": 5, "initial_planes": 1, "initial_discarded": 9, "vicinity_planes": 1,
                        "occupation_planes": 1, "residual_planes": 0, "final_planes": 1, "final_discarded": 0}, "times_s": {}})",
                       "s.json");
      },
      "table_i.initial_discarded");
  // The dropped planes' counts: read where written, 0 in a file from before them, refused negative.
  const std::string table = R"({"table_i": {"scene_points": 5, "initial_planes": 1, "initial_discarded": 2, "vicinity_planes": 1,
                        "occupation_planes": 1, "residual_planes": 0, "final_planes": 1, "final_discarded": 2)";
  const StatsRecord old_file = ParseStatsJson(table + R"(}, "times_s": {}})", "s.json");
  EXPECT_EQ(old_file.table_i.curved_regions + old_file.table_i.edge_on_planes + old_file.table_i.unoccupied_final_planes, 0);
  const StatsRecord counted = ParseStatsJson(
      table + R"(, "curved_regions": 4, "edge_on_planes": 1, "unoccupied_final_planes": 3}, "times_s": {}})", "s.json");
  EXPECT_EQ(counted.table_i.curved_regions, 4);
  EXPECT_EQ(counted.table_i.edge_on_planes, 1);
  EXPECT_EQ(counted.table_i.unoccupied_final_planes, 3);
  test::ExpectInputError([&] { ParseStatsJson(table + R"(, "unoccupied_final_planes": -1}, "times_s": {}})", "s.json"); },
                         "table_i.unoccupied_final_planes");
  const std::string pose = R"({"translation_m": [0, 0, 0], "rotation_xyzw": [0, 0, 0, 1]})";
  test::ExpectInputError(
      [&] {
        ParseViewsJson(R"({"format": "envrecon-recon-views", "version": 1, "pairs_tried": 1, "pairs_used": 2, "views_refined": 0,
                        "residual_rms_deg": 0, "refused": [], "views": []})",
                       "v.json");
      },
      "v.json: pairs_used");
  const std::string station = R"({"name": "s0", "pose_source": "odometry", "start": )" + pose + R"(, "registered": )" + pose +
                              R"(, "success": true, "message": "", "iterations": 1, "stages": 1, "correspondences": 10,
      "overlap": 1, "rms_m": 0, "constraint_ratio": 1, "covariance_rotation_translation": [0], "seconds": 0})";
  test::ExpectInputError(
      [&] { ParseRegistrationJson(R"({"format": "envrecon-registration", "version": 1, "stations": [)" + station + "]}", "r.json"); },
      "stations[0].covariance_rotation_translation");
}

// object_meshes.json: the objects' parts read back as written; malformed
// ones refused naming the field.
TEST(ReconFiles, ObjectMeshesReadBackAndMalformedOnesAreRefused) {
  ModelObject o;
  o.name = "object0", o.url = "textures/sphere_0_s0.png";
  o.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0.5}};
  o.triangles = {{0, 1, 2}};
  o.corner_st = {{0.1, 0.2}, {0.3, 0.2}, {1.05, 0.4}};
  const std::string text = ObjectMeshesJson({o}).dump();
  const std::vector<ModelObject> back = ParseObjectMeshesJson(text, "m.json");
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back[0].name, "object0");
  EXPECT_EQ(back[0].url, o.url);
  ASSERT_EQ(back[0].vertices.size(), 3u);
  EXPECT_LT((back[0].vertices[2] - o.vertices[2]).norm(), 1e-9);
  EXPECT_EQ(back[0].triangles[0], o.triangles[0]);
  ASSERT_EQ(back[0].corner_st.size(), 3u);
  EXPECT_NEAR(back[0].corner_st[2].x(), 1.05, 1e-9);
  auto doc = [](const std::string& part) {
    return R"({"format": "envrecon-recon-object-meshes", "version": 1, "parts": [)" + part + "]}";
  };
  const std::string v = R"("vertices": [0,0,0, 1,0,0, 0,1,0])";
  test::ExpectInputError([&] { ParseObjectMeshesJson(doc(R"({"name": "a", "texture": "", )" + v + R"(, "triangles": [0,1,3], "corner_st": []})"), "m.json"); },
                         "parts[0].triangles[2]");
  test::ExpectInputError([&] { ParseObjectMeshesJson(doc(R"({"name": "a", "texture": "", )" + v + R"(, "triangles": [0,1], "corner_st": []})"), "m.json"); },
                         "parts[0].triangles");
  test::ExpectInputError([&] { ParseObjectMeshesJson(doc(R"({"name": "a", "texture": "t.png", )" + v + R"(, "triangles": [0,1,2], "corner_st": [0,0]})"), "m.json"); },
                         "parts[0].corner_st");
  test::ExpectInputError([&] { ParseObjectMeshesJson(doc(R"({"name": "a", "texture": "../x.png", )" + v + R"(, "triangles": [0,1,2], "corner_st": []})"), "m.json"); },
                         "parts[0].texture");
  test::ExpectInputError([&] { ParseObjectMeshesJson(doc(R"({"name": "a b", "texture": "", )" + v + R"(, "triangles": [0,1,2], "corner_st": []})"), "m.json"); },
                         "parts[0].name");
  test::ExpectInputError([&] { ParseObjectMeshesJson(doc(R"({"name": "a", "texture": "", "vertices": [0,0], "triangles": [], "corner_st": []})"), "m.json"); },
                         "parts[0].vertices");
}

TEST(ReconFiles, AFolderWithALabelNoPlaneHasIsRefused) {
  const Reconstruction r = CornerReconstruction();
  ASSERT_TRUE(r.success) << r.message;
  test::TempDir tmp;
  WriteReconstruction(r, tmp.path());
  // planes.json with its last plane taken out: labels.ply names a plane it lacks.
  nlohmann::json doc = ReadJsonFile(tmp / "planes.json");
  doc["planes"].erase(doc["planes"].size() - 1);
  WriteFileAtomic(tmp / "planes.json", doc.dump());
  test::ExpectInputError([&] { ReadReconstruction(tmp.path()); }, "labels.ply: plane label 2 is not in planes.json");
  std::filesystem::remove(tmp / "stats.json");
  std::filesystem::remove(tmp / "planes.json");
  test::ExpectInputError([&] { ReadReconstruction(tmp.path()); }, "planes.json");
}

TEST(ReconFiles, TheFilesAreTheSameWrittenOnOneThreadOrOnSeveral) {
  Reconstruction r = CornerReconstruction();
  ASSERT_TRUE(r.success) << r.message;
  // Two planes textured (the glTF embeds their PNGs, written before it).
  TextureResult t;
  for (int p : {0, 2}) {
    PlaneTexture tex;
    tex.plane = p, tex.pixels_per_m = 10;
    tex.rgb = ImageF(16, 8, 3, 0.25f * static_cast<float>(p + 1));
    tex.mask = Image8(16, 8, 1, 255);
    tex.texels_in_regions = tex.texels_seen = 128;
    t.planes.push_back(tex);
  }
  r.textures = t;
  test::TempDir tmp;
  std::filesystem::create_directories(tmp / "one"), std::filesystem::create_directories(tmp / "four");
  WriteReconstruction(r, tmp / "one", 1);
  WriteReconstruction(r, tmp / "four", 4);
  for (const char* f : {"labels.ply", "planes.json", "objects.json", "object_meshes.json", "model.wrl", "model.obj", "model.mtl",
                        "model.glb", "textures/plane_0.png", "textures/plane_2.png"}) {
    ASSERT_TRUE(std::filesystem::exists(tmp / "four" / f)) << f;
    EXPECT_EQ(test::ReadFile(tmp / "one" / f), test::ReadFile(tmp / "four" / f)) << f;
  }
  // The glTF holds both textures' bytes.
  const std::string glb = test::ReadFile(tmp / "four" / "model.glb");
  for (const char* png : {"textures/plane_0.png", "textures/plane_2.png"})
    EXPECT_NE(glb.find(test::ReadFile(tmp / "four" / png)), std::string::npos) << png;
  // A file that cannot be written fails the whole write, on any number of
  // threads, naming it (a folder stands where labels.ply would go).
  for (int threads : {1, 4}) {
    const std::filesystem::path dir = tmp / ("blocked" + std::to_string(threads));
    std::filesystem::create_directories(dir / "labels.ply.tmp");
    test::ExpectInputError([&] { WriteReconstruction(r, dir, threads); }, "labels.ply");
  }
}

TEST(ReconFiles, AnOutputFolderIsOursOrRefused) {
  test::TempDir tmp;
  // Someone else's files: refused, and left as they were.
  test::WriteFile(tmp / "theirs" / "notes.txt", "mine");
  test::ExpectInputError([&] { CheckOutputDir(tmp / "theirs"); }, "was not written by envrecon");
  test::ExpectInputError([&] { PrepareOutputDir(tmp / "theirs"); }, "was not written by envrecon");
  EXPECT_EQ(test::ReadFile(tmp / "theirs" / "notes.txt"), "mine");
  test::WriteFile(tmp / "file", "x");
  test::ExpectInputError([&] { PrepareOutputDir(tmp / "file"); }, "is not a directory");
  // Ours (a run.json): our parts go, anything else stays.
  for (const char* f : {"run.json", "planes.json", "recon/stats.json", "notes.txt"}) test::WriteFile(tmp / "ours" / f, "{}");
  CheckOutputDir(tmp / "ours");
  EXPECT_TRUE(std::filesystem::exists(tmp / "ours" / "planes.json"));
  PrepareOutputDir(tmp / "ours");
  EXPECT_FALSE(std::filesystem::exists(tmp / "ours" / "planes.json"));
  EXPECT_FALSE(std::filesystem::exists(tmp / "ours" / "recon"));
  EXPECT_FALSE(std::filesystem::exists(tmp / "ours" / "run.json"));
  EXPECT_TRUE(std::filesystem::exists(tmp / "ours" / "notes.txt"));
  PrepareOutputDir(tmp / "new" / "deeper");
  EXPECT_TRUE(std::filesystem::is_directory(tmp / "new" / "deeper"));
}

TEST(ReconFiles, AFailedReconstructionIsNotWritten) {
  Reconstruction r;  // not run
  test::TempDir tmp;
  test::ExpectInputError([&] { WriteReconstruction(r, tmp.path()); }, "did not run to its end");
  EXPECT_FALSE(std::filesystem::exists(tmp / "labels.ply"));
}

}  // namespace
}  // namespace envrecon
