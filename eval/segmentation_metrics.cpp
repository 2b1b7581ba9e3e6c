#include "eval/segmentation_metrics.h"

#include <cmath>
#include <array>
#include <limits>
#include <map>
#include <stdexcept>

namespace envrecon::eval {

HooverScore ScoreSegmentation(const GroundTruth& gt, const std::vector<int32_t>& truth_surface,
                              const std::vector<Eigen::Vector3d>& points, const std::vector<int32_t>& label,
                              const std::vector<Plane>& planes, double T, int min_true_points) {
  if (truth_surface.size() != label.size() || points.size() != label.size())
    throw std::invalid_argument("ScoreSegmentation: truth, points and labels differ in length");
  HooverScore h;
  h.tolerance = T;
  h.min_true_points = min_true_points;
  const size_t n_true = gt.planes.size(), n_est = planes.size();
  std::vector<long long> g(n_true, 0), m(n_est, 0);
  std::vector<Eigen::Vector3d> g_sum(n_true, Eigen::Vector3d::Zero());
  std::map<std::pair<int, int>, long long> overlap;  // (true, est) -> points in both
  for (size_t i = 0; i < label.size(); ++i) {
    const int s = truth_surface[i];
    const int t = s >= 0 && gt.surfaces.at(s).planar ? gt.surfaces[s].plane_id : -1;
    const int e = label[i];
    ++h.returns;
    if (e < 0) ++h.discarded;
    if (e >= 0) ++m.at(e);
    if (t >= 0) {
      ++g[t];
      g_sum[t] += points[i];
      ++h.on_true_planes;
      if (e < 0) ++h.on_true_planes_discarded;
    } else if (s >= 0) {
      ++h.free_form;
      if (e >= 0) ++h.free_form_on_planes;
    }
    if (t >= 0 && e >= 0) ++overlap[{t, e}];
  }
  std::vector<bool> scored(n_true);
  for (size_t t = 0; t < n_true; ++t) scored[t] = g[t] >= min_true_points;
  auto O = [&](int t, int e) {
    auto it = overlap.find({t, e});
    return it == overlap.end() ? 0ll : it->second;
  };
  std::vector<int> t_class(n_true, 0), e_class(n_est, 0);  // 0 unclassified, 1 classified
  // Correct detections: the overlap is at least T of both regions.
  for (const auto& [key, o] : overlap) {
    const auto [t, e] = key;
    if (!scored[t] || t_class[t] || e_class[e]) continue;
    if (o >= T * g[t] && o >= T * m[e]) {
      t_class[t] = e_class[e] = 1;
      PlaneMatch pm;
      pm.true_plane = t;
      pm.est_plane = e;
      pm.true_points = g[t];
      pm.est_points = m[e];
      pm.overlap = o;
      const PlaneTruth& tp = gt.planes[t];
      const Plane& ep = planes[e];
      pm.normal_error_rad = std::acos(std::min(1.0, std::abs(tp.normal.dot(ep.normal))));
      // Compare the planes where the true region is: its centroid, put on the true plane.
      Eigen::Vector3d c = g_sum[t] / static_cast<double>(g[t]);
      c -= (tp.normal.dot(c) - tp.d) * tp.normal;
      pm.offset_error_m = std::abs(ep.Distance(c));
      h.matches.push_back(pm);
      ++h.correct;
    }
  }
  // Over-segmentation: one true region, several estimated ones each mostly inside it.
  for (size_t t = 0; t < n_true; ++t) {
    if (!scored[t] || t_class[t]) continue;
    std::vector<int> parts;
    long long sum = 0;
    for (size_t e = 0; e < n_est; ++e)
      if (!e_class[e] && m[e] > 0 && O(static_cast<int>(t), static_cast<int>(e)) >= T * m[e]) {
        parts.push_back(static_cast<int>(e));
        sum += O(static_cast<int>(t), static_cast<int>(e));
      }
    if (parts.size() >= 2 && sum >= T * g[t]) {
      t_class[t] = 1;
      for (int e : parts) e_class[e] = 1;
      ++h.over;
    }
  }
  // Under-segmentation: one estimated region covering several true ones.
  for (size_t e = 0; e < n_est; ++e) {
    if (e_class[e] || m[e] == 0) continue;
    std::vector<int> parts;
    long long sum = 0;
    for (size_t t = 0; t < n_true; ++t)
      if (scored[t] && !t_class[t] && O(static_cast<int>(t), static_cast<int>(e)) >= T * g[t]) {
        parts.push_back(static_cast<int>(t));
        sum += O(static_cast<int>(t), static_cast<int>(e));
      }
    if (parts.size() >= 2 && sum >= T * m[e]) {
      e_class[e] = 1;
      for (int t : parts) t_class[t] = 1;
      ++h.under;
    }
  }
  for (size_t t = 0; t < n_true; ++t)
    if (scored[t]) {
      ++h.true_regions;
      if (!t_class[t]) {
        ++h.missed;
        h.missed_planes.push_back(static_cast<int>(t));
      }
    }
  for (size_t e = 0; e < n_est; ++e)
    if (m[e] > 0) {
      ++h.est_regions;
      if (!e_class[e]) ++h.noise;
    }
  for (const PlaneMatch& pm : h.matches) {
    h.mean_normal_error_rad += pm.normal_error_rad / h.matches.size();
    h.mean_offset_error_m += pm.offset_error_m / h.matches.size();
    h.max_normal_error_rad = std::max(h.max_normal_error_rad, pm.normal_error_rad);
    h.max_offset_error_m = std::max(h.max_offset_error_m, pm.offset_error_m);
  }
  return h;
}

std::vector<Eigen::Vector3d> ModelPoints(const std::vector<Eigen::Vector3d>& points, const std::vector<int32_t>& label,
                                         const std::vector<Plane>& planes, const std::vector<Eigen::Vector3d>* viewpoints) {
  if (label.size() != points.size() || (viewpoints && viewpoints->size() != points.size()))
    throw std::invalid_argument("ModelPoints: points, labels and viewpoints differ in length");
  std::vector<Eigen::Vector3d> out(points);
  for (size_t i = 0; i < points.size(); ++i) {
    if (label[i] < 0) continue;
    if (static_cast<size_t>(label[i]) >= planes.size()) throw std::invalid_argument("ModelPoints: a label names no plane");
    out[i] = OntoPlane(planes[label[i]], points[i], viewpoints ? &(*viewpoints)[i] : nullptr);
  }
  return out;
}

void ScoreDimensions(HooverScore& h, const GroundTruth& gt, const std::vector<int32_t>& truth_surface,
                     const std::vector<Eigen::Vector3d>& true_points, const std::vector<Eigen::Vector3d>& points,
                     const std::vector<int32_t>& label, double margin) {
  if (true_points.size() != truth_surface.size() || points.size() != truth_surface.size() || label.size() != points.size())
    throw std::invalid_argument("ScoreDimensions: truth, points and labels differ in length");
  constexpr double kInf = std::numeric_limits<double>::infinity();
  struct Piece {
    int match = -1;             // index into h.matches
    Eigen::Vector3d axis[2];    // the polygon's longest edge direction and the perpendicular in-plane
    double poly[2][2];          // true polygon extent (min, max) per axis
    double seen[2][2];          // true points seen
    double labelled[2][2];      // measured points on the matched plane
  };
  std::map<int, Piece> pieces;  // by surface id
  for (size_t m = 0; m < h.matches.size(); ++m) {
    const PlaneTruth& tp = gt.planes[h.matches[m].true_plane];
    for (size_t k = 0; k < tp.surfaces.size() && k < tp.polygons.size(); ++k) {
      const auto& poly = tp.polygons[k];
      Piece pc;
      pc.match = static_cast<int>(m);
      Eigen::Vector3d a = tp.normal.unitOrthogonal();
      double best = -1;
      for (size_t v = 0; v < poly.size(); ++v) {
        const Eigen::Vector3d e = poly[(v + 1) % poly.size()] - poly[v];
        if (e.norm() > best) best = e.norm(), a = e.normalized();
      }
      pc.axis[0] = (a - a.dot(tp.normal) * tp.normal).normalized();
      pc.axis[1] = tp.normal.cross(pc.axis[0]);
      for (int ax = 0; ax < 2; ++ax) {
        pc.poly[ax][0] = pc.seen[ax][0] = pc.labelled[ax][0] = kInf;
        pc.poly[ax][1] = pc.seen[ax][1] = pc.labelled[ax][1] = -kInf;
        for (const auto& v : poly) {
          pc.poly[ax][0] = std::min(pc.poly[ax][0], pc.axis[ax].dot(v));
          pc.poly[ax][1] = std::max(pc.poly[ax][1], pc.axis[ax].dot(v));
        }
      }
      pieces[tp.surfaces[k]] = pc;
    }
  }
  for (size_t i = 0; i < truth_surface.size(); ++i) {
    auto it = pieces.find(truth_surface[i]);
    if (it == pieces.end()) continue;
    Piece& pc = it->second;
    const bool on_match = label[i] == h.matches[pc.match].est_plane;
    for (int ax = 0; ax < 2; ++ax) {
      const double t = pc.axis[ax].dot(true_points[i]);
      pc.seen[ax][0] = std::min(pc.seen[ax][0], t), pc.seen[ax][1] = std::max(pc.seen[ax][1], t);
      if (!on_match) continue;
      const double q = pc.axis[ax].dot(points[i]);
      pc.labelled[ax][0] = std::min(pc.labelled[ax][0], q), pc.labelled[ax][1] = std::max(pc.labelled[ax][1], q);
    }
  }
  std::vector<double> sum(h.matches.size(), 0.0);
  std::vector<int> count(h.matches.size(), 0);
  for (const auto& [sid, pc] : pieces)
    for (int ax = 0; ax < 2; ++ax) {
      const bool whole = pc.seen[ax][0] <= pc.poly[ax][0] + margin && pc.seen[ax][1] >= pc.poly[ax][1] - margin;
      if (!whole || pc.labelled[ax][1] < pc.labelled[ax][0]) continue;
      sum[pc.match] += std::abs((pc.poly[ax][1] - pc.poly[ax][0]) - (pc.labelled[ax][1] - pc.labelled[ax][0]));
      ++count[pc.match];
    }
  double total = 0, worst = 0;
  int n = 0;
  for (size_t m = 0; m < h.matches.size(); ++m) {
    h.matches[m].dimensions_measured = count[m];
    if (count[m] == 0) continue;
    h.matches[m].dimension_error_m = sum[m] / count[m];
    total += h.matches[m].dimension_error_m;
    worst = std::max(worst, h.matches[m].dimension_error_m);
    ++n;
  }
  if (n > 0) {
    h.mean_dimension_error_m = total / n;
    h.max_dimension_error_m = worst;
  }
}

}  // namespace envrecon::eval
