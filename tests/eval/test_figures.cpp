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
