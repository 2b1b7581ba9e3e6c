#include "sim/target.h"

#include <cmath>
#include <random>

#include "recon/error.h"
#include "sim/scene.h"
#include "sim/texture.h"

namespace envrecon::sim {

void TargetOptions::Check() const {
  if (cols < 3 || rows < 3 || cols > 60 || rows > 60) throw OptionError("target: cols and rows (inner corners) in [3, 60]");
  for (double v : {square_m, min_distance_m, max_distance_m, max_angle_rad, margin_px})
    if (!std::isfinite(v) || v < 0) throw OptionError("target options must be finite and not negative");
  if (square_m <= 0 || min_distance_m <= 0 || max_distance_m < min_distance_m)
    throw OptionError("target: need square_m > 0 and 0 < min_distance_m <= max_distance_m");
  if (max_angle_rad > 1.3) throw OptionError("target: max_angle_deg at most 75");
  if (views < 1 || views > 500) throw OptionError("target: views in [1, 500]");
}

namespace {

// The board in the target frame: inner corner (c, r) at (c s, r s, 0); the
// texture's squares with their white margin around them.
Scene TargetScene(const TargetOptions& o) {
  const int w = o.cols + 3, h = o.rows + 3;  // squares across, margin included
  const double s = o.square_m;
  Scene sc;
  sc.name = "calibration_target";
  Material m;
  m.name = "target";
  m.color = Eigen::Vector3d::Ones();
  TextureMap t;
  t.pattern = "checkerboard";
  t.pixels = Eigen::Vector2i(kCheckerSquarePx * w, kCheckerSquarePx * h);
  t.origin = Eigen::Vector3d(-2 * s, -2 * s, 0);
  t.u_axis = Eigen::Vector3d::UnitX();
  t.v_axis = Eigen::Vector3d::UnitY();
  t.size_m = Eigen::Vector2d(w * s, h * s);
  m.texture = t;
  sc.materials.push_back(m);
  Object board;
  board.name = "board";
  board.material = 0;
  const double x0 = -2 * s, y0 = -2 * s, x1 = (w - 2) * s, y1 = (h - 2) * s;
  board.shape = PolygonShape{{{x0, y0, 0}, {x1, y0, 0}, {x1, y1, 0}, {x0, y1, 0}}};
  sc.objects.push_back(board);
  return sc;
}

}  // namespace

TargetViews RenderTarget(const TargetOptions& o, const PinholeCamera& camera, const WebcamNoise& noise, int supersample,
                         uint64_t seed) {
  o.Check();
  camera.Check();
  noise.Check();
  TargetViews out;
  for (int r = 0; r < o.rows; ++r)
    for (int c = 0; c < o.cols; ++c) out.corners_in_target.emplace_back(c * o.square_m, r * o.square_m, 0.0);
  const Scene scene = TargetScene(o);
  const Webcam webcam(scene, camera, supersample);
  std::mt19937_64 rng(seed ^ 0x7A26E7ull);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const Eigen::Vector3d centre((o.cols - 1) * o.square_m / 2, (o.rows - 1) * o.square_m / 2, 0);
  for (int v = 0; v < o.views; ++v) {
    Eigen::Isometry3d world_from_camera;
    bool ok = false;
    for (int attempt = 0; attempt < 2000 && !ok; ++attempt) {
      // A direction off the board's normal (the camera on the -z side), a
      // distance, a look point near the centre, a roll.
      const double theta = o.max_angle_rad * std::sqrt(uni(rng)), phi = 2 * 3.14159265358979323846 * uni(rng);
      const Eigen::Vector3d dir(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), -std::cos(theta));
      const double dist = o.min_distance_m + (o.max_distance_m - o.min_distance_m) * uni(rng);
      const Eigen::Vector3d pos = centre + dist * dir;
      const Eigen::Vector3d look = centre + Eigen::Vector3d((uni(rng) - 0.5) * 4 * o.square_m, (uni(rng) - 0.5) * 4 * o.square_m, 0);
      const Eigen::Vector3d z = (look - pos).normalized();
      const Eigen::Vector3d x = Eigen::Vector3d::UnitY().cross(z).normalized();
      const Eigen::Vector3d y = z.cross(x);
      Eigen::Matrix3d R;
      R << x, y, z;
      const double roll = (uni(rng) - 0.5) * 0.8;
      world_from_camera = Eigen::Isometry3d::Identity();
      world_from_camera.linear() = R * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      world_from_camera.translation() = pos;
      ok = true;
      const Eigen::Isometry3d camera_from_world = world_from_camera.inverse();
      for (const Eigen::Vector3d& p : out.corners_in_target) {
        Eigen::Vector2d px;
        if (!camera.Project(camera_from_world * p, px) || px.x() < o.margin_px || px.y() < o.margin_px ||
            px.x() > camera.width - 1 - o.margin_px || px.y() > camera.height - 1 - o.margin_px) {
          ok = false;
          break;
        }
      }
    }
    if (!ok) throw OptionError("target: no pose keeps the whole board in view (board too large for the camera?)");
    const double gain = 0.9 + 0.1 * uni(rng);
    out.images.push_back(Expose(webcam.Render(world_from_camera, gain), noise, seed * 1000 + static_cast<uint64_t>(v)));
    out.camera_from_target.push_back(world_from_camera.inverse());
  }
  return out;
}

}  // namespace envrecon::sim
