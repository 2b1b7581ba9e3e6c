// Range sensors other than the tilting SICK, for clouds "from other
// scanners": a pinhole depth camera (organised, Kinect class) and a
// terrestrial laser scanner's spherical scan (TLS class). They give plain
// point grids with per-point ground truth, which tests write as PCD and PLY
// files the way other tools would.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "sim/scene.h"

namespace envrecon::sim {

struct RangeImage {
  int rows = 0, cols = 0;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // the sensor, world frame
  // Row-major rows x cols, world frame; NaN where there is no return.
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3d> true_points;  // noise-free (NaN where none)
  std::vector<int32_t> surface;              // ground-truth surface id, -1 where none
};

struct DepthCameraOptions {
  // Kinect v2 class (time of flight): 512 x 424 pixels, 70.6 x 60 deg.
  int width = 512, height = 424;
  double horizontal_fov_deg = 70.6;
  double min_range_m = 0.5, max_range_m = 4.5;
  // Axial noise of Fankhauser et al., "Kinect v2 for mobile robot
  // navigation: evaluation and modeling", ICAR 2015: sigma_z [mm] =
  // 1.5 - 0.5 z + 0.3 z^2 + 0.1 z^1.5 theta^2 / (pi/2 - theta)^2, z in m,
  // theta the incidence angle; times noise_scale (0: noise-free).
  double noise_scale = 1.0;
  void Check() const;  // throws OptionError
};

// A depth image from a camera looking along world_from_camera's +z (x right,
// y down), as points along each pixel's ray.
RangeImage RenderDepthCamera(const Scene& scene, const Eigen::Isometry3d& world_from_camera,
                             const DepthCameraOptions& options, uint64_t seed);

struct SphericalScanOptions {
  double azimuth_step_deg = 0.25, elevation_step_deg = 0.25;
  double elevation_min_deg = -60, elevation_max_deg = 85;
  double min_range_m = 0.6, max_range_m = 30.0;
  double noise_sigma_m = 0.002;  // ranging noise of a phase-based TLS (a few mm at 10 m)
  void Check() const;            // throws OptionError
};

// A full turn in azimuth about +z at `origin`: rows are elevations, columns azimuths.
RangeImage ScanSpherical(const Scene& scene, const Eigen::Vector3d& origin, const SphericalScanOptions& options,
                         uint64_t seed);

}  // namespace envrecon::sim
