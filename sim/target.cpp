#include "sim/target.h"

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "recon/base/error.h"
#include "recon/base/json_io.h"
#include "recon/calib/camera_file.h"
#include "recon/data/range_word.h"
#include "sim/line_caster.h"
#include "sim/raycaster.h"
#include "sim/scene.h"
#include "sim/simulate.h"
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
      const double theta = o.max_angle_rad * std::sqrt(uni(rng)), phi = 2 * std::numbers::pi * uni(rng);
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

void RangeTargetOptions::Check() const {
  if (distances_m.size() < 2) throw OptionError("range target: at least two distances");
  for (double d : distances_m)
    if (!(d > 0.05 && d < 80)) throw OptionError("range target: distances in (0.05, 80) m, got " + std::to_string(d));
  if (lines < 1 || lines > 1000) throw OptionError("range target: lines in [1, 1000]");
  if (!(max_yaw_rad >= 0 && max_yaw_rad < 0.5)) throw OptionError("range target: max_yaw in [0, 28] deg");
}

std::vector<double> RangeTargetDistances(int count, double max_m) {
  if (count < 2) throw OptionError("range target: at least two distances, got " + std::to_string(count));
  if (!(max_m > 0.5)) throw OptionError("range target: the farthest distance must be above 0.5 m");
  std::vector<double> d;
  // Geometric: a view at d sees the wall from d to d / cos(30 deg) = 1.155 d
  // within the calibration's window, so steps of at most that ratio leave no
  // range between views uncovered.
  for (int i = 0; i < count; ++i) d.push_back(0.5 * std::pow(max_m / 0.5, static_cast<double>(i) / (count - 1)));
  return d;
}

std::vector<RangeTargetView> ScanRangeTarget(const RangeTargetOptions& o, const LaserOptions& laser, double phase,
                                             uint64_t seed, std::vector<std::vector<std::vector<uint16_t>>>* raw) {
  if (raw) raw->clear();
  o.Check();
  laser.Check();
  // The wall: the plane x = 0 facing -x, 200 m wide and 6 m tall, so every
  // beam within the calibration's window hits it.
  Scene sc;
  sc.name = "range_target";
  Material m;
  m.name = "wall";
  m.reflectivity = 0.5;
  sc.materials.push_back(m);
  Object wall;
  wall.name = "wall";
  wall.material = 0;
  wall.shape = PolygonShape{{{0, -100, -3}, {0, 100, -3}, {0, 100, 3}, {0, -100, 3}}};
  sc.objects.push_back(wall);
  const RayCaster caster(sc);
  const ScannerInfo scanner = laser.Scanner();
  LineCaster lines(caster, scanner, TiltInfo{}, laser, phase);
  const std::vector<double> level(static_cast<size_t>(lines.beams()), 0.0);
  std::mt19937_64 rng(seed ^ 0x4A3C9E51ull);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  std::vector<RangeTargetView> out;
  LineMeasurement meas;
  for (double d : o.distances_m) {
    RangeTargetView v;
    v.distance_m = d;
    // The scanner's origin d from the wall; facing it (+x) but for the yaw.
    const Eigen::Isometry3d world_from_robot = MakePose(Eigen::Vector3d(-d, 0, 0), o.max_yaw_rad * uni(rng));
    if (raw) raw->emplace_back();
    for (int k = 0; k < o.lines; ++k) {
      lines.Cast(world_from_robot, level, rng, meas);
      if (raw) raw->back().push_back(meas.raw);
      for (int j = 0; j < lines.beams(); ++j) {
        const DecodedRange r = DecodeRange(meas.raw[static_cast<size_t>(j)], scanner.units);
        if (!r.valid) continue;
        v.angle_rad.push_back(scanner.BeamAngle(j));
        v.range_m.push_back(r.range_m);
      }
    }
    out.push_back(std::move(v));
  }
  return out;
}

RangeCalibration CalibrateSimulatedRange(const LaserOptions& laser, uint64_t seed) {
  RangeTargetOptions to;
  to.distances_m = RangeTargetDistances(laser.range_calibration_distances, laser.range_calibration_max_m);
  const std::vector<RangeTargetView> views = ScanRangeTarget(to, laser, SystematicPhase(seed), seed ^ 0x3A26EC0Aull);
  RangeCalibOptions fo;
  fo.max_valid_range_m = (kFirstErrorCode - 1) * MetresPerCount(laser.units);
  return FitRangeCorrection(views, fo);
}

TargetViews WriteTargetPhotographs(const TargetOptions& to, const CameraOptions& co, uint64_t seed,
                                   const std::filesystem::path& dir) {
  to.Check();
  co.Check();
  const TargetViews tv = RenderTarget(to, co.camera, co.noise, co.supersample, seed);
  std::filesystem::create_directories(dir);
  std::vector<TargetPhotograph> photographs;
  for (size_t v = 0; v < tv.images.size(); ++v) {
    char name[32];
    std::snprintf(name, sizeof name, "view_%02zu.png", v);
    WriteImage(dir / name, tv.images[v]);
    photographs.push_back({name, tv.camera_from_target[v]});
  }
  WriteFileAtomic(dir / "true_camera.yaml", TrueCameraFile(co.camera, to.cols, to.rows, to.square_m * 1000.0, seed, photographs));
  return tv;
}

}  // namespace envrecon::sim
