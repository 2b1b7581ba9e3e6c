// Mosaic building blocks against analytic answers: eq. 10's homography,
// bilinear sampling, the LM alignment of eq. 11-13 and eq. 14's weight.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>

#include "recon/base/error.h"
#include "recon/texture/mosaic.h"

namespace envrecon {
namespace {

// A smooth texture with detail at several scales (sums of sinusoids).
GrayImage Texture(int w, int h, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  double fx[6], fy[6], ph[6];
  for (int k = 0; k < 6; ++k) fx[k] = 0.01 + 0.12 * u(rng), fy[k] = 0.01 + 0.12 * u(rng), ph[k] = 6.28 * u(rng);
  GrayImage img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double v = 0.5;
      for (int k = 0; k < 6; ++k) v += 0.07 * std::sin(fx[k] * x + fy[k] * y + ph[k]);
      img.at(x, y) = static_cast<float>(v);
    }
  return img;
}

// B(x) = A(M^-1 x) by bilinear sampling (NaN, no data, outside A).
GrayImage Warp(const GrayImage& a, const Eigen::Matrix3d& m, int w, int h) {
  GrayImage b(w, h, std::numeric_limits<float>::quiet_NaN());  // no data where A shows nothing
  const Eigen::Matrix3d inv = m.inverse();
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const Eigen::Vector2d p = Apply(inv, {double(x), double(y)});
      double v = 0;
      if (SampleBilinear(a, p.x(), p.y(), v)) b.at(x, y) = static_cast<float>(v);
    }
  return b;
}

double CornerError(const Eigen::Matrix3d& m, const Eigen::Matrix3d& truth, int w, int h) {
  double worst = 0;
  for (const Eigen::Vector2d& c : {Eigen::Vector2d(0, 0), Eigen::Vector2d(w - 1, 0), Eigen::Vector2d(0, h - 1), Eigen::Vector2d(w - 1, h - 1)})
    worst = std::max(worst, (Apply(m, c) - Apply(truth, c)).norm());
  return worst;
}

TEST(Mosaic, FourExactCorrespondencesGiveTheHomography) {
  Eigen::Matrix3d truth;
  truth << 1.05, 0.04, 12.5, -0.03, 0.97, -7.25, 2e-5, -4e-5, 1.0;
  const std::array<Eigen::Vector2d, 4> a = {Eigen::Vector2d(10, 20), Eigen::Vector2d(600, 35), Eigen::Vector2d(580, 450),
                                           Eigen::Vector2d(25, 470)};
  std::array<Eigen::Vector2d, 4> b;
  for (int k = 0; k < 4; ++k) b[k] = Apply(truth, a[k]);
  const Eigen::Matrix3d m = HomographyFrom4(a, b);
  EXPECT_LT((m - truth).norm(), 1e-9);
  EXPECT_LT((Apply(m, {300, 200}) - Apply(truth, {300, 200})).norm(), 1e-8);
  std::array<Eigen::Vector2d, 4> line = a;
  line[2] = Eigen::Vector2d(305, 27.5);  // on the line through a[0] and a[1]
  EXPECT_THROW(HomographyFrom4(line, b), OptionError);
}

TEST(Mosaic, BilinearSamplingIsExactOnALinearImage) {
  GrayImage img(20, 10);
  for (int y = 0; y < 10; ++y)
    for (int x = 0; x < 20; ++x) img.at(x, y) = static_cast<float>(0.01 * x + 0.02 * y);
  double v;
  Eigen::Vector2d g;
  ASSERT_TRUE(SampleBilinear(img, 3.25, 7.5, v, &g));
  EXPECT_NEAR(v, 0.01 * 3.25 + 0.02 * 7.5, 1e-6);
  EXPECT_NEAR(g.x(), 0.01, 1e-6);
  EXPECT_NEAR(g.y(), 0.02, 1e-6);
  ASSERT_TRUE(SampleBilinear(img, 19, 9, v));  // the last pixel centre is inside
  EXPECT_NEAR(v, 0.19 + 0.18, 1e-6);
  EXPECT_FALSE(SampleBilinear(img, 19.01, 5, v));
  EXPECT_FALSE(SampleBilinear(img, -0.01, 5, v));
}

TEST(Mosaic, LevenbergMarquardtRecoversAKnownWarpFromAPerturbedStart) {
  const GrayImage a = Texture(640, 480, 3);
  Eigen::Matrix3d truth;
  truth << 0.98, 0.03, -60.0, -0.02, 1.01, 15.0, 1.5e-5, -1e-5, 1.0;  // B = A shifted by about 60 px, slightly projective
  const GrayImage b = Warp(a, truth, 640, 480);
  // A start a few pixels off, as four hand-picked correspondences give.
  const std::array<Eigen::Vector2d, 4> pa = {Eigen::Vector2d(100, 100), Eigen::Vector2d(500, 90), Eigen::Vector2d(520, 400),
                                            Eigen::Vector2d(90, 380)};
  std::array<Eigen::Vector2d, 4> pb;
  const Eigen::Vector2d off[4] = {{2.5, -1.5}, {-2, 2}, {1.5, 2.5}, {-2.5, -2}};
  for (int k = 0; k < 4; ++k) pb[k] = Apply(truth, pa[k]) + off[k];
  const Eigen::Matrix3d start = HomographyFrom4(pa, pb);
  ASSERT_GT(CornerError(start, truth, 640, 480), 2.0);
  const AlignResult r = AlignImages(a, b, start);
  ASSERT_TRUE(r.converged) << r.message;
  EXPECT_LT(CornerError(r.m, truth, 640, 480), 0.05);  // the floor: 0.3 px
  EXPECT_LT(r.rms, 1e-3);
  EXPECT_GT(r.overlap, 0.7 * 640 * 480);
}

// Faint texture under sensor noise (the corridor's plaster: a mean gradient
// of 0.005 a pixel, noise 0.006): bilinear sampling of A between its pixels
// averages its noise, so the raw luminance error is lowest at half-pixel
// offsets and its minimum is pulled towards them. Smoothed first
// (prefilter_sigma_px, the default), the alignment finds the true shift.
TEST(Mosaic, SmoothingFirstRemovesTheNoiseBiasOfInterpolation) {
  const int w = 640, h = 480;
  GrayImage clean = Texture(w + 40, h + 40, 11);
  for (float& p : clean.pixels) p = 0.5f + 0.6f * (p - 0.5f);
  Eigen::Matrix3d truth = Eigen::Matrix3d::Identity();
  truth(0, 2) = -20.15, truth(1, 2) = -10.1;  // B = A shifted, a small fraction of a pixel off the grid
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 0.006);
  GrayImage a(w, h), b = Warp(clean, truth, w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) a.at(x, y) = clean.at(x, y) + static_cast<float>(noise(rng));
  for (float& p : b.pixels) p += static_cast<float>(noise(rng));
  Eigen::Matrix3d start = truth;
  start(0, 2) += 1.2, start(1, 2) -= 0.8;
  double err[2];
  for (int smooth = 0; smooth < 2; ++smooth) {
    AlignOptions o;
    o.prefilter_sigma_px = smooth ? AlignOptions{}.prefilter_sigma_px : 0.0;
    o.max_corner_sigma_px = 1.0;  // judged here against the truth, not refused
    const AlignResult r = AlignImages(a, b, start, o);
    ASSERT_TRUE(r.converged) << r.message;
    err[smooth] = CornerError(r.m, truth, w, h);
  }
  EXPECT_GT(err[0], 0.2);   // raw: pulled towards the half-pixel offset (measured 0.31 px)
  EXPECT_LT(err[1], 0.06);  // smoothed (measured 0.042 px; 0.029 at sigma 1.5, 0.18 at 0.5)
  std::printf("faint texture: corner error %.3f px raw, %.3f px smoothed\n", err[0], err[1]);
}

// Two photographs from one centre, the camera turned: M = K R K^-1. The
// rotation model recovers it from a start 2-3 px off, the result is of that
// form exactly, and the start check agrees with itself.
TEST(Mosaic, TheCameraTurnModelRecoversARotationAboutTheOpticalCentre) {
  const GrayImage a = Texture(640, 480, 5);
  Eigen::Matrix3d k;
  k << 520, 0, 318, 0, 515, 244, 0, 0, 1;
  const Eigen::Matrix3d rot =
      (Eigen::AngleAxisd(0.12, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(-0.01, Eigen::Vector3d::UnitX())).toRotationMatrix();
  Eigen::Matrix3d truth = k * rot * k.inverse();
  truth /= truth(2, 2);
  const GrayImage b = Warp(a, truth, 640, 480);
  const std::array<Eigen::Vector2d, 4> pa = {Eigen::Vector2d(120, 100), Eigen::Vector2d(560, 90), Eigen::Vector2d(560, 400),
                                            Eigen::Vector2d(120, 380)};
  std::array<Eigen::Vector2d, 4> pb;
  const Eigen::Vector2d off[4] = {{2.5, -1.5}, {-2, 2}, {1.5, 2.5}, {-2.5, -2}};
  for (int i = 0; i < 4; ++i) pb[i] = Apply(truth, pa[i]) + off[i];
  const Eigen::Matrix3d start = HomographyFrom4(pa, pb);
  ASSERT_GT(CornerError(start, truth, 640, 480), 2.0);
  AlignOptions o;
  o.rotation_k = k;
  o.start_check_px = 2;
  const AlignResult r = AlignImages(a, b, start, o);
  ASSERT_TRUE(r.converged) << r.message;
  EXPECT_LT(CornerError(r.m, truth, 640, 480), 0.05);
  EXPECT_LT(r.start_disagreement_px, 0.01);
  EXPECT_LT(r.corner_sigma_px, 0.01);
  // K^-1 M K is a rotation up to scale.
  Eigen::Matrix3d q = k.inverse() * r.m * k;
  q /= std::cbrt(q.determinant());
  EXPECT_LT((q * q.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-9);
  // A matrix that is not a camera matrix is refused.
  AlignOptions bad = o;
  bad.rotation_k(2, 0) = 0.1;
  EXPECT_THROW(AlignImages(a, b, start, bad), OptionError);
}

// Pixels without data (NaN) are left out: a band of B lost to NaN changes
// neither the result nor, much, the overlap it reports.
TEST(Mosaic, PixelsWithoutDataAreLeftOut) {
  const GrayImage a = Texture(320, 240, 8);
  Eigen::Matrix3d truth = Eigen::Matrix3d::Identity();
  truth(0, 2) = 12.0, truth(1, 2) = -5.0;
  GrayImage b = Warp(a, truth, 320, 240);
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 40; ++x) b.at(x, y) = std::numeric_limits<float>::quiet_NaN();
  Eigen::Matrix3d start = truth;
  start(0, 2) += 1.5, start(1, 2) -= 1.0;
  const AlignResult r = AlignImages(a, b, start);
  ASSERT_TRUE(r.converged) << r.message;
  EXPECT_LT(CornerError(r.m, truth, 320, 240), 0.05);
  EXPECT_LT(r.overlap, 280 * 240);
}

// A periodic pattern has a minimum every period: started near half a
// period off, the alignment ends in one of them, and the second start,
// 2 px further at two corners and 2 px back at the others, does not end in
// the same one. The pair is refused, and says why.
TEST(Mosaic, AMinimumThatDependsOnTheStartIsRefused) {
  GrayImage a(320, 240);
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 320; ++x)
      a.at(x, y) = static_cast<float>(0.5 + 0.2 * std::sin(2 * std::numbers::pi * x / 16) * std::sin(2 * std::numbers::pi * y / 16));
  const GrayImage b = a;  // the truth: the identity
  Eigen::Matrix3d start = Eigen::Matrix3d::Identity();
  start(0, 2) = 7.0;
  AlignOptions o;
  o.levels = 1;
  const AlignResult plain = AlignImages(a, b, start, o);
  o.start_check_px = 2;
  const AlignResult checked = AlignImages(a, b, start, o);
  ASSERT_TRUE(plain.converged) << plain.message;  // the corner uncertainty alone does not see it
  EXPECT_FALSE(checked.converged);
  EXPECT_GT(checked.start_disagreement_px, 0.1);
  EXPECT_NE(checked.message.find("from a start 2"), std::string::npos) << checked.message;
}

TEST(Mosaic, ImagesThatDoNotOverlapAreReportedNotAligned) {
  const GrayImage a = Texture(200, 150, 1), b = Texture(200, 150, 2);
  Eigen::Matrix3d far = Eigen::Matrix3d::Identity();
  far(0, 2) = 195;  // almost no common area
  const AlignResult r = AlignImages(a, b, far);
  EXPECT_FALSE(r.converged);
  EXPECT_FALSE(r.message.empty());
}

TEST(Mosaic, PyramidWeightIsOneAtTheCentreAndZeroOnTheBorder) {
  EXPECT_NEAR(PyramidWeight(319.5, 239.5, 640, 480), 1.0, 1e-12);
  EXPECT_NEAR(PyramidWeight(0, 239.5, 640, 480), 0.0, 1e-12);
  EXPECT_NEAR(PyramidWeight(639, 100, 640, 480), 0.0, 1e-12);
  EXPECT_NEAR(PyramidWeight(319.5 / 2, 239.5, 640, 480), 0.5, 1e-12);
  EXPECT_NEAR(PyramidWeight(319.5 / 2, 239.5 / 2, 640, 480), 0.25, 1e-12);
  EXPECT_NEAR(PyramidWeight(100, 50, 640, 480), PyramidWeight(639 - 100, 479 - 50, 640, 480), 1e-12);
}

TEST(Mosaic, AlignOptionsRefuseNonsense) {
  AlignOptions o;
  o.Check();
  auto refused = [](auto change) {
    AlignOptions bad;
    change(bad);
    EXPECT_THROW(bad.Check(), OptionError);
    GrayImage a(8, 8, 0.5f), b(8, 8, 0.5f);
    EXPECT_THROW(AlignImages(a, b, Eigen::Matrix3d::Identity(), bad), OptionError);
  };
  refused([](AlignOptions& x) { x.levels = 0; });
  refused([](AlignOptions& x) { x.max_iterations = 0; });
  refused([](AlignOptions& x) { x.min_overlap = 0; });
  refused([](AlignOptions& x) { x.lambda0 = std::numeric_limits<double>::quiet_NaN(); });
  refused([](AlignOptions& x) { x.threads = -1; });
  refused([](AlignOptions& x) { x.rotation_k = 2 * Eigen::Matrix3d::Identity(); });  // K(2, 2) must be 1
  refused([](AlignOptions& x) { x.prefilter_sigma_px = 30; });
  refused([](AlignOptions& x) { x.max_start_disagreement_px = 0; });
}

}  // namespace
}  // namespace envrecon
