#include "sim/scene.h"

#include <cmath>

namespace envrecon::sim {
namespace {

// Plane of a polygon by Newell's method: robust for concave polygons.
Eigen::Vector3d NewellNormal(const std::vector<Eigen::Vector3d>& v) {
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < v.size(); ++i) {
    const Eigen::Vector3d& a = v[i];
    const Eigen::Vector3d& b = v[(i + 1) % v.size()];
    n.x() += (a.y() - b.y()) * (a.z() + b.z());
    n.y() += (a.z() - b.z()) * (a.x() + b.x());
    n.z() += (a.x() - b.x()) * (a.y() + b.y());
  }
  return n.normalized();
}

// Two oriented planes are the same geometric plane (either orientation).
bool SamePlane(const Eigen::Vector3d& n1, double d1, const Eigen::Vector3d& n2, double d2) {
  constexpr double kAngleCos = 0.99999998;  // ~0.01 deg
  constexpr double kOffset = 1e-4;          // 0.1 mm
  const double dot = n1.dot(n2);
  if (dot > kAngleCos) return std::abs(d1 - d2) < kOffset;
  if (dot < -kAngleCos) return std::abs(d1 + d2) < kOffset;
  return false;
}

}  // namespace

std::vector<std::vector<Eigen::Vector3d>> BoxFaces(const BoxShape& box) {
  std::vector<std::vector<Eigen::Vector3d>> faces;
  const Eigen::Vector3d h = 0.5 * box.size;
  for (int axis = 0; axis < 3; ++axis) {
    for (int sign : {-1, 1}) {
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      std::vector<Eigen::Vector3d> face;
      // Corners in counter-clockwise order seen from outside.
      const double su[4] = {-1, 1, 1, -1}, sv[4] = {-1, -1, 1, 1};
      for (int k = 0; k < 4; ++k) {
        Eigen::Vector3d local;
        local[axis] = sign * h[axis];
        local[u] = su[k] * h[u];
        local[v] = (sign > 0 ? sv[k] : -sv[k]) * h[v];
        face.push_back(box.center + box.rotation * local);
      }
      faces.push_back(std::move(face));
    }
  }
  return faces;
}

std::vector<Surface> SceneSurfaces(const Scene& scene) {
  static const char* kFaceNames[6] = {"-x", "+x", "-y", "+y", "-z", "+z"};
  std::vector<Surface> out;
  for (size_t o = 0; o < scene.objects.size(); ++o) {
    const Object& obj = scene.objects[o];
    auto add_planar = [&](const std::string& name, std::vector<Eigen::Vector3d> poly) {
      Surface s;
      s.id = static_cast<int>(out.size());
      s.object = static_cast<int>(o);
      s.name = name;
      s.planar = true;
      s.normal = NewellNormal(poly);
      s.polygon = std::move(poly);
      out.push_back(std::move(s));
    };
    if (auto* poly = std::get_if<PolygonShape>(&obj.shape)) {
      add_planar(obj.name, poly->vertices);
    } else if (auto* box = std::get_if<BoxShape>(&obj.shape)) {
      auto faces = BoxFaces(*box);
      for (int f = 0; f < 6; ++f) add_planar(obj.name + "." + kFaceNames[f], std::move(faces[f]));
    } else {
      Surface s;
      s.id = static_cast<int>(out.size());
      s.object = static_cast<int>(o);
      s.name = obj.name;
      s.planar = false;
      out.push_back(std::move(s));
    }
  }
  return out;
}

GroundTruth SceneGroundTruth(const Scene& scene) {
  GroundTruth gt;
  for (const Surface& s : SceneSurfaces(scene)) {
    SurfaceTruth st;
    st.id = s.id;
    st.name = s.name;
    st.planar = s.planar;
    st.material = scene.materials.at(scene.objects[s.object].material).name;
    if (s.planar) {
      const double d = s.normal.dot(s.polygon[0]);
      int found = -1;
      for (const PlaneTruth& p : gt.planes)
        if (SamePlane(p.normal, p.d, s.normal, d)) found = p.id;
      if (found < 0) {
        PlaneTruth p;
        p.id = static_cast<int>(gt.planes.size());
        p.name = s.name;
        p.normal = s.normal;
        p.d = d;
        gt.planes.push_back(p);
        found = p.id;
      }
      gt.planes[found].surfaces.push_back(s.id);
      gt.planes[found].polygons.push_back(s.polygon);
      st.plane_id = found;
    }
    gt.surfaces.push_back(std::move(st));
  }
  return gt;
}

Eigen::AlignedBox3d SceneBounds(const Scene& scene) {
  Eigen::AlignedBox3d box;
  for (const Object& obj : scene.objects) {
    std::visit(
        [&](const auto& s) {
          using T = std::decay_t<decltype(s)>;
          if constexpr (std::is_same_v<T, PolygonShape>) {
            for (const auto& v : s.vertices) box.extend(v);
          } else if constexpr (std::is_same_v<T, BoxShape>) {
            for (const auto& f : BoxFaces(s))
              for (const auto& v : f) box.extend(v);
          } else if constexpr (std::is_same_v<T, CylinderShape>) {
            const Eigen::Vector3d r = Eigen::Vector3d::Constant(s.radius);
            box.extend(s.base - r).extend(s.base + r);
            box.extend(s.base + s.height * s.axis - r).extend(s.base + s.height * s.axis + r);
          } else if constexpr (std::is_same_v<T, SphereShape>) {
            box.extend(s.center - Eigen::Vector3d::Constant(s.radius)).extend(s.center + Eigen::Vector3d::Constant(s.radius));
          } else if constexpr (std::is_same_v<T, CapsuleShape>) {
            const Eigen::Vector3d r = Eigen::Vector3d::Constant(s.radius);
            box.extend(s.p0 - r).extend(s.p0 + r).extend(s.p1 - r).extend(s.p1 + r);
          } else if constexpr (std::is_same_v<T, ConeShape>) {
            const Eigen::Vector3d r = Eigen::Vector3d::Constant(std::max(s.radius, s.top_radius));
            box.extend(s.base - r).extend(s.base + r);
            box.extend(s.base + s.height * s.axis - r).extend(s.base + s.height * s.axis + r);
          } else {
            for (const auto& v : s.vertices) box.extend(v);
          }
        },
        obj.shape);
  }
  return box;
}

}  // namespace envrecon::sim
