// The virtual webcam: the scene rendered offscreen through OSMesa (Mesa's
// software OpenGL) with its textures, through OpenCV's pinhole model with
// radial distortion k1, k2 applied exactly as recon/data/camera.h defines it.
//
// Pixel values are linear: gain x albedo (sim/texture.h) with no shading, then
// sensor noise and 8-bit quantisation (Expose). The scene is drawn once on
// an undistorted canvas `supersample` times finer than the image, averaged
// down, and resampled through the distortion map, so the image is what a
// lens with that distortion forms, anti-aliased.
#pragma once

#include <Eigen/Geometry>
#include <memory>

#include "recon/data/camera.h"
#include "recon/io/image_io.h"
#include "sim/scene.h"

namespace envrecon::sim {

struct WebcamNoise {
  double sigma = 1.5 / 255.0;   // Gaussian sensor noise, 1 sigma, in [0, 1] units
  void Check() const;
};

// Holds an OSMesa context with the scene uploaded: build once, render many
// frames, from one thread at a time.
class Webcam {
 public:
  Webcam(const Scene& scene, const PinholeCamera& camera, int supersample = 2);
  ~Webcam();
  Webcam(const Webcam&) = delete;
  Webcam& operator=(const Webcam&) = delete;
  // gain x albedo as the camera at `world_from_camera` (optical frame: x
  // right, y down, z forward) sees it, RGB float, noise-free.
  // With `depth`, the same draw's depth too (as RenderDepth's).
  ImageF Render(const Eigen::Isometry3d& world_from_camera, double gain = 1.0, ImageF* depth = nullptr) const;
  // The same view's depth along the optical axis (m, camera frame z) of the
  // nearest surface at each pixel, one channel; 0 where nothing is.
  ImageF RenderDepth(const Eigen::Isometry3d& world_from_camera) const;
  const PinholeCamera& camera() const { return camera_; }

 private:
  static constexpr double kNear = 0.02, kFar = 200.0;  // the frustum's clipping planes, m
  void Draw(const Eigen::Isometry3d& world_from_camera) const;  // the scene into the context's buffers
  ImageF ReadDepth() const;                                      // the last draw's depth, as RenderDepth gives it
  struct Impl;
  PinholeCamera camera_;
  std::unique_ptr<Impl> impl_;
};

// Sensor noise and 8-bit quantisation, seeded.
Image8 Expose(const ImageF& image, const WebcamNoise& noise, uint64_t seed);

}  // namespace envrecon::sim
