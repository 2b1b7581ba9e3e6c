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

// A free-form object's mesh, or the part of it one station's spherical
// mosaic textures: triangles on its vertices, and with a texture, the
// texture coordinates of each triangle's corners (3 per triangle, s across
// and t down the image, t may run past 1 or s past [0, 1] where the
// mosaic's image wraps: textures repeat).
struct ModelObject {
  std::string name;
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  std::vector<Eigen::Vector2d> corner_st;  // empty: the flat colour
  std::string url;                         // the texture, relative to the model
  Eigen::Vector3d colour = Eigen::Vector3d(0.7, 0.7, 0.7);
};

// With `textures` (one per plane, or empty), textured regions get an
// ImageTexture and a TextureCoordinate per vertex.
// Each plane's colour in the models and the report's pictures: distinct and
// stable (golden-ratio hue steps), linear RGB in [0.35, 0.9].
Eigen::Vector3d PlaneColour(size_t id);

// `objects` follow the planes, each an IndexedFaceSet (with its
// ImageTexture and TextureCoordinate where it has a texture).
std::string ModelToVrml(const std::vector<PlaneRegions>& planes, const std::vector<ModelTexture>& textures = {},
                        const std::vector<ModelObject>& objects = {});
void WriteVrml(const std::filesystem::path& path, const std::vector<PlaneRegions>& planes,
               const std::vector<ModelTexture>& textures = {}, const std::vector<ModelObject>& objects = {});

// Wavefront OBJ with its MTL beside it (NAME.mtl): one object per region,
// texture coordinates and map_Kd where the plane has a texture.
void WriteObj(const std::filesystem::path& path, const std::vector<PlaneRegions>& planes,
              const std::vector<ModelTexture>& textures = {}, const std::vector<ModelObject>& objects = {});

}  // namespace envrecon
