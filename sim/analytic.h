// Exact ray intersection with the scene's analytic free-form shapes.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "sim/scene.h"

namespace envrecon::sim {

struct AnalyticHit {
  double t = 0;
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // unit, outward
};

// First intersection of o + t d (d unit) with t in (t_min, t_max), if any.
std::optional<AnalyticHit> IntersectSphere(const SphereShape& s, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                                           double t_min, double t_max);
std::optional<AnalyticHit> IntersectCylinder(const CylinderShape& c, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                                             double t_min, double t_max);
std::optional<AnalyticHit> IntersectCapsule(const CapsuleShape& c, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                                            double t_min, double t_max);

// Ear-clipping triangulation of a simple planar polygon (indices into it).
std::vector<Eigen::Vector3i> TriangulatePolygon(const std::vector<Eigen::Vector3d>& polygon);

}  // namespace envrecon::sim
