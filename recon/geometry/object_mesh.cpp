// CGAL's triangulation on the sphere lives in this translation unit alone.
#include "recon/geometry/object_mesh.h"

#include <CGAL/Delaunay_triangulation_on_sphere_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Projection_on_sphere_traits_3.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <unordered_map>

#include "recon/base/error.h"

namespace envrecon {

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Traits = CGAL::Projection_on_sphere_traits_3<K>;
using Vb = CGAL::Triangulation_vertex_base_with_info_2<int32_t, Traits, CGAL::Triangulation_on_sphere_vertex_base_2<Traits>>;
using Fb = CGAL::Triangulation_on_sphere_face_base_2<Traits>;
using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
using Dtos = CGAL::Delaunay_triangulation_on_sphere_2<Traits, Tds>;

int64_t CellKey(const Eigen::Vector3d& p, double size) {
  const auto c = [&](double v) { return static_cast<int64_t>(std::floor(v / size)) & 0x1FFFFF; };
  return (c(p.x()) << 42) | (c(p.y()) << 21) | c(p.z());
}

// The triangles of one station's points (cloud indices), on the sphere about `centre`.
struct StationMesh {
  std::vector<Eigen::Vector3i> triangles;  // cloud indices
  bool collinear = false;
};

StationMesh Triangulate(const Cloud& cloud, const std::vector<int32_t>& pts, const Eigen::Vector3d& centre,
                        const ObjectMeshOptions& o, ObjectMesh& stats) {
  StationMesh out;
  Traits traits(K::Point_3(centre.x(), centre.y(), centre.z()), 1.0);
  Dtos dt(traits);
  Dtos::Face_handle hint;
  for (int32_t i : pts) {
    const Eigen::Vector3d& p = cloud.points[i];
    if (!((p - centre).norm() > 1e-9)) continue;  // at the centre: no direction
    const size_t before = dt.number_of_vertices();
    Dtos::Vertex_handle v = dt.insert(traits.construct_point_on_sphere_2_object()(K::Point_3(p.x(), p.y(), p.z())), hint);
    if (v == Dtos::Vertex_handle()) continue;
    if (dt.number_of_vertices() > before) v->info() = i;
    hint = v->face();
  }
  if (dt.dimension() < 2) {
    out.collinear = true;
    return out;
  }
  const double cos_max = std::cos(o.max_incidence_rad);
  for (auto f = dt.solid_faces_begin(); f != dt.solid_faces_end(); ++f) {
    const int32_t a = f->vertex(0)->info(), b = f->vertex(1)->info(), c = f->vertex(2)->info();
    const Eigen::Vector3d& pa = cloud.points[a], &pb = cloud.points[b], &pc = cloud.points[c];
    const double ra = (pa - centre).norm(), rb = (pb - centre).norm(), rc = (pc - centre).norm();
    bool gap = false, step = false;
    for (const auto& [p, q, rp, rq] : {std::tuple{&pa, &pb, ra, rb}, {&pb, &pc, rb, rc}, {&pc, &pa, rc, ra}}) {
      const double near = std::min(rp, rq);
      if ((*p - *q).norm() > std::max(o.max_edge_m, o.max_edge_per_range * near)) gap = true;
      if (std::abs(rp - rq) > o.max_depth_step * near) step = true;
    }
    if (step) {
      ++stats.dropped_depth;
      continue;
    }
    if (gap) {
      ++stats.dropped_gap;
      continue;
    }
    Eigen::Vector3d n = (pb - pa).cross(pc - pa);
    const Eigen::Vector3d ray = (pa + pb + pc) / 3.0 - centre;
    if (!(n.norm() > 0) || std::abs(n.dot(ray)) < cos_max * n.norm() * ray.norm()) {
      ++stats.dropped_oblique;
      continue;
    }
    // Counter-clockwise seen from the station: the normal towards it.
    if (n.dot(ray) > 0) out.triangles.emplace_back(a, c, b);
    else out.triangles.emplace_back(a, b, c);
  }
  return out;
}

}  // namespace

void ObjectMeshOptions::Check() const {
  if (!(max_edge_m > 0 && max_edge_m <= 10)) throw OptionError("object_mesh.max_edge_m must be in (0, 10]");
  if (!(max_edge_per_range >= 0 && max_edge_per_range <= 1)) throw OptionError("object_mesh.max_edge_per_range must be in [0, 1]");
  if (!(max_depth_step > 0 && max_depth_step <= 10)) throw OptionError("object_mesh.max_depth_step must be in (0, 10]");
  if (!(max_incidence_rad > 0 && max_incidence_rad <= 1.5707963267948966))
    throw OptionError("object_mesh.max_incidence_deg must be in (0, 90]");
}

std::vector<ObjectMesh> MeshObjects(const Cloud& cloud, const ObjectClusters& objects, const ObjectMeshOptions& o) {
  o.Check();
  std::vector<ObjectMesh> out(objects.objects.size());
  if (!o.enabled) {
    for (ObjectMesh& m : out) m.skipped = "meshing turned off (object_mesh.enabled=false)";
    return out;
  }
  for (size_t k = 0; k < objects.objects.size(); ++k) {
    const FreeFormObject& obj = objects.objects[k];
    ObjectMesh& mesh = out[k];
    if (!cloud.HasViewpoints()) {
      mesh.skipped = "the cloud has no viewpoints (the directions to triangulate are from the sensor)";
      continue;
    }
    // The object's points by station, the best-sampled station first.
    std::map<int, std::vector<int32_t>> by_grid;
    for (int32_t i : obj.points) by_grid[cloud.grid_id.empty() ? -1 : cloud.grid_id[i]].push_back(i);
    std::vector<std::pair<int, std::vector<int32_t>>> order(by_grid.begin(), by_grid.end());
    std::stable_sort(order.begin(), order.end(), [](const auto& a, const auto& b) { return a.second.size() > b.second.size(); });
    std::unordered_map<int64_t, std::vector<int32_t>> taken;  // vertices of the meshes kept so far, by cell
    std::unordered_map<int32_t, int32_t> vertex_of;
    bool any_collinear = false;
    for (const auto& [grid, pts] : order) {
      if (pts.size() < 3) continue;
      Eigen::Vector3d centre = Eigen::Vector3d::Zero();
      for (int32_t i : pts) centre += cloud.Viewpoint(i);
      centre /= static_cast<double>(pts.size());
      const StationMesh sm = Triangulate(cloud, pts, centre, o, mesh);
      any_collinear = any_collinear || sm.collinear;
      // Covered: a vertex of an earlier station's mesh within the gap of the triangle's centroid.
      const double cell = o.max_edge_m;
      auto covered = [&](const Eigen::Vector3d& x) {
        for (int dx = -1; dx <= 1; ++dx)
          for (int dy = -1; dy <= 1; ++dy)
            for (int dz = -1; dz <= 1; ++dz) {
              const auto it = taken.find(CellKey(x + cell * Eigen::Vector3d(dx, dy, dz), cell));
              if (it == taken.end()) continue;
              for (int32_t j : it->second)
                if ((cloud.points[j] - x).squaredNorm() < cell * cell) return true;
            }
        return false;
      };
      std::vector<int32_t> added;
      size_t kept = 0;
      for (const Eigen::Vector3i& t : sm.triangles) {
        if (!mesh.stations.empty() && covered((cloud.points[t[0]] + cloud.points[t[1]] + cloud.points[t[2]]) / 3.0)) {
          ++mesh.dropped_covered;
          continue;
        }
        Eigen::Vector3i local;
        for (int c = 0; c < 3; ++c) {
          auto [it, fresh] = vertex_of.try_emplace(t[c], static_cast<int32_t>(mesh.vertices.size()));
          if (fresh) mesh.vertices.push_back(t[c]), added.push_back(t[c]);
          local[c] = it->second;
        }
        mesh.triangles.push_back(local);
        mesh.triangle_station.push_back(grid);
        ++kept;
      }
      if (kept) mesh.stations.push_back(grid);
      for (int32_t i : added) taken[CellKey(cloud.points[i], cell)].push_back(i);
    }
    if (mesh.triangles.empty()) {
      mesh.vertices.clear();
      mesh.skipped = any_collinear ? "its points' directions are collinear (on one great circle): no triangle"
                                   : "every triangle spanned a gap or a depth step, or was seen edge-on";
    }
  }
  return out;
}

}  // namespace envrecon
