// Free-form objects as triangle meshes (issue 19, deliverable 4; the
// paper's section III.B.6, eq. 16 and Fig. 11, "under development" when it
// was published): each object's points are triangulated by their
// directions from the station that measured them, a Delaunay triangulation
// on the sphere (CGAL's Delaunay_triangulation_on_sphere_2 with its
// projection traits: the points need not lie on the sphere, their
// directions from its centre are triangulated), so the triangles are
// spherical triangles (eq. 16) whose vertices are the measured 3D points.
// A triangle is left out where it spans a gap in the scan (an edge longer
// than the scan's spacing allows) or a depth discontinuity (an edge whose
// ends' ranges differ by more than a share of their range, or a triangle
// seen edge-on: two surfaces, the nearer one's border and the farther one),
// and on a scan grid where a beam passed through it (a return inside it
// farther away: the free-space or visibility constraint of range-image
// fusion, Curless and Levoy, "A volumetric method for building complex
// models from range images", SIGGRAPH 1996, sec. 3: the space between the
// sensor and a measured surface is empty).
//
// An object seen from several stations: each station's triangulation is
// made from its own points; the station with the most returns on the
// object (the finest sampling, so usually the nearest and most frontal)
// gives its whole mesh, and each other station adds its triangles only
// where no earlier mesh covers them: along the earlier station's ray
// through the triangle's centroid no earlier triangle lies within
// `cover_depth_m` of the centroid. So the parts the first station did not
// see (beyond its silhouette, in its holes, behind its surface) come from
// the others, and no surface is covered twice.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "recon/data/cloud.h"
#include "recon/geometry/objects.h"

namespace envrecon {

struct ObjectMeshOptions {
  bool enabled = true;
  double max_edge_m = 0.04;          // an edge is a gap when longer than this ...
  double max_edge_per_range = 0.025; // ... and than this fraction of its nearer end's range
  double max_depth_step = 0.08;      // ... or when its ends' ranges differ by this fraction of the nearer
  // A triangle seen more obliquely than this is left out (90 deg: only
  // degenerate ones; range noise tilts the small triangles between
  // neighbouring scan lines at random, so a tighter cut makes holes).
  double max_incidence_rad = 1.5707963267948966;
  // A triangle is left out where a beam of its station passed through it:
  // a return inside it on the scan grid (between its corners' rows and
  // columns) lies beyond it, along its own ray, by more than this (the
  // beam saw through the gap the triangle would close: between a chair's
  // legs, past a pot's rim). 0: no such test.
  double see_through_m = 0.05;
  // A station's triangle is covered by another station's mesh that lies on
  // that station's ray through its centroid within this depth (the two
  // stations' range noise apart: 5 mm a side in mm mode, 1 cm in cm mode).
  double cover_depth_m = 0.03;
  // Where two stations' meshes cover the same part of a surface, the one
  // that samples it finer by this factor (in the cosine between the line
  // of sight and the surface's normal over the range) keeps it; within
  // this factor, the station with the most returns on the object.
  double finer_sampling = 1.5;
  void Check() const;                // throws OptionError
};

struct ObjectMesh {
  std::vector<int32_t> vertices;          // indices into the cloud (the measured points)
  std::vector<Eigen::Vector3i> triangles; // into `vertices`, counter-clockwise seen from the station
  std::vector<int> triangle_station;      // per triangle: the grid (station) it was made from (-1: unorganised)
  std::vector<int> stations;              // the grids that gave triangles, in the order they were taken
  long long dropped_gap = 0, dropped_depth = 0, dropped_oblique = 0, dropped_covered = 0, dropped_see_through = 0;
  std::string skipped;                    // why the object has no mesh (empty: it has one)
};

// One mesh per object of `objects` (in its order). The station of a point
// is its grid; its sphere's centre the mean of its points' viewpoints. An
// object is skipped with the reason (collinear points, no viewpoints, every
// triangle left out), never an error.
std::vector<ObjectMesh> MeshObjects(const Cloud& cloud, const ObjectClusters& objects, const ObjectMeshOptions& options);

}  // namespace envrecon
