// The report's parts against analytic answers: a region read back is meshed
// to its exact area; the model scene renders a plane's texture where the
// plane is and its flat colour where it has none; the figures' section marks
// each value under its floor; report.html carries report.md's tables.
#include <gtest/gtest.h>

#include <cmath>

#include "eval/figures.h"
#include "eval/html.h"
#include "recon/geometry/regions.h"
#include "recon/io/image_io.h"
#include "sim/webcam.h"
#include "tests/support/test_support.h"

namespace envrecon {
namespace {
namespace fs = std::filesystem;
using eval::FiguresMarkdown;
using eval::MarkdownToHtmlPage;
using eval::ModelScene;
using eval::ReportFigures;

double MeshArea(const PlaneRegion& r) {
  double a = 0;
  for (const auto& t : r.mesh_triangles)
    a += 0.5 * (r.mesh_vertices[t[1]] - r.mesh_vertices[t[0]]).cross(r.mesh_vertices[t[2]] - r.mesh_vertices[t[0]]).norm();
  return a;
}

TEST(Figures, ARegionReadBackIsMeshedToItsAreaOnItsPlane) {
  // A 2 m x 1.5 m piece of the wall y = 1 with a 0.5 m x 0.4 m hole.
  PlaneRegion r;
  r.outer = {{0, 1, 0}, {2, 1, 0}, {2, 1, 1.5}, {0, 1, 1.5}};
  r.holes = {{{0.5, 1, 0.5}, {0.5, 1, 0.9}, {1.0, 1, 0.9}, {1.0, 1, 0.5}}};
  MeshRegion(r, Eigen::Vector3d(0, -1, 0));
  ASSERT_FALSE(r.mesh_triangles.empty());
  EXPECT_NEAR(MeshArea(r), 2 * 1.5 - 0.5 * 0.4, 1e-9);
  for (const auto& v : r.mesh_vertices) EXPECT_NEAR(v.y(), 1.0, 1e-12);
}

TEST(Figures, TheModelSceneShowsEachPlanesTextureAndItsFlatColourWithoutOne) {
  test::TempDir tmp;
  // Plane 0: the wall y = 2 (x in [-1, 1], z in [-1, 1]) with a uniform texture; plane 1: the floor-like z = -0.5
  // strip below it, untextured.
  ReconFolder f;
  f.dir = tmp.path();
  PlaneRecord wall;
  wall.plane.normal = {0, -1, 0}, wall.plane.d = -2;
  PlaneRegion w;
  w.outer = {{-1, 2, -1}, {1, 2, -1}, {1, 2, 1}, {-1, 2, 1}};
  wall.regions.push_back(w);
  TextureRecord t;
  t.file = "textures/plane_0.png", t.origin = {-1, 2, 1}, t.u = {1, 0, 0}, t.v = {0, 0, -1}, t.pixels_per_m = 10, t.width = 20, t.height = 20;
  wall.texture = t;
  Image8 tex(20, 20, 4);
  for (int y = 0; y < 20; ++y)
    for (int x = 0; x < 20; ++x) tex.at(x, y, 0) = 64, tex.at(x, y, 1) = 128, tex.at(x, y, 2) = 192, tex.at(x, y, 3) = 255;
  fs::create_directories(tmp / "textures");
  WriteImage(tmp / "textures" / "plane_0.png", tex);
  PlaneRecord floor;
  floor.plane.normal = {0, 0, 1}, floor.plane.d = -1.5;
  PlaneRegion fl;
  fl.outer = {{-3, 0.5, -1.5}, {3, 0.5, -1.5}, {3, 1.9, -1.5}, {-3, 1.9, -1.5}};
  floor.regions.push_back(fl);
  f.planes = {wall, floor};
  const sim::Scene s = ModelScene(f, Eigen::Vector3d(0.25, 0.5, 0.75));
  ASSERT_EQ(s.objects.size(), 2u);
  PinholeCamera cam;
  cam.width = 64, cam.height = 64, cam.fx = cam.fy = 32, cam.cx = cam.cy = 31.5;
  const sim::Webcam webcam(s, cam, 1);
  // From the origin looking along +y (optical z), image down is world -z.
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  const ImageF img = webcam.Render(pose);
  // The wall fills the centre: the texture's colour.
  EXPECT_NEAR(img.at(32, 20, 0), 64 / 255.0, 1.5 / 255);
  EXPECT_NEAR(img.at(32, 20, 1), 128 / 255.0, 1.5 / 255);
  EXPECT_NEAR(img.at(32, 20, 2), 192 / 255.0, 1.5 / 255);
  // The floor strip below (z = -1.5 between y = 0.5 and 1.9): the flat colour; row 63 sees it at y ~ 1.5.
  EXPECT_NEAR(img.at(32, 62, 0), 0.25, 1e-3);
  EXPECT_NEAR(img.at(32, 62, 2), 0.75, 1e-3);
  // Beside the wall (x beyond 1 at y = 2 is |x/y| > 0.5: columns < 16 or > 47) nothing: black.
  EXPECT_NEAR(img.at(4, 20, 0) + img.at(4, 20, 1) + img.at(4, 20, 2), 0.0, 1e-6);
}

// Half of the ball of radius r about c (the half towards -x, or the other),
// its triangles counter-clockwise seen from outside.
sim::MeshShape HalfBall(const Eigen::Vector3d& c, double r, bool front) {
  constexpr double kPi = 3.14159265358979323846;
  sim::MeshShape m;
  const int nt = 16, np = 32;
  for (int i = 0; i <= nt; ++i)
    for (int j = 0; j < np; ++j) {
      const double t = (front ? 0.0 : kPi / 2) + kPi / 2 * i / nt, ph = 2 * kPi * j / np;
      m.vertices.push_back(c + r * Eigen::Vector3d(-std::cos(t), std::sin(t) * std::cos(ph), std::sin(t) * std::sin(ph)));
    }
  for (int i = 0; i < nt; ++i)
    for (int j = 0; j < np; ++j) {
      const int a = i * np + j, b = i * np + (j + 1) % np, d = (i + 1) * np + j, e = (i + 1) * np + (j + 1) % np;
      for (Eigen::Vector3i t : {Eigen::Vector3i(a, b, e), Eigen::Vector3i(a, e, d)}) {
        const Eigen::Vector3d &p = m.vertices[t[0]], &q = m.vertices[t[1]], &w = m.vertices[t[2]];
        if ((q - p).cross(w - p).norm() < 1e-12) continue;  // at the pole
        if ((q - p).cross(w - p).dot((p + q + w) / 3.0 - c) < 0) std::swap(t[1], t[2]);
        m.triangles.push_back(t);
      }
    }
  return m;
}

// An object's texture is scored where the model shows one of its objects
// at the true surface: a red ball 2 m ahead of the camera before a wall, and
// models of it (front-only meshes, as ModelScene makes them): its front half
// in red scores the texture near perfect; in blue, badly; its front half
// 10 cm too far, or only its back half (seen from behind), has no texture
// scored however it looks, and only the all-pixels score sees the loss.
TEST(Figures, AnObjectsTextureIsScoredWhereTheModelShowsItAtTheTrueSurface) {
  const Eigen::Vector3d c(2, 0, 0);
  sim::Scene truth;
  truth.materials.push_back({"wall", 0.5, {0.6, 0.6, 0.6}, std::nullopt, false});
  truth.materials.push_back({"red", 0.5, {0.8, 0.1, 0.1}, std::nullopt, false});
  truth.objects.push_back({"wall", 0, sim::PolygonShape{{{3, -2, -2}, {3, 2, -2}, {3, 2, 2}, {3, -2, 2}}}, 0});
  truth.objects.push_back({"ball", 1, sim::SphereShape{c, 0.3}, 0});
  sim::Scene planes_only;
  planes_only.materials = {truth.materials[0]};
  planes_only.objects = {truth.objects[0]};
  auto model = [&](const sim::MeshShape& mesh, const Eigen::Vector3d& colour) {
    sim::Scene m = planes_only;
    m.materials.push_back({"object", 0.5, colour, std::nullopt, true});
    m.objects.push_back({"object0", 1, mesh, 0});
    return m;
  };
  PinholeCamera cam;
  cam.width = cam.height = 128, cam.fx = cam.fy = 200, cam.cx = cam.cy = 63.5;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;  // optical z along +x
  const Eigen::Vector3d red(0.8, 0.1, 0.1), blue(0.1, 0.1, 0.8);
  sim::MeshShape far = HalfBall(c, 0.3, true);
  for (Eigen::Vector3d& v : far.vertices) v.x() += 0.1;

  const eval::ObjectView right = eval::ScoreObjectViewOf(model(HalfBall(c, 0.3, true), red), planes_only, truth, 1, cam, pose);
  EXPECT_EQ(right.object, "ball");
  EXPECT_GT(right.pixels, 2000);  // pi (200 * 0.3 / 2)^2 = 2800
  EXPECT_TRUE(right.Scored());
  EXPECT_GT(right.coverage, 0.95);
  EXPECT_GT(right.psnr_db, 40.0);
  EXPECT_GT(right.ssim, 0.98);
  EXPECT_GT(right.psnr_all_db, right.planes_only_psnr_db + 10);

  const eval::ObjectView wrong = eval::ScoreObjectViewOf(model(HalfBall(c, 0.3, true), blue), planes_only, truth, 1, cam, pose);
  EXPECT_TRUE(wrong.Scored());
  EXPECT_GT(wrong.coverage, 0.95);
  EXPECT_LT(wrong.psnr_db, 12.0);

  for (const auto& [what, mesh] : {std::pair{"10 cm too far", far}, {"only its back half", HalfBall(c, 0.3, false)}}) {
    const eval::ObjectView v = eval::ScoreObjectViewOf(model(mesh, red), planes_only, truth, 1, cam, pose);
    EXPECT_FALSE(v.Scored()) << what;
    EXPECT_LT(v.coverage, 0.01) << what;
    EXPECT_EQ(v.psnr_db, 0.0) << what;
  }
  // Seen from behind, the back half shows nothing: the all-pixels score is the planes-only model's.
  const eval::ObjectView back = eval::ScoreObjectViewOf(model(HalfBall(c, 0.3, false), red), planes_only, truth, 1, cam, pose);
  EXPECT_NEAR(back.psnr_all_db, back.planes_only_psnr_db, 1e-6);
}

TEST(Figures, TheSectionMarksEachViewUnderItsFloorAndTheHtmlKeepsTheTables) {
  ReportFigures f;
  f.pictures = {{"report/a.png", "Picture A."}};
  f.fig17_plane = 3;
  f.fig17 = {{"frontal", 0, 1.0, 31.5, 0.95}, {"75 deg", 75, 0.9, 21.25, 0.80}};
  const std::string md = FiguresMarkdown(f, 28.0, 0.85);
  EXPECT_NE(md.find("![Picture A.](report/a.png)"), std::string::npos) << md;
  EXPECT_NE(md.find("| frontal | 0 deg | 100% | 31.50 dB | 0.950 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| 75 deg | 75 deg | 90% | **21.25 dB (under the floor)** | **0.800 (under the floor)** |"), std::string::npos) << md;
  const std::string html = MarkdownToHtmlPage(md, "t <&>");
  EXPECT_NE(html.find("<title>t &lt;&amp;&gt;</title>"), std::string::npos);
  EXPECT_NE(html.find("<img src=\"report/a.png\" alt=\"Picture A.\""), std::string::npos) << html;
  EXPECT_NE(html.find("<th>view</th>"), std::string::npos) << html;
  EXPECT_NE(html.find("<td><strong>21.25 dB (under the floor)</strong></td>"), std::string::npos) << html;
}

}  // namespace
}  // namespace envrecon
