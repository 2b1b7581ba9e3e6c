#include "eval/object_metrics.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <map>
#include <optional>
#include <random>

#include "recon/base/error.h"
#include "recon/base/kdtree.h"
#include "recon/data/cloud.h"
#include "sim/analytic.h"

namespace envrecon {

namespace {

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

double Within(const std::vector<double>& v, double d) {
  if (v.empty()) return 0.0;
  return static_cast<double>(std::count_if(v.begin(), v.end(), [&](double x) { return x <= d; })) / static_cast<double>(v.size());
}

double F(double p, double r) { return p + r > 0 ? 2 * p * r / (p + r) : 0.0; }

}  // namespace

namespace {

// A free-form object's mesh on the cloud: each triangle's corners as indices of returns.
struct MeshOnCloud {
  int object = -1;
  std::vector<std::array<int32_t, 3>> triangles;
};

// SplitMix64 (Steele, Lea and Flood, "Fast splittable pseudorandom number
// generators", OOPSLA 2014): a triangle's samples drawn from its own seed,
// so the scores do not depend on the order the triangles come in.
struct SplitMix64 {
  uint64_t state;
  uint64_t Next() {
    uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }
};

SplitMix64 TriangleRng(uint64_t seed, std::array<int32_t, 3> t) {
  std::sort(t.begin(), t.end());
  SplitMix64 g{seed};
  for (int32_t v : t) g.state ^= static_cast<uint64_t>(static_cast<uint32_t>(v)), g.Next();
  return g;
}

std::vector<ObjectMeshScore> ScoreMeshes(const sim::Scene& scene, const std::vector<int32_t>& truth,
                                         const std::vector<Eigen::Vector3d>& true_points, const std::vector<Eigen::Vector3d>& points,
                                         const std::vector<int32_t>& label, const std::vector<int32_t>& grid_id,
                                         const std::vector<MeshOnCloud>& meshes, const ObjectMeshScoreOptions& o) {
  if (!(o.sample_spacing_m > 0)) throw OptionError("the objects' sample spacing must be positive");
  const std::vector<sim::Surface> surfaces = sim::SceneSurfaces(scene);
  auto free_form = [&](int32_t s) { return s >= 0 && static_cast<size_t>(s) < surfaces.size() && !surfaces[s].planar; };
  // The true free-form surfaces reached, with their returns per station.
  std::map<int, std::map<int, long long>> per_station;
  std::map<int, long long> on_planes;
  for (size_t i = 0; i < truth.size(); ++i)
    if (free_form(truth[i])) {
      ++per_station[truth[i]][grid_id.empty() ? -1 : grid_id[i]];
      if (i < label.size() && label[i] >= 0) ++on_planes[truth[i]];
    }
  // Each object's true surface: where most of its mesh's vertices are.
  std::vector<int> object_surface(meshes.size(), -1);
  for (size_t k = 0; k < meshes.size(); ++k) {
    std::vector<int32_t> vertices;
    for (const auto& t : meshes[k].triangles) vertices.insert(vertices.end(), t.begin(), t.end());
    std::sort(vertices.begin(), vertices.end());
    vertices.erase(std::unique(vertices.begin(), vertices.end()), vertices.end());
    std::map<int, long long> votes;
    for (int32_t i : vertices) ++votes[truth[i]];
    long long best = 0;
    for (const auto& [s, n] : votes)
      if (n > best) best = n, object_surface[k] = s;
    if (!free_form(object_surface[k])) object_surface[k] = -1;
  }
  // Each triangle's: where two or three of its vertices are, when that is
  // a free-form surface (an object of two parts, the extinguisher's body and
  // top, is scored part by part); else its object's (a triangle on a wall
  // counts against its object's accuracy).
  std::vector<std::vector<int>> triangle_surface(meshes.size());
  for (size_t k = 0; k < meshes.size(); ++k)
    for (const auto& t : meshes[k].triangles) {
      const int a = truth[t[0]], b = truth[t[1]], c = truth[t[2]];
      const int major = (a == b || a == c) ? a : (b == c ? b : -1);
      triangle_surface[k].push_back(free_form(major) ? major : object_surface[k]);
    }
  std::vector<ObjectMeshScore> out;
  for (const auto& [surface, stations] : per_station) {
    ObjectMeshScore sc;
    sc.surface = surface;
    sc.name = surfaces[surface].name;
    for (const auto& [g, n] : stations) sc.returns += n, sc.most_from_one_station = std::max(sc.most_from_one_station, n);
    sc.on_planes = on_planes[surface];
    const sim::Shape& shape = scene.objects.at(surfaces[surface].object).shape;
    // A true mesh's distances through its grid of triangles (the same exact
    // distances as DistanceToShape's, without visiting every triangle).
    std::optional<sim::MeshDistance> mesh_distance;
    if (const auto* mesh = std::get_if<sim::MeshShape>(&shape)) mesh_distance.emplace(mesh->vertices, mesh->triangles);
    auto distance = [&](const Eigen::Vector3d& q) { return mesh_distance ? (*mesh_distance)(q) : sim::DistanceToShape(shape, q); };
    // The meshes of the objects on this surface: samples on them, and their triangles.
    std::vector<double> accuracy;
    std::vector<std::array<Eigen::Vector3d, 3>> triangles;
    for (size_t k = 0; k < meshes.size(); ++k) {
      bool any = false;
      for (size_t ti = 0; ti < meshes[k].triangles.size(); ++ti) {
        if (triangle_surface[k][ti] != surface) continue;
        any = true;
        const std::array<int32_t, 3>& t = meshes[k].triangles[ti];
        const std::array<Eigen::Vector3d, 3> v = {points[t[0]], points[t[1]], points[t[2]]};
        triangles.push_back(v);
        SplitMix64 rng = TriangleRng(o.seed, t);
        const double area = 0.5 * (v[1] - v[0]).cross(v[2] - v[0]).norm();
        const double expected = area / (o.sample_spacing_m * o.sample_spacing_m);
        long long n = static_cast<long long>(expected);
        if (rng.Uniform() < expected - static_cast<double>(n)) ++n;
        for (long long s = 0; s < n; ++s) {
          double a = rng.Uniform(), b = rng.Uniform();
          if (a + b > 1) a = 1 - a, b = 1 - b;
          accuracy.push_back(distance(v[0] + a * (v[1] - v[0]) + b * (v[2] - v[0])));
        }
      }
      if (any) sc.objects.push_back(meshes[k].object);
    }
    sc.triangles = static_cast<long long>(triangles.size());
    std::vector<double> completeness;
    if (!triangles.empty()) {
      std::vector<Eigen::Vector3d> centroids;
      for (const auto& t : triangles) centroids.push_back((t[0] + t[1] + t[2]) / 3.0);
      PointsAdaptor adaptor{centroids};
      KdTree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16));
      tree.buildIndex();
      const size_t k = std::min<size_t>(16, centroids.size());
      std::vector<uint32_t> idx(k);
      std::vector<double> d2(k);
      for (size_t i = 0; i < truth.size(); ++i) {
        if (truth[i] != surface) continue;
        const Eigen::Vector3d& p = true_points[i];
        const size_t found = tree.knnSearch(p.data(), k, idx.data(), d2.data());
        double best = std::numeric_limits<double>::infinity();
        for (size_t j = 0; j < found; ++j) {
          const auto& t = triangles[idx[j]];
          best = std::min(best, (p - sim::ClosestPointOnTriangle(p, t[0], t[1], t[2])).norm());
        }
        completeness.push_back(best);
      }
    } else {
      for (size_t i = 0; i < truth.size(); ++i)
        if (truth[i] == surface) completeness.push_back(std::numeric_limits<double>::infinity());
    }
    std::sort(sc.objects.begin(), sc.objects.end());
    sc.accuracy_mean_m = Mean(accuracy), sc.accuracy_median_m = Median(accuracy);
    sc.completeness_mean_m = triangles.empty() ? 0.0 : Mean(completeness), sc.completeness_median_m = triangles.empty() ? 0.0 : Median(completeness);
    sc.precision_1cm = Within(accuracy, 0.01), sc.recall_1cm = Within(completeness, 0.01), sc.f_1cm = F(sc.precision_1cm, sc.recall_1cm);
    sc.precision_2cm = Within(accuracy, 0.02), sc.recall_2cm = Within(completeness, 0.02), sc.f_2cm = F(sc.precision_2cm, sc.recall_2cm);
    out.push_back(std::move(sc));
  }
  return out;
}

// The object a part of object_meshes.json belongs to: k of object{k}, object{k}_...; -1 for another name.
int PartObject(const std::string& name) {
  if (name.rfind("object", 0) != 0) return -1;
  size_t i = 6;
  int k = 0;
  while (i < name.size() && std::isdigit(static_cast<unsigned char>(name[i])) && k < 100000000) k = 10 * k + (name[i++] - '0');
  if (i == 6 || (i < name.size() && name[i] != '_')) return -1;
  return k;
}

}  // namespace

std::vector<ObjectMeshScore> ScoreObjectMeshes(const sim::Scene& scene, const Dataset& ds, const Reconstruction& r,
                                               const ObjectMeshScoreOptions& o) {
  if (!ds.truth) throw InputError("scoring the objects needs the dataset's ground truth");
  const std::vector<int32_t> truth = TruthSurfaces(ds);
  if (truth.size() != r.cloud.size())
    throw InputError("scoring the objects: the reconstruction has " + std::to_string(r.cloud.size()) + " points, the dataset's truth " +
                     std::to_string(truth.size()));
  std::vector<MeshOnCloud> meshes(std::min(r.object_meshes.size(), r.objects.objects.size()));
  for (size_t k = 0; k < meshes.size(); ++k) {
    const ObjectMesh& m = r.object_meshes[k];
    meshes[k].object = static_cast<int>(k);
    for (const Eigen::Vector3i& t : m.triangles) meshes[k].triangles.push_back({m.vertices[t[0]], m.vertices[t[1]], m.vertices[t[2]]});
  }
  return ScoreMeshes(scene, truth, TruthPoints(ds, r.cloud), r.cloud.points, r.segmentation.label, r.cloud.grid_id, meshes, o);
}

std::vector<ObjectMeshScore> ScoreObjectMeshes(const sim::Scene& scene, const Dataset& ds, const ReconFolder& folder,
                                               const ObjectMeshScoreOptions& o) {
  if (!ds.truth) throw InputError("scoring the objects needs the dataset's ground truth");
  const std::string where = (folder.dir / "object_meshes.json").string();
  // The cloud the model was built on: the dataset posed as registration.json says, where written.
  Dataset posed = ds;
  if (!folder.stations.empty()) {
    if (folder.stations.size() != ds.stations.size())
      throw InputError((folder.dir / "registration.json").string() + ": " + std::to_string(folder.stations.size()) +
                       " stations, the dataset " + std::to_string(ds.stations.size()));
    for (size_t s = 0; s < ds.stations.size(); ++s) posed.stations[s].world_from_robot = folder.stations[s].registered;
  }
  const Cloud cloud = AssembleCloud(posed);
  const std::vector<int32_t> truth = TruthSurfaces(ds);
  if (truth.size() != cloud.size() || folder.points.size() != cloud.size() || folder.labels.size() != cloud.size())
    throw InputError((folder.dir / "labels.ply").string() + ": " + std::to_string(folder.points.size()) + " points, the dataset " +
                     std::to_string(cloud.size()) + " returns: the reconstruction is not of this dataset");
  // Each part's vertices are returns: found as the nearest return, within 0.1 mm (the file keeps 10 um).
  constexpr double kMatchM = 1e-4;
  PointsAdaptor adaptor{cloud.points};
  KdTree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  tree.buildIndex();
  std::map<int, size_t> mesh_of;  // object -> index in meshes
  std::vector<MeshOnCloud> meshes;
  int next_unnamed = 0;
  for (const ModelObject& part : folder.objects) {
    const int k = PartObject(part.name);
    if (k >= next_unnamed) next_unnamed = k + 1;
  }
  for (const ModelObject& part : folder.objects) {
    int k = PartObject(part.name);
    if (k < 0) k = next_unnamed++;
    auto [it, fresh] = mesh_of.try_emplace(k, meshes.size());
    if (fresh) meshes.push_back({k, {}});
    std::vector<int32_t> point_of(part.vertices.size());
    for (size_t v = 0; v < part.vertices.size(); ++v) {
      uint32_t idx = 0;
      double d2 = 0;
      if (!part.vertices[v].allFinite() || tree.knnSearch(part.vertices[v].data(), 1, &idx, &d2) != 1 || d2 > kMatchM * kMatchM)
        throw InputError(where + ": part " + part.name + ", vertex " + std::to_string(v) +
                         " is no return of the dataset's cloud (a mesh's vertices are its measured points): the reconstruction is not of this dataset");
      point_of[v] = static_cast<int32_t>(idx);
    }
    for (const Eigen::Vector3i& t : part.triangles) meshes[it->second].triangles.push_back({point_of[t[0]], point_of[t[1]], point_of[t[2]]});
  }
  return ScoreMeshes(scene, truth, TruthPoints(ds, cloud), cloud.points, folder.labels, cloud.grid_id, meshes, o);
}

nlohmann::json ToJson(const std::vector<ObjectMeshScore>& scores) {
  nlohmann::json a = nlohmann::json::array();
  for (const ObjectMeshScore& s : scores)
    a.push_back({{"surface", s.surface}, {"name", s.name}, {"returns", s.returns}, {"most_returns_from_one_station", s.most_from_one_station},
                 {"returns_on_planes", s.on_planes},
                 {"objects", s.objects}, {"triangles", s.triangles},
                 {"accuracy_mean_m", s.accuracy_mean_m}, {"accuracy_median_m", s.accuracy_median_m},
                 {"completeness_mean_m", s.completeness_mean_m}, {"completeness_median_m", s.completeness_median_m},
                 {"precision_1cm", s.precision_1cm}, {"recall_1cm", s.recall_1cm}, {"f_score_1cm", s.f_1cm},
                 {"precision_2cm", s.precision_2cm}, {"recall_2cm", s.recall_2cm}, {"f_score_2cm", s.f_2cm}});
  return a;
}

SphereRoundTrip SphereResampling(const TextureView& view, const SphereMosaicOptions& options) {
  if (!view.image) throw OptionError("the sphere's round trip needs a photograph");
  const SphereMosaic m = StitchSphere({view}, {0}, {}, view.world_from_camera.linear().col(2), options);
  SphereRoundTrip out;
  out.radius_px = m.radius_px, out.radius_over_image = m.radius_px / view.camera.width;
  out.theta_step = m.dtheta * m.radius_px, out.phi_step = m.dphi * m.radius_px;
  const int border = static_cast<int>(std::ceil(options.border_px)) + 1;
  double sq = 0;
  const Image8& img = *view.image;
  for (int y = border; y < img.height - border; ++y)
    for (int x = border; x < img.width - border; ++x) {
      Eigen::Vector3f c;
      if (!m.Sample(view.world_from_camera.linear() * view.camera.Ray({x, y}), c)) continue;
      for (int k = 0; k < 3; ++k) {
        const double e = c[k] - img.at(x, y, std::min(k, img.channels - 1)) / 255.0;
        sq += e * e;
      }
      ++out.pixels;
    }
  if (out.pixels == 0) return out;
  out.rms = std::sqrt(sq / (3.0 * static_cast<double>(out.pixels)));
  out.psnr_db = out.rms > 0 ? 20 * std::log10(1.0 / out.rms) : 99.0;
  return out;
}

}  // namespace envrecon
