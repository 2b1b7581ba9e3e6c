#include "recon/io/recon_files.h"

#include <array>
#include <cctype>
#include <unordered_map>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>

#include "recon/base/error.h"
#include "recon/base/json_io.h"
#include "recon/base/parallel.h"
#include "recon/io/gltf.h"
#include "recon/io/image_io.h"
#include "recon/io/ply.h"
#include "recon/io/vrml.h"

namespace envrecon {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr double kDegPerRad = 180.0 / std::numbers::pi;
constexpr const char* kRunFile = "run.json";
constexpr const char* kPlanesFormat = "envrecon-recon-planes";
constexpr const char* kViewsFormat = "envrecon-recon-views";
constexpr const char* kObjectMeshesFormat = "envrecon-recon-object-meshes";
constexpr const char* kRegistrationFormat = "envrecon-registration";

json Point(const Eigen::Vector3d& p) { return {p.x(), p.y(), p.z()}; }
void CheckFormat(const JsonIn& in, const char* format);

json Ring(const std::vector<Eigen::Vector3d>& ring) {
  json pts = json::array();
  for (const auto& v : ring) pts.push_back(Point(v));
  return pts;
}

// The model files, each one a task for WriteReconstruction's threads: in
// `images` each textured plane's texture (textures/plane_K.png) and each
// spherical mosaic, in `models` (to run after them: the glTF embeds the
// texture files) model.wrl (VRML 2.0), model.obj with model.mtl and
// model.glb (glTF 2.0).
void ModelTasks(const Reconstruction& r, const fs::path& dir, const std::vector<ModelObject>& objects,
                std::vector<ModelTexture>& textures, std::vector<std::function<void()>>& images,
                std::vector<std::function<void()>>& models) {
  textures.assign(r.regions.size(), {});
  if (r.textures || !r.spheres.empty()) fs::create_directories(dir / "textures");
  if (r.textures) {
    for (const PlaneTexture& t : r.textures->planes) {
      if (t.texels_seen == 0) continue;
      const std::string url = "textures/plane_" + std::to_string(t.plane) + ".png";
      textures[t.plane] = {&t, url};
      images.push_back([&t, path = dir / url] { WriteImage(path, t.Rgba()); });
    }
  }
  for (size_t k = 0; k < r.spheres.size(); ++k)
    images.push_back([&r, k, path = dir / SphereTextureFile(r, k)] { WriteImage(path, r.spheres[k].Rgba()); });
  models.push_back([&, path = dir / "model.obj"] { WriteObj(path, r.regions, textures, objects); });
  models.push_back([&, path = dir / "model.wrl"] { WriteVrml(path, r.regions, textures, objects); });
  models.push_back([&, path = dir / "model.glb"] { WriteGlb(path, r.regions, textures, objects); });
}

}  // namespace

nlohmann::json ObjectMeshesJson(const std::vector<ModelObject>& objects) {
  json parts = json::array();
  for (const ModelObject& o : objects) {
    json v = json::array(), t = json::array(), st = json::array();
    for (const auto& x : o.vertices)
      for (int k = 0; k < 3; ++k) v.push_back(std::round(x[k] * 1e5) / 1e5);
    for (const auto& x : o.triangles)
      for (int k = 0; k < 3; ++k) t.push_back(x[k]);
    for (const auto& x : o.corner_st)
      for (int k = 0; k < 2; ++k) st.push_back(std::round(x[k] * 1e6) / 1e6);
    parts.push_back({{"name", o.name}, {"texture", o.url}, {"vertices", v}, {"triangles", t}, {"corner_st", st}});
  }
  return {{"format", kObjectMeshesFormat}, {"version", 1}, {"parts", parts}};
}

std::vector<ModelObject> ParseObjectMeshesJson(const std::string& text, const std::string& file) {
  const json doc = ParseJson(text, file);
  const JsonIn in(doc, file);
  CheckFormat(in, kObjectMeshesFormat);
  std::vector<ModelObject> out;
  const JsonIn parts = in["parts"];
  for (size_t i = 0; i < parts.Size(); ++i) {
    const JsonIn p = parts.At(i);
    ModelObject o;
    o.name = p["name"].Str();
    if (o.name.empty() || o.name.size() > 200 ||
        !std::all_of(o.name.begin(), o.name.end(), [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }))
      p["name"].Fail("expected a name of letters, digits and _");
    o.url = p["texture"].Str();
    if (!o.url.empty() && (o.url.front() == '/' || o.url.find("..") != std::string::npos || o.url.find('"') != std::string::npos))
      p["texture"].Fail("expected a file inside the folder");
    const JsonIn v = p["vertices"], t = p["triangles"], st = p["corner_st"];
    if (v.Size() % 3) v.Fail("expected x, y, z for each vertex (a multiple of 3 numbers)");
    if (t.Size() % 3) t.Fail("expected three vertex indices for each triangle");
    for (size_t k = 0; k < v.Size(); k += 3) o.vertices.emplace_back(v.At(k).Num(), v.At(k + 1).Num(), v.At(k + 2).Num());
    const long long nv = static_cast<long long>(o.vertices.size());
    for (size_t k = 0; k < t.Size(); k += 3)
      o.triangles.emplace_back(static_cast<int>(t.At(k).Int(0, nv - 1)), static_cast<int>(t.At(k + 1).Int(0, nv - 1)),
                               static_cast<int>(t.At(k + 2).Int(0, nv - 1)));
    if (st.Size() != 0 && st.Size() != 6 * o.triangles.size())
      st.Fail("expected s, t for each triangle's three corners (" + std::to_string(6 * o.triangles.size()) + " numbers) or none");
    for (size_t k = 0; k < st.Size(); k += 2) o.corner_st.emplace_back(st.At(k).Num(), st.At(k + 1).Num());
    if (!o.corner_st.empty() && o.url.empty()) p["texture"].Fail("texture coordinates without a texture file");
    out.push_back(std::move(o));
  }
  return out;
}

std::string SphereTextureFile(const Reconstruction& r, size_t k) {
  std::string name = r.spheres.at(k).station;
  for (char& c : name)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') c = '_';
  return "textures/sphere_" + std::to_string(r.sphere_station.at(k)) + (name.empty() ? "" : "_" + name) + ".png";
}

namespace {

// How much nearer than a mesh's corner a scan point along the camera's ray
// makes the corner hidden from that station's photographs: an object's own
// surface within a depth cell (half a degree) stays within this, an
// occluder in front of it (a chair's rail before a bin) does not.
constexpr double kOccluderDepthM = 0.05;

// How far the mesh may lie off the true surface along its normal, for the
// choice of the mosaic that textures a triangle: the LMS200's statistical
// range error, 1 sigma, in mm mode (SICK LMS200 technical description: 5 mm).
constexpr double kSurfaceUncertaintyM = 0.005;

// Where another station's mosaic places a triangle's texture this many
// times nearer its true place than its own station's does (TextureError),
// it textures it (well above 1: the texture stays in one piece, and each
// station's own photographs keep what they see well; the stations'
// exposures never agree exactly).
constexpr double kBetterTexture = 2.0;

// A triangle's texture coordinates in a mosaic: false where a corner lies
// off it (a part no photograph took).
bool CornerSt(const SphereMosaic& sphere, const std::array<Eigen::Vector3d, 3>& corners, std::array<Eigen::Vector2d, 3>& st) {
  for (int c = 0; c < 3; ++c) st[c] = sphere.St(corners[c]);
  // Across the seam of a mosaic that closes the circle: the corners on one side.
  const double lo = std::min({st[0].x(), st[1].x(), st[2].x()}), hi = std::max({st[0].x(), st[1].x(), st[2].x()});
  if (sphere.FullCircle() && hi - lo > 0.5)
    for (auto& c : st)
      if (c.x() < 0.5) c.x() += 1.0;
  bool inside = true;
  for (const auto& c : st) inside = inside && c.y() >= 0 && c.y() <= 1 && (sphere.FullCircle() || (c.x() >= 0 && c.x() <= 1));
  return inside;
}

// Whether a mosaic's photographs show a triangle: every corner seen, and
// no more than one hidden behind a nearer scan point.
bool ShowsTriangle(const SphereMosaic& sphere, const std::array<Eigen::Vector3d, 3>& corners) {
  int hidden = 0;
  for (const auto& c : corners) {
    if (!sphere.Seen(c)) return false;
    hidden += sphere.Occluded(c, kOccluderDepthM);
  }
  return hidden <= 1;
}

// How far off, on the surface, a mosaic's texel for a surface point at
// `x` with outward normal `n` may lie (m; infinity where the surface faces
// away): the photographs' footprint there, the mosaic's angular step times
// the range over the cosine between the line of sight and the normal, and
// the texture's slide along the surface where the mesh is off the true
// surface by kSurfaceUncertaintyM along its normal, that times the tangent
// of the angle (seen edge-on, near the object's outline from that
// station, the slide is the whole texel and more, and the texels there
// are half the wall behind).
double TextureError(const SphereMosaic& sphere, const Eigen::Vector3d& x, const Eigen::Vector3d& n) {
  const Eigen::Vector3d ray = sphere.world_from_sphere.translation() - x;
  const double r = ray.norm();
  const double c = r > 0 ? n.dot(ray) / r : 0.0;
  if (!(c > 1e-3)) return std::numeric_limits<double>::infinity();
  const double footprint = r * std::max(sphere.dtheta, sphere.dphi) / c;
  const double slide = kSurfaceUncertaintyM * std::sqrt(std::max(0.0, 1 - c * c)) / c;
  return std::hypot(footprint, slide);
}

// Each triangle's unit normal, smoothed over its corners' neighbours (the
// range noise tilts the small triangles at random): the sum of the
// area-weighted normals of the triangles at its corners. The triangles
// face the station they were made from, which looks at the object from
// outside, so the normals point out of it.
std::vector<Eigen::Vector3d> SmoothTriangleNormals(const Cloud& cloud, const ObjectMesh& mesh) {
  std::vector<Eigen::Vector3d> at(mesh.vertices.size(), Eigen::Vector3d::Zero());
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Eigen::Vector3d& a = cloud.points[mesh.vertices[t[0]]];
    const Eigen::Vector3d n = (cloud.points[mesh.vertices[t[1]]] - a).cross(cloud.points[mesh.vertices[t[2]]] - a);
    for (int c = 0; c < 3; ++c) at[t[c]] += n;
  }
  std::vector<Eigen::Vector3d> out(mesh.triangles.size());
  for (size_t k = 0; k < mesh.triangles.size(); ++k) {
    const Eigen::Vector3d n = at[mesh.triangles[k][0]] + at[mesh.triangles[k][1]] + at[mesh.triangles[k][2]];
    out[k] = n.norm() > 0 ? Eigen::Vector3d(n.normalized()) : Eigen::Vector3d::Zero();
  }
  return out;
}

}  // namespace

std::vector<ModelObject> ObjectModels(const Reconstruction& r) {
  std::vector<ModelObject> out;
  for (size_t k = 0; k < r.object_meshes.size(); ++k) {
    const ObjectMesh& mesh = r.object_meshes[k];
    if (mesh.triangles.empty()) continue;
    // Each triangle takes its texture from its own station's mosaic where
    // that station's photographs show it, unless another station's show it
    // too and place its texture kBetterTexture times better (TextureError:
    // its own camera sees it edge-on, near the object's outline from
    // there); where they do not show it (a nearer object hides it from the
    // camera, which is not where the scanner is, or no photograph took
    // it), from another station's mosaic that does; failing both, from its
    // own station's where the corners lie on it, else it is left
    // untextured. One part per mosaic, in the order of the mesh's stations.
    std::vector<int> sphere_of_grid(mesh.stations.size(), -1);
    for (size_t g = 0; g < mesh.stations.size(); ++g)
      for (size_t s = 0; s < r.spheres.size(); ++s)
        if (r.sphere_station[s] == mesh.stations[g]) sphere_of_grid[g] = static_cast<int>(s);
    std::vector<int> order;  // spheres: the mesh's stations' first, then the others
    for (int s : sphere_of_grid)
      if (s >= 0) order.push_back(s);
    for (size_t s = 0; s < r.spheres.size(); ++s)
      if (std::find(order.begin(), order.end(), static_cast<int>(s)) == order.end()) order.push_back(static_cast<int>(s));
    std::vector<int> chosen(mesh.triangles.size(), -1);
    std::vector<std::array<Eigen::Vector2d, 3>> st(mesh.triangles.size());
    const std::vector<Eigen::Vector3d> normal = SmoothTriangleNormals(r.cloud, mesh);
    for (size_t t = 0; t < mesh.triangles.size(); ++t) {
      std::array<Eigen::Vector3d, 3> corners;
      for (int c = 0; c < 3; ++c) corners[c] = r.cloud.points[mesh.vertices[mesh.triangles[t][c]]];
      const Eigen::Vector3d x = (corners[0] + corners[1] + corners[2]) / 3.0;
      int own = -1;
      for (size_t g = 0; g < mesh.stations.size(); ++g)
        if (mesh.stations[g] == mesh.triangle_station[t]) own = sphere_of_grid[g];
      std::array<Eigen::Vector2d, 3> c_st;
      bool own_shows = false;
      double best = std::numeric_limits<double>::infinity();
      if (own >= 0 && CornerSt(r.spheres[own], corners, c_st) && ShowsTriangle(r.spheres[own], corners)) {
        chosen[t] = own, st[t] = c_st, own_shows = true;
        best = TextureError(r.spheres[own], x, normal[t]) / kBetterTexture;
      }
      // Another station's mosaic that shows it and places its texture
      // better by kBetterTexture takes it (the own station's camera sees it
      // edge-on, near the object's outline from there); failing its own,
      // the first other that shows it.
      for (int s : order)
        if (s != own && CornerSt(r.spheres[s], corners, c_st) && ShowsTriangle(r.spheres[s], corners)) {
          const double e = TextureError(r.spheres[s], x, normal[t]);
          if (chosen[t] < 0 || e < best) chosen[t] = s, st[t] = c_st, best = e;
          if (!own_shows) break;
        }
      if (chosen[t] < 0 && own >= 0 && CornerSt(r.spheres[own], corners, c_st)) chosen[t] = own, st[t] = c_st;
    }
    std::vector<int> parts;  // the spheres used, in `order`
    for (int s : order)
      if (std::find(chosen.begin(), chosen.end(), s) != chosen.end()) parts.push_back(s);
    const bool untextured = std::find(chosen.begin(), chosen.end(), -1) != chosen.end();
    if (untextured) parts.push_back(-1);
    const std::string base = "object" + std::to_string(k);
    for (int s : parts) {
      ModelObject o;
      if (s >= 0) {
        o.url = SphereTextureFile(r, s);
        o.name = parts.size() > 1 ? base + "_station" + std::to_string(r.sphere_station[s]) : base;
      } else {
        o.name = parts.size() > 1 ? base + "_untextured" : base;
      }
      std::unordered_map<int32_t, int> local;
      for (size_t t = 0; t < mesh.triangles.size(); ++t) {
        if (chosen[t] != s) continue;
        Eigen::Vector3i tri;
        for (int c = 0; c < 3; ++c) {
          const int32_t point = mesh.vertices[mesh.triangles[t][c]];
          auto [it, fresh] = local.try_emplace(point, static_cast<int>(o.vertices.size()));
          if (fresh) o.vertices.push_back(r.cloud.points[point]);
          tri[c] = it->second;
        }
        o.triangles.push_back(tri);
        if (s >= 0)
          for (const auto& c : st[t]) o.corner_st.push_back(c);
      }
      out.push_back(std::move(o));
    }
  }
  return out;
}

namespace {

json PlanesJson(const Reconstruction& r) {
  const Segmentation& seg = r.segmentation;
  std::vector<const PlaneTexture*> texture_of(seg.planes.size(), nullptr);
  if (r.textures)
    for (const PlaneTexture& pt : r.textures->planes)
      if (pt.texels_seen > 0) texture_of[pt.plane] = &pt;
  json planes = json::array();
  for (size_t i = 0; i < seg.planes.size(); ++i) {
    const Plane& p = seg.planes[i];
    json regions = json::array();
    for (const PlaneRegion& reg : r.regions[i].regions) {
      json holes = json::array();
      for (const auto& h : reg.holes) holes.push_back(Ring(h));
      regions.push_back({{"area_m2", reg.area_m2}, {"outer", Ring(reg.outer)}, {"holes", holes}});
    }
    planes.push_back({{"id", i}, {"normal", Point(p.normal)}, {"d", p.d}, {"point_count", p.count},
                      {"area_m2", r.regions[i].area_m2}, {"rms_m", p.rms_m}, {"centroid", Point(p.centroid)},
                      {"edge_limit_m", r.regions[i].edge_limit_m}, {"regions", regions}});
    if (const PlaneTexture* pt = texture_of[i])
      planes.back()["texture"] = {{"file", "textures/plane_" + std::to_string(i) + ".png"}, {"origin", Point(pt->origin)},
                                  {"u", Point(pt->u)}, {"v", Point(pt->v)}, {"pixels_per_m", pt->pixels_per_m},
                                  {"width", pt->rgb.width}, {"height", pt->rgb.height},
                                  {"texels_seen", pt->texels_seen}, {"photometric_offset_m", pt->offset_m}};
  }
  return {{"format", kPlanesFormat}, {"version", 1}, {"planes", planes}};
}

json ViewsJson(const Reconstruction& r) {
  const ViewRefineResult& v = *r.view_refine;
  json views = json::array();
  for (const ViewPose& p : r.views)
    views.push_back({{"file", p.file}, {"start", PoseToJson(p.start)}, {"refined", PoseToJson(p.used)},
                     {"correction_deg", p.correction_rad * kDegPerRad}});
  return {{"format", kViewsFormat}, {"version", 1}, {"pairs_tried", v.pairs_tried}, {"pairs_used", v.pairs_used},
          {"views_refined", v.views_refined}, {"residual_rms_deg", v.residual_rms_rad * kDegPerRad},
          {"refused", v.refused}, {"views", views}};
}

json RegistrationJson(const Reconstruction& r) {
  json stations = json::array();
  for (const StationPose& s : r.stations) {
    const RegistrationResult& x = s.registration;
    json cov = json::array();
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j) cov.push_back(x.covariance(i, j));
    stations.push_back({{"name", s.name}, {"pose_source", ToString(s.pose_source)}, {"start", PoseToJson(s.start)},
                        {"registered", PoseToJson(s.registered)}, {"success", x.success}, {"message", x.message},
                        {"iterations", x.iterations}, {"stages", x.stages}, {"correspondences", x.correspondences},
                        {"overlap", x.overlap}, {"rms_m", x.rms_m}, {"constraint_ratio", x.constraint_ratio},
                        {"covariance_rotation_translation", cov}, {"seconds", x.seconds}});
  }
  return {{"format", kRegistrationFormat}, {"version", 1}, {"stations", stations}};
}

// objects.json: each free-form object's returns, centroid and bounds, largest first.
json ObjectsJson(const Reconstruction& r) {
  const auto v3 = [](const Eigen::Vector3d& x) { return json::array({x.x(), x.y(), x.z()}); };
  json objects = json::array();
  for (const FreeFormObject& o : r.objects.objects) {
    auto v = [](const Eigen::Vector3d& x) { return json::array({x.x(), x.y(), x.z()}); };
    objects.push_back({{"returns", o.points.size()}, {"centroid", v(o.centroid)}, {"min", v(o.box.min())}, {"max", v(o.box.max())},
                       {"station_grid", o.grid}});
    const size_t k = objects.size() - 1;
    if (k < r.object_meshes.size()) {
      const ObjectMesh& m = r.object_meshes[k];
      json mesh = {{"vertices", m.vertices.size()}, {"triangles", m.triangles.size()}, {"stations", m.stations},
                   {"dropped", {{"gap", m.dropped_gap}, {"depth_step", m.dropped_depth}, {"oblique", m.dropped_oblique},
                                {"seen_through", m.dropped_see_through}, {"seen_from_a_better_station", m.dropped_covered}}}};
      if (!m.skipped.empty()) mesh["skipped"] = m.skipped;
      objects.back()["mesh"] = mesh;
    }
  }
  json spheres = json::array();
  for (size_t s = 0; s < r.spheres.size(); ++s) {
    const SphereMosaic& m = r.spheres[s];
    const Eigen::Vector3d c = m.world_from_sphere.translation(), x = m.world_from_sphere.linear().col(0);
    spheres.push_back({{"station", m.station}, {"file", SphereTextureFile(r, s)}, {"centre", v3(c)}, {"forward", v3(x)},
                       {"radius_px", m.radius_px}, {"theta_max_rad", m.theta_max}, {"phi_max_rad", m.phi_max},
                       {"dtheta_rad", m.dtheta}, {"dphi_rad", m.dphi}, {"width", m.rgb.width}, {"height", m.rgb.height},
                       {"views", m.views.size()}, {"seconds", m.seconds}});
  }
  return {{"format", "envrecon-recon-objects"}, {"version", 1}, {"objects", objects}, {"spheres", spheres}};
}

json StatsJson(const Reconstruction& r, double write_s) {
  const SegmentStats& s = r.segmentation.stats;
  json stats = {{"table_i", TableIToJson(s)},
                {"times_s",
                 {{"assemble", r.times.assemble_s}, {"register", r.times.register_s}, {"normals", r.times.normals_s},
                  {"grow", s.grow_s}, {"vicinity", s.vicinity_s}, {"occupation", s.occupation_s},
                  {"residual", s.residual_s}, {"final", s.final_s}, {"regions", r.times.regions_s},
                  {"objects", r.times.objects_s}, {"object_mesh", r.times.object_mesh_s}, {"spheres", r.times.sphere_s},
                  {"write", write_s}}}};
  const ObjectStats& os = r.objects.stats;
  stats["objects"] = {{"objects", r.objects.objects.size()}, {"free_returns", os.free_returns}, {"in_objects", os.in_objects},
                      {"left_out", os.left_out}, {"small_clusters", os.small_clusters}, {"in_small_clusters", os.in_small_clusters},
                      {"part_planes", os.part_planes}, {"in_part_planes", os.in_part_planes}};
  {
    json skipped = json::array();
    long long meshed = 0, triangles = 0;
    for (size_t k = 0; k < r.object_meshes.size(); ++k) {
      const ObjectMesh& m = r.object_meshes[k];
      if (!m.skipped.empty()) skipped.push_back({{"object", k}, {"reason", m.skipped}});
      else ++meshed, triangles += static_cast<long long>(m.triangles.size());
    }
    stats["objects"]["meshed"] = meshed;
    stats["objects"]["triangles"] = triangles;
    stats["objects"]["skipped"] = skipped;  // objects with no mesh, and why
  }
  stats["input"] = {{"points", r.cloud.size()}, {"non_finite_skipped", r.cloud.non_finite_skipped}};
  // The range noise the normals were judged by (NormalOptions::range_noise_m), and whether it took over from the crease tests.
  stats["normals"] = {{"range_noise_m", r.normals.range_noise_m}, {"noise_judged", r.normals.noise_judged}};
  if (!r.partial_stations.empty()) {
    json partial = json::array();
    for (const auto& [name, lines] : r.partial_stations) partial.push_back({{"station", name}, {"lines", lines}});
    stats["partial_stations"] = partial;  // taken while still being acquired (--allow-partial)
  }
  if (r.textures) {
    json planes = json::array();
    for (const PlaneTexture& pt : r.textures->planes)
      planes.push_back({{"plane", pt.plane}, {"width", pt.rgb.width}, {"height", pt.rgb.height},
                        {"pixels_per_m", pt.pixels_per_m}, {"texels_in_regions", pt.texels_in_regions},
                        {"texels_seen", pt.texels_seen}, {"photometric_offset_m", pt.offset_m}});
    stats["texture"] = {{"views", r.textures->gains.size()}, {"gains", r.textures->gains},
                        {"overlap_pairs", r.textures->overlap_pairs}, {"planes", planes}};
    stats["times_s"]["read_images"] = r.times.read_images_s;
    stats["times_s"]["texture"] = r.times.texture_s;
  }
  if (r.view_refine) {
    const ViewRefineResult& v = *r.view_refine;
    stats["view_refine"] = {{"pairs_tried", v.pairs_tried}, {"pairs_used", v.pairs_used}, {"views_refined", v.views_refined},
                            {"residual_rms_deg", v.residual_rms_rad * kDegPerRad}};
    stats["times_s"]["view_refine"] = r.times.view_refine_s;
  }
  return stats;
}

// A document of ours: its format name and version checked.
void CheckFormat(const JsonIn& in, const char* format) {
  if (!in.raw().is_object()) in.Fail(std::string("expected an object (an ") + format + " document)");
  if (in["format"].Str() != format) in["format"].Fail(std::string("expected \"") + format + "\"");
  if (in["version"].Int(0, 1000) != 1) in["version"].Fail("version 1 expected");
}

std::vector<Eigen::Vector3d> ParseRing(const JsonIn& ring) {
  std::vector<Eigen::Vector3d> out;
  for (size_t k = 0; k < ring.Size(); ++k) out.push_back(ring.At(k).Vec3());
  return out;
}

Eigen::Vector3d UnitVec3(const JsonIn& v) {
  const Eigen::Vector3d n = v.Vec3();
  if (std::abs(n.norm() - 1.0) > 1e-6) v.Fail("expected a unit vector");
  return n;
}

constexpr long long kMaxCount = 1LL << 40;

}  // namespace

nlohmann::json TableIToJson(const SegmentStats& s) {
  const double n = static_cast<double>(std::max<long long>(1, s.points));
  return {{"scene_points", s.points},
          {"initial_planes", s.initial_planes},
          {"initial_discarded", s.initial_discarded},
          {"initial_discarded_fraction", s.initial_discarded / n},
          {"vicinity_planes", s.vicinity_planes},
          {"occupation_planes", s.occupation_planes},
          {"residual_planes", s.residual_planes},
          {"curved_regions", s.curved_regions},
          {"edge_on_planes", s.edge_on_planes},
          {"unoccupied_final_planes", s.unoccupied_final_planes},
          {"final_planes", s.final_planes},
          {"final_discarded", s.final_discarded},
          {"final_discarded_fraction", s.final_discarded / n}};
}

void CheckOutputDir(const fs::path& dir) {
  if (!fs::exists(dir)) return;
  if (!fs::is_directory(dir)) throw InputError(dir.string() + ": exists and is not a directory");
  if (!fs::is_empty(dir) && !fs::exists(dir / kRunFile))
    throw InputError(dir.string() + ": folder is not empty and was not written by envrecon; choose another -o");
}

void PrepareOutputDir(const fs::path& dir) {
  CheckOutputDir(dir);
  if (fs::exists(dir)) {
    if (!fs::is_empty(dir))
      // Everything an earlier envrecon command wrote here, so nothing stale stays beside new results.
      for (const char* part : {"scans", "images", "ground_truth", "manifest.json", kRunFile, "report.md", "report",
                               "metrics.json", "recon", "labels.ply", "planes.json", "model.wrl", "model.obj", "model.mtl",
                               "model.glb", "textures", "stats.json", "registration.json", "views.json", "objects.json",
                               "object_meshes.json"})
        fs::remove_all(dir / part);
  }
  fs::create_directories(dir);
}

double WriteReconstruction(const Reconstruction& r, const fs::path& dir, int threads) {
  if (!r.success || r.segmentation.label.size() != r.cloud.size() || r.regions.size() != r.segmentation.planes.size())
    throw InputError(dir.string() + ": cannot write a reconstruction that did not run to its end (" + r.message + ")");
  const auto t = std::chrono::steady_clock::now();
  // Every file is its own: they are written over the threads, each a task
  // (the same bytes whatever the threads; the first failure is rethrown),
  // the models after the textures they embed.
  const std::vector<ModelObject> objects = ObjectModels(r);
  std::vector<ModelTexture> textures;
  std::vector<std::function<void()>> tasks, models;
  tasks.push_back([&] { WriteFileAtomic(dir / "object_meshes.json", ObjectMeshesJson(objects).dump() + "\n"); });
  tasks.push_back([&] { WriteLabelsPly(dir / "labels.ply", r.cloud.points, r.segmentation.label); });
  tasks.push_back([&] {
    WriteFileAtomic(dir / "planes.json", PlanesJson(r).dump(1) + "\n");
    WriteFileAtomic(dir / "objects.json", ObjectsJson(r).dump(1) + "\n");
  });
  ModelTasks(r, dir, objects, textures, tasks, models);
  for (const std::vector<std::function<void()>>* phase : {&tasks, &models})
    ParallelFor(phase->size(), ThreadCount(threads), 1, [&](size_t b, size_t e, int) {
      for (size_t k = b; k < e; ++k) (*phase)[k]();
    });
  const double write_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  if (r.view_refine) WriteFileAtomic(dir / "views.json", ViewsJson(r).dump(1) + "\n");
  if (!r.stations.empty()) WriteFileAtomic(dir / "registration.json", RegistrationJson(r).dump(2) + "\n");
  WriteFileAtomic(dir / "stats.json", StatsJson(r, write_s).dump(2) + "\n");
  return write_s;
}

std::vector<PlaneRecord> ParsePlanesJson(const std::string& text, const std::string& file) {
  const json doc = ParseJson(text, file);
  const JsonIn in(doc, file);
  CheckFormat(in, kPlanesFormat);
  std::vector<PlaneRecord> out;
  const JsonIn planes = in["planes"];
  for (size_t i = 0; i < planes.Size(); ++i) {
    const JsonIn p = planes.At(i);
    if (p["id"].Int(0, kMaxCount) != static_cast<long long>(i)) p["id"].Fail("expected " + std::to_string(i) + " (planes in id order)");
    PlaneRecord r;
    r.plane.normal = UnitVec3(p["normal"]);
    r.plane.d = p["d"].Num();
    r.plane.count = p["point_count"].Int(0, kMaxCount);
    r.plane.rms_m = p["rms_m"].Num();
    r.plane.centroid = p["centroid"].Vec3();
    r.area_m2 = p["area_m2"].Num();
    r.edge_limit_m = p["edge_limit_m"].Num();
    const JsonIn regions = p["regions"];
    for (size_t k = 0; k < regions.Size(); ++k) {
      const JsonIn g = regions.At(k);
      PlaneRegion reg;
      reg.area_m2 = g["area_m2"].Num();
      reg.outer = ParseRing(g["outer"]);
      for (size_t h = 0; h < g["holes"].Size(); ++h) reg.holes.push_back(ParseRing(g["holes"].At(h)));
      r.regions.push_back(std::move(reg));
    }
    if (p.Has("texture")) {
      const JsonIn t = p["texture"];
      TextureRecord tr;
      tr.file = t["file"].Str();
      if (tr.file.empty() || tr.file.front() == '/' || tr.file.find("..") != std::string::npos)
        t["file"].Fail("expected a file inside the folder");
      tr.origin = t["origin"].Vec3(), tr.u = UnitVec3(t["u"]), tr.v = UnitVec3(t["v"]);
      tr.pixels_per_m = t["pixels_per_m"].Num();
      if (!(tr.pixels_per_m > 0)) t["pixels_per_m"].Fail("must be positive");
      tr.width = static_cast<int>(t["width"].Int(1, 1 << 16));
      tr.height = static_cast<int>(t["height"].Int(1, 1 << 16));
      tr.texels_seen = t["texels_seen"].Int(0, static_cast<long long>(tr.width) * tr.height);
      tr.offset_m = t["photometric_offset_m"].Num();
      r.texture = std::move(tr);
    }
    out.push_back(std::move(r));
  }
  return out;
}

StatsRecord ParseStatsJson(const std::string& text, const std::string& file) {
  const json doc = ParseJson(text, file);
  const JsonIn in(doc, file);
  if (!doc.is_object()) in.Fail("expected an object (stats.json: table_i, times_s)");
  StatsRecord s;
  const JsonIn t = in["table_i"];
  SegmentStats& c = s.table_i;
  c.points = t["scene_points"].Int(0, kMaxCount);
  c.initial_planes = t["initial_planes"].Int(0, kMaxCount);
  c.initial_discarded = t["initial_discarded"].Int(0, c.points);
  c.vicinity_planes = t["vicinity_planes"].Int(0, kMaxCount);
  c.occupation_planes = t["occupation_planes"].Int(0, kMaxCount);
  c.residual_planes = t["residual_planes"].Int(0, kMaxCount);
  // The dropped planes' counts (absent from stats.json written before them: 0).
  if (t.Has("curved_regions")) c.curved_regions = t["curved_regions"].Int(0, kMaxCount);
  if (t.Has("edge_on_planes")) c.edge_on_planes = t["edge_on_planes"].Int(0, kMaxCount);
  if (t.Has("unoccupied_final_planes")) c.unoccupied_final_planes = t["unoccupied_final_planes"].Int(0, kMaxCount);
  c.final_planes = t["final_planes"].Int(0, kMaxCount);
  c.final_discarded = t["final_discarded"].Int(0, c.points);
  const JsonIn times = in["times_s"];
  if (!times.raw().is_object()) times.Fail("expected an object of seconds by step");
  for (const auto& [step, value] : times.raw().items()) {
    const double v = times[step].Num();
    if (v < 0) times[step].Fail("a time cannot be negative");
    s.times_s[step] = v;
  }
  auto time_of = [&](const char* step) { return s.times_s.count(step) ? s.times_s.at(step) : 0.0; };
  c.grow_s = time_of("grow"), c.vicinity_s = time_of("vicinity"), c.occupation_s = time_of("occupation");
  c.residual_s = time_of("residual"), c.final_s = time_of("final");
  if (in.Has("texture")) {
    const JsonIn x = in["texture"];
    s.textured = true;
    s.texture_views = static_cast<int>(x["views"].Int(0, 1 << 20));
    for (size_t k = 0; k < x["gains"].Size(); ++k) s.gains.push_back(x["gains"].At(k).Num());
    if (s.gains.size() != static_cast<size_t>(s.texture_views))
      x["gains"].Fail("has " + std::to_string(s.gains.size()) + " gains for " + std::to_string(s.texture_views) + " views");
    s.overlap_pairs = x["overlap_pairs"].Int(0, kMaxCount);
  }
  return s;
}

ViewsRecord ParseViewsJson(const std::string& text, const std::string& file) {
  const json doc = ParseJson(text, file);
  const JsonIn in(doc, file);
  CheckFormat(in, kViewsFormat);
  ViewsRecord v;
  v.pairs_tried = static_cast<int>(in["pairs_tried"].Int(0, 1000000000));
  v.pairs_used = static_cast<int>(in["pairs_used"].Int(0, v.pairs_tried));
  v.views_refined = static_cast<int>(in["views_refined"].Int(0, 1000000000));
  v.residual_rms_rad = in["residual_rms_deg"].Num() / kDegPerRad;
  for (size_t k = 0; k < in["refused"].Size(); ++k) v.refused.push_back(in["refused"].At(k).Str());
  const JsonIn views = in["views"];
  for (size_t k = 0; k < views.Size(); ++k) {
    const JsonIn x = views.At(k);
    v.views.push_back({x["file"].Str(), x["start"].Pose(), x["refined"].Pose(), x["correction_deg"].Num() / kDegPerRad});
  }
  if (v.views_refined > static_cast<int>(v.views.size()))
    in["views_refined"].Fail("is more than the " + std::to_string(v.views.size()) + " views");
  return v;
}

std::vector<StationPose> ParseRegistrationJson(const std::string& text, const std::string& file) {
  const json doc = ParseJson(text, file);
  const JsonIn in(doc, file);
  CheckFormat(in, kRegistrationFormat);
  std::vector<StationPose> out;
  const JsonIn sts = in["stations"];
  for (size_t k = 0; k < sts.Size(); ++k) {
    const JsonIn s = sts.At(k);
    StationPose p;
    p.name = s["name"].Str();
    const auto source = ParsePoseSource(s["pose_source"].Str());
    if (!source) s["pose_source"].Fail("ground_truth, odometry or manual");
    p.pose_source = *source;
    p.start = s["start"].Pose();
    p.registered = s["registered"].Pose();
    RegistrationResult& x = p.registration;
    x.success = s["success"].Bool();
    x.message = s["message"].Str();
    x.iterations = static_cast<int>(s["iterations"].Int(0, 1000000000));
    x.stages = static_cast<int>(s["stages"].Int(0, 1000000000));
    x.correspondences = s["correspondences"].Int(0, kMaxCount);
    x.overlap = s["overlap"].Num();
    x.rms_m = s["rms_m"].Num();
    x.constraint_ratio = s["constraint_ratio"].Num();
    const JsonIn cov = s["covariance_rotation_translation"];
    if (cov.Size() != 36) cov.Fail("expected 36 numbers (6 x 6, row by row)");
    for (int i = 0; i < 36; ++i) x.covariance(i / 6, i % 6) = cov.At(static_cast<size_t>(i)).Num();
    x.seconds = s["seconds"].Num();
    x.correction = p.registered * p.start.inverse();
    for (const StationPose& other : out)
      if (other.name == p.name) s["name"].Fail("station " + p.name + " appears twice");
    out.push_back(std::move(p));
  }
  return out;
}

std::vector<Plane> ReconFolder::Planes() const {
  std::vector<Plane> out;
  for (const PlaneRecord& p : planes) out.push_back(p.plane);
  return out;
}

ReconFolder ReadReconstruction(const fs::path& dir) {
  ReconFolder f;
  f.dir = dir;
  const fs::path labels = dir / "labels.ply";
  PlyPoints ply = ReadPly(labels);
  if (ply.plane.size() != ply.points.size())
    throw InputError(labels.string() + ": has no plane label per point (not a labels.ply of envrecon reconstruct)");
  f.points = std::move(ply.points);
  f.labels = std::move(ply.plane);
  f.planes = ParsePlanesJson(ReadWholeFile(dir / "planes.json"), (dir / "planes.json").string());
  for (int32_t l : f.labels)
    if (l < -1 || l >= static_cast<int32_t>(f.planes.size()))
      throw InputError(labels.string() + ": plane label " + std::to_string(l) + " is not in planes.json");
  f.stats = ParseStatsJson(ReadWholeFile(dir / "stats.json"), (dir / "stats.json").string());
  if (f.stats.table_i.points != static_cast<long long>(f.points.size()))
    throw InputError((dir / "stats.json").string() + ": table_i.scene_points: " + std::to_string(f.stats.table_i.points) +
                     ", labels.ply has " + std::to_string(f.points.size()) + " points");
  if (fs::exists(dir / "views.json")) f.views = ParseViewsJson(ReadWholeFile(dir / "views.json"), (dir / "views.json").string());
  if (fs::exists(dir / "registration.json"))
    f.stations = ParseRegistrationJson(ReadWholeFile(dir / "registration.json"), (dir / "registration.json").string());
  if (fs::exists(dir / "object_meshes.json"))
    f.objects = ParseObjectMeshesJson(ReadWholeFile(dir / "object_meshes.json"), (dir / "object_meshes.json").string());
  return f;
}

std::vector<PlaneTexture> ReadTextures(const ReconFolder& folder) {
  std::vector<PlaneTexture> out;
  for (size_t i = 0; i < folder.planes.size(); ++i) {
    if (!folder.planes[i].texture) continue;
    const TextureRecord& t = *folder.planes[i].texture;
    PlaneTexture pt;
    pt.plane = static_cast<int>(i);
    pt.origin = t.origin, pt.u = t.u, pt.v = t.v;
    pt.pixels_per_m = t.pixels_per_m;
    pt.offset_m = t.offset_m;
    const fs::path file = folder.dir / t.file;
    const Image8 img = ReadImage8(file);
    if (img.channels != 4 || img.width != t.width || img.height != t.height)
      throw InputError(file.string() + ": " + std::to_string(img.width) + " x " + std::to_string(img.height) + " x " +
                       std::to_string(img.channels) + ", not the " + std::to_string(t.width) + " x " +
                       std::to_string(t.height) + " RGBA texture planes.json describes");
    pt.rgb = ImageF(img.width, img.height, 3);
    pt.mask = Image8(img.width, img.height, 1);
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x) {
        for (int k = 0; k < 3; ++k) pt.rgb.at(x, y, k) = img.at(x, y, k) / 255.0f;
        pt.mask.at(x, y) = img.at(x, y, 3) > 127 ? 255 : 0;
        pt.texels_seen += pt.mask.at(x, y) ? 1 : 0;
      }
    out.push_back(std::move(pt));
  }
  return out;
}

}  // namespace envrecon
