// Grouping points into planes with the paper's stages (section III.A, Table
// I): initial planes by region growing on the local normals, simplification
// by vicinity (similar planes merge, pieces of one wall become one plane),
// by occupation (planes covering too little are dropped), and the final
// planes with the points left discarded.
#pragma once

#include <numbers>
#include <string>
#include <vector>

#include "recon/data/cloud.h"
#include "recon/geometry/normals.h"
#include "recon/geometry/plane.h"

namespace envrecon {

struct SegmentOptions {
  // Stage 1, initial planes: seeds are the flattest points; a neighbour joins
  // while its normal and its distance agree with the region's plane.
  double seed_max_flatness = 0.05;     // lambda3 / lambda2 of a seed
  double grow_max_flatness = 0.1;      // of any point that joins
  double grow_angle_rad = 8.0 * std::numbers::pi / 180.0;
  double grow_distance_m = 0.025;
  int min_region_points = 30;          // smaller regions go back to the discarded
  // A growing region is refitted to its points only where the fit stays
  // within grow_angle_rad of its plane (its points joined with normals
  // within that angle). false: wherever the fit's standard error allows.
  bool refit_within_grow_angle = true;
  // A curved surface grows into facets that are flat locally, but their point
  // normals turn steadily across them (by 1 / radius per metre). A region
  // whose normals turn faster than this (1/m) is not a plane: a radius below
  // 2 m, a pillar, an extinguisher.
  double max_region_curvature = 0.5;
  // ... along an axis across which they turn by at least this much: a
  // facet grown on a cylinder turns by about twice the growth angle (16
  // deg), a strip of a plane a few centimetres wide by up to 5 deg where
  // the boxes at its creases tilt its normals. Along an axis they turn less
  // on, the points' own bow from the plane is the curvature (a cylinder
  // narrower than the normal boxes, whose normals they smooth flat); along
  // an axis they do turn on, the points must bow as well.
  double min_curved_turn_rad = 6.0 * std::numbers::pi / 180.0;
  // A plane whose own points were seen edge-on (the median angle between
  // their rays and the plane's normal beyond this) is not a surface: none
  // returns echoes there (the simulator's laser.max_incidence_deg is 86),
  // but the range noise at a silhouette (a cylinder's side seen grazing, a
  // far jamb a few columns wide) spreads the returns along their rays, into
  // a fan through the sensor that fits a plane. Such a plane joins the
  // plane it lies on, or else is dropped and its points may join the plane
  // beside them. Only where the cloud has the sensor's origins line by line
  // (a dataset, 3DTK scans, a bag), not a PCD's one VIEWPOINT; 90: off.
  double max_plane_incidence_rad = 86.0 * std::numbers::pi / 180.0;
  // Stage 2, vicinity: planes this alike merge (least-squares refit after).
  double merge_angle_rad = 3.0 * std::numbers::pi / 180.0;
  double merge_offset_m = 0.04;
  double merge_max_rms_m = 0.015;      // a merge must still be a plane
  // Stage 3, occupation: a plane needs this many points and this much covered area.
  int min_plane_points = 100;
  double occupation_cell_m = 0.1;
  double min_area_m2 = 0.05;
  // ... and, once the final stage has moved its points, this width across
  // its longest direction (sqrt(12) times the root of the points' middle
  // eigenvalue: a uniform strip's width); 0: any.
  double min_width_m = 0.04;
  // Final: discarded points joined to a neighbouring plane they lie this
  // close to, spreading outwards from the planes (breadth first).
  double reassign_distance_m = 0.03;
  // ... across a step to a neighbouring cell of the scan grid at most this
  // many times the plane's sample spacing there (range x the grid's
  // diagonal step / cos(incidence)): a longer step jumps a depth
  // discontinuity onto another surface that merely crosses the plane's
  // extension (a plant pot before a pillar's face). Grids with known
  // angular steps only; 0: any step.
  double spread_max_step = 2.0;
  // Unorganised clouds are grouped on the centroids of voxels this large
  // (uniform density, a growth graph that spans the surfaces rather than
  // strings along dense scan lines), the labels then carried back to the
  // points (ReduceToVoxels, CarryToPoints). 0: group the points themselves.
  double voxel_m = 0.03;
  // ... then, where two planes meet, points move to the neighbouring plane
  // they lie closer to (within reassign_distance_m), for at most this many
  // passes (one neighbour per pass; 0: off). Unorganised clouds: the same
  // once more on the points carried back, one voxel per pass, where a point
  // lies off its plane by more than twice the plane's rms.
  int boundary_passes = 4;
  // ... and between the passes, the planes covering at most this area
  // (occupation's cells) are refitted to their points: a small plane fitted
  // across a crease (a door's panel and part of its jamb) is tilted toward
  // the other face and holds its points there until it turns back. A point
  // moves by the refits only between two refitted planes (else a jamb's
  // refit hands its crease to the wall beside it). 0: none.
  double boundary_refit_max_area_m2 = 0.5;
  // After occupation, planes among the discarded points found from the
  // points alone (RANSAC on pieces linked through the growth graph, points
  // within residual_link_m of each other): at most this many hypotheses per
  // plane, fewer once a better one is unlikely (0: no search); a piece
  // given up after this many failed planes in a row.
  int residual_iterations = 100;
  int residual_failures = 2;
  double residual_link_m = 0.15;
  int residual_seed = 1;               // of the hypotheses' random draws (>= 0)
  int knn = 8;                         // unorganised clouds: graph neighbours
  void Check() const;                  // throws OptionError
};

// The paper's Table I, with the time of each stage.
struct SegmentStats {
  long long points = 0;
  long long initial_planes = 0, initial_discarded = 0;
  long long curved_regions = 0;        // regions grown on curved surfaces, dropped
  long long edge_on_planes = 0;        // planes seen edge-on (SegmentOptions::max_plane_incidence_rad), dropped
  long long vicinity_planes = 0;
  long long occupation_planes = 0;
  long long residual_planes = 0;       // then found among the discarded points (before the final merges)
  long long final_planes = 0, final_discarded = 0;
  // Planes the final moves left under occupation's limits or narrower than
  // min_width_m, dropped (DropUnoccupiedPlanes).
  long long unoccupied_final_planes = 0;
  double grow_s = 0, vicinity_s = 0, occupation_s = 0, residual_s = 0, final_s = 0;
};

struct Segmentation {
  bool success = false;
  std::string message;                 // why not, when !success
  std::vector<int32_t> label;          // plane id per point, -1 discarded
  std::vector<int32_t> initial_label;  // after stage 1 (initial planes' ids), -1 discarded
  std::vector<Plane> planes;           // ids in order of decreasing point count
  std::vector<double> area_m2;         // covered area per plane (occupation cells)
  SegmentStats stats;
};

Segmentation SegmentPlanes(const Cloud& cloud, const Normals& normals, const SegmentOptions& options);

// The planes `ids` (ascending or not, each once) taken out of a
// segmentation: their points discarded (label -1), the other planes
// renumbered in their order, their areas with them, the final counts of
// the stats updated. InputError for an id that names no plane.
void RemovePlanes(Segmentation& segmentation, std::vector<int> ids);

// The final stage moves points between planes: a plane it leaves under
// occupation's limits (min_plane_points, min_area_m2 on seg.area_m2) is
// dropped as occupation would have dropped it, and so is a plane narrower
// than min_width_m: a sliver 2.7 cm wide along the crease of a wall and the
// floor, tilted halfway between them, 400 returns at 50,000 tilt steps,
// which points and cells cannot tell from a plane there. The width is a
// uniform strip's: sqrt(12) times the root of its points' middle
// eigenvalue, or where less twice the interquartile range of some 256 of
// its points (`points`: the cloud's, one a label) across the minor axis of
// their core (the half nearest their median): a strip of a cylinder 2 cm
// wide seen edge-on, with a fifth as many returns of another object 30 cm
// off on its plane, spreads 32 cm by the eigenvalue, 2 cm by the quartiles
// (two strips 10 cm apart, a face's two edges, 10 cm or more by both).
// SegmentPlanes' last step; RemovePlanes' renumbering. Returns how many it
// dropped, and adds them to the stats' unoccupied_final_planes; an
// InputError where the labels and the points differ in number.
long long DropUnoccupiedPlanes(Segmentation& segmentation, const SegmentOptions& options,
                               const std::vector<Eigen::Vector3d>& points);

// An unorganised cloud reduced to the centroids of its occupied voxels (in
// order of first occurrence), each with the mean viewpoint of its points.
struct VoxelCloud {
  Cloud cloud;                   // the centroids
  std::vector<int32_t> voxel_of; // per input point: its voxel (index into cloud.points)
  std::vector<int32_t> count;    // per voxel: its points
  // Per voxel its integer cell (x, y, z in voxel units), and an open-
  // addressing hash table of the cells for lookups (a power of two slots,
  // at most half full; voxel -1: an empty slot).
  std::vector<Eigen::Vector3i> cell;
  std::vector<std::pair<uint64_t, int32_t>> slots;
  int32_t Find(const Eigen::Vector3i& c) const;  // -1 where empty
};
VoxelCloud ReduceToVoxels(const Cloud& cloud, double voxel_m);

// A segmentation of the voxels carried back to the points: a point takes
// the nearest of the planes of its voxel and the 26 around it, when it lies
// within reassign_distance_m of it (so labels settle at creases and cover
// voxels that were discarded as a whole); then, for up to boundary_passes
// passes, planes spread from the points' labels to the points one voxel on
// that lie closer to them; the planes are refitted on their points and the
// Table I counts given in points (a stage's discarded points: those of its
// discarded voxels).
Segmentation CarryToPoints(const Cloud& cloud, const VoxelCloud& voxels, const Segmentation& voxel_segmentation,
                           const SegmentOptions& options);

}  // namespace envrecon
