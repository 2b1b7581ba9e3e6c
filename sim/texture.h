// Scene textures: the albedo the webcam sees, from an image file (read
// through OpenImageIO) or a seeded procedural pattern, mapped in world
// space by the material's TextureMap (docs/scenes.md). Albedo = the
// material's colour x the texture, linear RGB in [0, 1].
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "recon/io/image_io.h"
#include "sim/scene.h"

namespace envrecon::sim {

// A procedural pattern: "plaster" (soft mottling), "tiles" (square tiles
// with grout and per-tile tone), "posters" (coloured sheets and discs on a
// mottled wall), "wood" (grain stripes); the texture atlases of the meshes
// of sim/furniture.h: "chair", "plant_pot", "rounded_box". Width x height
// pixels, seeded.
// "checkerboard": black squares on white, kCheckerSquarePx a square, a white
// margin one square wide (width and height multiples of it; a calibration target).
inline constexpr int kCheckerSquarePx = 64;
ImageF MakePattern(const std::string& kind, uint64_t seed, int width, int height);
bool IsPatternKind(const std::string& kind);

// Bilinear sample at texture coordinates (s, t) in [0, 1) that repeat:
// s along the image's x (columns), t along its y (rows, top row at t = 0).
Eigen::Vector3d SampleRepeat(const ImageF& image, double s, double t);

// Per material its texture image (empty when it has none), loaded or made
// once.
class SceneTextures {
 public:
  explicit SceneTextures(const Scene& scene);
  const ImageF& Image(int material) const { return images_[material]; }
  // Texture coordinates (s, t) of a world point under material m's map.
  Eigen::Vector2d Coordinates(int material, const Eigen::Vector3d& p_in_world) const;
  // The albedo at a world point of a surface with material m; with
  // `footprint_m` > 0, the mean over a square of that side on the surface
  // (4 x 4 samples), as a camera pixel or a texel of that size sees it.
  Eigen::Vector3d Albedo(int material, const Eigen::Vector3d& p_in_world, double footprint_m = 0.0) const;

 private:
  const Scene* scene_;
  std::vector<ImageF> images_;
};

}  // namespace envrecon::sim
