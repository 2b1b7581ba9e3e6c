// Free-form objects from the points on no plane (issue 19, deliverable 2;
// the paper's section III.B.4: what is not a plane is an object to model
// apart). The returns left unlabelled by the grouping are joined into
// clusters: on the scan grid, where there is one, a return joins its eight
// grid neighbours that are also free and near it in space; in voxels
// otherwise (26-connected). A return with fewer than `min_neighbours` such
// neighbours (an isolated return, or a mixed pixel at a depth edge, whose
// range lies between the two surfaces and so near neither) joins nothing.
// Clusters of different stations' grids that touch are one object (seen
// from both). Each cluster of at least `min_returns` returns is an object.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "recon/data/cloud.h"
#include "recon/geometry/plane.h"

namespace envrecon {

struct ObjectOptions {
  int min_returns = 50;           // an object has at least this many returns
  double max_gap_m = 0.03;        // grid neighbours join when nearer than this ...
  double gap_per_range = 0.02;    // ... or this fraction of their range (a farther scan is sparser)
  int min_neighbours = 2;         // free grid neighbours a return needs to join anything
  double voxel_m = 0.05;          // unorganised clouds: voxels of this size, 26-connected
  // A plane found on an object's flat part (a chair's seat, a box's face, a
  // facet of a pot) is the object's: a plane of at most this area and this
  // extent in its longest direction whose points cluster with at least
  // min_returns returns on no plane, and a quarter as many as the plane
  // has (ObjectPartPlanes). 0: none is.
  double max_part_area_m2 = 0.35;
  double max_part_extent_m = 1.2;
  void Check() const;             // throws OptionError
};

struct FreeFormObject {
  std::vector<int32_t> points;    // indices into the cloud, ascending
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::AlignedBox3d box;
  int grid = -1;                  // the station's grid it was seen on (-1: unorganised, or several stations)
};

struct ObjectStats {
  long long free_returns = 0;     // returns on no plane
  long long left_out = 0;         // ... with too few free neighbours (noise, mixed pixels)
  long long small_clusters = 0;   // clusters under min_returns
  long long in_small_clusters = 0;
  long long in_objects = 0;
  long long part_planes = 0;      // planes given to the objects as their flat parts
  long long in_part_planes = 0;   // ... and their returns
};

struct ObjectClusters {
  std::vector<FreeFormObject> objects;  // largest first
  ObjectStats stats;
};

// `label` per point, -1 on no plane.
ObjectClusters ClusterObjects(const Cloud& cloud, const std::vector<int32_t>& label, const ObjectOptions& options);

// The planes of `planes` (with their points' `label`s and covered areas)
// that are flat parts of free-form objects: at most max_part_area_m2 and
// max_part_extent_m (between the 2nd and 98th percentiles of its points
// along its longest in-plane direction), and with their points taken off
// the planes, clustered (ClusterObjects) with at least min_returns returns
// that were on no plane and a quarter as many as the plane has. A small
// plane alone (a panel on a wall) stays a plane. Ascending ids.
std::vector<int> ObjectPartPlanes(const Cloud& cloud, const std::vector<int32_t>& label, const std::vector<Plane>& planes,
                                  const std::vector<double>& area_m2, const ObjectOptions& options);

}  // namespace envrecon
