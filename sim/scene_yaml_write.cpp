// SceneToYaml: the inverse of ParseScene, used by `envrecon scene generate`.
#include <yaml-cpp/yaml.h>
#include <numbers>
#include <cmath>

#include "recon/base/text_io.h"
#include "sim/scene_io.h"

namespace envrecon::sim {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

void EmitVec(YAML::Emitter& out, const Eigen::Vector3d& v) {
  out << YAML::Flow << YAML::BeginSeq << FormatDouble(v.x()) << FormatDouble(v.y()) << FormatDouble(v.z())
      << YAML::EndSeq;
}

void EmitRotation(YAML::Emitter& out, const Eigen::Matrix3d& r) {
  if (r.isIdentity(1e-15)) return;
  Eigen::Vector3d ypr = r.eulerAngles(2, 1, 0);  // z-y-x intrinsic, as MakePose
  // Eigen gives yaw in [0, pi]; the same rotation with the pitch in
  // [-pi/2, pi/2] reads better (a turn of -100 deg, not 80 deg upside down).
  if (std::abs(ypr[1]) > std::numbers::pi / 2) {
    auto wrap = [](double a) { return std::remainder(a, 2 * std::numbers::pi); };
    ypr = {wrap(ypr[0] + std::numbers::pi), wrap(std::numbers::pi - ypr[1]), wrap(ypr[2] + std::numbers::pi)};
  }
  out << YAML::Key << "yaw_deg" << YAML::Value << FormatDouble(ypr[0] * kRadToDeg);
  out << YAML::Key << "pitch_deg" << YAML::Value << FormatDouble(ypr[1] * kRadToDeg);
  out << YAML::Key << "roll_deg" << YAML::Value << FormatDouble(ypr[2] * kRadToDeg);
}

}  // namespace

std::string SceneToYaml(const Scene& scene) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "envrecon_scene" << YAML::Value << kSceneFormatVersion;
  out << YAML::Key << "name" << YAML::Value << scene.name;
  if (!scene.description.empty()) out << YAML::Key << "description" << YAML::Value << scene.description;
  out << YAML::Key << "materials" << YAML::Value << YAML::BeginSeq;
  for (const Material& m : scene.materials) {
    out << YAML::BeginMap << YAML::Key << "name" << YAML::Value << m.name;
    out << YAML::Key << "reflectivity" << YAML::Value << FormatDouble(m.reflectivity);
    out << YAML::Key << "color" << YAML::Value;
    EmitVec(out, m.color);
    if (m.texture) {
      const TextureMap& t = *m.texture;
      out << YAML::Key << "texture" << YAML::Value << YAML::BeginMap;
      if (t.pattern.empty()) {
        out << YAML::Key << "image" << YAML::Value << t.image;
      } else {
        out << YAML::Key << "pattern" << YAML::Value << t.pattern;
        out << YAML::Key << "seed" << YAML::Value << t.seed;
        out << YAML::Key << "pixels" << YAML::Value << YAML::Flow << YAML::BeginSeq << t.pixels.x() << t.pixels.y()
            << YAML::EndSeq;
      }
      if (t.world_map) {
        out << YAML::Key << "origin" << YAML::Value;
        EmitVec(out, t.origin);
        out << YAML::Key << "u" << YAML::Value;
        EmitVec(out, t.u_axis);
        out << YAML::Key << "v" << YAML::Value;
        EmitVec(out, t.v_axis);
        out << YAML::Key << "size_m" << YAML::Value << YAML::Flow << YAML::BeginSeq << FormatDouble(t.size_m.x())
            << FormatDouble(t.size_m.y()) << YAML::EndSeq;
      }
      out << YAML::EndMap;
    }
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::Key << "objects" << YAML::Value << YAML::BeginSeq;
  for (const Object& o : scene.objects) {
    out << YAML::BeginMap;
    std::visit(
        [&](const auto& s) {
          using T = std::decay_t<decltype(s)>;
          auto head = [&](const char* type) {
            out << YAML::Key << "type" << YAML::Value << type << YAML::Key << "name" << YAML::Value << o.name;
            out << YAML::Key << "material" << YAML::Value << scene.materials.at(o.material).name;
          };
          if constexpr (std::is_same_v<T, PolygonShape>) {
            head("polygon");
            out << YAML::Key << "vertices" << YAML::Value << YAML::BeginSeq;
            for (const auto& v : s.vertices) EmitVec(out, v);
            out << YAML::EndSeq;
          } else if constexpr (std::is_same_v<T, BoxShape>) {
            head("box");
            out << YAML::Key << "center" << YAML::Value;
            EmitVec(out, s.center);
            out << YAML::Key << "size" << YAML::Value;
            EmitVec(out, s.size);
            EmitRotation(out, s.rotation);
          } else if constexpr (std::is_same_v<T, CylinderShape>) {
            head("cylinder");
            out << YAML::Key << "base" << YAML::Value;
            EmitVec(out, s.base);
            out << YAML::Key << "axis" << YAML::Value;
            EmitVec(out, s.axis);
            out << YAML::Key << "radius" << YAML::Value << FormatDouble(s.radius);
            out << YAML::Key << "height" << YAML::Value << FormatDouble(s.height);
          } else if constexpr (std::is_same_v<T, SphereShape>) {
            head("sphere");
            out << YAML::Key << "center" << YAML::Value;
            EmitVec(out, s.center);
            out << YAML::Key << "radius" << YAML::Value << FormatDouble(s.radius);
          } else if constexpr (std::is_same_v<T, ConeShape>) {
            head("cone");
            out << YAML::Key << "base" << YAML::Value;
            EmitVec(out, s.base);
            out << YAML::Key << "axis" << YAML::Value;
            EmitVec(out, s.axis);
            out << YAML::Key << "radius" << YAML::Value << FormatDouble(s.radius);
            out << YAML::Key << "top_radius" << YAML::Value << FormatDouble(s.top_radius);
            out << YAML::Key << "height" << YAML::Value << FormatDouble(s.height);
          } else if constexpr (std::is_same_v<T, CapsuleShape>) {
            head("capsule");
            out << YAML::Key << "p0" << YAML::Value;
            EmitVec(out, s.p0);
            out << YAML::Key << "p1" << YAML::Value;
            EmitVec(out, s.p1);
            out << YAML::Key << "radius" << YAML::Value << FormatDouble(s.radius);
          } else {
            head("mesh");
            out << YAML::Key << "file" << YAML::Value << s.file;
            out << YAML::Key << "position" << YAML::Value;
            EmitVec(out, s.position);
            out << YAML::Key << "scale" << YAML::Value << FormatDouble(s.scale);
            EmitRotation(out, s.rotation);
          }
        },
        o.shape);
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::Key << "stations" << YAML::Value << YAML::BeginSeq;
  for (const StationSpec& st : scene.stations) {
    out << YAML::BeginMap << YAML::Key << "name" << YAML::Value << st.name;
    out << YAML::Key << "position" << YAML::Value;
    EmitVec(out, st.world_from_robot.translation());
    EmitRotation(out, st.world_from_robot.linear());
    out << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

}  // namespace envrecon::sim
