#include "recon/geometry/objects.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_map>

#include "recon/base/error.h"

namespace envrecon {

namespace {

struct UnionFind {
  std::vector<int32_t> parent;
  explicit UnionFind(size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int32_t Find(int32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void Join(int32_t a, int32_t b) {
    a = Find(a), b = Find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

using Voxel = Eigen::Matrix<int64_t, 3, 1>;  // a voxel's integer position

Voxel VoxelOf(const Eigen::Vector3d& p, double size) {
  return Voxel(static_cast<int64_t>(std::floor(p.x() / size)), static_cast<int64_t>(std::floor(p.y() / size)),
               static_cast<int64_t>(std::floor(p.z() / size)));
}

// 21 bits a coordinate (they wrap every 2^21 voxels).
int64_t VoxelKey(const Voxel& c) { return ((c.x() & 0x1FFFFF) << 42) | ((c.y() & 0x1FFFFF) << 21) | (c.z() & 0x1FFFFF); }
int64_t VoxelKey(const Eigen::Vector3d& p, double size) { return VoxelKey(VoxelOf(p, size)); }

}  // namespace

void ObjectOptions::Check() const {
  if (min_returns < 3 || min_returns > 100000000) throw OptionError("objects.min_returns must be in [3, 1e8]");
  if (!(max_gap_m > 0 && max_gap_m <= 10)) throw OptionError("objects.max_gap_m must be in (0, 10]");
  if (!(gap_per_range >= 0 && gap_per_range <= 1)) throw OptionError("objects.gap_per_range must be in [0, 1]");
  if (min_neighbours < 0 || min_neighbours > 8) throw OptionError("objects.min_neighbours must be in [0, 8]");
  if (!(voxel_m > 0 && voxel_m <= 10)) throw OptionError("objects.voxel_m must be in (0, 10]");
  if (!(max_part_area_m2 >= 0 && max_part_area_m2 <= 1e6)) throw OptionError("objects.max_part_area_m2 must be in [0, 1e6]");
  if (!(max_part_extent_m >= 0 && max_part_extent_m <= 1e6)) throw OptionError("objects.max_part_extent_m must be in [0, 1e6]");
}

ObjectClusters ClusterObjects(const Cloud& cloud, const std::vector<int32_t>& label, const ObjectOptions& o) {
  o.Check();
  if (label.size() != cloud.size()) throw InputError("objects: " + std::to_string(label.size()) + " labels for " + std::to_string(cloud.size()) + " points");
  ObjectClusters out;
  const size_t n = cloud.size();
  UnionFind uf(n);
  std::vector<uint8_t> joins(n, 0);  // 1: a free return that takes part
  for (size_t i = 0; i < n; ++i) out.stats.free_returns += label[i] < 0 && cloud.points[i].allFinite();
  auto free_at = [&](int32_t i) { return i >= 0 && label[i] < 0 && cloud.points[i].allFinite(); };
  auto near = [&](int32_t i, int32_t j) {
    const double range = (cloud.points[i] - cloud.ViewpointOrOrigin(i)).norm();
    return (cloud.points[i] - cloud.points[j]).norm() < std::max(o.max_gap_m, o.gap_per_range * range);
  };
  // On each grid: the eight neighbours.
  for (const Grid& g : cloud.grids) {
    for (int r = 0; r < g.rows; ++r)
      for (int c = 0; c < g.cols; ++c) {
        const int32_t i = g.At(r, c);
        if (!free_at(i)) continue;
        int count = 0;
        for (int dr = -1; dr <= 1; ++dr)
          for (int dc = -1; dc <= 1; ++dc) {
            if ((dr == 0 && dc == 0) || r + dr < 0 || r + dr >= g.rows || c + dc < 0 || c + dc >= g.cols) continue;
            const int32_t j = g.At(r + dr, c + dc);
            count += free_at(j) && near(i, j);
          }
        joins[i] = count >= o.min_neighbours;
      }
    for (int r = 0; r < g.rows; ++r)
      for (int c = 0; c < g.cols; ++c) {
        const int32_t i = g.At(r, c);
        if (i < 0 || !joins[i]) continue;
        // Forward neighbours only: each pair once.
        for (const auto& [dr, dc] : {std::pair{0, 1}, {1, -1}, {1, 0}, {1, 1}}) {
          if (r + dr >= g.rows || c + dc < 0 || c + dc >= g.cols) continue;
          const int32_t j = g.At(r + dr, c + dc);
          if (j >= 0 && joins[j] && near(i, j)) uf.Join(i, j);
        }
      }
  }
  // Unorganised points: voxels, each joined with its occupied neighbours.
  std::unordered_map<int64_t, int32_t> voxel;  // key -> a member
  std::vector<int32_t> loose;
  for (size_t i = 0; i < n; ++i) {
    const bool on_grid = !cloud.grid_id.empty() && cloud.grid_id[i] >= 0 && static_cast<size_t>(cloud.grid_id[i]) < cloud.grids.size();
    if (on_grid || !free_at(static_cast<int32_t>(i))) continue;
    loose.push_back(static_cast<int32_t>(i));
    auto [it, fresh] = voxel.try_emplace(VoxelKey(cloud.points[i], o.voxel_m), static_cast<int32_t>(i));
    if (!fresh) uf.Join(it->second, static_cast<int32_t>(i));
  }
  if (!loose.empty()) {
    std::unordered_map<int64_t, int> occupancy;
    for (int32_t i : loose) ++occupancy[VoxelKey(cloud.points[i], o.voxel_m)];
    for (const auto& [key, member] : voxel) {
      const Eigen::Vector3d p = cloud.points[member];
      int neighbours = 0;
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dz = -1; dz <= 1; ++dz) {
            if (!dx && !dy && !dz) continue;
            const auto it = voxel.find(VoxelKey(p + o.voxel_m * Eigen::Vector3d(dx, dy, dz), o.voxel_m));
            if (it == voxel.end()) continue;
            ++neighbours;
            uf.Join(member, it->second);
          }
      // A lone voxel of a lone return: noise.
      if (neighbours == 0 && occupancy[key] < 2) joins[member] = 0;
      else joins[member] = 1;
    }
    for (int32_t i : loose) joins[i] = joins[voxel[VoxelKey(cloud.points[i], o.voxel_m)]];
  }
  // The clusters.
  std::unordered_map<int32_t, size_t> index;
  std::vector<FreeFormObject> clusters;
  for (size_t i = 0; i < n; ++i) {
    if (!joins[i]) continue;
    const int32_t root = uf.Find(static_cast<int32_t>(i));
    auto [it, fresh] = index.try_emplace(root, clusters.size());
    if (fresh) clusters.emplace_back();
    clusters[it->second].points.push_back(static_cast<int32_t>(i));
  }
  for (size_t i = 0; i < n; ++i) out.stats.left_out += free_at(static_cast<int32_t>(i)) && !joins[i];
  // One object however many stations saw it: clusters of different grids
  // (or voxels) that touch (a point of one within the gap of a point of the
  // other, on a hash of voxels of the gap's size) are one.
  if (clusters.size() > 1) {
    const double cell = std::max(o.max_gap_m, 0.05);
    // Each voxel of the gap's size with its clusters and their points
    // there; a point within the gap of another lies in its voxel or one of
    // the 26 around it, so each occupied voxel looks at those once (not each
    // point), and only the points of two clusters that may join are compared.
    struct Entry {
      int32_t cluster;
      std::vector<int32_t> points;
    };
    std::unordered_map<int64_t, std::vector<Entry>> at_voxel;
    std::vector<Voxel> occupied;
    for (size_t k = 0; k < clusters.size(); ++k)
      for (int32_t i : clusters[k].points) {
        const Voxel c = VoxelOf(cloud.points[i], cell);
        auto [it, fresh] = at_voxel.try_emplace(VoxelKey(c));
        if (fresh) occupied.push_back(c);
        // A cluster's points come together: its entry in a voxel is the last one.
        if (it->second.empty() || it->second.back().cluster != static_cast<int32_t>(k)) it->second.push_back({static_cast<int32_t>(k), {}});
        it->second.back().points.push_back(i);
      }
    UnionFind cuf(clusters.size());
    std::vector<int32_t> grid_of(clusters.size());
    for (size_t k = 0; k < clusters.size(); ++k)
      grid_of[k] = cloud.grid_id.empty() ? -1 : cloud.grid_id[clusters[k].points.front()];
    auto touch = [&](const Entry& a, const Entry& b) {
      for (int32_t i : a.points)
        for (int32_t j : b.points)
          if ((cloud.points[j] - cloud.points[i]).squaredNorm() < cell * cell) return true;
      return false;
    };
    for (const Voxel& c : occupied) {
      const std::vector<Entry>& here = at_voxel.find(VoxelKey(c))->second;
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dz = -1; dz <= 1; ++dz) {
            const auto it = at_voxel.find(VoxelKey(Voxel(c + Voxel(dx, dy, dz))));
            if (it == at_voxel.end()) continue;
            for (const Entry& a : here)
              for (const Entry& b : it->second) {
                if (a.cluster == b.cluster || cuf.Find(a.cluster) == cuf.Find(b.cluster)) continue;
                // Clusters of one grid stay apart (the grid already said they do not touch).
                if (grid_of[a.cluster] == grid_of[b.cluster] && grid_of[a.cluster] >= 0) continue;
                if (touch(a, b)) cuf.Join(a.cluster, b.cluster);
              }
          }
    }
    std::vector<FreeFormObject> merged;
    std::unordered_map<int32_t, size_t> at;
    for (size_t k = 0; k < clusters.size(); ++k) {
      auto [it, fresh] = at.try_emplace(cuf.Find(static_cast<int32_t>(k)), merged.size());
      if (fresh) merged.emplace_back();
      auto& pts = merged[it->second].points;
      pts.insert(pts.end(), clusters[k].points.begin(), clusters[k].points.end());
    }
    for (auto& m : merged) std::sort(m.points.begin(), m.points.end());
    clusters = std::move(merged);
  }
  for (FreeFormObject& c : clusters) {
    if (static_cast<int>(c.points.size()) < o.min_returns) {
      ++out.stats.small_clusters, out.stats.in_small_clusters += static_cast<long long>(c.points.size());
      continue;
    }
    for (int32_t i : c.points) c.centroid += cloud.points[i], c.box.extend(cloud.points[i]);
    c.centroid /= static_cast<double>(c.points.size());
    c.grid = cloud.grid_id.empty() ? -1 : cloud.grid_id[c.points.front()];
    for (int32_t i : c.points)
      if (cloud.grid_id.empty() || cloud.grid_id[i] != c.grid) c.grid = -1;
    out.stats.in_objects += static_cast<long long>(c.points.size());
    out.objects.push_back(std::move(c));
  }
  std::stable_sort(out.objects.begin(), out.objects.end(), [](const auto& a, const auto& b) { return a.points.size() > b.points.size(); });
  return out;
}

std::vector<int> ObjectPartPlanes(const Cloud& cloud, const std::vector<int32_t>& label, const std::vector<Plane>& planes,
                                  const std::vector<double>& area_m2, const ObjectOptions& o) {
  o.Check();
  if (label.size() != cloud.size()) throw InputError("objects: " + std::to_string(label.size()) + " labels for " + std::to_string(cloud.size()) + " points");
  std::vector<int> out;
  if (!(o.max_part_area_m2 > 0) || !(o.max_part_extent_m > 0) || planes.empty()) return out;
  // Small enough by area, then by extent.
  std::vector<char> small(planes.size(), 0);
  bool any = false;
  for (size_t p = 0; p < planes.size(); ++p) {
    small[p] = p < area_m2.size() && area_m2[p] <= o.max_part_area_m2;
    any = any || small[p];
  }
  if (!any) return out;
  std::vector<std::vector<int32_t>> members(planes.size());
  for (size_t i = 0; i < label.size(); ++i)
    if (label[i] >= 0 && static_cast<size_t>(label[i]) < planes.size() && small[label[i]] && cloud.points[i].allFinite())
      members[label[i]].push_back(static_cast<int32_t>(i));
  for (size_t p = 0; p < planes.size(); ++p) {
    if (!small[p]) continue;
    const std::vector<int32_t>& m = members[p];
    if (m.size() < 3) {
      small[p] = 0;
      continue;
    }
    if (!planes[p].normal.allFinite() || !(planes[p].normal.norm() > 1e-9))
      throw InputError("objects: plane " + std::to_string(p) + " has no normal");
    // The longest in-plane direction: the principal axis of the points' in-plane coordinates.
    const Eigen::Vector3d n = planes[p].normal.normalized(), u = n.unitOrthogonal(), v = n.cross(u);
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    std::vector<Eigen::Vector2d> q;
    q.reserve(m.size());
    for (int32_t i : m) q.emplace_back(u.dot(cloud.points[i]), v.dot(cloud.points[i])), mean += q.back();
    mean /= static_cast<double>(q.size());
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (const Eigen::Vector2d& x : q) cov += (x - mean) * (x - mean).transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
    const Eigen::Vector2d axis = es.eigenvectors().col(1);
    std::vector<double> t;
    t.reserve(q.size());
    for (const Eigen::Vector2d& x : q) t.push_back(axis.dot(x - mean));
    const size_t lo = t.size() / 50, hi = t.size() - 1 - t.size() / 50;
    std::nth_element(t.begin(), t.begin() + lo, t.end());
    const double a = t[lo];
    std::nth_element(t.begin(), t.begin() + hi, t.end());
    if (t[hi] - a > o.max_part_extent_m) small[p] = 0;
  }
  // Off the planes, clustered: a part joins returns that were on no plane.
  std::vector<int32_t> off = label;
  for (int32_t& l : off)
    if (l >= 0 && static_cast<size_t>(l) < planes.size() && small[l]) l = -1;
  const ObjectClusters clusters = ClusterObjects(cloud, off, o);
  std::vector<int32_t> object_of(cloud.size(), -1);
  std::vector<long long> free_in(clusters.objects.size(), 0);
  for (size_t k = 0; k < clusters.objects.size(); ++k)
    for (int32_t i : clusters.objects[k].points) {
      object_of[i] = static_cast<int32_t>(k);
      free_in[k] += label[i] < 0;
    }
  for (size_t p = 0; p < planes.size(); ++p) {
    if (!small[p]) continue;
    std::unordered_map<int32_t, long long> votes;
    for (int32_t i : members[p])
      if (object_of[i] >= 0) ++votes[object_of[i]];
    int32_t best = -1;
    long long most = 0;
    for (const auto& [k, c] : votes)
      if (c > most || (c == most && k < best)) most = c, best = k;
    // The object's own returns (on no plane) at least min_returns and a
    // quarter of the plane's: a wall's small piece that touches a few
    // stray returns, or small planes that only join one another, stay.
    if (best >= 0 && free_in[best] >= std::max<long long>(o.min_returns, static_cast<long long>(members[p].size()) / 4))
      out.push_back(static_cast<int>(p));
  }
  return out;
}

}  // namespace envrecon
