// The virtual webcam (sim/webcam.h) and the camera model it renders through
// (recon/data/camera.h): rendered pixels against the albedo along each pixel's
// ray, computed independently of OpenGL.
#include <gtest/gtest.h>

#include "recon/io/image_io.h"

#include "tests/support/test_support.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>

#include "recon/data/camera.h"
#include "recon/base/error.h"
#include "recon/data/rig.h"
#include "recon/texture/texture.h"
#include "recon/texture/view_refine.h"
#include "sim/scene_io.h"
#include "sim/texture.h"
#include "sim/webcam.h"

namespace envrecon {
namespace {

constexpr double kPi = std::numbers::pi;

PinholeCamera TestCamera() { return {400, 410, 162.3, 118.7, -0.12, 0.03, 320, 240}; }

// A textured wall x = 2 facing a camera at the origin looking along +x.
sim::Scene WallScene(const std::string& pattern) {
  return sim::ParseScene(
      "envrecon_scene: 1\nname: w\nmaterials:\n"
      "  - {name: m, reflectivity: 0.5, color: [0.9, 0.8, 1.0], texture: {pattern: " + pattern +
          ", seed: 4, pixels: [512, 512], origin: [2, 3, 3], u: [0, -1, 0], v: [0, 0, -1], size_m: [2, 2]}}\n"
      "objects:\n  - {type: polygon, name: wall, material: m, vertices: [[2, 4, -4], [2, -4, -4], [2, -4, 4], [2, 4, 4]]}\n"
      "stations:\n  - {name: s, position: [0, 0, 0]}\n",
      "wall.yaml", ".");
}

Eigen::Isometry3d LookAlongX() {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = PanTiltInfo::DefaultHeadFromCamera().linear();
  return t;
}

// Per pixel |rendered - expected| where expected is the albedo (over the
// pixel's footprint) where `model`'s ray of that pixel meets the wall.
std::vector<double> Errors(const sim::Scene& scene, const ImageF& img, const PinholeCamera& model, double gain) {
  const sim::SceneTextures tex(scene);
  const Eigen::Isometry3d pose = LookAlongX();
  std::vector<double> err;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const Eigen::Vector3d d = pose.linear() * model.Ray({x, y});
      const Eigen::Vector3d p = d * (2.0 / d.x());
      const Eigen::Vector3d a = gain * tex.Albedo(0, p, p.norm() / model.fx);
      for (int k = 0; k < 3; ++k) err.push_back(std::abs(img.at(x, y, k) - a[k]));
    }
  return err;
}

double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(q * (v.size() - 1))];
}

TEST(Camera, DistortionAndProjectionRoundTrip) {
  const PinholeCamera c = TestCamera();
  for (double x = -0.45; x <= 0.45; x += 0.05)
    for (double y = -0.35; y <= 0.35; y += 0.05) {
      const Eigen::Vector2d u(x, y);
      EXPECT_LT((c.Undistort(c.Distort(u)) - u).norm(), 1e-12);
      Eigen::Vector2d px;
      ASSERT_TRUE(c.Project(Eigen::Vector3d(x, y, 1) * 3.7, px));
      EXPECT_LT((c.Ray(px) - Eigen::Vector3d(x, y, 1)).norm(), 1e-12);
    }
  Eigen::Vector2d px;
  EXPECT_FALSE(c.Project({0.1, 0.1, -1}, px));
}

TEST(Camera, ChecksRejectNonsense) {
  PinholeCamera c = TestCamera();
  EXPECT_NO_THROW(c.Check());
  c.fx = 0;
  EXPECT_THROW(c.Check(), OptionError);
  c = TestCamera();
  c.k1 = -3;  // folds the image corners over
  EXPECT_THROW(c.Check(), OptionError);
  c = TestCamera();
  c.width = 0;
  EXPECT_THROW(c.Check(), OptionError);
}

TEST(Camera, PanTiltTurnsTheOpticalAxis) {
  PanTiltInfo ptu;
  ptu.camera = TestCamera();
  ptu.scanner_from_ptu.translation() = Eigen::Vector3d(0.1, 0, 0.2);
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  EXPECT_LT((ScannerFromCamera(ptu, 0, 0).linear() * z - Eigen::Vector3d::UnitX()).norm(), 1e-12);
  EXPECT_LT((ScannerFromCamera(ptu, kPi / 2, 0).linear() * z - Eigen::Vector3d::UnitY()).norm(), 1e-12);  // pan left
  EXPECT_LT((ScannerFromCamera(ptu, 0, kPi / 2).linear() * z - Eigen::Vector3d::UnitZ()).norm(), 1e-12);  // tilt up
  // Image x stays horizontal under pan and tilt (no roll).
  EXPECT_NEAR((ScannerFromCamera(ptu, 0.7, 0.4).linear() * Eigen::Vector3d::UnitX()).z(), 0.0, 1e-12);
  EXPECT_LT((ScannerFromCamera(ptu, 0.3, -0.2).translation() - Eigen::Vector3d(0.1, 0, 0.2)).norm(), 1e-12);
}

TEST(Webcam, RenderedPixelsAreTheAlbedoAlongTheirDistortedRays) {
  const sim::Scene scene = WallScene("posters");
  const PinholeCamera cam = TestCamera();
  const sim::Webcam webcam(scene, cam, 2);
  const ImageF img = webcam.Render(LookAlongX(), 0.8);
  ASSERT_EQ(img.width, cam.width);
  ASSERT_EQ(img.height, cam.height);
  const std::vector<double> err = Errors(scene, img, cam, 0.8);
  const double mean = std::accumulate(err.begin(), err.end(), 0.0) / err.size();
  std::printf("|rendered - albedo|: mean %.4f, median %.4f, 99%% %.4f\n", mean, Quantile(err, 0.5), Quantile(err, 0.99));
  EXPECT_LT(Quantile(err, 0.5), 0.001);  // flat parts: exact up to float and mipmap filtering
  EXPECT_LT(mean, 0.003);                 // sheet edges: partial pixels
  // The same frame scored as if the lens had no distortion is far off: the
  // renderer bends the rays as the model says.
  PinholeCamera straight = cam;
  straight.k1 = straight.k2 = 0;
  const std::vector<double> wrong = Errors(scene, img, straight, 0.8);
  EXPECT_GT(std::accumulate(wrong.begin(), wrong.end(), 0.0) / wrong.size(), 3 * mean);
}

// A mesh with its own texture coordinates shows its texture image by them,
// not by the material's world map: a quad whose corners take the image
// mirrored left to right shows its left half's colour on the right.
TEST(Webcam, AMeshIsTexturedByItsCornersTextureCoordinates) {
  test::TempDir tmp;
  Image8 img(8, 8, 3);
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x) {
      img.at(x, y, 0) = x < 4 ? 200 : 20;  // left half red, right half blue
      img.at(x, y, 2) = x < 4 ? 20 : 200;
    }
  WriteImage(tmp / "uv.png", img);
  sim::Scene scene;
  sim::Material m;
  m.name = "uv", m.color = Eigen::Vector3d::Ones();
  sim::TextureMap t;
  t.image = (tmp / "uv.png").string();
  m.texture = t;
  scene.materials.push_back(m);
  sim::MeshShape q;  // the wall x = 2, y in [-1, 1], z in [-1, 1]; seen from the origin, +y is image left
  q.vertices = {{2, 1, 1}, {2, -1, 1}, {2, -1, -1}, {2, 1, -1}};
  q.triangles = {{0, 1, 2}, {0, 2, 3}};
  // Mirrored: the image's left (s = 0) on the wall's right (y = -1).
  const Eigen::Vector2d tl(1, 0), tr(0, 0), br(0, 1), bl(1, 1);
  q.corner_uv = {tl, tr, br, tl, br, bl};
  scene.objects.push_back({"quad", 0, q, 0});
  PinholeCamera cam;
  cam.width = 64, cam.height = 64, cam.fx = cam.fy = 32, cam.cx = cam.cy = 31.5;
  const sim::Webcam webcam(scene, cam, 1);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;  // optical z along +x, image x along -y, image y along -z
  const ImageF out = webcam.Render(pose);
  EXPECT_NEAR(out.at(24, 32, 0), 20 / 255.0, 2 / 255.0);   // image left (+y; the wall spans columns 16-47): the image's right half, blue
  EXPECT_NEAR(out.at(24, 32, 2), 200 / 255.0, 2 / 255.0);
  EXPECT_NEAR(out.at(40, 32, 0), 200 / 255.0, 2 / 255.0);  // image right: red
  EXPECT_NEAR(out.at(40, 32, 2), 20 / 255.0, 2 / 255.0);
}

// A front-only material's triangles are drawn where they are
// counter-clockwise seen from the camera and not from behind; a two-sided
// one from both sides.
TEST(Webcam, FrontOnlyTrianglesAreNotSeenFromBehind) {
  sim::Scene scene;
  sim::Material m;
  m.name = "white", m.color = Eigen::Vector3d::Ones();
  scene.materials.push_back(m);
  m.name = "white_front", m.front_only = true;
  scene.materials.push_back(m);
  // The wall x = 2 seen from the origin (+y is image left, +z up): the
  // corners top left, bottom left, bottom right are counter-clockwise.
  sim::MeshShape ccw;
  ccw.vertices = {{2, 1, 1}, {2, 1, -1}, {2, -1, -1}, {2, -1, 1}};
  ccw.triangles = {{0, 1, 2}, {0, 2, 3}};
  sim::MeshShape cw = ccw;
  for (Eigen::Vector3i& t : cw.triangles) std::swap(t[1], t[2]);
  PinholeCamera cam;
  cam.width = 64, cam.height = 64, cam.fx = cam.fy = 32, cam.cx = cam.cy = 31.5;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;  // optical z along +x, image x along -y, image y along -z
  auto centre = [&](const sim::MeshShape& q, int material) {
    sim::Scene s = scene;
    s.objects.push_back({"quad", material, q, 0});
    return sim::Webcam(s, cam, 1).Render(pose).at(32, 32, 0);
  };
  EXPECT_NEAR(centre(ccw, 1), 1.0, 1e-3);  // its front
  EXPECT_NEAR(centre(cw, 1), 0.0, 1e-3);   // its back: not drawn
  EXPECT_NEAR(centre(ccw, 0), 1.0, 1e-3);  // two-sided: both
  EXPECT_NEAR(centre(cw, 0), 1.0, 1e-3);
  // Behind the camera's back of a front-only quad, what it hides shows.
  sim::Scene s = scene;
  sim::MeshShape far = ccw;
  for (Eigen::Vector3d& v : far.vertices) v.x() = 3;
  s.materials.push_back({"grey", 0.5, {0.5, 0.5, 0.5}, std::nullopt, false});
  s.objects.push_back({"far", 2, far, 0});
  s.objects.push_back({"quad", 1, cw, 0});
  EXPECT_NEAR(sim::Webcam(s, cam, 1).Render(pose).at(32, 32, 0), 0.5, 1e-3);
}

// The depth render is each pixel's distance along the optical axis to the
// nearest surface: the wall x = 2 straight ahead is at 2 m at every pixel
// it covers, a nearer quad in front of part of it at its own distance, and
// nothing is 0.
TEST(Webcam, DepthIsTheNearestSurfaceAlongTheOpticalAxis) {
  sim::Scene scene;
  scene.materials.push_back({"grey", 0.5, {0.5, 0.5, 0.5}, std::nullopt, false});
  sim::MeshShape wall;  // y, z in [-1, 1] at x = 2: columns and rows 16-47 of the 64 x 64 view
  wall.vertices = {{2, 1, 1}, {2, 1, -1}, {2, -1, -1}, {2, -1, 1}};
  wall.triangles = {{0, 1, 2}, {0, 2, 3}};
  sim::MeshShape near = wall;  // y in [0, 0.5], z in [-0.5, 0.5] at x = 1: columns 16-31, rows 16-47 of the view
  near.vertices = {{1, 0.5, 0.5}, {1, 0.5, -0.5}, {1, 0, -0.5}, {1, 0, 0.5}};
  scene.objects.push_back({"wall", 0, wall, 0});
  scene.objects.push_back({"near", 0, near, 0});
  PinholeCamera cam;
  cam.width = 64, cam.height = 64, cam.fx = cam.fy = 32, cam.cx = cam.cy = 31.5;
  cam.k1 = -0.05;  // resampled through the distortion as the colours are
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;  // optical z along +x, image x along -y, image y along -z
  for (int ss : {1, 2}) {
    const ImageF d = sim::Webcam(scene, cam, ss).RenderDepth(pose);
    ASSERT_EQ(d.channels, 1);
    EXPECT_NEAR(d.at(40, 32, 0), 2.0, 1e-3) << ss;  // the wall, off the optical axis: still 2 m along it
    EXPECT_NEAR(d.at(40, 20, 0), 2.0, 1e-3) << ss;
    EXPECT_NEAR(d.at(26, 32, 0), 1.0, 1e-3) << ss;  // the nearer quad hides the wall
    EXPECT_EQ(d.at(2, 2, 0), 0.0f) << ss;           // nothing
    // A colour render's depth, from the same draw, is the same.
    ImageF same;
    sim::Webcam(scene, cam, ss).Render(pose, 1.0, &same);
    EXPECT_EQ(same.data, d.data) << ss;
  }
}

TEST(Webcam, ExposeAddsSeededNoiseOfTheGivenSigmaAndQuantises) {
  ImageF flat(200, 100, 3, 0.5f);
  const Image8 a = sim::Expose(flat, {3.0 / 255}, 7), b = sim::Expose(flat, {3.0 / 255}, 7), c = sim::Expose(flat, {3.0 / 255}, 8);
  EXPECT_EQ(a.data, b.data);
  EXPECT_NE(a.data, c.data);
  double sum = 0, sum2 = 0;
  for (uint8_t v : a.data) sum += v, sum2 += double(v) * v;
  const double n = static_cast<double>(a.data.size()), mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 127.5, 0.2);
  EXPECT_NEAR(sd, std::sqrt(9.0 + 1.0 / 12), 0.1);  // noise plus quantisation
  EXPECT_EQ(sim::Expose(ImageF(4, 4, 3, 2.0f), {0.0}, 1).data, std::vector<uint8_t>(48, 255));  // saturates
  EXPECT_THROW(sim::Expose(flat, {-1.0}, 1), OptionError);
}

TEST(Textures, PatternsAreSeededAndInRange) {
  for (const std::string kind : {"plaster", "tiles", "posters", "wood"}) {
    const ImageF a = sim::MakePattern(kind, 3, 64, 48), b = sim::MakePattern(kind, 3, 64, 48), c = sim::MakePattern(kind, 4, 64, 48);
    EXPECT_EQ(a.data, b.data) << kind;
    EXPECT_NE(a.data, c.data) << kind;
    const auto [lo, hi] = std::minmax_element(a.data.begin(), a.data.end());
    EXPECT_GE(*lo, 0.0f);
    EXPECT_LE(*hi, 1.0f);
    EXPECT_GT(*hi - *lo, 0.1f) << kind << " has no contrast";
  }
  EXPECT_THROW(sim::MakePattern("marble", 1, 64, 64), OptionError);
  // Bilinear sampling repeats: s and s + 1 are the same place.
  const ImageF t = sim::MakePattern("tiles", 1, 32, 32);
  EXPECT_LT((sim::SampleRepeat(t, 0.3, 0.7) - sim::SampleRepeat(t, 1.3, -0.3)).norm(), 1e-6);
}

// The plane x = `x` facing the camera at the origin, and a 1.2 x 1 m region
// of it (counter-clockwise seen from -x).
Plane WallPlane(double x) {
  Plane wall;
  wall.normal = -Eigen::Vector3d::UnitX();
  wall.d = -x;
  return wall;
}

PlaneRegions WallRegion(double x) {
  PlaneRegion r;
  r.outer = {{x, 0.6, -0.5}, {x, -0.6, -0.5}, {x, -0.6, 0.5}, {x, 0.6, 0.5}};
  r.mesh_vertices = r.outer;
  r.mesh_triangles = {{0, 1, 2}, {0, 2, 3}};
  PlaneRegions regions;
  regions.regions.push_back(r);
  return regions;
}

// PSNR of a wall texture against the scene's source texture, after one
// least-squares brightness scale.
double PsnrAgainstSource(const sim::Scene& scene, const PlaneTexture& t) {
  const sim::SceneTextures tex(scene);
  double num = 0, den = 0, sq = 0;
  long long n = 0;
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> pairs;
  for (int j = 0; j < t.rgb.height; ++j)
    for (int i = 0; i < t.rgb.width; ++i) {
      if (!t.mask.at(i, j)) continue;
      const Eigen::Vector3d truth = tex.Albedo(0, t.Texel(i + 0.5, j + 0.5), 1.0 / t.pixels_per_m);
      const Eigen::Vector3d got(t.rgb.at(i, j, 0), t.rgb.at(i, j, 1), t.rgb.at(i, j, 2));
      num += truth.dot(got), den += got.squaredNorm();
      pairs.push_back({truth, got});
    }
  const double scale = num / den;
  for (const auto& [truth, got] : pairs) sq += (scale * got - truth).squaredNorm(), n += 3;
  return 10 * std::log10(n / sq);
}

TEST(Texture, ARenderedWallIsTexturedBackToItsSource) {
  // Three photographs of the wall at different exposures, panned apart so
  // they overlap; the wall's region textured from them must come back to
  // the scene's texture up to one brightness scale.
  const sim::Scene scene = WallScene("posters");
  const PinholeCamera cam = TestCamera();
  const sim::Webcam webcam(scene, cam, 2);
  const std::vector<double> pans = {-0.15, 0.0, 0.15}, gains = {0.7, 0.9, 1.05};
  std::vector<Image8> images;
  std::vector<TextureView> views;
  for (size_t k = 0; k < pans.size(); ++k) {
    Eigen::Isometry3d pose = LookAlongX();
    pose.linear() = Eigen::AngleAxisd(pans[k], Eigen::Vector3d::UnitZ()).toRotationMatrix() * pose.linear();
    images.push_back(sim::Expose(webcam.Render(pose, gains[k]), {1.5 / 255}, 10 + k));
    views.push_back({nullptr, cam, pose, "view" + std::to_string(k)});
  }
  for (size_t k = 0; k < views.size(); ++k) views[k].image = &images[k];
  const Plane wall = WallPlane(2.0);
  const PlaneRegions regions = WallRegion(2.0);
  TextureOptions o;
  const TextureResult res = TexturePlanes({wall}, {regions}, views, o);
  ASSERT_EQ(res.planes.size(), 1u);
  const PlaneTexture& t = res.planes[0];
  EXPECT_EQ(t.rgb.width, 120);
  EXPECT_EQ(t.rgb.height, 100);
  EXPECT_EQ(t.texels_seen, t.texels_in_regions);
  EXPECT_GE(t.texels_in_regions, 120 * 100 - 2 * 220);  // the rectangle, up to its border texels
  EXPECT_EQ(res.overlap_pairs, 3);
  // Gains up to a common factor.
  for (size_t k = 1; k < gains.size(); ++k)
    EXPECT_NEAR(res.gains[k] / res.gains[0], gains[k] / gains[0], 0.01 * gains[k] / gains[0]) << k;
  const double psnr = PsnrAgainstSource(scene, t);
  std::printf("textured back: PSNR %.2f dB (1 / mean gain %.4f)\n", psnr, 1 / res.gains[0]);
  EXPECT_GT(psnr, 40.0);
}

// The pan-tilt unit pointed a fraction of a degree off the poses: the
// photographs disagree on the wall and its texture blurs and ghosts;
// refined by aligning them first (recon/texture/view_refine.h), it comes back.
TEST(Texture, PhotographsPointingOffThePosesAreAlignedBeforeTexturing) {
  const sim::Scene scene = WallScene("posters");
  const PinholeCamera cam = TestCamera();
  const sim::Webcam webcam(scene, cam, 2);
  // Offsets of mean zero: what the pairs cannot see, a turn of all three
  // together, is then nothing (recon/test_view_refine.cpp has it).
  const std::vector<double> pans = {-0.15, 0.0, 0.15}, off_deg = {0.4, -0.7, 0.3};
  std::vector<Image8> images;
  std::vector<TextureView> views;
  for (size_t k = 0; k < pans.size(); ++k) {
    Eigen::Isometry3d pose = LookAlongX();
    pose.linear() = Eigen::AngleAxisd(pans[k], Eigen::Vector3d::UnitZ()).toRotationMatrix() * pose.linear();
    images.push_back(sim::Expose(webcam.Render(pose, 0.9), {1.5 / 255}, 30 + k));
    // The pose the texturing is given: turned off the true one, in pan and tilt.
    Eigen::Isometry3d given = pose;
    given.linear() = Eigen::AngleAxisd(off_deg[k] * kPi / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                     Eigen::AngleAxisd(-0.5 * off_deg[k] * kPi / 180, Eigen::Vector3d::UnitY()).toRotationMatrix() * pose.linear();
    views.push_back({nullptr, cam, given, "view" + std::to_string(k)});
  }
  for (size_t k = 0; k < views.size(); ++k) views[k].image = &images[k];
  const Plane wall = WallPlane(2.0);
  const PlaneRegions regions = WallRegion(2.0);
  const double as_given = PsnrAgainstSource(scene, TexturePlanes({wall}, {regions}, views, {}).planes.at(0));
  const ViewRefineResult refined = RefineViewOrientations(views, {});
  EXPECT_EQ(refined.pairs_used, 3);
  std::vector<TextureView> aligned = views;
  for (size_t k = 0; k < views.size(); ++k) aligned[k].world_from_camera = refined.world_from_camera[k];
  const double after = PsnrAgainstSource(scene, TexturePlanes({wall}, {regions}, aligned, {}).planes.at(0));
  std::printf("pointing off by up to 0.78 deg: PSNR %.2f dB as given, %.2f dB aligned\n", as_given, after);
  EXPECT_LT(as_given, 30.0);  // measured 25.7 dB
  EXPECT_GT(after, 44.0);     // 47.0 dB; the poses exact: 46.6 dB (the test above)
}

TEST(Texture, ThePhotographsFindTheWallWhereTheLaserPutItTooNear) {
  // Photographs from three places 0.4 m apart; the plane given 12 mm in
  // front of the true wall. Parallax makes the views disagree there; the
  // offset sweep moves the texture plane back to the wall.
  const sim::Scene scene = WallScene("posters");
  const PinholeCamera cam = TestCamera();
  const sim::Webcam webcam(scene, cam, 2);
  std::vector<Image8> images;
  std::vector<TextureView> views;
  for (double y : {-0.4, 0.0, 0.4}) {
    Eigen::Isometry3d pose = LookAlongX();
    pose.translation() = Eigen::Vector3d(0, y, 0);
    images.push_back(sim::Expose(webcam.Render(pose, 0.9), {1.5 / 255}, 20));
    views.push_back({nullptr, cam, pose, "view"});
  }
  for (size_t k = 0; k < views.size(); ++k) views[k].image = &images[k];
  const Plane wall = WallPlane(2.0 - 0.012);
  const PlaneRegions regions = WallRegion(2.0 - 0.012);
  TextureOptions o;
  const TextureResult found = TexturePlanes({wall}, {regions}, views, o);
  ASSERT_EQ(found.planes.size(), 1u);
  std::printf("photometric offset %.2f mm (true -12 mm along the normal)\n", 1e3 * found.planes[0].offset_m);
  EXPECT_NEAR(found.planes[0].offset_m, -0.012, 0.002);
  o.offset_search_m = 0;
  EXPECT_EQ(TexturePlanes({wall}, {regions}, views, o).planes[0].offset_m, 0.0);
}

TEST(Texture, RejectsAnImageThatIsNotTheCamerasSize) {
  const PinholeCamera cam = TestCamera();
  const Image8 small(10, 10, 3);
  Plane wall;
  EXPECT_THROW(TexturePlanes({wall}, {PlaneRegions{}}, {{&small, cam, Eigen::Isometry3d::Identity(), "small.png"}}, {}), InputError);
  TextureOptions bad;
  bad.pixels_per_m = 0;
  EXPECT_THROW(TexturePlanes({}, {}, {}, bad), OptionError);
}

}  // namespace
}  // namespace envrecon
