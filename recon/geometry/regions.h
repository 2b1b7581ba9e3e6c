// Plane regions and their contours (section III.A): the points of each plane
// projected onto it, a 2D Delaunay triangulation, triangles longer than a
// data-driven edge limit removed (so doors and holes survive), the connected
// pieces as regions, their boundaries as simplified polygons.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <vector>

#include "recon/data/cloud.h"
#include "recon/geometry/plane.h"

namespace envrecon {

struct RegionOptions {
  double cell_m = 0.02;          // points are thinned to one per cell of this size on the plane
  // The edge limit is data-driven: a triangle goes when its longest edge is
  // longer than edge_factor x the median edge, and longer than
  // spacing_factor x the sampling the sensor gave there (range x angular
  // step / |cos incidence| at its vertices: grazing parts are sparse, not holes).
  double edge_factor = 4.0;
  double spacing_factor = 2.0;
  double max_grazing_stretch = 6.0;   // 1 / |cos incidence| is capped here
  double min_edge_m = 0.05;      // the limit is never below this
  double simplify_m = 0.02;      // Douglas-Peucker tolerance of the contours
  double min_region_area_m2 = 0.01;
  // Before the outlines, each plane is refitted along the sensor rays where
  // they are known (FitPlaneAlongRays: Gauss-Newton iterations, 0: off), and
  // its points are put on it along their rays (OntoPlane).
  int ray_fit_iterations = 6;
  // Bearing over range noise (sigma_bearing / sigma_range, 1/m) of that
  // fit's noise model; 0: range noise only. On the corridor 0 to 0.5 give the
  // same normals within the seeds' scatter; a depth camera wants 0.
  double ray_fit_bearing_per_range = 0.0;
  void Check() const;            // throws OptionError
};

struct PlaneRegion {
  // On the plane, in 3D. The outer ring runs counter-clockwise and the holes
  // clockwise, seen from the side the plane's normal points to.
  std::vector<Eigen::Vector3d> outer;
  std::vector<std::vector<Eigen::Vector3d>> holes;
  double area_m2 = 0;                              // of the triangulated region
  // A light triangulation of the simplified polygon (outer minus holes), for models.
  std::vector<Eigen::Vector3d> mesh_vertices;
  std::vector<Eigen::Vector3i> mesh_triangles;
};

struct PlaneRegions {
  std::vector<PlaneRegion> regions;
  double area_m2 = 0;
  double edge_limit_m = 0;  // the limit used
};

// One entry per plane: the regions of the points labelled with it. The
// planes are shared among `threads` workers (0: every core), each taking
// the largest plane left when it is free; `beside`, where given, is work of
// the caller's that one worker takes first (the pipeline's objects, which
// need no region). Each plane's regions depend on its own points alone, so
// the result does not depend on the workers' number or timing.
std::vector<PlaneRegions> ExtractRegions(const Cloud& cloud, const std::vector<int32_t>& label,
                                         const std::vector<Plane>& planes, const RegionOptions& options, int threads = 1,
                                         const std::function<void()>& beside = {});

// The region's mesh (mesh_vertices, mesh_triangles) from its outer ring and
// holes on the plane of `normal`: the triangulation ExtractRegions makes,
// for regions read back from planes.json (which holds no mesh).
void MeshRegion(PlaneRegion& region, const Eigen::Vector3d& normal);

// A 2D frame on the plane: u, v orthonormal, u x v = normal.
void PlaneBasis(const Eigen::Vector3d& normal, Eigen::Vector3d& u, Eigen::Vector3d& v);

}  // namespace envrecon
