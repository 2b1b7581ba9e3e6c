#include "recon/registration/registration.h"

#include <Eigen/Eigenvalues>
#include <chrono>
#include <cmath>
#include <numbers>
#include <unordered_map>

#include "recon/base/kdtree.h"

namespace envrecon {

void RegistrationOptions::Check() const {
  if (mode != "auto" && mode != "on" && mode != "off")
    throw OptionError("registration.mode must be auto, on or off (got \"" + mode + "\")");
  for (double v : {voxel_m, max_distance_start_m, max_distance_end_m, max_normal_angle_rad, robust_scale_m,
                   converged_translation_m, converged_rotation_rad, min_overlap, min_constraint_ratio, max_correction_m,
                   max_correction_rad})
    if (!std::isfinite(v) || v < 0) throw OptionError("registration options must be finite and not negative");
  if (voxel_m <= 0 || robust_scale_m <= 0) throw OptionError("registration.voxel_m and robust_scale_m must be positive");
  if (max_distance_end_m <= 0 || max_distance_start_m < max_distance_end_m)
    throw OptionError("registration: need 0 < max_distance_end_m <= max_distance_start_m");
  if (max_normal_angle_rad > 1.5708) throw OptionError("registration.max_normal_angle_rad must be at most 90 deg");
  if (min_overlap > 1) throw OptionError("registration.min_overlap must be in [0, 1]");
  if (max_iterations < 1 || max_iterations > 10000) throw OptionError("registration.max_iterations must be in [1, 10000]");
  if (min_correspondences < 6) throw OptionError("registration.min_correspondences must be at least 6");
}

namespace {

struct Thinned {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3d> normals;
};

// One point a voxel (the one nearest the voxel's centre), with its normal;
// points without a normal are left out.
Thinned Thin(const std::vector<Eigen::Vector3d>& pts, const std::vector<Eigen::Vector3f>& nrm, double voxel) {
  std::unordered_map<uint64_t, std::pair<size_t, double>> best;
  best.reserve(pts.size() / 4 + 16);
  for (size_t i = 0; i < pts.size(); ++i) {
    if (nrm[i].squaredNorm() < 0.25f || !pts[i].allFinite()) continue;
    const Eigen::Vector3d s = pts[i] / voxel;
    const Eigen::Vector3d f = s.array().floor();
    const auto key = [&](int c) { return static_cast<uint64_t>(static_cast<int64_t>(f[c]) + (1 << 20)) & 0x1FFFFF; };
    const uint64_t k = key(0) | (key(1) << 21) | (key(2) << 42);
    const double d2 = (s - f - Eigen::Vector3d::Constant(0.5)).squaredNorm();
    auto [it, fresh] = best.try_emplace(k, i, d2);
    if (!fresh && d2 < it->second.second) it->second = {i, d2};
  }
  Thinned t;
  t.points.reserve(best.size());
  t.normals.reserve(best.size());
  for (const auto& [k, v] : best) {
    t.points.push_back(pts[v.first]);
    t.normals.push_back(nrm[v.first].cast<double>().normalized());
  }
  return t;
}

struct Normal6 {
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
  long long n = 0;
  double sse = 0, wsse = 0, wsum = 0;
};

}  // namespace

RegistrationResult RegisterPointToPlane(const std::vector<Eigen::Vector3d>& source_points,
                                        const std::vector<Eigen::Vector3f>& source_normals,
                                        const std::vector<Eigen::Vector3d>& target_points,
                                        const std::vector<Eigen::Vector3f>& target_normals,
                                        const RegistrationOptions& o) {
  o.Check();
  const auto t0 = std::chrono::steady_clock::now();
  RegistrationResult r;
  auto finish = [&](bool ok, std::string msg) {
    r.success = ok;
    r.message = std::move(msg);
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
  };
  if (source_points.size() != source_normals.size() || target_points.size() != target_normals.size())
    throw std::invalid_argument("RegisterPointToPlane: points and normals differ in number");
  const Thinned src = Thin(source_points, source_normals, o.voxel_m);
  const Thinned tgt = Thin(target_points, target_normals, 0.5 * o.voxel_m);
  if (static_cast<long long>(src.points.size()) < o.min_correspondences ||
      static_cast<long long>(tgt.points.size()) < o.min_correspondences)
    return finish(false, "too few points with normals to register (" + std::to_string(src.points.size()) + " source, " +
                             std::to_string(tgt.points.size()) + " target voxels; need " +
                             std::to_string(o.min_correspondences) + ")");
  const PointsAdaptor adaptor{tgt.points};
  KdTree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  tree.buildIndex();

  // Rotations are taken about the source's centroid, which keeps rotation and
  // translation apart in the normal equations.
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : src.points) c += p;
  c /= static_cast<double>(src.points.size());
  double spread = 0;
  for (const auto& p : src.points) spread += (p - c).squaredNorm();
  const double L = std::sqrt(spread / static_cast<double>(src.points.size())) + 1e-9;  // the lever arm

  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const double cos_max = std::cos(o.max_normal_angle_rad);
  // Accumulates the normal equations of the current pose at gate `gate`.
  auto accumulate = [&](double gate) {
    Normal6 ne;
    const double gate2 = gate * gate;
    for (size_t i = 0; i < src.points.size(); ++i) {
      const Eigen::Vector3d p = T * src.points[i];
      uint32_t j = 0;
      double d2 = 0;
      nanoflann::KNNResultSet<double, uint32_t> res(1);
      res.init(&j, &d2);
      tree.findNeighbors(res, p.data(), nanoflann::SearchParams(10));
      if (res.size() == 0 || d2 > gate2) continue;
      const Eigen::Vector3d& nq = tgt.normals[j];
      if (std::abs((T.linear() * src.normals[i]).dot(nq)) < cos_max) continue;
      // Point-to-plane residual and its Jacobian in (rotation about c, translation).
      const double res_m = nq.dot(p - tgt.points[j]);
      const double u = res_m / o.robust_scale_m;
      const double w = 1.0 / (1.0 + u * u);  // Cauchy
      Eigen::Matrix<double, 6, 1> J;
      J << (p - c).cross(nq), nq;
      ne.H.noalias() += w * J * J.transpose();
      ne.g.noalias() += w * J * res_m;
      ++ne.n;
      ne.sse += res_m * res_m;
      ne.wsse += w * res_m * res_m;
      ne.wsum += w;
    }
    return ne;
  };

  double gate = o.max_distance_start_m;
  Normal6 ne;
  bool converged = false;
  for (;;) {
    ++r.stages;
    converged = false;
    for (int it = 0; it < o.max_iterations; ++it) {
      ne = accumulate(gate);
      if (ne.n < o.min_correspondences)
        return finish(false, "lost the overlap: " + std::to_string(ne.n) + " correspondences within " +
                                 std::to_string(gate) + " m (need " + std::to_string(o.min_correspondences) + ")");
      const Eigen::Matrix<double, 6, 1> delta = -ne.H.ldlt().solve(ne.g);
      if (!delta.allFinite()) return finish(false, "the normal equations are singular (a direction is unconstrained)");
      ++r.iterations;
      const Eigen::Vector3d w = delta.head<3>(), t = delta.tail<3>();
      Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
      if (w.norm() > 0) step.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
      step.translation() = c + t - step.linear() * c;
      T = step * T;
      T.linear() = Eigen::Quaterniond(T.linear()).normalized().toRotationMatrix();
      if (t.norm() < o.converged_translation_m && w.norm() < o.converged_rotation_rad) {
        converged = true;
        break;
      }
    }
    if (gate <= o.max_distance_end_m) break;
    gate = std::max(o.max_distance_end_m, gate * 0.5);
  }
  ne = accumulate(o.max_distance_end_m);
  r.correction = T;
  r.correspondences = ne.n;
  r.overlap = static_cast<double>(ne.n) / static_cast<double>(src.points.size());
  r.rms_m = ne.n > 0 ? std::sqrt(ne.sse / static_cast<double>(ne.n)) : 0.0;
  // Directions: rotation scaled by the lever arm so both parts are metres.
  Eigen::Matrix<double, 6, 6> D = Eigen::Matrix<double, 6, 6>::Identity();
  D.topLeftCorner<3, 3>() *= 1.0 / L;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(D * ne.H * D);
  const double lmax = eig.eigenvalues().maxCoeff();
  r.constraint_ratio = lmax > 0 ? eig.eigenvalues().minCoeff() / lmax : 0.0;
  if (ne.n > 6 && ne.wsum > 6) {
    const double sigma2 = ne.wsse / (ne.wsum - 6.0);
    r.covariance = sigma2 * ne.H.inverse();
  }
  if (ne.n < o.min_correspondences)
    return finish(false, "too few correspondences at the final gate (" + std::to_string(ne.n) + ")");
  if (r.overlap < o.min_overlap)
    return finish(false, "too little overlap: " + std::to_string(r.overlap) + " of the source matched (need " +
                             std::to_string(o.min_overlap) + ")");
  if (r.constraint_ratio < o.min_constraint_ratio)
    return finish(false, "a direction is barely constrained (eigenvalue ratio " + std::to_string(r.constraint_ratio) +
                             ", need " + std::to_string(o.min_constraint_ratio) + ")");
  if (!converged)
    return finish(false, "did not converge in " + std::to_string(o.max_iterations) + " iterations at the final gate");
  // How far the correction moves the source (its centroid) and turns it.
  const double moved = (T * c - c).norm(), turned = Eigen::AngleAxisd(T.linear()).angle();
  if (moved > o.max_correction_m || turned > o.max_correction_rad)
    return finish(false, "the alignment found lies " + std::to_string(moved) + " m and " +
                             std::to_string(turned * 180.0 / std::numbers::pi) +
                             " deg from the start pose, more than registration.max_correction_m / _deg allow: "
                             "taken for a wrong match");
  return finish(true, "converged");
}

std::vector<RegistrationResult> RegisterStations(const Cloud& cloud, const Normals& normals, const RegistrationOptions& o) {
  o.Check();
  const size_t stations = cloud.grids.size();
  std::vector<RegistrationResult> out(stations);
  if (stations == 0) return out;
  out[0].success = true;
  out[0].message = "reference station";
  std::vector<std::vector<size_t>> members(stations);
  for (size_t i = 0; i < cloud.size(); ++i)
    if (cloud.grid_id[i] >= 0) members[static_cast<size_t>(cloud.grid_id[i])].push_back(i);
  std::vector<Eigen::Vector3d> tp;
  std::vector<Eigen::Vector3f> tn;
  auto add_target = [&](size_t s, const Eigen::Isometry3d& corr) {
    const Eigen::Matrix3f R = corr.linear().cast<float>();
    for (size_t i : members[s]) {
      tp.push_back(corr * cloud.points[i]);
      tn.push_back(R * normals.normal[i] * (normals.valid[i] ? 1.0f : 0.0f));
    }
  };
  add_target(0, Eigen::Isometry3d::Identity());
  for (size_t s = 1; s < stations; ++s) {
    std::vector<Eigen::Vector3d> sp;
    std::vector<Eigen::Vector3f> sn;
    sp.reserve(members[s].size());
    sn.reserve(members[s].size());
    for (size_t i : members[s]) {
      sp.push_back(cloud.points[i]);
      sn.push_back(normals.valid[i] ? normals.normal[i] : Eigen::Vector3f::Zero());
    }
    out[s] = RegisterPointToPlane(sp, sn, tp, tn, o);
    if (out[s].success) add_target(s, out[s].correction);
  }
  return out;
}

bool RegistrationWanted(const Dataset& ds, const RegistrationOptions& o) {
  if (o.mode == "off" || ds.stations.size() < 2) return false;
  if (o.mode == "on") return true;
  for (const Station& st : ds.stations)
    if (st.pose_source != PoseSource::kGroundTruth) return true;
  return false;
}

}  // namespace envrecon
