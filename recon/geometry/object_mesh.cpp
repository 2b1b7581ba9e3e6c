// CGAL's triangulation on the sphere lives in this translation unit alone.
#include "recon/geometry/object_mesh.h"

#include <CGAL/Delaunay_triangulation_on_sphere_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Projection_on_sphere_traits_3.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <Eigen/Geometry>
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

// One station's kept triangles seen from its sphere's centre, for asking
// whether they cover a point: each triangle in the gnomonic projection
// (the paper's eq. 15-16: central projection onto the tangent plane at the
// object's mean direction maps a planar triangle to a triangle), binned on
// a grid of that plane.
class CoverIndex {
 public:
  CoverIndex(const Cloud& cloud, const std::vector<Eigen::Vector3i>& triangles, const Eigen::Vector3d& centre) : c_(centre) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3i& t : triangles)
      for (int k = 0; k < 3; ++k) mean += (cloud.points[t[k]] - c_).normalized();
    if (!(mean.norm() > 1e-9)) return;
    w_ = mean.normalized();
    u_ = w_.unitOrthogonal(), v_ = w_.cross(u_);
    Eigen::AlignedBox2d box;
    for (const Eigen::Vector3i& t : triangles) {
      Tri tri;
      bool front = true;
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d d = cloud.points[t[k]] - c_;
        // A triangle reaching 60 deg or more off the mean direction is not
        // indexed (the projection stretches without bound): it covers nothing.
        if (!(w_.dot(d) > 0.5 * d.norm())) front = false;
        else tri.g[k] = Project(d);
      }
      if (!front) continue;
      const Eigen::Vector3d& a = cloud.points[t[0]];
      tri.n = (cloud.points[t[1]] - a).cross(cloud.points[t[2]] - a);
      if (!(tri.n.norm() > 0)) continue;
      tri.n.normalize();
      tri.nd = tri.n.dot(a - c_);
      for (int k = 0; k < 3; ++k) box.extend(tri.g[k]);
      tris_.push_back(tri);
    }
    if (tris_.empty()) return;
    lo_ = box.min();
    const Eigen::Vector2d size = box.sizes().cwiseMax(1e-9);
    n_ = std::clamp(static_cast<int>(std::sqrt(static_cast<double>(tris_.size()) / 2.0)), 1, 256);
    cell_ = size / n_;
    cells_.assign(static_cast<size_t>(n_) * n_, {});
    for (int32_t i = 0; i < static_cast<int32_t>(tris_.size()); ++i) {
      Eigen::AlignedBox2d b;
      for (int k = 0; k < 3; ++k) b.extend(tris_[i].g[k]);
      const Eigen::Vector2i c0 = Cell(b.min()), c1 = Cell(b.max());
      for (int y = c0.y(); y <= c1.y(); ++y)
        for (int x = c0.x(); x <= c1.x(); ++x) cells_[static_cast<size_t>(y) * n_ + x].push_back(i);
    }
  }

  // Whether a triangle of this mesh lies on the ray from the centre through
  // `x` within `depth` of it.
  bool Covers(const Eigen::Vector3d& x, double depth) const {
    if (tris_.empty()) return false;
    const Eigen::Vector3d d = x - c_;
    const double r = d.norm();
    if (!(w_.dot(d) > 0.5 * r)) return false;
    const Eigen::Vector2d g = Project(d);
    if ((g - lo_).minCoeff() < 0 || (g - lo_ - cell_ * n_).maxCoeff() > 0) return false;
    const Eigen::Vector2i c = Cell(g);
    for (int32_t i : cells_[static_cast<size_t>(c.y()) * n_ + c.x()]) {
      const Tri& t = tris_[i];
      if (!Inside(t, g)) continue;
      const double nr = t.n.dot(d) / r;  // the ray's cosine to the triangle's normal
      if (std::abs(nr) < 1e-9) continue;
      if (std::abs(t.nd / nr - r) <= depth) return true;
    }
    return false;
  }

 private:
  struct Tri {
    Eigen::Vector2d g[3];
    Eigen::Vector3d n;
    double nd = 0;  // n . (a - centre)
  };
  Eigen::Vector2d Project(const Eigen::Vector3d& d) const { return Eigen::Vector2d(u_.dot(d), v_.dot(d)) / w_.dot(d); }
  Eigen::Vector2i Cell(const Eigen::Vector2d& g) const {
    const Eigen::Vector2d f = (g - lo_).cwiseQuotient(cell_);
    return Eigen::Vector2i(std::clamp(static_cast<int>(f.x()), 0, n_ - 1), std::clamp(static_cast<int>(f.y()), 0, n_ - 1));
  }
  static bool Inside(const Tri& t, const Eigen::Vector2d& p) {
    auto side = [&](int a, int b) {
      const Eigen::Vector2d e = t.g[b] - t.g[a], q = p - t.g[a];
      return e.x() * q.y() - e.y() * q.x();
    };
    const double s0 = side(0, 1), s1 = side(1, 2), s2 = side(2, 0);
    return (s0 >= 0 && s1 >= 0 && s2 >= 0) || (s0 <= 0 && s1 <= 0 && s2 <= 0);
  }
  Eigen::Vector3d c_, w_ = Eigen::Vector3d::UnitX(), u_, v_;
  std::vector<Tri> tris_;
  Eigen::Vector2d lo_ = Eigen::Vector2d::Zero(), cell_ = Eigen::Vector2d::Ones();
  int n_ = 1;
  std::vector<std::vector<int32_t>> cells_;
};

// The triangles of one station's points (cloud indices), on the sphere about `centre`.
struct StationMesh {
  std::vector<Eigen::Vector3i> triangles;  // cloud indices
  // Per triangle: the surface's unit normal there, averaged over the
  // triangles around its corners (range noise tilts each small triangle at
  // random).
  std::vector<Eigen::Vector3d> normal;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  int grid = -1;
  bool collinear = false;
};

void SmoothNormals(const Cloud& cloud, StationMesh& m) {
  std::unordered_map<int32_t, Eigen::Vector3d> at;  // area-weighted, per corner
  for (const Eigen::Vector3i& t : m.triangles) {
    const Eigen::Vector3d n = (cloud.points[t[1]] - cloud.points[t[0]]).cross(cloud.points[t[2]] - cloud.points[t[0]]);
    for (int c = 0; c < 3; ++c) at.try_emplace(t[c], Eigen::Vector3d::Zero()).first->second += n;
  }
  m.normal.resize(m.triangles.size());
  for (size_t k = 0; k < m.triangles.size(); ++k) {
    const Eigen::Vector3i& t = m.triangles[k];
    const Eigen::Vector3d n = at[t[0]] + at[t[1]] + at[t[2]];
    m.normal[k] = n.norm() > 0 ? Eigen::Vector3d(n.normalized()) : Eigen::Vector3d::Zero();
  }
}

// How finely a station at `centre` samples a surface at `x` with normal
// `n`: the cosine between its line of sight and the normal over the range
// (a scan's spacing on the surface is the angular step times range / cosine,
// and its range noise, along the line of sight, leaves the surface by as much).
double Sampling(const Eigen::Vector3d& centre, const Eigen::Vector3d& x, const Eigen::Vector3d& n) {
  const Eigen::Vector3d ray = centre - x;
  return ray.norm() > 0 ? std::abs(n.dot(ray)) / ray.squaredNorm() : 0.0;
}

// Whether a beam of grid g passed through the triangle (a, b, c), all
// returns on g: a return in a cell inside it, or on its border, in the
// grid's rows and columns (where the scanner's angles map the triangle
// nearly affinely: its corners are neighbours on the sphere) lies beyond
// its plane, along the return's own ray, by more than `margin`. A cell
// without a return tells nothing (no echo is no proof of free space).
bool SeenThrough(const Cloud& cloud, const Grid& g, int32_t a, int32_t b, int32_t c, double margin) {
  const int32_t v[3] = {a, b, c};
  int r_lo = cloud.row[a], r_hi = r_lo, c_lo = cloud.col[a], c_hi = c_lo;
  for (int32_t i : v) {
    r_lo = std::min(r_lo, cloud.row[i]), r_hi = std::max(r_hi, cloud.row[i]);
    c_lo = std::min(c_lo, cloud.col[i]), c_hi = std::max(c_hi, cloud.col[i]);
  }
  // Integer grid positions: the side tests are exact.
  const long long ar = cloud.row[a], ac = cloud.col[a], br = cloud.row[b], bc = cloud.col[b], cr = cloud.row[c], cc = cloud.col[c];
  auto side = [](long long pr, long long pc, long long qr, long long qc, long long r, long long k) {
    return (qr - pr) * (k - pc) - (qc - pc) * (r - pr);
  };
  const Eigen::Vector3d& pa = cloud.points[a];
  const Eigen::Vector3d n = (cloud.points[b] - pa).cross(cloud.points[c] - pa);
  for (int r = r_lo; r <= r_hi; ++r)
    for (int k = c_lo; k <= c_hi; ++k) {
      const int32_t j = g.At(r, k);
      if (j < 0 || j == a || j == b || j == c) continue;
      const long long s0 = side(ar, ac, br, bc, r, k), s1 = side(br, bc, cr, cc, r, k), s2 = side(cr, cc, ar, ac, r, k);
      if (!((s0 >= 0 && s1 >= 0 && s2 >= 0) || (s0 <= 0 && s1 <= 0 && s2 <= 0))) continue;
      const Eigen::Vector3d& from = cloud.Viewpoint(static_cast<size_t>(j));
      const Eigen::Vector3d ray = cloud.points[j] - from;
      const double den = n.dot(ray);
      if (!(std::abs(den) > 1e-12 * n.norm() * ray.norm())) continue;  // the ray along the triangle's plane
      const double s = n.dot(pa - from) / den;  // the plane at s times the return's range
      if (s > 0 && (1.0 - s) * ray.norm() > margin) return true;
    }
  return false;
}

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
  // The station's grid, where all its points are on one (a station's points are).
  const Grid* grid = nullptr;
  if (o.see_through_m > 0 && cloud.organised() && !pts.empty() && cloud.grid_id[pts[0]] >= 0) {
    const int32_t gi = cloud.grid_id[pts[0]];
    grid = &cloud.grids[static_cast<size_t>(gi)];
    for (int32_t i : pts)
      if (cloud.grid_id[i] != gi) grid = nullptr;
  }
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
    if (grid && SeenThrough(cloud, *grid, a, b, c, o.see_through_m)) {
      ++stats.dropped_see_through;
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
  if (!(cover_depth_m >= 0 && cover_depth_m <= 10)) throw OptionError("object_mesh.cover_depth_m must be in [0, 10]");
  if (!(see_through_m >= 0 && see_through_m <= 10)) throw OptionError("object_mesh.see_through_m must be in [0, 10]");
  if (!(finer_sampling >= 1 && finer_sampling <= 1e6)) throw OptionError("object_mesh.finer_sampling must be in [1, 1e6]");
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
    bool any_collinear = false;
    std::vector<StationMesh> meshes;
    for (const auto& [grid, pts] : order) {
      if (pts.size() < 3) continue;
      Eigen::Vector3d centre = Eigen::Vector3d::Zero();
      for (int32_t i : pts) centre += cloud.Viewpoint(i);
      centre /= static_cast<double>(pts.size());
      StationMesh sm = Triangulate(cloud, pts, centre, o, mesh);
      any_collinear = any_collinear || sm.collinear;
      if (sm.triangles.empty()) continue;
      sm.centre = centre, sm.grid = grid;
      SmoothNormals(cloud, sm);
      meshes.push_back(std::move(sm));
    }
    std::vector<CoverIndex> index;
    if (meshes.size() > 1)
      for (const StationMesh& sm : meshes) index.emplace_back(cloud, sm.triangles, sm.centre);
    // A triangle is left out where another station's mesh covers it (lies
    // along that station's ray through its centroid, at about its depth)
    // and that station samples the spot finer (cosine over range) by the
    // factor object_mesh.finer_sampling, or about as finely and comes first
    // (the station with the most returns on the object): so each part of
    // the surface is kept from the station that sees it best, whose camera
    // sees it best too. Both stations' view of the spot is judged with the
    // one normal (the triangle's), so the two meshes agree on where the one
    // ends and the other begins.
    std::unordered_map<int32_t, int32_t> vertex_of;
    for (size_t s = 0; s < meshes.size(); ++s) {
      const StationMesh& sm = meshes[s];
      bool kept_any = false;
      for (size_t ti = 0; ti < sm.triangles.size(); ++ti) {
        const Eigen::Vector3i& t = sm.triangles[ti];
        const Eigen::Vector3d x = (cloud.points[t[0]] + cloud.points[t[1]] + cloud.points[t[2]]) / 3.0;
        bool covered = false;
        const double own = Sampling(sm.centre, x, sm.normal[ti]);
        for (size_t q = 0; q < index.size() && !covered; ++q) {
          if (q == s) continue;
          const double other = Sampling(meshes[q].centre, x, sm.normal[ti]);
          if (!(other > own * o.finer_sampling || (q < s && other * o.finer_sampling >= own))) continue;
          covered = index[q].Covers(x, o.cover_depth_m);
        }
        if (covered) {
          ++mesh.dropped_covered;
          continue;
        }
        Eigen::Vector3i local;
        for (int c = 0; c < 3; ++c) {
          auto [it, fresh] = vertex_of.try_emplace(t[c], static_cast<int32_t>(mesh.vertices.size()));
          if (fresh) mesh.vertices.push_back(t[c]);
          local[c] = it->second;
        }
        mesh.triangles.push_back(local);
        mesh.triangle_station.push_back(sm.grid);
        kept_any = true;
      }
      if (kept_any) mesh.stations.push_back(sm.grid);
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
