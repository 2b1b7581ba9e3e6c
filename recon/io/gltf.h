// The model as glTF 2.0 binary (.glb, through tinygltf): one mesh per plane
// (its regions' triangles), textures embedded as PNG, so Blender, MeshLab and
// web viewers open it. glTF is y-up: a root node turns our z-up world.
#pragma once

#include <filesystem>
#include <vector>

#include "recon/io/vrml.h"

namespace envrecon {

// `textures[p].url` must name a PNG file, relative to `path`'s folder,
// already written (its bytes are embedded). InputError if it cannot write.
void WriteGlb(const std::filesystem::path& path, const std::vector<PlaneRegions>& planes,
              const std::vector<ModelTexture>& textures = {}, const std::vector<ModelObject>& objects = {});

}  // namespace envrecon
