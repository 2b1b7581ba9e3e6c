// Exact ray intersection with the scene's analytic free-form shapes.
#pragma once

#include <Eigen/Core>
#include <cstdint>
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
std::optional<AnalyticHit> IntersectCone(const ConeShape& c, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                                         double t_min, double t_max);
std::optional<AnalyticHit> IntersectCapsule(const CapsuleShape& c, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                                            double t_min, double t_max);

// The point of triangle (a, b, c) nearest to p (Ericson, "Real-Time
// Collision Detection", 2005, sec. 5.1.5: by the Voronoi regions of the
// triangle's vertices, edges and face).
Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                       const Eigen::Vector3d& c);
// The distance from p to an object's true surface: analytic for spheres,
// closed cylinders (their discs included), capsules and boxes, over every
// triangle for meshes, the polygon for a polygon.
double DistanceToShape(const Shape& shape, const Eigen::Vector3d& p);

// Exact distances from many points to one triangle mesh: its triangles in
// a uniform grid (each in every cell its bounding box meets, about one
// triangle a cell), searched in shells of cells round the point's until no
// unsearched cell can be nearer than the nearest triangle found.
class MeshDistance {
 public:
  MeshDistance(const std::vector<Eigen::Vector3d>& vertices, const std::vector<Eigen::Vector3i>& triangles);
  double operator()(const Eigen::Vector3d& p) const;

 private:
  const std::vector<Eigen::Vector3d>* vertices_;
  const std::vector<Eigen::Vector3i>* triangles_;
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  double cell_ = 1.0;
  Eigen::Vector3i dims_ = Eigen::Vector3i::Ones();
  std::vector<uint32_t> start_;    // per cell, into items_ (CSR)
  std::vector<uint32_t> items_;    // triangle indices
};

// Ear-clipping triangulation of a simple planar polygon (indices into it).
std::vector<Eigen::Vector3i> TriangulatePolygon(const std::vector<Eigen::Vector3d>& polygon);

}  // namespace envrecon::sim
