// The spherical mosaic (recon/texture/sphere_mosaic.h) of photographs of a
// known world: 12 pans x 3 tilts of a pinhole camera with lens distortion
// photograph a sky whose colour is a smooth function of direction; the
// mosaic's every pixel has that function's colour at its direction, it
// closes the circle, and its grid and texture coordinates invert its
// directions. With the camera off the pan and tilt axes (parallax), the
// scan's points give each direction its depth and the mosaic stays right.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "recon/base/error.h"
#include "recon/texture/sphere_mosaic.h"

namespace envrecon {
namespace {

constexpr double kPi = std::numbers::pi;

Eigen::Vector3d Sky(const Eigen::Vector3d& d) {
  const Eigen::Vector2d a = SphereAngles(d);
  return {0.5 + 0.35 * std::sin(3 * a.x()) * std::cos(2 * a.y()), 0.5 + 0.35 * std::cos(5 * a.y()),
          0.5 + 0.3 * std::sin(a.x() + 2 * a.y())};
}

PinholeCamera Camera() {
  PinholeCamera c;
  c.fx = c.fy = 500, c.cx = 319.5, c.cy = 239.5, c.k1 = -0.12, c.k2 = 0.01, c.width = 640, c.height = 480;
  return c;
}

// Optical z along (pan, tilt); x right, y down. `offset`: the optical centre
// in the head's frame (turning with it).
Eigen::Isometry3d Pose(double pan, double tilt, const Eigen::Vector3d& centre, const Eigen::Vector3d& offset) {
  const Eigen::Matrix3d head = (Eigen::AngleAxisd(pan, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(-tilt, Eigen::Vector3d::UnitY())).toRotationMatrix();
  Eigen::Matrix3d axes;  // camera x -> -y, y -> -z, z -> x of the head
  axes.col(0) = -Eigen::Vector3d::UnitY(), axes.col(1) = -Eigen::Vector3d::UnitZ(), axes.col(2) = Eigen::Vector3d::UnitX();
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = head * axes;
  p.translation() = centre + head * offset;
  return p;
}

struct Shots {
  std::vector<Image8> images;
  std::vector<TextureView> views;
  std::vector<int> all;
};

// The sky at infinity (world_radius 0) or on a sphere of that radius about `centre`.
Shots Photograph(const Eigen::Vector3d& centre, const Eigen::Vector3d& offset, double world_radius) {
  Shots s;
  const PinholeCamera cam = Camera();
  for (int t = 0; t < 3; ++t)
    for (int p = 0; p < 12; ++p) s.views.push_back({nullptr, cam, Pose(p * kPi / 6, (t - 1) * 0.5, centre, offset), ""});
  s.images.reserve(s.views.size());
  for (TextureView& v : s.views) {
    Image8 img(cam.width, cam.height, 3);
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x) {
        const Eigen::Vector3d d = (v.world_from_camera.linear() * cam.Ray({x, y})).normalized();
        Eigen::Vector3d dir = d;
        if (world_radius > 0) {  // the ray from the optical centre to the world's sphere
          const Eigen::Vector3d o = v.world_from_camera.translation() - centre;
          const double b = o.dot(d), t = -b + std::sqrt(b * b - o.squaredNorm() + world_radius * world_radius);
          dir = (o + t * d).normalized();
        }
        const Eigen::Vector3d c = Sky(dir);
        for (int k = 0; k < 3; ++k) img.at(x, y, k) = static_cast<uint8_t>(std::lround(255 * c[k]));
      }
    s.images.push_back(std::move(img));
    v.image = &s.images.back();
    s.all.push_back(static_cast<int>(s.all.size()));
  }
  return s;
}

// Mean and max colour error of the mosaic's seen pixels against the sky at their directions.
std::pair<double, double> Error(const SphereMosaic& m, long long* seen = nullptr) {
  double sum = 0, worst = 0;
  long long n = 0;
  for (int j = 0; j < m.rgb.height; ++j)
    for (int i = 0; i < m.rgb.width; ++i) {
      if (!m.mask.at(i, j)) continue;
      const Eigen::Vector3d want = Sky(m.world_from_sphere.linear().transpose() * m.Direction(i + 0.5, j + 0.5));
      for (int k = 0; k < 3; ++k) {
        const double e = std::abs(m.rgb.at(i, j, k) - want[k]);
        sum += e, worst = std::max(worst, e), ++n;
      }
    }
  if (seen) *seen = n / 3;
  return {sum / static_cast<double>(std::max(n, 1LL)), worst};
}

TEST(SphereMosaic, EveryPixelHasTheColourOfItsDirection) {
  const Shots s = Photograph(Eigen::Vector3d(1, 2, 0.7), Eigen::Vector3d::Zero(), 0);
  SphereMosaicOptions o;
  o.threads = 2;
  const SphereMosaic m = StitchSphere(s.views, s.all, {}, Eigen::Vector3d::UnitX(), o, {}, "s0");
  EXPECT_TRUE(m.FullCircle());
  EXPECT_NEAR(m.radius_px, 500, 1e-12);
  EXPECT_NEAR(m.dtheta, 2 * kPi / m.rgb.width, 1e-15);
  EXPECT_NEAR(m.dphi, 1.0 / 500, 1e-15);
  // Tilts of -0.5, 0, 0.5 rad with a half field of 0.45 rad: phi to about +-0.95 rad.
  EXPECT_GT(m.phi_max, 0.9);
  EXPECT_LT(m.phi_max, 1.1);
  long long seen = 0;
  const auto [mean, worst] = Error(m, &seen);
  EXPECT_GT(seen, static_cast<long long>(m.rgb.width) * m.rgb.height * 9 / 10);
  EXPECT_LT(mean, 0.004);   // 8-bit quantisation and bilinear sampling
  EXPECT_LT(worst, 0.03);
  // Grid coordinates and texture coordinates invert the directions.
  for (const auto& [i, j] : {std::pair{10.5, 20.5}, {1570.5, 400.5}, {3000.25, 900.75}}) {
    const Eigen::Vector3d x = m.world_from_sphere.translation() + 3.0 * m.Direction(i, j);
    const Eigen::Vector2d g = m.GridOf(x), st = m.St(x);
    EXPECT_NEAR(g.x(), i, 1e-6);
    EXPECT_NEAR(g.y(), j, 1e-6);
    EXPECT_NEAR(st.x(), i / m.rgb.width, 1e-9);
    EXPECT_NEAR(st.y(), j / m.rgb.height, 1e-9);
  }
  // The robot's forward axis is the middle column, its left the left half.
  EXPECT_NEAR(m.GridOf(m.world_from_sphere.translation() + Eigen::Vector3d::UnitX()).x(), m.rgb.width / 2.0, 1e-6);
  EXPECT_LT(m.GridOf(m.world_from_sphere.translation() + Eigen::Vector3d::UnitY()).x(), m.rgb.width / 2.0);
}

TEST(SphereMosaic, TheRadiusAndStepsSetTheResolution) {
  const Shots s = Photograph(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 0);
  SphereMosaicOptions o;
  o.radius_px = 250, o.theta_step = 1, o.phi_step = 2;
  const SphereMosaic m = StitchSphere(s.views, s.all, {}, Eigen::Vector3d::UnitX(), o);
  EXPECT_NEAR(m.dphi, 2.0 / 250, 1e-15);
  EXPECT_EQ(m.rgb.width, static_cast<int>(std::ceil(2 * kPi * 250)));
  EXPECT_LT(Error(m).first, 0.01);
  // Only the forward half photographed: the mosaic spans it, not the circle.
  std::vector<int> front;
  for (int k = 0; k < 36; ++k)
    if (k % 12 <= 2 || k % 12 >= 10) front.push_back(k);  // pans -60 .. 60 deg
  const SphereMosaic h = StitchSphere(s.views, front, {}, Eigen::Vector3d::UnitX(), SphereMosaicOptions{});
  EXPECT_FALSE(h.FullCircle());
  const double span = h.rgb.width * h.dtheta;
  // 120 deg between the outer axes and a field of 0.9 rad on the horizon,
  // wider at the tilted views' outer corners (theta spreads as 1 / cos phi).
  EXPECT_GT(span, 2 * 60 * kPi / 180 + 0.9);
  EXPECT_LT(span, 2 * kPi - 2.0);
  EXPECT_NEAR(h.GridOf(h.world_from_sphere.translation() + Eigen::Vector3d::UnitX()).x(), h.rgb.width / 2.0, 2.0);
  EXPECT_LT(Error(h).first, 0.004);
  EXPECT_THROW(StitchSphere(s.views, {}, {}, Eigen::Vector3d::UnitX(), SphereMosaicOptions{}), OptionError);
  EXPECT_THROW(StitchSphere(s.views, {40}, {}, Eigen::Vector3d::UnitX(), SphereMosaicOptions{}), OptionError);
}

TEST(SphereMosaic, TheScansDepthRemovesTheParallaxOfACameraOffItsAxes) {
  // The optical centre 6 cm ahead of the pan and tilt axes, the world 1.5 m away.
  const Eigen::Vector3d centre(0, 0, 1);
  const double radius = 1.5;
  const Shots s = Photograph(centre, Eigen::Vector3d(0.06, 0, 0), radius);
  std::vector<Eigen::Vector3d> scan;  // the laser's points on the world's sphere
  for (int a = 0; a < 720; ++a)
    for (int b = -160; b <= 160; ++b) scan.push_back(centre + radius * SphereDirection(a * kPi / 360, b * kPi / 360));
  SphereMosaicOptions o;
  o.threads = 2;
  const SphereMosaic at_infinity = StitchSphere(s.views, s.all, {}, Eigen::Vector3d::UnitX(), o);
  const SphereMosaic with_depth = StitchSphere(s.views, s.all, {}, Eigen::Vector3d::UnitX(), o, scan);
  // The mosaic's centre is the optical centres' mean, the axes' point: the sky's centre.
  EXPECT_NEAR((with_depth.world_from_sphere.translation() - centre).norm(), 0.0, 0.03);
  const double e_inf = Error(at_infinity).first, e_depth = Error(with_depth).first;
  EXPECT_LT(e_depth, 0.006);
  EXPECT_GT(e_inf, 2 * e_depth);
}

// The scan's depth per direction tells what the camera cannot see: a point
// of the world behind a post is hidden, the post itself and the world
// beside it are not; and where no photograph looked, nothing is seen.
TEST(SphereMosaic, ItKnowsWhatTheScanHidesFromTheCamera) {
  const Eigen::Vector3d centre(0, 0, 1);
  const Shots s = Photograph(centre, Eigen::Vector3d::Zero(), 0);
  std::vector<Eigen::Vector3d> scan;
  for (int a = 0; a < 720; ++a)
    for (int b = -160; b <= 160; ++b) {
      const double theta = a * kPi / 360, phi = b * kPi / 360;
      // A post 0.7 m away, 4 deg wide, before a world 3 m away.
      const double r = std::abs(std::remainder(theta - 0.3, 2 * kPi)) < 0.035 && std::abs(phi) < 0.3 ? 0.7 : 3.0;
      scan.push_back(centre + r * SphereDirection(theta, phi));
    }
  SphereMosaicOptions o;
  o.threads = 2;
  const SphereMosaic m = StitchSphere(s.views, s.all, {}, Eigen::Vector3d::UnitX(), o, scan);
  ASSERT_FALSE(m.depth.empty());
  EXPECT_NEAR(m.depth_factor * std::max(m.dtheta, m.dphi), 0.5 * kPi / 180, 0.2 * kPi / 180);
  const auto at = [&](double theta, double phi, double r) -> Eigen::Vector3d { return centre + r * SphereDirection(theta, phi); };
  EXPECT_TRUE(m.Occluded(at(0.3, 0.0, 3.0), 0.05));   // behind the post
  EXPECT_TRUE(m.Occluded(at(0.3, 0.0, 0.8), 0.05));   // 10 cm behind it
  EXPECT_FALSE(m.Occluded(at(0.3, 0.0, 0.72), 0.05)); // on it, within the tolerance
  EXPECT_FALSE(m.Occluded(at(0.3, 0.0, 0.7), 0.05));
  EXPECT_FALSE(m.Occluded(at(1.0, 0.0, 3.0), 0.05));  // the world beside it
  EXPECT_FALSE(m.Occluded(at(0.3, 0.5, 3.0), 0.05));  // above it
  EXPECT_TRUE(m.Seen(at(1.0, 0.0, 3.0)));
  // The photographs reach 0.5 + 0.48 rad up (tilt and half the vertical field): not the zenith.
  EXPECT_FALSE(m.Seen(at(1.0, 1.5, 3.0)));
  // Without the scan, nothing is known to be hidden.
  const SphereMosaic flat = StitchSphere(s.views, s.all, {}, Eigen::Vector3d::UnitX(), o);
  EXPECT_TRUE(flat.depth.empty());
  EXPECT_FALSE(flat.Occluded(at(0.3, 0.0, 3.0), 0.05));
}

}  // namespace
}  // namespace envrecon
