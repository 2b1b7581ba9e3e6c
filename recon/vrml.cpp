#include "recon/vrml.h"

#include <cmath>

#include "recon/json_io.h"
#include "recon/text_io.h"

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

// Distinct, stable colours per plane (golden-ratio hue steps).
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

}  // namespace

std::string ModelToVrml(const std::vector<PlaneRegions>& planes) {
  std::string out = "#VRML V2.0 utf8\n# envrecon model: plane regions (faces) and their contours (lines)\n";
  for (size_t p = 0; p < planes.size(); ++p) {
    const Eigen::Vector3d c = PlaneColour(p);
    for (size_t r = 0; r < planes[p].regions.size(); ++r) {
      const PlaneRegion& reg = planes[p].regions[r];
      if (reg.mesh_triangles.empty()) continue;
      out += "DEF plane" + std::to_string(p) + "_region" + std::to_string(r) + " Shape {\n";
      out += "  appearance Appearance { material Material { diffuseColor ";
      out += FormatDouble(c.x()) + " " + FormatDouble(c.y()) + " " + FormatDouble(c.z()) + " } }\n";
      out += "  geometry IndexedFaceSet {\n    solid FALSE\n    coord Coordinate { point [\n";
      for (const auto& v : reg.mesh_vertices) AppendPoint(out, v);
      out += "    ] }\n    coordIndex [\n";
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
  return out;
}

void WriteVrml(const std::filesystem::path& path, const std::vector<PlaneRegions>& planes) {
  WriteFileAtomic(path, ModelToVrml(planes));
}

}  // namespace envrecon
