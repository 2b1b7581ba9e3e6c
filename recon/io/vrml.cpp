#include "recon/io/vrml.h"

#include <cmath>

#include "recon/base/json_io.h"
#include "recon/base/text_io.h"

namespace envrecon {
namespace {

void AppendPoint(std::string& out, const Eigen::Vector3d& p) {
  AppendDouble(out, std::round(p.x() * 1e4) / 1e4);
  out += ' ';
  AppendDouble(out, std::round(p.y() * 1e4) / 1e4);
  out += ' ';
  AppendDouble(out, std::round(p.z() * 1e4) / 1e4);
  out += ",\n";
}

}  // namespace

Eigen::Vector3d PlaneColour(size_t id) {
  const double h = std::fmod(0.13 + 0.618033988749895 * static_cast<double>(id), 1.0) * 6.0;
  const double x = 1.0 - std::abs(std::fmod(h, 2.0) - 1.0);
  Eigen::Vector3d c;
  switch (static_cast<int>(h)) {
    case 0: c = {1, x, 0}; break;
    case 1: c = {x, 1, 0}; break;
    case 2: c = {0, 1, x}; break;
    case 3: c = {0, x, 1}; break;
    case 4: c = {x, 0, 1}; break;
    default: c = {1, 0, x}; break;
  }
  return 0.35 + 0.55 * c.array();
}


std::string ModelToVrml(const std::vector<PlaneRegions>& planes, const std::vector<ModelTexture>& textures,
                        const std::vector<ModelObject>& objects) {
  std::string out = "#VRML V2.0 utf8\n# envrecon model: plane regions (faces) and their contours (lines)\n";
  for (size_t p = 0; p < planes.size(); ++p) {
    const Eigen::Vector3d c = PlaneColour(p);
    for (size_t r = 0; r < planes[p].regions.size(); ++r) {
      const PlaneRegion& reg = planes[p].regions[r];
      if (reg.mesh_triangles.empty()) continue;
      const PlaneTexture* tex = p < textures.size() ? textures[p].texture : nullptr;
      out += "DEF plane" + std::to_string(p) + "_region" + std::to_string(r) + " Shape {\n";
      if (tex) {
        out += "  appearance Appearance {\n    material Material { diffuseColor 1 1 1 }\n";
        out += "    texture ImageTexture { url \"" + textures[p].url + "\" repeatS FALSE repeatT FALSE }\n  }\n";
      } else {
        out += "  appearance Appearance { material Material { diffuseColor ";
        out += FormatDouble(c.x()) + " " + FormatDouble(c.y()) + " " + FormatDouble(c.z()) + " } }\n";
      }
      out += "  geometry IndexedFaceSet {\n    solid FALSE\n    coord Coordinate { point [\n";
      for (const auto& v : reg.mesh_vertices) AppendPoint(out, v);
      out += "    ] }\n";
      if (tex) {
        // VRML's t runs up the image; ours down.
        out += "    texCoord TextureCoordinate { point [\n";
        for (const auto& v : reg.mesh_vertices) {
          const Eigen::Vector2d st = tex->St(v);
          AppendDouble(out, std::round(st.x() * 1e6) / 1e6);
          out += ' ';
          AppendDouble(out, std::round((1 - st.y()) * 1e6) / 1e6);
          out += ",\n";
        }
        out += "    ] }\n";
      }
      out += "    coordIndex [\n";
      for (const auto& t : reg.mesh_triangles) {
        AppendInt(out, t[0]); out += ' ';
        AppendInt(out, t[1]); out += ' ';
        AppendInt(out, t[2]); out += " -1,\n";
      }
      out += "    ]\n  }\n}\n";
      // Contours: the outer ring and the holes, closed.
      out += "Shape {\n  appearance Appearance { material Material { emissiveColor 0 0 0 } }\n";
      out += "  geometry IndexedLineSet {\n    coord Coordinate { point [\n";
      std::string index;
      int base = 0;
      auto ring = [&](const std::vector<Eigen::Vector3d>& pts) {
        for (const auto& v : pts) AppendPoint(out, v);
        for (size_t k = 0; k < pts.size(); ++k) {
          AppendInt(index, base + static_cast<int>(k));
          index += ' ';
        }
        AppendInt(index, base);
        index += " -1,\n";
        base += static_cast<int>(pts.size());
      };
      ring(reg.outer);
      for (const auto& h : reg.holes) ring(h);
      out += "    ] }\n    coordIndex [\n" + index + "    ]\n  }\n}\n";
    }
  }
  for (const ModelObject& o : objects) {
    if (o.triangles.empty()) continue;
    const bool tex = !o.corner_st.empty();
    out += "DEF " + o.name + " Shape {\n";
    if (tex) {
      out += "  appearance Appearance {\n    material Material { diffuseColor 1 1 1 }\n";
      out += "    texture ImageTexture { url \"" + o.url + "\" repeatS TRUE repeatT FALSE }\n  }\n";
    } else {
      out += "  appearance Appearance { material Material { diffuseColor ";
      out += FormatDouble(o.colour.x()) + " " + FormatDouble(o.colour.y()) + " " + FormatDouble(o.colour.z()) + " } }\n";
    }
    out += "  geometry IndexedFaceSet {\n    solid FALSE\n    coord Coordinate { point [\n";
    for (const auto& v : o.vertices) AppendPoint(out, v);
    out += "    ] }\n";
    if (tex) {
      out += "    texCoord TextureCoordinate { point [\n";
      for (const auto& st : o.corner_st) {
        AppendDouble(out, std::round(st.x() * 1e6) / 1e6);
        out += ' ';
        AppendDouble(out, std::round((1 - st.y()) * 1e6) / 1e6);
        out += ",\n";
      }
      out += "    ] }\n    texCoordIndex [\n";
      for (size_t t = 0; t < o.triangles.size(); ++t) {
        for (int k = 0; k < 3; ++k) AppendInt(out, static_cast<int>(3 * t + k)), out += ' ';
        out += "-1,\n";
      }
      out += "    ]\n";
    }
    out += "    coordIndex [\n";
    for (const auto& t : o.triangles) {
      for (int k = 0; k < 3; ++k) AppendInt(out, t[k]), out += ' ';
      out += "-1,\n";
    }
    out += "    ]\n  }\n}\n";
  }
  return out;
}

void WriteVrml(const std::filesystem::path& path, const std::vector<PlaneRegions>& planes,
               const std::vector<ModelTexture>& textures, const std::vector<ModelObject>& objects) {
  WriteFileAtomic(path, ModelToVrml(planes, textures, objects));
}

void WriteObj(const std::filesystem::path& path, const std::vector<PlaneRegions>& planes,
              const std::vector<ModelTexture>& textures, const std::vector<ModelObject>& objects) {
  const std::string mtl_name = path.stem().string() + ".mtl";
  std::string obj = "# envrecon model: plane regions\nmtllib " + mtl_name + "\n", mtl = "# envrecon materials\n";
  long long v_base = 1, vt_base = 1;
  for (size_t p = 0; p < planes.size(); ++p) {
    const PlaneTexture* tex = p < textures.size() ? textures[p].texture : nullptr;
    const std::string material = "plane" + std::to_string(p);
    const Eigen::Vector3d c = tex ? Eigen::Vector3d::Ones() : PlaneColour(p);
    mtl += "newmtl " + material + "\nKa 0 0 0\nKd " + FormatDouble(c.x()) + " " + FormatDouble(c.y()) + " " + FormatDouble(c.z()) +
           "\nKs 0 0 0\nillum 1\n";
    if (tex) mtl += "map_Kd " + textures[p].url + "\n";
    mtl += "\n";
    for (size_t r = 0; r < planes[p].regions.size(); ++r) {
      const PlaneRegion& reg = planes[p].regions[r];
      if (reg.mesh_triangles.empty()) continue;
      obj += "o plane" + std::to_string(p) + "_region" + std::to_string(r) + "\nusemtl " + material + "\n";
      for (const auto& v : reg.mesh_vertices) {
        obj += "v ";
        AppendPoint(obj, v);
        obj.erase(obj.size() - 2);  // AppendPoint ends with ",\n"
        obj += "\n";
      }
      if (tex)
        for (const auto& v : reg.mesh_vertices) {
          const Eigen::Vector2d st = tex->St(v);  // OBJ's v runs up the image
          obj += "vt " + FormatDouble(std::round(st.x() * 1e6) / 1e6) + " " + FormatDouble(std::round((1 - st.y()) * 1e6) / 1e6) + "\n";
        }
      for (const auto& t : reg.mesh_triangles) {
        obj += "f";
        for (int k = 0; k < 3; ++k) {
          obj += ' ' + std::to_string(v_base + t[k]);
          if (tex) obj += '/' + std::to_string(vt_base + t[k]);
        }
        obj += "\n";
      }
      v_base += static_cast<long long>(reg.mesh_vertices.size());
      if (tex) vt_base += static_cast<long long>(reg.mesh_vertices.size());
    }
  }
  for (const ModelObject& o : objects) {
    if (o.triangles.empty()) continue;
    const bool tex = !o.corner_st.empty();
    const Eigen::Vector3d c = tex ? Eigen::Vector3d::Ones() : o.colour;
    mtl += "newmtl " + o.name + "\nKa 0 0 0\nKd " + FormatDouble(c.x()) + " " + FormatDouble(c.y()) + " " + FormatDouble(c.z()) +
           "\nKs 0 0 0\nillum 1\n";
    if (tex) mtl += "map_Kd " + o.url + "\n";
    mtl += "\n";
    obj += "o " + o.name + "\nusemtl " + o.name + "\n";
    for (const auto& v : o.vertices) {
      obj += "v ";
      AppendPoint(obj, v);
      obj.erase(obj.size() - 2);
      obj += "\n";
    }
    for (const auto& st : o.corner_st)
      obj += "vt " + FormatDouble(std::round(st.x() * 1e6) / 1e6) + " " + FormatDouble(std::round((1 - st.y()) * 1e6) / 1e6) + "\n";
    for (size_t t = 0; t < o.triangles.size(); ++t) {
      obj += "f";
      for (int k = 0; k < 3; ++k) {
        obj += ' ' + std::to_string(v_base + o.triangles[t][k]);
        if (tex) obj += '/' + std::to_string(vt_base + static_cast<long long>(3 * t + k));
      }
      obj += "\n";
    }
    v_base += static_cast<long long>(o.vertices.size());
    if (tex) vt_base += static_cast<long long>(o.corner_st.size());
  }
  WriteFileAtomic(path.parent_path() / mtl_name, mtl);
  WriteFileAtomic(path, obj);
}

}  // namespace envrecon
