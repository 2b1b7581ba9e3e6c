// The only translation unit that includes CGAL (heavy headers in one place).
#include "recon/geometry/regions.h"

#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_face_base_with_info_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <numeric>
#include <unordered_map>

#include "recon/base/error.h"
#include "recon/base/parallel.h"

namespace envrecon {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using P2 = K::Point_2;
using Vb = CGAL::Triangulation_vertex_base_with_info_2<int, K>;
using Fb = CGAL::Triangulation_face_base_with_info_2<int, K>;
using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
using Delaunay = CGAL::Delaunay_triangulation_2<K, Tds>;

using Ring = std::vector<Eigen::Vector2d>;

double SignedArea(const Ring& r) {
  double a = 0;
  for (size_t i = 0; i < r.size(); ++i) {
    const auto& p = r[i];
    const auto& q = r[(i + 1) % r.size()];
    a += p.x() * q.y() - q.x() * p.y();
  }
  return 0.5 * a;
}

// Douglas-Peucker on a closed ring: split at the two farthest-apart vertices.
void Simplify(const Ring& in, size_t a, size_t b, double tol, std::vector<bool>& keep) {
  if (b <= a + 1) return;
  const Eigen::Vector2d p = in[a], q = in[b % in.size()];
  const Eigen::Vector2d d = q - p;
  const double len = d.norm();
  double best = -1;
  size_t at = a;
  for (size_t k = a + 1; k < b; ++k) {
    const Eigen::Vector2d w = in[k] - p;
    const double dist = len > 1e-12 ? std::abs(d.x() * w.y() - d.y() * w.x()) / len : w.norm();
    if (dist > best) best = dist, at = k;
  }
  if (best > tol) {
    keep[at] = true;
    Simplify(in, a, at, tol, keep);
    Simplify(in, at, b, tol, keep);
  }
}

Ring SimplifyRing(const Ring& ring, double tol) {
  if (ring.size() <= 4) return ring;
  size_t far = 0;
  double best = -1;
  for (size_t k = 0; k < ring.size(); ++k) {
    const double d = (ring[k] - ring[0]).squaredNorm();
    if (d > best) best = d, far = k;
  }
  std::vector<bool> keep(ring.size(), false);
  keep[0] = keep[far] = true;
  Simplify(ring, 0, far, tol, keep);
  Simplify(ring, far, ring.size(), tol, keep);
  Ring out;
  for (size_t k = 0; k < ring.size(); ++k)
    if (keep[k]) out.push_back(ring[k]);
  return out.size() >= 3 ? out : ring;
}

// Triangulates outer minus holes (a constrained Delaunay triangulation whose
// faces are kept by nesting depth: odd depth is inside).
void MeshPolygon(const Ring& outer, const std::vector<Ring>& holes, std::vector<Eigen::Vector2d>& verts,
                 std::vector<Eigen::Vector3i>& tris) {
  struct FaceInfo {
    int depth = -1;
  };
  using CFb = CGAL::Constrained_triangulation_face_base_2<K, CGAL::Triangulation_face_base_with_info_2<FaceInfo, K>>;
  using CTds = CGAL::Triangulation_data_structure_2<CGAL::Triangulation_vertex_base_with_info_2<int, K>, CFb>;
  using Cdt = CGAL::Constrained_Delaunay_triangulation_2<K, CTds, CGAL::Exact_predicates_tag>;
  Cdt cdt;
  auto add_ring = [&](const Ring& r) {
    std::vector<P2> pts;
    for (const auto& p : r) pts.emplace_back(p.x(), p.y());
    cdt.insert_constraint(pts.begin(), pts.end(), true);
  };
  add_ring(outer);
  for (const Ring& h : holes) add_ring(h);
  // Flood the depth from the infinite face across constrained edges.
  std::vector<Cdt::Face_handle> queue;
  for (auto f = cdt.all_faces_begin(); f != cdt.all_faces_end(); ++f) f->info().depth = -1;
  cdt.infinite_face()->info().depth = 0;
  queue.push_back(cdt.infinite_face());
  for (size_t q = 0; q < queue.size(); ++q) {
    const Cdt::Face_handle f = queue[q];
    for (int i = 0; i < 3; ++i) {
      const Cdt::Face_handle g = f->neighbor(i);
      if (g->info().depth >= 0) continue;
      g->info().depth = f->info().depth + (cdt.is_constrained({f, i}) ? 1 : 0);
      // Same depth first so a face is reached by its shallowest path.
      if (cdt.is_constrained({f, i})) queue.push_back(g);
      else queue.insert(queue.begin() + static_cast<long>(q) + 1, g);
    }
  }
  int index = 0;
  for (auto v = cdt.finite_vertices_begin(); v != cdt.finite_vertices_end(); ++v) {
    v->info() = index++;
    verts.emplace_back(v->point().x(), v->point().y());
  }
  for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f)
    if (f->info().depth % 2 == 1) tris.emplace_back(f->vertex(0)->info(), f->vertex(1)->info(), f->vertex(2)->info());
}

// The sampling distance the sensor gives on the plane at a point: range x
// angular step, stretched by 1 / |cos incidence| (capped) along the surface.
double SensorSpacing(const Cloud& cloud, int32_t i, const Eigen::Vector3d& normal, double step, double max_stretch) {
  if (cloud.viewpoint_of.empty()) return 0.0;
  const Eigen::Vector3d ray = cloud.points[i] - cloud.Viewpoint(i);
  const double r = ray.norm();
  if (r <= 0) return 0.0;
  const double c = std::abs(normal.dot(ray / r));
  return r * step * std::min(max_stretch, 1.0 / std::max(c, 1e-9));
}

}  // namespace

void RegionOptions::Check() const {
  if (!(cell_m > 0) || !(edge_factor > 1) || !(min_edge_m > 0) || !(simplify_m >= 0) || !(min_region_area_m2 >= 0) ||
      !(spacing_factor >= 0) || !(max_grazing_stretch >= 1) || ray_fit_iterations < 0 || ray_fit_iterations > 100 ||
      !(ray_fit_bearing_per_range >= 0))
    throw OptionError("regions: cell_m, min_edge_m > 0; edge_factor > 1; simplify_m, min_region_area_m2, "
                      "spacing_factor, ray_fit_bearing_per_range >= 0; max_grazing_stretch >= 1; ray_fit_iterations in [0, 100]");
}

void PlaneBasis(const Eigen::Vector3d& n, Eigen::Vector3d& u, Eigen::Vector3d& v) {
  // A stable choice: u horizontal where possible (walls), else along x.
  u = std::abs(n.z()) < 0.9 ? Eigen::Vector3d::UnitZ().cross(n).normalized() : Eigen::Vector3d::UnitY().cross(n).normalized();
  v = n.cross(u);
}

std::vector<PlaneRegions> ExtractRegions(const Cloud& cloud, const std::vector<int32_t>& label,
                                         const std::vector<Plane>& planes, const RegionOptions& o, int threads,
                                         const std::function<void()>& beside) {
  o.Check();
  std::vector<std::vector<int32_t>> members(planes.size());
  for (size_t i = 0; i < label.size(); ++i)
    if (label[i] >= 0) members[label[i]].push_back(static_cast<int32_t>(i));
  std::vector<PlaneRegions> out(planes.size());
  // The coarsest angular step of the sensor grids (0 for unorganised clouds).
  double step = 0;
  for (const Grid& g : cloud.grids) step = std::max({step, g.row_step_rad, g.col_step_rad});
  // A plane's regions depend on its own points alone: each worker takes
  // the largest plane left (after `beside`, the first task), so the
  // results are the same whatever the workers and their timing.
  std::vector<size_t> order(planes.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return members[a].size() > members[b].size(); });
  const size_t tasks = order.size() + (beside ? 1 : 0);
  const int workers = std::max(1, std::min<int>(ThreadCount(threads), static_cast<int>(tasks)));
  std::atomic<size_t> next{0};
  auto one_plane = [&](size_t p) {
    const Plane& plane = planes[p];
    Eigen::Vector3d u, v;
    PlaneBasis(plane.normal, u, v);
    // Project (along the sensor ray where it is known: OntoPlane) and thin:
    // one point per cell (the first met).
    std::unordered_map<int64_t, std::pair<Eigen::Vector2d, int32_t>> cells;
    cells.reserve(members[p].size() / 2 + 16);
    const bool rays = cloud.viewpoint_measured && cloud.HasViewpoints();
    for (int32_t i : members[p]) {
      const Eigen::Vector3d q = OntoPlane(plane, cloud.points[i], rays ? &cloud.Viewpoint(i) : nullptr) - plane.centroid;
      const Eigen::Vector2d xy(q.dot(u), q.dot(v));
      const int64_t a = static_cast<int64_t>(std::floor(xy.x() / o.cell_m)), b = static_cast<int64_t>(std::floor(xy.y() / o.cell_m));
      cells.emplace((a << 32) ^ (b & 0xFFFFFFFFll), std::make_pair(xy, i));
    }
    if (cells.size() < 3) return;
    std::vector<std::pair<P2, int>> pts;
    std::vector<Eigen::Vector2d> xy;
    std::vector<double> spacing;  // the sensor's sampling distance on the plane at each vertex
    for (const auto& [key, cell] : cells) {
      pts.emplace_back(P2(cell.first.x(), cell.first.y()), static_cast<int>(xy.size()));
      xy.push_back(cell.first);
      spacing.push_back(step > 0 ? SensorSpacing(cloud, cell.second, plane.normal, step, o.max_grazing_stretch) : 0.0);
    }
    Delaunay dt;
    dt.insert(pts.begin(), pts.end());
    // The data-driven edge limit: a multiple of the median edge.
    std::vector<double> lens;
    for (auto e = dt.finite_edges_begin(); e != dt.finite_edges_end(); ++e)
      lens.push_back(std::sqrt(dt.segment(*e).squared_length()));
    if (lens.empty()) return;
    if (step <= 0) {
      // No sensor grid to tell the sampling (an unorganised cloud): the
      // local spacing at a vertex is the median of its Delaunay edges, so
      // sparsely sampled parts (far, grazing) are not cut into pieces.
      std::vector<double> around;
      for (auto vtx = dt.finite_vertices_begin(); vtx != dt.finite_vertices_end(); ++vtx) {
        around.clear();
        auto e = dt.incident_edges(vtx), end = e;
        do {
          if (!dt.is_infinite(e)) around.push_back(std::sqrt(dt.segment(*e).squared_length()));
        } while (++e != end);
        if (around.empty()) continue;
        std::nth_element(around.begin(), around.begin() + static_cast<long>(around.size() / 2), around.end());
        spacing[vtx->info()] = around[around.size() / 2];
      }
    }
    std::nth_element(lens.begin(), lens.begin() + static_cast<long>(lens.size() / 2), lens.end());
    const double limit = std::max(o.min_edge_m, o.edge_factor * lens[lens.size() / 2]);
    out[p].edge_limit_m = limit;
    for (auto f = dt.finite_faces_begin(); f != dt.finite_faces_end(); ++f) {
      double local = limit;
      for (int i = 0; i < 3; ++i) local = std::max(local, o.spacing_factor * spacing[f->vertex(i)->info()]);
      bool keep = true;
      for (int i = 0; i < 3; ++i) keep = keep && dt.segment(f, i).squared_length() <= local * local;
      f->info() = keep ? -1 : -2;  // -1: kept, unassigned; -2: removed
    }
    for (auto f = dt.all_faces_begin(); f != dt.all_faces_end(); ++f)
      if (dt.is_infinite(f)) f->info() = -2;
    // Regions: connected components of kept faces.
    int n_regions = 0;
    std::vector<Delaunay::Face_handle> stack;
    for (auto f = dt.finite_faces_begin(); f != dt.finite_faces_end(); ++f) {
      if (f->info() != -1) continue;
      f->info() = n_regions;
      stack.assign(1, f);
      while (!stack.empty()) {
        const Delaunay::Face_handle g = stack.back();
        stack.pop_back();
        for (int i = 0; i < 3; ++i) {
          const Delaunay::Face_handle h = g->neighbor(i);
          if (h->info() == -1) h->info() = n_regions, stack.push_back(h);
        }
      }
      ++n_regions;
    }
    std::vector<double> area(static_cast<size_t>(n_regions), 0.0);
    // Boundary half-edges a -> b with the region on their left, per region.
    std::vector<std::multimap<int, int>> edges(static_cast<size_t>(n_regions));
    for (auto f = dt.finite_faces_begin(); f != dt.finite_faces_end(); ++f) {
      const int r = f->info();
      if (r < 0) continue;
      area[r] += std::abs(CGAL::area(f->vertex(0)->point(), f->vertex(1)->point(), f->vertex(2)->point()));
      for (int i = 0; i < 3; ++i)
        if (f->neighbor(i)->info() != r)
          edges[r].emplace(f->vertex(Delaunay::ccw(i))->info(), f->vertex(Delaunay::cw(i))->info());
    }
    for (int r = 0; r < n_regions; ++r) {
      if (area[r] < o.min_region_area_m2) continue;
      // Chain the half-edges into rings; at a vertex shared by two rings,
      // take the sharpest right turn so each ring stays simple.
      std::vector<Ring> rings;
      auto& E = edges[r];
      while (!E.empty()) {
        auto it = E.begin();
        const int start = it->first;
        int prev = it->first, cur = it->second;
        E.erase(it);
        Ring ring{xy[start]};
        for (int guard = 0; cur != start && guard < 10000000; ++guard) {
          ring.push_back(xy[cur]);
          auto range = E.equal_range(cur);
          if (range.first == range.second) break;  // open chain (degenerate input): stop
          auto pick = range.first;
          if (std::next(range.first) != range.second) {
            const Eigen::Vector2d in = xy[cur] - xy[prev];
            double best = 1e9;
            for (auto c = range.first; c != range.second; ++c) {
              const Eigen::Vector2d outv = xy[c->second] - xy[cur];
              const double ang = std::atan2(in.x() * outv.y() - in.y() * outv.x(), in.dot(outv));  // left positive
              if (ang < best) best = ang, pick = c;
            }
          }
          prev = cur;
          cur = pick->second;
          E.erase(pick);
        }
        if (ring.size() >= 3) rings.push_back(std::move(ring));
      }
      if (rings.empty()) continue;
      // The outer ring encloses the largest area; the others are holes.
      size_t outer = 0;
      for (size_t k = 1; k < rings.size(); ++k)
        if (std::abs(SignedArea(rings[k])) > std::abs(SignedArea(rings[outer]))) outer = k;
      PlaneRegion region;
      region.area_m2 = area[r];
      auto to3d = [&](const Eigen::Vector2d& q) { return Eigen::Vector3d(plane.centroid + q.x() * u + q.y() * v); };
      const Ring outer_s = SimplifyRing(rings[outer], o.simplify_m);
      std::vector<Ring> holes_s;
      for (size_t k = 0; k < rings.size(); ++k) {
        if (k == outer) continue;
        const Ring h = SimplifyRing(rings[k], o.simplify_m);
        if (std::abs(SignedArea(h)) >= o.min_region_area_m2) holes_s.push_back(h);
      }
      for (const auto& q : outer_s) region.outer.push_back(to3d(q));
      for (const Ring& h : holes_s) {
        region.holes.emplace_back();
        for (const auto& q : h) region.holes.back().push_back(to3d(q));
      }
      std::vector<Eigen::Vector2d> mv;
      MeshPolygon(outer_s, holes_s, mv, region.mesh_triangles);
      for (const auto& q : mv) region.mesh_vertices.push_back(to3d(q));
      out[p].area_m2 += region.area_m2;
      out[p].regions.push_back(std::move(region));
    }
  };
  ParallelFor(static_cast<size_t>(workers), workers, 1, [&](size_t, size_t, int) {
    for (size_t k = next++; k < tasks; k = next++) {
      if (beside && k == 0) beside();
      else one_plane(order[k - (beside ? 1 : 0)]);
    }
  });
  return out;
}

void MeshRegion(PlaneRegion& region, const Eigen::Vector3d& normal) {
  region.mesh_vertices.clear(), region.mesh_triangles.clear();
  if (region.outer.size() < 3) return;
  Eigen::Vector3d u, v;
  PlaneBasis(normal.normalized(), u, v);
  const Eigen::Vector3d o = region.outer.front();
  const double d = normal.normalized().dot(o);
  auto to2d = [&](const std::vector<Eigen::Vector3d>& ring) {
    Ring r;
    for (const auto& p : ring) r.emplace_back((p - o).dot(u), (p - o).dot(v));
    return r;
  };
  std::vector<Ring> holes;
  for (const auto& h : region.holes)
    if (h.size() >= 3) holes.push_back(to2d(h));
  std::vector<Eigen::Vector2d> mv;
  MeshPolygon(to2d(region.outer), holes, mv, region.mesh_triangles);
  // Back on the plane itself (the rings' points lie on it within rounding).
  const Eigen::Vector3d n = normal.normalized(), base = o + (d - n.dot(o)) * n;
  for (const auto& q : mv) region.mesh_vertices.push_back(base + q.x() * u + q.y() * v);
}

}  // namespace envrecon
