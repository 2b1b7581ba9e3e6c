#include "recon/io/gltf.h"

#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#define TINYGLTF_NO_INCLUDE_STB_IMAGE
#define TINYGLTF_NO_INCLUDE_STB_IMAGE_WRITE
#define TINYGLTF_IMPLEMENTATION
#include <tiny_gltf.h>

#include <cstring>
#include <map>
#include <fstream>
#include <sstream>
#include <system_error>

#include "recon/base/error.h"

namespace envrecon {
namespace {

// (recon/base/json_io.h's file helpers would pull a second nlohmann::json into
// this file beside tinygltf's, with other visibility.)
std::string ReadBytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw InputError(p.string() + ": cannot read");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Appends raw bytes to the single buffer as a view; returns the view's index.
int AddView(tinygltf::Model& m, const void* data, size_t bytes, int target) {
  auto& buf = m.buffers[0].data;
  while (buf.size() % 4) buf.push_back(0);  // glTF: views aligned to 4 bytes
  tinygltf::BufferView v;
  v.buffer = 0;
  v.byteOffset = buf.size();
  v.byteLength = bytes;
  if (target) v.target = target;
  const auto* p = static_cast<const unsigned char*>(data);
  buf.insert(buf.end(), p, p + bytes);
  m.bufferViews.push_back(v);
  return static_cast<int>(m.bufferViews.size()) - 1;
}

int AddAccessor(tinygltf::Model& m, int view, int component, int type, size_t count, std::vector<double> lo = {},
                std::vector<double> hi = {}) {
  tinygltf::Accessor a;
  a.bufferView = view;
  a.componentType = component;
  a.type = type;
  a.count = count;
  a.minValues = std::move(lo);
  a.maxValues = std::move(hi);
  m.accessors.push_back(a);
  return static_cast<int>(m.accessors.size()) - 1;
}

}  // namespace

void WriteGlb(const std::filesystem::path& path, const std::vector<PlaneRegions>& planes,
              const std::vector<ModelTexture>& textures, const std::vector<ModelObject>& objects) {
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.asset.generator = "envrecon";
  m.buffers.emplace_back();
  tinygltf::Node root;
  root.name = "envrecon_model";
  root.rotation = {-0.70710678118654752, 0.0, 0.0, 0.70710678118654752};  // z-up to glTF's y-up
  m.samplers.emplace_back();
  m.samplers[0].magFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
  m.samplers[0].minFilter = TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_LINEAR;
  m.samplers[0].wrapS = m.samplers[0].wrapT = TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE;
  m.samplers.push_back(m.samplers[0]);  // the spherical mosaics wrap around in s
  m.samplers[1].wrapS = TINYGLTF_TEXTURE_WRAP_REPEAT;
  std::map<std::string, int> texture_of;  // url -> texture (a mosaic shared by several objects is embedded once)
  // One mesh: positions, texture coordinates (or none), triangles.
  auto add_mesh = [&](const std::string& name, const std::vector<float>& pos, const std::vector<float>& uv,
                      const std::vector<uint32_t>& idx, const std::string& url, const Eigen::Vector3d& colour, int sampler) {
    std::vector<double> lo(3, 1e300), hi(3, -1e300);
    for (size_t i = 0; i < pos.size(); ++i) lo[i % 3] = std::min(lo[i % 3], double(pos[i])), hi[i % 3] = std::max(hi[i % 3], double(pos[i]));
    tinygltf::Material mat;
    mat.name = name;
    mat.doubleSided = true;
    mat.pbrMetallicRoughness.metallicFactor = 0.0;
    mat.pbrMetallicRoughness.roughnessFactor = 1.0;
    if (!uv.empty()) {
      auto [it, fresh] = texture_of.try_emplace(url, 0);
      if (fresh) {
        const std::string png = ReadBytes(path.parent_path() / url);
        tinygltf::Image img;
        img.name = url;
        img.mimeType = "image/png";
        img.bufferView = AddView(m, png.data(), png.size(), 0);
        m.images.push_back(img);
        tinygltf::Texture t;
        t.sampler = sampler;
        t.source = static_cast<int>(m.images.size()) - 1;
        m.textures.push_back(t);
        it->second = static_cast<int>(m.textures.size()) - 1;
      }
      mat.pbrMetallicRoughness.baseColorTexture.index = it->second;
      mat.alphaMode = "MASK";  // unseen texels (alpha 0) are holes, not black
    } else {
      mat.pbrMetallicRoughness.baseColorFactor = {colour.x(), colour.y(), colour.z(), 1.0};
    }
    m.materials.push_back(mat);
    tinygltf::Primitive prim;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    prim.material = static_cast<int>(m.materials.size()) - 1;
    prim.attributes["POSITION"] = AddAccessor(m, AddView(m, pos.data(), pos.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                                              TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, pos.size() / 3, lo, hi);
    if (!uv.empty())
      prim.attributes["TEXCOORD_0"] = AddAccessor(m, AddView(m, uv.data(), uv.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER),
                                                  TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC2, uv.size() / 2);
    prim.indices = AddAccessor(m, AddView(m, idx.data(), idx.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
                               TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, idx.size());
    tinygltf::Mesh mesh;
    mesh.name = name;
    mesh.primitives.push_back(prim);
    m.meshes.push_back(mesh);
    tinygltf::Node node;
    node.name = name;
    node.mesh = static_cast<int>(m.meshes.size()) - 1;
    m.nodes.push_back(node);
    root.children.push_back(static_cast<int>(m.nodes.size()) - 1);
  };
  for (size_t p = 0; p < planes.size(); ++p) {
    std::vector<float> pos, uv;
    std::vector<uint32_t> idx;
    const PlaneTexture* tex = p < textures.size() ? textures[p].texture : nullptr;
    for (const PlaneRegion& r : planes[p].regions) {
      const uint32_t base = static_cast<uint32_t>(pos.size() / 3);
      for (const auto& v : r.mesh_vertices) {
        for (int k = 0; k < 3; ++k) pos.push_back(static_cast<float>(v[k]));
        if (tex) {
          const Eigen::Vector2d st = tex->St(v);  // glTF's t runs down the image, as ours
          uv.push_back(static_cast<float>(st.x()));
          uv.push_back(static_cast<float>(st.y()));
        }
      }
      for (const auto& t : r.mesh_triangles)
        for (int k = 0; k < 3; ++k) idx.push_back(base + static_cast<uint32_t>(t[k]));
    }
    if (idx.empty()) continue;
    add_mesh("plane" + std::to_string(p), pos, uv, idx, tex ? textures[p].url : "", PlaneColour(p), 0);
  }
  for (const ModelObject& o : objects) {
    if (o.triangles.empty()) continue;
    std::vector<float> pos, uv;
    std::vector<uint32_t> idx;
    const bool tex = !o.corner_st.empty();
    if (tex) {  // a vertex per corner: each corner has its own texture coordinate
      for (size_t t = 0; t < o.triangles.size(); ++t)
        for (int k = 0; k < 3; ++k) {
          for (int c = 0; c < 3; ++c) pos.push_back(static_cast<float>(o.vertices[o.triangles[t][k]][c]));
          uv.push_back(static_cast<float>(o.corner_st[3 * t + k].x()));
          uv.push_back(static_cast<float>(o.corner_st[3 * t + k].y()));
          idx.push_back(static_cast<uint32_t>(3 * t + k));
        }
    } else {
      for (const auto& v : o.vertices)
        for (int c = 0; c < 3; ++c) pos.push_back(static_cast<float>(v[c]));
      for (const auto& t : o.triangles)
        for (int k = 0; k < 3; ++k) idx.push_back(static_cast<uint32_t>(t[k]));
    }
    add_mesh(o.name, pos, uv, idx, o.url, o.colour, 1);
  }
  m.nodes.push_back(root);
  tinygltf::Scene scene;
  scene.nodes.push_back(static_cast<int>(m.nodes.size()) - 1);
  m.scenes.push_back(scene);
  m.defaultScene = 0;
  std::ostringstream out;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&m, out, false, true))
    throw InputError(path.string() + ": tinygltf could not serialise the model");
  const std::filesystem::path tmp = path.parent_path() / (".tmp." + path.filename().string());
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    f << out.str();
    if (!f.flush()) throw InputError(path.string() + ": cannot write");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw InputError(path.string() + ": cannot write (" + ec.message() + ")");
}

}  // namespace envrecon
