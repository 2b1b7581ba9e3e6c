#include "sim/scene_io.h"
#include "sim/texture.h"

#include <algorithm>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <numbers>
#include <set>

#include "recon/base/error.h"
#include "recon/base/json_io.h"
#include "recon/base/text_io.h"

namespace envrecon::sim {
namespace fs = std::filesystem;
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// A YAML node with the file name, for "file:line: message" errors.
class Node {
 public:
  Node(YAML::Node n, const std::string* file, std::string path) : n_(std::move(n)), file_(file), path_(std::move(path)) {}

  long Line() const { return n_.Mark().line >= 0 ? n_.Mark().line + 1 : 0; }
  [[noreturn]] void Fail(const std::string& msg) const {
    throw InputError::AtLine(*file_, Line(), (path_.empty() ? "" : path_ + ": ") + msg);
  }
  bool Has(const std::string& key) const { return n_.IsMap() && n_[key]; }
  Node operator[](const std::string& key) const {
    if (!n_.IsMap()) Fail("expected a mapping");
    YAML::Node child = n_[key];
    if (!child) Fail("missing key '" + key + "'");
    return Node(child, file_, path_.empty() ? key : path_ + "." + key);
  }
  std::vector<Node> Items() const {
    if (!n_.IsSequence()) Fail("expected a list");
    std::vector<Node> out;
    for (size_t i = 0; i < n_.size(); ++i) out.emplace_back(n_[i], file_, path_ + "[" + std::to_string(i) + "]");
    return out;
  }
  // Rejects keys not in `allowed` (catches typos).
  void OnlyKeys(std::initializer_list<const char*> allowed) const {
    if (!n_.IsMap()) Fail("expected a mapping");
    for (auto it = n_.begin(); it != n_.end(); ++it) {
      const std::string key = it->first.as<std::string>();
      if (!IsValidUtf8(key)) Node(it->first, file_, path_).Fail("a key is not UTF-8 text");
      bool ok = false;
      for (const char* a : allowed) ok = ok || key == a;
      if (!ok) {
        std::string list;
        for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
        Node(it->first, file_, path_).Fail("unknown key '" + Printable(key) + "' (expected one of: " + list + ")");
      }
    }
  }
  double Num() const {
    if (!n_.IsScalar()) Fail("expected a number");
    const std::string s = n_.Scalar();
    double v = 0;
    auto res = std::from_chars(s.data(), s.data() + s.size(), v);
    if (res.ec != std::errc() || res.ptr != s.data() + s.size() || !std::isfinite(v))
      Fail("expected a finite number, found '" + Printable(s) + "'");
    return v;
  }
  double Positive() const {
    double v = Num();
    if (!(v > 0)) Fail("must be positive");
    return v;
  }
  long long Int() const {
    if (!n_.IsScalar()) Fail("expected an integer");
    const std::string s = n_.Scalar();
    long long v = 0;
    auto res = std::from_chars(s.data(), s.data() + s.size(), v);
    if (res.ec != std::errc() || res.ptr != s.data() + s.size()) Fail("expected an integer, found '" + Printable(s) + "'");
    return v;
  }
  std::string Str() const {
    if (!n_.IsScalar()) Fail("expected a string");
    if (!IsValidUtf8(n_.Scalar())) Fail("is not UTF-8 text");
    return n_.Scalar();
  }
  Eigen::Vector3d Vec3() const {
    auto items = Items();
    if (items.size() != 3) Fail("expected [x, y, z]");
    return {items[0].Num(), items[1].Num(), items[2].Num()};
  }
  Eigen::Vector2d Vec2() const {
    auto items = Items();
    if (items.size() != 2) Fail("expected [a, b]");
    return {items[0].Num(), items[1].Num()};
  }
  Eigen::Vector3d UnitVec3() const {
    Eigen::Vector3d v = Vec3();
    if (v.norm() < 1e-12) Fail("must not be the zero vector");
    return v.normalized();
  }

 private:
  YAML::Node n_;
  const std::string* file_;
  std::string path_;
};

double OptNum(const Node& n, const char* key, double fallback) { return n.Has(key) ? n[key].Num() : fallback; }

Eigen::Matrix3d Rotation(const Node& n) {
  const double yaw = OptNum(n, "yaw_deg", 0) * kDeg, pitch = OptNum(n, "pitch_deg", 0) * kDeg,
               roll = OptNum(n, "roll_deg", 0) * kDeg;
  return MakePose(Eigen::Vector3d::Zero(), yaw, pitch, roll).linear();
}

Material ParseMaterial(const Node& n, const fs::path& base, Scene& scene) {
  n.OnlyKeys({"name", "reflectivity", "color", "texture"});
  Material m;
  m.name = n["name"].Str();
  if (n.Has("reflectivity")) {
    m.reflectivity = n["reflectivity"].Num();
    if (!(m.reflectivity > 0 && m.reflectivity <= 1)) n["reflectivity"].Fail("must be in (0, 1]");
  }
  if (n.Has("color")) {
    m.color = n["color"].Vec3();
    if (m.color.minCoeff() < 0 || m.color.maxCoeff() > 1) n["color"].Fail("components must be in [0, 1]");
  }
  if (n.Has("texture")) {
    Node t = n["texture"];
    t.OnlyKeys({"image", "pattern", "seed", "pixels", "origin", "u", "v", "size_m"});
    TextureMap tex;
    if (t.Has("image") == t.Has("pattern")) t.Fail("a texture needs either an image or a pattern");
    if (t.Has("image")) {
      tex.image = t["image"].Str();
      if (!fs::exists(base / tex.image)) t["image"].Fail("texture image '" + (base / tex.image).string() + "' not found");
      scene.asset_files.push_back(tex.image);
    } else {
      tex.pattern = t["pattern"].Str();
      if (!IsPatternKind(tex.pattern)) t["pattern"].Fail("expected plaster, tiles, posters or wood");
      if (t.Has("seed")) {
        const long long seed = t["seed"].Int();
        if (seed < 0) t["seed"].Fail("must not be negative");
        tex.seed = static_cast<uint64_t>(seed);
      }
      if (t.Has("pixels")) {
        const Eigen::Vector2d px = t["pixels"].Vec2();
        if (px.minCoeff() < 8 || px.maxCoeff() > 8192 || px != px.array().round().matrix()) t["pixels"].Fail("must be whole numbers in [8, 8192]");
        tex.pixels = px.cast<int>();
      }
    }
    tex.origin = t.Has("origin") ? t["origin"].Vec3() : Eigen::Vector3d::Zero();
    // A mesh with texture coordinates is mapped by them; its material's
    // world map (u, v, size_m: all three) may then be left out.
    tex.world_map = t.Has("u") || t.Has("v") || t.Has("size_m");
    if (tex.world_map) {
      tex.u_axis = t["u"].UnitVec3();
      tex.v_axis = t["v"].UnitVec3();
      if (std::abs(tex.u_axis.dot(tex.v_axis)) > 1e-6) t["v"].Fail("must be perpendicular to u");
      tex.size_m = t["size_m"].Vec2();
      if (tex.size_m.minCoeff() <= 0) t["size_m"].Fail("must be positive");
    }
    m.texture = tex;
  }
  return m;
}

Object ParseObject(const Node& n, const std::string& file, const fs::path& base, Scene& scene) {
  Object obj;
  obj.source_line = n.Line();
  const std::string type = n["type"].Str();
  obj.name = n["name"].Str();
  const std::string mat = n["material"].Str();
  obj.material = -1;
  for (size_t i = 0; i < scene.materials.size(); ++i)
    if (scene.materials[i].name == mat) obj.material = static_cast<int>(i);
  if (obj.material < 0) n["material"].Fail("unknown material '" + mat + "'");
  if (type == "polygon") {
    n.OnlyKeys({"type", "name", "material", "vertices"});
    PolygonShape p;
    for (const Node& v : n["vertices"].Items()) p.vertices.push_back(v.Vec3());
    CheckPolygon(p.vertices, file, n["vertices"].Line());
    obj.shape = p;
  } else if (type == "box") {
    n.OnlyKeys({"type", "name", "material", "center", "size", "yaw_deg", "pitch_deg", "roll_deg"});
    BoxShape b;
    b.center = n["center"].Vec3();
    b.size = n["size"].Vec3();
    if (b.size.minCoeff() <= 0) n["size"].Fail("box sizes must be positive");
    b.rotation = Rotation(n);
    obj.shape = b;
  } else if (type == "cylinder") {
    n.OnlyKeys({"type", "name", "material", "base", "axis", "radius", "height"});
    CylinderShape c;
    c.base = n["base"].Vec3();
    c.axis = n.Has("axis") ? n["axis"].UnitVec3() : Eigen::Vector3d::UnitZ();
    c.radius = n["radius"].Positive();
    c.height = n["height"].Positive();
    obj.shape = c;
  } else if (type == "cone") {
    n.OnlyKeys({"type", "name", "material", "base", "axis", "radius", "top_radius", "height"});
    ConeShape c;
    c.base = n["base"].Vec3();
    c.axis = n.Has("axis") ? n["axis"].UnitVec3() : Eigen::Vector3d::UnitZ();
    c.radius = n["radius"].Positive();
    if (n.Has("top_radius")) {
      c.top_radius = n["top_radius"].Num();
      if (!(c.top_radius >= 0 && std::isfinite(c.top_radius))) n["top_radius"].Fail("must be 0 (an apex) or positive");
    }
    c.height = n["height"].Positive();
    obj.shape = c;
  } else if (type == "sphere") {
    n.OnlyKeys({"type", "name", "material", "center", "radius"});
    obj.shape = SphereShape{n["center"].Vec3(), n["radius"].Positive()};
  } else if (type == "capsule") {
    n.OnlyKeys({"type", "name", "material", "p0", "p1", "radius"});
    CapsuleShape c{n["p0"].Vec3(), n["p1"].Vec3(), n["radius"].Positive()};
    if ((c.p1 - c.p0).norm() < 1e-9) n["p1"].Fail("capsule end points must differ");
    obj.shape = c;
  } else if (type == "mesh") {
    n.OnlyKeys({"type", "name", "material", "file", "position", "scale", "yaw_deg", "pitch_deg", "roll_deg"});
    const std::string rel = n["file"].Str();
    const fs::path path = base / rel;
    std::string text;
    try {
      text = ReadWholeFile(path);
    } catch (const InputError& e) {
      n["file"].Fail(e.what());
    }
    MeshShape mesh = ParseObj(text, path.string());
    mesh.file = rel;
    const double scale = n.Has("scale") ? n["scale"].Positive() : 1.0;
    const Eigen::Matrix3d rot = Rotation(n);
    const Eigen::Vector3d pos = n.Has("position") ? n["position"].Vec3() : Eigen::Vector3d::Zero();
    for (auto& v : mesh.vertices) v = pos + rot * (scale * v);
    mesh.position = pos;
    mesh.rotation = rot;
    mesh.scale = scale;
    scene.asset_files.push_back(rel);
    obj.shape = std::move(mesh);
  } else {
    n["type"].Fail("unknown object type '" + type + "' (expected polygon, box, cylinder, cone, sphere, capsule or mesh)");
  }
  return obj;
}

StationSpec ParseStation(const Node& n) {
  n.OnlyKeys({"name", "position", "yaw_deg", "pitch_deg", "roll_deg"});
  StationSpec s;
  s.name = n["name"].Str();
  s.world_from_robot = Eigen::Isometry3d::Identity();
  s.world_from_robot.linear() = Rotation(n);
  s.world_from_robot.translation() = n["position"].Vec3();
  return s;
}

}  // namespace

constexpr double kMaxSceneCoordinate = 1e6;  // m

void CheckPolygon(const std::vector<Eigen::Vector3d>& v, const std::string& file, long line) {
  auto fail = [&](const std::string& m) { throw InputError::AtLine(file, line, "polygon: " + m); };
  if (v.size() < 3) fail("needs at least 3 vertices, has " + std::to_string(v.size()));
  // Within a million metres: a scene's coordinates (a larger one overflows
  // the area below and leaves a plane without a normal).
  for (size_t i = 0; i < v.size(); ++i)
    if (!v[i].allFinite() || v[i].cwiseAbs().maxCoeff() > kMaxSceneCoordinate)
      fail("vertex " + std::to_string(i) + " is not a finite coordinate within 1e6 m");
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < v.size(); ++i) n += v[i].cross(v[(i + 1) % v.size()]);
  const double area = 0.5 * n.norm();
  if (!(area >= 1e-8)) fail("has no area (collinear or repeated vertices)");
  n.normalize();
  const double d = n.dot(v[0]);
  for (size_t i = 0; i < v.size(); ++i)
    if (std::abs(n.dot(v[i]) - d) > 1e-6)
      fail("vertex " + std::to_string(i) + " lies " + FormatDouble(std::abs(n.dot(v[i]) - d)) + " m off the plane");
  // Simple: no two non-adjacent edges cross (in the plane's 2D frame).
  const Eigen::Vector3d a = n.unitOrthogonal(), b = n.cross(a);
  std::vector<Eigen::Vector2d> p;
  for (const auto& x : v) p.emplace_back(a.dot(x), b.dot(x));
  auto orient = [](const Eigen::Vector2d& o, const Eigen::Vector2d& q, const Eigen::Vector2d& r) {
    return (q.x() - o.x()) * (r.y() - o.y()) - (q.y() - o.y()) * (r.x() - o.x());
  };
  const size_t m = p.size();
  for (size_t i = 0; i < m; ++i) {
    if ((p[i] - p[(i + 1) % m]).norm() < 1e-9) fail("vertices " + std::to_string(i) + " and " + std::to_string((i + 1) % m) + " coincide");
    for (size_t j = i + 2; j < m; ++j) {
      if (i == 0 && j == m - 1) continue;  // adjacent through the wrap
      const auto &p1 = p[i], &p2 = p[(i + 1) % m], &q1 = p[j], &q2 = p[(j + 1) % m];
      const double d1 = orient(q1, q2, p1), d2 = orient(q1, q2, p2), d3 = orient(p1, p2, q1), d4 = orient(p1, p2, q2);
      if (((d1 > 0) != (d2 > 0)) && ((d3 > 0) != (d4 > 0)) && d1 != 0 && d2 != 0 && d3 != 0 && d4 != 0)
        fail("edges " + std::to_string(i) + " and " + std::to_string(j) + " cross (the polygon must be simple)");
    }
  }
}

MeshShape ParseObj(std::string_view text, const std::string& file) {
  MeshShape mesh;
  std::vector<Eigen::Vector2d> uvs;
  bool all_uv = true;
  TextCursor cur(text, file);
  while (cur.NextLine()) {
    const std::string_view kind = cur.Word("record type");
    if (kind == "v") {
      Eigen::Vector3d p;
      for (int k = 0; k < 3; ++k) p[k] = cur.Double("vertex coordinate");
      while (!cur.AtEndOfLine()) cur.Double("vertex weight or colour");
      mesh.vertices.push_back(p);
    } else if (kind == "vt") {
      Eigen::Vector2d uv;
      for (int k = 0; k < 2; ++k) uv[k] = cur.Double("texture coordinate");
      while (!cur.AtEndOfLine()) cur.Double("texture coordinate w");
      uvs.emplace_back(uv.x(), 1.0 - uv.y());  // OBJ's v runs up the image, our t down
    } else if (kind == "f") {
      std::vector<int> idx, tidx;
      while (!cur.AtEndOfLine()) {
        std::string_view w = cur.Word("face index");
        const size_t slash = w.find('/');
        if (slash != std::string_view::npos) {  // "v/vt/vn", "v/vt", "v//vn"
          std::string_view vt = w.substr(slash + 1);
          vt = vt.substr(0, vt.find('/'));
          if (!vt.empty()) {
            long long j = 0;
            auto rj = std::from_chars(vt.data(), vt.data() + vt.size(), j);
            const long long nt = static_cast<long long>(uvs.size());
            if (rj.ec != std::errc() || rj.ptr != vt.data() + vt.size() || j == 0) cur.Fail("expected a texture coordinate index, found '" + std::string(vt) + "'");
            if (j < 0) j = nt + j + 1;
            if (j < 1 || j > nt) cur.Fail("texture coordinate index " + std::to_string(j) + " refers to none of the " + std::to_string(nt) + " so far");
            tidx.push_back(static_cast<int>(j - 1));
          }
        }
        w = w.substr(0, slash);  // "v/vt/vn" -> "v"
        long long i = 0;
        auto res = std::from_chars(w.data(), w.data() + w.size(), i);
        if (res.ec != std::errc() || res.ptr != w.data() + w.size() || i == 0)
          cur.Fail("expected a face vertex index, found '" + std::string(w) + "'");
        const long long nv = static_cast<long long>(mesh.vertices.size());
        if (i < 0) i = nv + i + 1;  // relative index
        if (i < 1 || i > nv) cur.Fail("face index " + std::to_string(i) + " refers to none of the " + std::to_string(nv) + " vertices so far");
        idx.push_back(static_cast<int>(i - 1));
      }
      if (idx.size() < 3) cur.Fail("a face needs at least 3 vertices");
      if (!tidx.empty() && tidx.size() != idx.size()) cur.Fail("some of the face's corners have texture coordinates and some not");
      // A mesh is mapped by its texture coordinates only if every face has them.
      if (tidx.empty()) all_uv = false;
      for (size_t k = 1; k + 1 < idx.size(); ++k) {
        // A triangle of no area (a repeated vertex, three in a line) has no
        // normal: the ray caster's and the scoring's surfaces need one.
        const Eigen::Vector3d& a = mesh.vertices[idx[0]], &b = mesh.vertices[idx[k]], &c = mesh.vertices[idx[k + 1]];
        const double scale = std::max({(b - a).squaredNorm(), (c - a).squaredNorm(), (c - b).squaredNorm()});
        if (!((b - a).cross(c - a).squaredNorm() > 1e-18 * scale * scale) || !(scale > 0))
          cur.Fail("face " + std::to_string(mesh.triangles.size() + 1) + " is degenerate (vertices " + std::to_string(idx[0] + 1) + ", " +
                   std::to_string(idx[k] + 1) + ", " + std::to_string(idx[k + 1] + 1) + " coincide or lie on one line)");
        mesh.triangles.emplace_back(idx[0], idx[k], idx[k + 1]);
        if (all_uv) mesh.corner_uv.insert(mesh.corner_uv.end(), {uvs[tidx[0]], uvs[tidx[k]], uvs[tidx[k + 1]]});
      }
    }
    // Other records (vn, o, g, s, usemtl, mtllib) carry nothing the laser needs; the texture image is the material's.
  }
  if (mesh.triangles.empty()) throw InputError(file + ": OBJ file has no faces");
  if (!all_uv) mesh.corner_uv.clear();
  return mesh;
}

Scene ParseScene(std::string_view yaml_text, const std::string& file, const fs::path& base_dir) {
  YAML::Node root;
  try {
    root = YAML::Load(std::string(yaml_text));
  } catch (const YAML::Exception& e) {
    throw InputError::AtLine(file, e.mark.line >= 0 ? e.mark.line + 1 : 0, "invalid YAML: " + e.msg);
  }
  Node r(root, &file, "");
  if (!root.IsMap()) r.Fail("a scene file is a mapping with envrecon_scene, name, materials, objects, stations");
  try {
    r.OnlyKeys({"envrecon_scene", "name", "description", "materials", "objects", "stations"});
    if (r["envrecon_scene"].Int() != kSceneFormatVersion)
      r["envrecon_scene"].Fail("scene format version must be " + std::to_string(kSceneFormatVersion));
    Scene scene;
    scene.name = r["name"].Str();
    if (r.Has("description")) scene.description = r["description"].Str();
    for (const Node& m : r["materials"].Items()) {
      Material mat = ParseMaterial(m, base_dir, scene);
      for (const auto& other : scene.materials)
        if (other.name == mat.name) m["name"].Fail("duplicate material '" + mat.name + "'");
      scene.materials.push_back(std::move(mat));
    }
    std::set<std::string> names;
    for (const Node& o : r["objects"].Items()) {
      Object obj = ParseObject(o, file, base_dir, scene);
      if (!names.insert(obj.name).second) o["name"].Fail("duplicate object name '" + obj.name + "'");
      const Material& mat = scene.materials[obj.material];
      const auto* mesh = std::get_if<MeshShape>(&obj.shape);
      if (mat.texture && !mat.texture->world_map && !(mesh && !mesh->corner_uv.empty()))
        o["material"].Fail("material '" + mat.name +
                           "' has no world map for its texture (u, v, size_m): only meshes with texture coordinates can use it");
      scene.objects.push_back(std::move(obj));
    }
    if (scene.objects.empty()) r["objects"].Fail("a scene needs at least one object");
    std::set<std::string> stations;
    for (const Node& s : r["stations"].Items()) {
      StationSpec st = ParseStation(s);
      bool ok = !st.name.empty() && st.name.size() <= 64;
      for (char c : st.name) ok = ok && (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-');
      if (!ok) s["name"].Fail("station names use A-Z a-z 0-9 _ - (1 to 64 characters)");
      if (!stations.insert(st.name).second) s["name"].Fail("duplicate station '" + st.name + "'");
      scene.stations.push_back(std::move(st));
    }
    if (scene.stations.empty()) r["stations"].Fail("a scene needs at least one station");
    return scene;
  } catch (const YAML::Exception& e) {
    throw InputError::AtLine(file, e.mark.line >= 0 ? e.mark.line + 1 : 0, e.msg);
  }
}

Scene LoadScene(const fs::path& path) {
  Scene scene = ParseScene(ReadWholeFile(path), path.string(), path.parent_path());
  scene.source_file = path;
  return scene;
}

Scene LoadSceneOrEmbedded(const fs::path& path) {
  if (path.empty()) return ParseScene(EmbeddedCartifCorridor(), "(embedded) cartif_corridor.yaml", fs::path());
  return LoadScene(path);
}

std::string CopySceneInto(const Scene& scene, const fs::path& dataset_dir) {
  const fs::path scene_dir = dataset_dir / "ground_truth" / "scene";
  fs::create_directories(scene_dir);
  if (scene.source_file.empty()) {
    const fs::path target = scene_dir / (scene.name + ".yaml");
    WriteFileAtomic(target, std::string(EmbeddedCartifCorridor()));
    return fs::relative(target, dataset_dir).string();
  }
  const fs::path target = scene_dir / scene.source_file.filename();
  fs::copy_file(scene.source_file, target, fs::copy_options::overwrite_existing);
  for (const std::string& rel : scene.asset_files) {
    const fs::path p(rel);
    if (p.is_absolute() || rel.find("..") != std::string::npos)
      throw InputError(scene.source_file.string() + ": asset '" + rel +
                       "' must be a relative path inside the scene's folder to be copied into the dataset");
    fs::create_directories((scene_dir / p).parent_path());
    fs::copy_file(scene.source_file.parent_path() / p, scene_dir / p, fs::copy_options::overwrite_existing);
  }
  return fs::relative(target, dataset_dir).string();
}

}  // namespace envrecon::sim
