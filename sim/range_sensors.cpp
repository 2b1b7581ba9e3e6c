#include "sim/range_sensors.h"

#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include "recon/base/error.h"
#include "sim/raycaster.h"

namespace envrecon::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

RangeImage Cast(const Scene& scene, const Eigen::Vector3d& origin, int rows, int cols, double min_range,
                double max_range, uint64_t seed, auto direction, auto sigma_of) {
  if (rows <= 0 || cols <= 0 || static_cast<long long>(rows) * cols > (1ll << 26))
    throw OptionError("range sensor: rows and columns must be positive, at most 2^26 rays");
  const RayCaster caster(scene);
  RangeImage img;
  img.rows = rows, img.cols = cols, img.origin = origin;
  const size_t n = static_cast<size_t>(rows) * cols;
  const Eigen::Vector3d none = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  img.points.assign(n, none);
  img.true_points.assign(n, none);
  img.surface.assign(n, -1);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const Eigen::Vector3d dir = direction(r, c);  // unit
      const RayHit h = caster.Cast(origin, dir, max_range);
      const double e = gauss(rng);  // drawn for every ray: the noise does not depend on what was hit before
      if (!h.hit || h.t < min_range) continue;
      const size_t i = static_cast<size_t>(r) * cols + c;
      img.true_points[i] = origin + h.t * dir;
      img.points[i] = origin + (h.t + sigma_of(h, dir) * e) * dir;
      img.surface[i] = h.surface;
    }
  return img;
}

}  // namespace

void DepthCameraOptions::Check() const {
  if (width < 1 || height < 1 || width > 8192 || height > 8192) throw OptionError("depth camera: 1 to 8192 pixels each way");
  if (!(horizontal_fov_deg > 0 && horizontal_fov_deg < 170) || !(min_range_m >= 0 && max_range_m > min_range_m) ||
      !(noise_scale >= 0) || !std::isfinite(max_range_m) || !std::isfinite(noise_scale))
    throw OptionError("depth camera: field of view in (0, 170) deg, 0 <= min range < max range, noise >= 0");
}

void SphericalScanOptions::Check() const {
  if (!(azimuth_step_deg >= 0.01) || !(elevation_step_deg >= 0.01) || !(elevation_max_deg > elevation_min_deg) ||
      !(elevation_min_deg >= -90 && elevation_max_deg <= 90) || !(noise_sigma_m >= 0) || !std::isfinite(noise_sigma_m) ||
      !(min_range_m >= 0 && max_range_m > min_range_m) || !std::isfinite(max_range_m))
    throw OptionError("spherical scan: steps of at least 0.01 deg, -90 <= elevation min < max <= 90, noise >= 0, ranges ordered");
}

RangeImage RenderDepthCamera(const Scene& scene, const Eigen::Isometry3d& world_from_camera,
                             const DepthCameraOptions& o, uint64_t seed) {
  o.Check();
  const double f = 0.5 * o.width / std::tan(0.5 * o.horizontal_fov_deg * kDeg);
  const double cx = 0.5 * (o.width - 1), cy = 0.5 * (o.height - 1);
  const Eigen::Matrix3d rot = world_from_camera.linear();
  return Cast(
      scene, world_from_camera.translation(), o.height, o.width, o.min_range_m, o.max_range_m, seed,
      [&](int r, int c) { return (rot * Eigen::Vector3d((c - cx) / f, (r - cy) / f, 1.0)).normalized().eval(); },
      // The noise is on depth z = t cos(angle off the axis): along the ray it is sigma_z / cos.
      [&](const RayHit& h, const Eigen::Vector3d& dir) {
        const double cos_axis = std::abs(dir.dot(rot.col(2)));
        const double z = h.t * cos_axis;
        const double theta = std::min(std::acos(std::min(1.0, std::abs(h.normal.dot(dir)))), 1.5);
        const double q = theta / (0.5 * std::numbers::pi - theta);
        const double sigma_z = 1e-3 * (1.5 - 0.5 * z + 0.3 * z * z + 0.1 * std::pow(z, 1.5) * q * q);
        return o.noise_scale * sigma_z / std::max(cos_axis, 1e-6);
      });
}

RangeImage ScanSpherical(const Scene& scene, const Eigen::Vector3d& origin, const SphericalScanOptions& o, uint64_t seed) {
  o.Check();
  const int rows = static_cast<int>(std::floor((o.elevation_max_deg - o.elevation_min_deg) / o.elevation_step_deg)) + 1;
  const int cols = static_cast<int>(std::lround(360.0 / o.azimuth_step_deg));
  return Cast(
      scene, origin, rows, cols, o.min_range_m, o.max_range_m, seed,
      [&](int r, int c) {
        const double el = (o.elevation_max_deg - r * o.elevation_step_deg) * kDeg, az = c * o.azimuth_step_deg * kDeg;
        return Eigen::Vector3d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
      },
      [&](const RayHit&, const Eigen::Vector3d&) { return o.noise_sigma_m; });
}

}  // namespace envrecon::sim
