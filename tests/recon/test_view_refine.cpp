// The photographs' orientations refined by mosaic alignment
// (recon/texture/view_refine.h), on photographs of an analytic scene: a camera
// turning about its optical centre sees the same textured sky in every
// shot, so the true turn between any two is known exactly.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <random>

#include "recon/base/error.h"
#include "recon/texture/view_refine.h"

namespace envrecon {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// Luminance of a direction: sinusoids over the sphere, periods of 10-40
// pixels at the test camera's focal length.
struct Sky {
  std::vector<Eigen::Vector3d> a;
  std::vector<double> phase;
  double contrast = 1.0;
  explicit Sky(uint64_t seed, double c = 1.0) : contrast(c) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> n(0, 1);
    std::uniform_real_distribution<double> u(0, 1);
    for (int k = 0; k < 10; ++k) {
      const Eigen::Vector3d d = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
      a.push_back(d * (40 + 110 * u(rng)));
      phase.push_back(6.28 * u(rng));
    }
  }
  double operator()(const Eigen::Vector3d& d) const {
    double v = 0.5;
    for (size_t k = 0; k < a.size(); ++k) v += contrast * 0.06 * std::sin(a[k].dot(d) + phase[k]);
    return v;
  }
};

// The photograph of `sky` by `cam` at `world_from_camera`, with lens
// distortion and sensor noise.
Image8 Photograph(const Sky& sky, const PinholeCamera& cam, const Eigen::Isometry3d& world_from_camera, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, 1.0 / 255);
  Image8 img(cam.width, cam.height, 1);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      const Eigen::Vector3d d = (world_from_camera.linear() * cam.Ray({x, y})).normalized();
      img.at(x, y) = static_cast<uint8_t>(std::lround(std::clamp(sky(d) + noise(rng), 0.0, 1.0) * 255));
    }
  return img;
}

// A station's grid of shots: pans 30 deg apart, tilts 35 deg apart.
struct Station {
  PinholeCamera cam{260, 260, 159.5, 119.5, -0.05, 0.0, 320, 240};
  std::vector<Eigen::Isometry3d> truth;
  std::vector<Image8> images;
  Station(const Sky& sky, int pans, int tilts) {
    for (int t = 0; t < tilts; ++t)
      for (int p = 0; p < pans; ++p) {
        Eigen::Isometry3d w = Eigen::Isometry3d::Identity();
        w.translation() = Eigen::Vector3d(1, 2, 1.5);
        // Optical frame: z forward, y down; pan about world z, tilt about the camera's x.
        const Eigen::Matrix3d base = (Eigen::Matrix3d() << 0, 0, 1, -1, 0, 0, 0, -1, 0).finished();
        w.linear() = Eigen::AngleAxisd(p * 30 * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix() * base *
                     Eigen::AngleAxisd(-(t - 0.5 * (tilts - 1)) * 35 * kDeg, Eigen::Vector3d::UnitX()).toRotationMatrix();
        truth.push_back(w);
        images.push_back(Photograph(sky, cam, w, 100 + truth.size()));
      }
  }
  std::vector<TextureView> Views(const std::vector<Eigen::Isometry3d>& poses) const {
    std::vector<TextureView> v;
    for (size_t i = 0; i < poses.size(); ++i) v.push_back({&images[i], cam, poses[i], "shot " + std::to_string(i)});
    return v;
  }
};

double Angle(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}

double RmsError(const std::vector<Eigen::Isometry3d>& est, const std::vector<Eigen::Isometry3d>& truth) {
  double s = 0;
  for (size_t i = 0; i < est.size(); ++i) s += std::pow(Angle(est[i], truth[i]), 2);
  return std::sqrt(s / est.size());
}

TEST(ViewRefine, OrientationsOffByAFractionOfADegreeComeBack) {
  const Sky sky(1);
  const Station st(sky, 5, 2);
  std::mt19937_64 rng(9);
  std::normal_distribution<double> e(0, 0.3 * kDeg);
  std::vector<Eigen::Isometry3d> start = st.truth;
  for (auto& p : start)
    p.linear() = (Eigen::AngleAxisd(e(rng), Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(e(rng), Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(e(rng), Eigen::Vector3d::UnitZ())).toRotationMatrix() * p.linear();
  const ViewRefineResult r = RefineViewOrientations(st.Views(start), {});
  const double before = RmsError(start, st.truth), after = RmsError(r.world_from_camera, st.truth);
  std::printf("pairs %d of %d, orientation error %.4f -> %.4f deg RMS, residual %.4f deg\n", r.pairs_used, r.pairs_tried,
              before / kDeg, after / kDeg, r.residual_rms_rad / kDeg);
  EXPECT_EQ(r.views_refined, 10);
  EXPECT_GE(r.pairs_used, 13);  // 8 pan neighbours, 5 tilt neighbours
  EXPECT_GT(before, 0.3 * kDeg);
  // What is left is the station's common turn, which only the poses fix:
  // the mean of their errors (small angles: the mean rotation vector).
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < start.size(); ++i) {
    const Eigen::AngleAxisd aa(start[i].linear() * st.truth[i].linear().transpose());
    mean += aa.angle() * aa.axis() / static_cast<double>(start.size());
  }
  EXPECT_NEAR(after, mean.norm(), 0.02 * kDeg);
  EXPECT_LT(after, 0.5 * before);
  // Relative orientations, what the texturing needs, come back far better.
  double rel = 0;
  for (int i = 0; i + 1 < 5; ++i)
    rel = std::max(rel, Angle(r.world_from_camera[i].inverse() * r.world_from_camera[i + 1],
                              st.truth[i].inverse() * st.truth[i + 1]));
  EXPECT_LT(rel, 0.02 * kDeg);
  EXPECT_LT(r.residual_rms_rad, 0.02 * kDeg);
  for (int i = 0; i < 10; ++i) EXPECT_NEAR(r.correction_rad[i], Angle(r.world_from_camera[i], start[i]), 1e-9);
}

TEST(ViewRefine, ExactPosesStayPut) {
  const Sky sky(2);
  const Station st(sky, 4, 1);
  const ViewRefineResult r = RefineViewOrientations(st.Views(st.truth), {});
  EXPECT_EQ(r.pairs_used, 3);
  for (size_t i = 0; i < st.truth.size(); ++i) EXPECT_LT(Angle(r.world_from_camera[i], st.truth[i]), 0.01 * kDeg) << i;
}

// A featureless sky: no pair can be aligned, every pose is kept, and the
// reasons are given.
TEST(ViewRefine, WithoutTextureThePosesAreKept) {
  const Sky sky(3, 0.0);
  const Station st(sky, 3, 1);
  std::vector<Eigen::Isometry3d> start = st.truth;
  start[1].linear() = Eigen::AngleAxisd(0.4 * kDeg, Eigen::Vector3d::UnitY()).toRotationMatrix() * start[1].linear();
  const ViewRefineResult r = RefineViewOrientations(st.Views(start), {});
  EXPECT_EQ(r.pairs_tried, 2);
  EXPECT_EQ(r.pairs_used, 0);
  ASSERT_EQ(r.refused.size(), 2u);
  EXPECT_NE(r.refused[0].find("too little texture"), std::string::npos) << r.refused[0];
  for (size_t i = 0; i < start.size(); ++i) EXPECT_EQ(Angle(r.world_from_camera[i], start[i]), 0.0);
}

// Views from different places are no pairs; different cameras and bad
// options are refused.
TEST(ViewRefine, OnlyViewsSharingACentreArePairedAndBadInputIsRefused) {
  const Sky sky(4);
  const Station st(sky, 2, 1);
  std::vector<Eigen::Isometry3d> apart = st.truth;
  apart[1].translation() += Eigen::Vector3d(0.5, 0, 0);
  EXPECT_EQ(RefineViewOrientations(st.Views(apart), {}).pairs_tried, 0);
  std::vector<TextureView> v = st.Views(st.truth);
  v[1].camera.fx += 1;
  EXPECT_THROW(RefineViewOrientations(v, {}), OptionError);
  ViewRefineOptions bad;
  bad.prior_sigma_rad = 0;
  EXPECT_THROW(RefineViewOrientations(st.Views(st.truth), bad), OptionError);
  ViewRefineOptions off;
  off.enabled = false;
  EXPECT_EQ(RefineViewOrientations(st.Views(apart), off).pairs_tried, 0);
}

}  // namespace
}  // namespace envrecon
