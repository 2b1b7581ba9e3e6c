// Multi-view planar calibration on targets seen by a camera of our own
// making: the floors for simulated calibration (f within 0.3%, the
// principal point within 1 px, reprojection RMS at most 0.3 px).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "recon/base/error.h"
#include "recon/calib/planar_calib.h"
#include "sim/simulate.h"
#include "sim/target.h"

namespace envrecon {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// A 9 x 6 corner grid of 30 mm squares in `n` poses around the camera's axis.
std::vector<std::vector<ControlPoint>> Views(const PinholeCamera& cam, int n, double noise_px, uint64_t seed,
                                             std::vector<Eigen::Isometry3d>* poses = nullptr) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_px);
  std::uniform_real_distribution<double> tilt(-45 * kDeg, 45 * kDeg), spin(-30 * kDeg, 30 * kDeg), off(-60, 60);
  std::vector<std::vector<ControlPoint>> views;
  while (static_cast<int>(views.size()) < n) {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.linear() = (Eigen::AngleAxisd(spin(rng), Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(tilt(rng), Eigen::Vector3d::UnitX()) *
                  Eigen::AngleAxisd(tilt(rng), Eigen::Vector3d::UnitY()))
                     .toRotationMatrix();
    t.translation() = Eigen::Vector3d(off(rng) - 120, off(rng) - 75, 480 + off(rng));
    std::vector<ControlPoint> v;
    bool inside = true;
    for (int i = 0; i < 9; ++i)
      for (int j = 0; j < 6; ++j) {
        ControlPoint p;
        p.world = {30.0 * i, 30.0 * j, 0};
        inside = inside && cam.Project(t * p.world, p.frame) && p.frame.x() > 0 && p.frame.y() > 0 &&
                 p.frame.x() < cam.width && p.frame.y() < cam.height;
        p.frame += Eigen::Vector2d(noise(rng), noise(rng));
        v.push_back(p);
      }
    if (!inside) continue;  // the whole target in the image, as a user would take it
    views.push_back(v);
    if (poses) poses->push_back(t);
  }
  return views;
}

// Twelve views filling much of the image, 0.1 px of corner noise; six
// seeds (at 0.7 m, where the target covers a sixth of the image, the
// principal point wanders by 1.5 px: take the target close).
TEST(PlanarCalibration, TwelveViewsGiveBackTheCamera) {
  PinholeCamera truth;
  truth.fx = 812.0, truth.fy = 810.5, truth.cx = 331.2, truth.cy = 236.8, truth.k1 = -0.21, truth.k2 = 0.08;
  truth.width = 640, truth.height = 480;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    std::vector<Eigen::Isometry3d> poses;
    const auto views = Views(truth, 12, 0.1, seed, &poses);
    const PlanarCalibration r = CalibratePlanar(views, 640, 480);
    EXPECT_NEAR(r.camera.fx, truth.fx, 0.003 * truth.fx) << seed;
    EXPECT_NEAR(r.camera.fy, truth.fy, 0.003 * truth.fy) << seed;
    EXPECT_NEAR(r.camera.cx, truth.cx, 1.0) << seed;
    EXPECT_NEAR(r.camera.cy, truth.cy, 1.0) << seed;
    EXPECT_NEAR(r.camera.k1, truth.k1, 0.02) << seed;
    EXPECT_LE(r.rms_px, 0.3) << seed;
    EXPECT_NEAR(r.rms_px, 0.1 * std::sqrt(2.0), 0.03) << seed;  // the image noise, both axes
    ASSERT_EQ(r.camera_from_target.size(), poses.size());
    for (size_t v = 0; v < poses.size(); ++v) {
      EXPECT_LT((r.camera_from_target[v].translation() - poses[v].translation()).norm(), 2.0) << seed;  // mm at 0.5 m
      EXPECT_LT(Eigen::AngleAxisd(r.camera_from_target[v].linear() * poses[v].linear().transpose()).angle(), 0.2 * kDeg);
      EXPECT_LT(r.view_rms_px[v], 0.3) << seed;
    }
  }
}

// The whole chain on rendered photographs: the webcam (default camera with
// its k1, k2, default sensor noise) photographs the chessboard target in
// twenty seeded poses; corners are found in the images and calibrated.
// Floors: f within 0.3%, principal point within 1 px, RMS at most 0.3 px.
TEST(PlanarCalibration, RenderedTargetPhotographsGiveBackTheCamera) {
  const sim::CameraOptions co;  // the default webcam
  const PinholeCamera& truth = co.camera;
  sim::TargetOptions to;
  for (uint64_t seed : {1u, 2u}) {
    const sim::TargetViews tv = sim::RenderTarget(to, truth, co.noise, co.supersample, seed);
    std::vector<std::vector<ControlPoint>> views;
    double worst_corner_px = 0, corner_sse = 0;
    long corner_n = 0;
    for (size_t v = 0; v < tv.images.size(); ++v) {
      const auto corners = FindChessboard(tv.images[v], to.cols, to.rows);
      ASSERT_TRUE(corners.has_value()) << "seed " << seed << " view " << v;
      std::vector<ControlPoint> pts;
      for (size_t k = 0; k < corners->size(); ++k) {
        const Eigen::Vector3d p = tv.corners_in_target[k] * 1000.0;  // mm
        pts.push_back({Eigen::Vector3d(p.x(), p.y(), 0.0), (*corners)[k]});
        // Against the true projection (either corner order: the board is
        // symmetric under a half turn).
        Eigen::Vector2d a, b;
        ASSERT_TRUE(truth.Project(tv.camera_from_target[v] * tv.corners_in_target[k], a));
        ASSERT_TRUE(truth.Project(tv.camera_from_target[v] * tv.corners_in_target[corners->size() - 1 - k], b));
        const double e = std::min((a - (*corners)[k]).norm(), (b - (*corners)[k]).norm());
        worst_corner_px = std::max(worst_corner_px, e);
        corner_sse += e * e, ++corner_n;
      }
      views.push_back(pts);
    }
    // The corners found lie within a tenth of a pixel (RMS) of the true
    // projections (the most oblique views' worst corners up to about 0.8 px).
    EXPECT_LT(std::sqrt(corner_sse / corner_n), 0.15) << "seed " << seed;
    const PlanarCalibration r = CalibratePlanar(views, truth.width, truth.height);
    EXPECT_NEAR(r.camera.fx / truth.fx, 1.0, 0.003) << "seed " << seed;
    EXPECT_NEAR(r.camera.fy / truth.fy, 1.0, 0.003) << "seed " << seed;
    EXPECT_NEAR(r.camera.cx, truth.cx, 1.0) << "seed " << seed;
    EXPECT_NEAR(r.camera.cy, truth.cy, 1.0) << "seed " << seed;
    EXPECT_LT(r.rms_px, 0.3) << "seed " << seed;
    EXPECT_NEAR(r.camera.k1, truth.k1, 0.02) << "seed " << seed;
    std::printf("seed %d: fx %+.3f%% fy %+.3f%% cx %+.2f cy %+.2f rms %.3f; corners vs truth rms %.3f, worst %.3f px\n", int(seed), 100 * (r.camera.fx / truth.fx - 1), 100 * (r.camera.fy / truth.fy - 1), r.camera.cx - truth.cx, r.camera.cy - truth.cy, r.rms_px, std::sqrt(corner_sse / corner_n), worst_corner_px);
    RecordProperty("fx_error_pct_seed" + std::to_string(seed), std::to_string(100 * (r.camera.fx / truth.fx - 1)));
    RecordProperty("rms_px_seed" + std::to_string(seed), std::to_string(r.rms_px));
  }
}

// The same photographs (the simulator's own calibration seeds), their
// corners refined on fronto-parallel views of the board (Datta, Kim and
// Kanade 2009): the corners found in the photographs lean toward the
// board's nearer side and the focal length comes out 0.06-0.21% long on six
// seeds; refined, within 0.012% (docs/camera.md). Floors: f within 0.03%,
// the principal point within 0.15 px, RMS at most 0.03 px, and every view
// refined.
TEST(PlanarCalibration, CornersRefinedOnFrontoParallelViewsGiveAnUnbiasedFocalLength) {
  const sim::CameraOptions co;
  const PinholeCamera& truth = co.camera;
  sim::TargetOptions to;
  for (uint64_t seed : {1u, 2u}) {
    const sim::TargetViews tv = sim::RenderTarget(to, truth, co.noise, co.supersample, seed ^ 0xCA11B8A7Eull);
    const std::vector<std::string> names(tv.images.size(), "view");
    const ChessboardCalibration c = CalibrateChessboardImages(tv.images, names, to.cols, to.rows, to.square_m * 1000);
    ASSERT_TRUE(c.refinement.kept) << "seed " << seed;
    EXPECT_EQ(c.refinement.rounds, kChessboardRefineRounds);
    EXPECT_EQ(c.refinement.views_refined, tv.images.size()) << "seed " << seed;
    const PinholeCamera& r = c.calibration.camera;
    const PinholeCamera& plain = c.refinement.initial_camera;
    EXPECT_NEAR(r.fx / truth.fx, 1.0, 3e-4) << "seed " << seed;
    EXPECT_NEAR(r.fy / truth.fy, 1.0, 3e-4) << "seed " << seed;
    EXPECT_NEAR(r.cx, truth.cx, 0.15) << "seed " << seed;
    EXPECT_NEAR(r.cy, truth.cy, 0.15) << "seed " << seed;
    EXPECT_NEAR(r.k1, truth.k1, 0.002) << "seed " << seed;
    EXPECT_LT(c.calibration.rms_px, 0.03) << "seed " << seed;
    EXPECT_LT(c.calibration.rms_px, c.refinement.initial_rms_px / 3) << "seed " << seed;
    // The corners as found: the focal length long (the bias the refinement removes).
    EXPECT_GT(plain.fx / truth.fx - 1, 3e-4) << "seed " << seed;
    std::printf("seed %d: unrefined fx %+.4f%% cx %+.3f cy %+.3f rms %.4f; refined fx %+.4f%% cx %+.3f cy %+.3f rms %.4f\n", int(seed),
                100 * (plain.fx / truth.fx - 1), plain.cx - truth.cx, plain.cy - truth.cy, c.refinement.initial_rms_px,
                100 * (r.fx / truth.fx - 1), r.cx - truth.cx, r.cy - truth.cy, c.calibration.rms_px);
  }
}

// Bad input to the refinement: mismatched photographs, views and poses, or
// a bad round count, an OptionError naming them; a photograph with no board
// in it (its unwarped image shows none) keeps its corners.
TEST(PlanarCalibration, TheRefinementRefusesMismatchedInputAndKeepsCornersItCannotRefine) {
  const sim::CameraOptions co;
  sim::TargetOptions to;
  to.views = 4;
  const sim::TargetViews tv = sim::RenderTarget(to, co.camera, co.noise, co.supersample, 5);
  std::vector<std::string> names(tv.images.size(), "view");
  const ChessboardCalibration c = CalibrateChessboardImages(tv.images, names, to.cols, to.rows, to.square_m * 1000, 0);
  EXPECT_FALSE(c.refinement.kept);
  EXPECT_EQ(c.refinement.rounds, 0);
  EXPECT_EQ(c.calibration.rms_px, c.refinement.initial_rms_px);
  std::vector<std::vector<ControlPoint>> views;
  for (size_t v = 0; v < tv.images.size(); ++v) {
    const auto corners = FindChessboard(tv.images[v], to.cols, to.rows);
    ASSERT_TRUE(corners.has_value());
    std::vector<ControlPoint> pts;
    for (size_t k = 0; k < corners->size(); ++k)
      pts.push_back({Eigen::Vector3d(double(k % to.cols) * 40.0, double(k / to.cols) * 40.0, 0.0), (*corners)[k]});
    views.push_back(pts);
  }
  std::vector<Image8> images = tv.images;
  EXPECT_THROW(RefineChessboardCalibration({images[0]}, to.cols, to.rows, 40.0, views, c.calibration), OptionError);
  EXPECT_THROW(RefineChessboardCalibration(images, to.cols, to.rows, 40.0, views, c.calibration, -1), OptionError);
  // The first photograph blanked: its board is not found unwarped, its corners stay.
  images[0] = Image8(images[0].width, images[0].height, images[0].channels, 128);
  const std::vector<ControlPoint> first = views[0];
  ChessboardRefinement info;
  RefineChessboardCalibration(images, to.cols, to.rows, 40.0, views, c.calibration, 1, &info);
  EXPECT_EQ(info.rounds, 1);
  EXPECT_EQ(info.views_refined, images.size() - 1);
  ASSERT_EQ(views[0].size(), first.size());
  for (size_t k = 0; k < first.size(); ++k) EXPECT_EQ(views[0][k].frame, first[k].frame);
  // Photographs of different sizes: an InputError naming the photograph.
  std::vector<Image8> mixed = tv.images;
  mixed[2] = Image8(320, 240, 3, 0);
  names[2] = "small.png";
  try {
    CalibrateChessboardImages(mixed, names, to.cols, to.rows, 40.0);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("small.png: 320 x 240 pixels"), std::string::npos) << e.what();
  }
}

TEST(PlanarCalibration, TooFewViewsOrPointsOffThePlaneAreRefused) {
  PinholeCamera cam;
  cam.fx = cam.fy = 800, cam.cx = 320, cam.cy = 240, cam.width = 640, cam.height = 480;
  auto views = Views(cam, 3, 0.1, 1);
  EXPECT_THROW(CalibratePlanar({views[0], views[1]}, 640, 480), OptionError);
  views[2][5].world.z() = 1;
  EXPECT_THROW(CalibratePlanar(views, 640, 480), OptionError);
  views[2].resize(4);
  views[2][3].world.z() = 0;
  EXPECT_THROW(CalibratePlanar(views, 640, 480), OptionError);
}

}  // namespace
}  // namespace envrecon
