// Point clouds: the input of the reconstruction, from a dataset (organised
// as scan lines x beams per station) or from a plain point-cloud file.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "recon/data/dataset.h"

namespace envrecon {

// Where a point sits in its scanner's grid: scan line (row) and beam (column).
struct Grid {
  int rows = 0, cols = 0;
  std::vector<int32_t> cell;  // rows * cols: point index, -1 where the beam returned nothing
  double row_step_rad = 0;    // angular spacing between rows (tilt step); 0 if unknown
  double col_step_rad = 0;    // angular spacing between columns (beam resolution); 0 if unknown
  int32_t At(int r, int c) const { return cell[static_cast<size_t>(r) * cols + c]; }
};

struct Cloud {
  std::vector<Eigen::Vector3d> points;     // world frame
  // The sensor origin each point was seen from: each distinct origin once in
  // `viewpoints` (one per scan line of a dataset, one per beam where the
  // tilt moved during the line, one for a whole PCD), and per point its
  // index there in `viewpoint_of` (4 bytes a point instead of 24). Both
  // empty if unknown; use Viewpoint(i) and HasViewpoints().
  std::vector<Eigen::Vector3d> viewpoints;
  std::vector<int32_t> viewpoint_of;
  // Whether the viewpoints are the real sensor origin (a dataset, a PCD's
  // VIEWPOINT) rather than a stand-in (PLY and XYZ files carry none): only
  // then are rays known, along which a range sensor's noise lies.
  bool viewpoint_measured = false;
  std::vector<int32_t> grid_id;            // per point: which grid (-1: unorganised)
  std::vector<int32_t> row, col;           // per point: grid position
  std::vector<Grid> grids;                 // one per station of an organised cloud
  // Points a file gave that were not finite (NaN, inf): left out, counted
  // (every reader, recon/io/cloud_io.h; on a grid they are absent cells).
  size_t non_finite_skipped = 0;
  size_t size() const { return points.size(); }
  bool organised() const { return !grids.empty(); }
  // Every point has a viewpoint (an empty cloud trivially).
  bool HasViewpoints() const { return viewpoint_of.size() == points.size(); }
  const Eigen::Vector3d& Viewpoint(size_t i) const { return viewpoints[static_cast<size_t>(viewpoint_of[i])]; }
  // Point i's viewpoint, the origin where the cloud has none.
  Eigen::Vector3d ViewpointOrOrigin(size_t i) const {
    return viewpoint_of.empty() ? Eigen::Vector3d::Zero() : Eigen::Vector3d(Viewpoint(i));
  }
  // Every point seen from `origin`.
  void SetOneViewpoint(const Eigen::Vector3d& origin) {
    viewpoints.assign(1, origin);
    viewpoint_of.assign(points.size(), 0);
  }
  // One viewpoint per point, as a plain array (for callers that want one).
  std::vector<Eigen::Vector3d> ViewpointPerPoint() const;
};

// A measured range through the scanner's range calibration (none: as measured).
double CorrectedRange(const ScannerInfo& scanner, double measured_m);

// Every valid return of every station, in order (station, line, beam), in
// the world frame given by each station's world_from_robot. A moving tilt is
// interpolated between the line's encoder readings at each beam's own time;
// ranges go through the rig's range calibration.
Cloud AssembleCloud(const Dataset& dataset);

// For a dataset cloud: the ground-truth surface of each point (-1: none).
std::vector<int32_t> TruthSurfaces(const Dataset& dataset);

// For a dataset cloud: each point moved to its noise-free range along its
// own ray (the true point the beam measured), in AssembleCloud's order.
std::vector<Eigen::Vector3d> TruthPoints(const Dataset& dataset, const Cloud& cloud);

}  // namespace envrecon
