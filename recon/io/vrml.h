// The model in VRML 2.0 (as the paper codes it): plane regions as
// IndexedFaceSet, their contours as IndexedLineSet.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "recon/geometry/regions.h"
#include "recon/texture/texture.h"

namespace envrecon {

// Per plane its texture and the texture file's path relative to the model
// (texture null: the plane keeps its flat colour).
struct ModelTexture {
  const PlaneTexture* texture = nullptr;
  std::string url;
};

// With `textures` (one per plane, or empty), textured regions get an
// ImageTexture and a TextureCoordinate per vertex.
// Each plane's colour in the models and the report's pictures: distinct and
// stable (golden-ratio hue steps), linear RGB in [0.35, 0.9].
Eigen::Vector3d PlaneColour(size_t id);

std::string ModelToVrml(const std::vector<PlaneRegions>& planes, const std::vector<ModelTexture>& textures = {});
void WriteVrml(const std::filesystem::path& path, const std::vector<PlaneRegions>& planes,
               const std::vector<ModelTexture>& textures = {});

// Wavefront OBJ with its MTL beside it (NAME.mtl): one object per region,
// texture coordinates and map_Kd where the plane has a texture.
void WriteObj(const std::filesystem::path& path, const std::vector<PlaneRegions>& planes,
              const std::vector<ModelTexture>& textures = {});

}  // namespace envrecon
