#include "recon/data/cloud.h"

#include <algorithm>

namespace envrecon {

double CorrectedRange(const ScannerInfo& scanner, double measured_m) {
  // A calibration's bias is under 0.5 m (RangeCorrection::Check); a return
  // closer than its bias stays a (tiny) positive range, so indices agree.
  return std::max(scanner.range_correction.Correct(measured_m), 1e-3);
}

std::vector<Eigen::Vector3d> Cloud::ViewpointPerPoint() const {
  std::vector<Eigen::Vector3d> out;
  out.reserve(viewpoint_of.size());
  for (size_t i = 0; i < viewpoint_of.size(); ++i) out.push_back(Viewpoint(i));
  return out;
}

Cloud AssembleCloud(const Dataset& ds) {
  Cloud cloud;
  const ScannerInfo& sc = ds.rig.scanner;
  const int beams = sc.Beams();
  // Beam directions and each beam's share of the line's duration.
  std::vector<Eigen::Vector3d> dir(static_cast<size_t>(beams));
  std::vector<double> frac(static_cast<size_t>(beams));
  const double duration = sc.LineDuration();
  for (int j = 0; j < beams; ++j) {
    dir[j] = BeamDirectionInScanner(sc.BeamAngle(j));
    frac[j] = sc.BeamTimeOffset(j) / duration;
  }
  // The returns counted first, so the per-point arrays are allocated once at
  // their final size (no-return beams take no room).
  size_t total = 0;
  for (const Station& st : ds.stations)
    for (const ScanLine& line : st.lines)
      for (int j = 0; j < beams; ++j) total += DecodeRange(line.raw[j], sc.units).valid;
  cloud.points.reserve(total);
  cloud.viewpoint_of.reserve(total);
  cloud.viewpoint_measured = true;
  cloud.grid_id.reserve(total);
  cloud.row.reserve(total);
  cloud.col.reserve(total);
  for (size_t s = 0; s < ds.stations.size(); ++s) {
    const Station& st = ds.stations[s];
    Grid grid;
    grid.rows = static_cast<int>(st.lines.size());
    grid.cols = beams;
    grid.cell.assign(static_cast<size_t>(grid.rows) * beams, -1);
    grid.row_step_rad = ds.rig.tilt.step_rad;
    grid.col_step_rad = sc.resolution_rad;
    for (size_t k = 0; k < st.lines.size(); ++k) {
      const ScanLine& line = st.lines[k];
      const bool moving = line.tilt_measured_end_rad != line.tilt_measured_start_rad;
      Eigen::Isometry3d world_from_scanner =
          st.world_from_robot * RobotFromScanner(ds.rig.tilt, line.tilt_measured_start_rad);
      // One viewpoint for the line, added with its first return; one per
      // return while the tilt moves.
      bool line_viewpoint = false;
      for (int j = 0; j < beams; ++j) {
        const DecodedRange r = DecodeRange(line.raw[j], sc.units);
        if (!r.valid) continue;
        if (moving) {
          const double tilt = line.tilt_measured_start_rad +
                              frac[j] * (line.tilt_measured_end_rad - line.tilt_measured_start_rad);
          world_from_scanner = st.world_from_robot * RobotFromScanner(ds.rig.tilt, tilt);
        }
        if (moving || !line_viewpoint) {
          cloud.viewpoints.push_back(world_from_scanner.translation());
          line_viewpoint = true;
        }
        const int32_t idx = static_cast<int32_t>(cloud.points.size());
        cloud.points.push_back(world_from_scanner * (CorrectedRange(sc, r.range_m) * dir[j]));
        cloud.viewpoint_of.push_back(static_cast<int32_t>(cloud.viewpoints.size() - 1));
        cloud.grid_id.push_back(static_cast<int32_t>(s));
        cloud.row.push_back(static_cast<int32_t>(k));
        cloud.col.push_back(j);
        grid.cell[k * beams + j] = idx;
      }
    }
    cloud.grids.push_back(std::move(grid));
  }
  return cloud;
}

std::vector<int32_t> TruthSurfaces(const Dataset& ds) {
  std::vector<int32_t> out;
  if (!ds.truth) return out;
  const RangeUnits units = ds.rig.scanner.units;
  for (size_t s = 0; s < ds.stations.size(); ++s)
    for (size_t k = 0; k < ds.stations[s].lines.size(); ++k)
      for (size_t j = 0; j < ds.stations[s].lines[k].raw.size(); ++j)
        if (DecodeRange(ds.stations[s].lines[k].raw[j], units).valid)
          out.push_back(ds.truth->stations[s].lines[k].surface[j]);
  return out;
}

}  // namespace envrecon

namespace envrecon {

std::vector<Eigen::Vector3d> TruthPoints(const Dataset& ds, const Cloud& cloud) {
  std::vector<Eigen::Vector3d> out;
  if (!ds.truth) return out;
  out.reserve(cloud.size());
  const RangeUnits units = ds.rig.scanner.units;
  size_t i = 0;
  for (size_t s = 0; s < ds.stations.size(); ++s)
    for (size_t k = 0; k < ds.stations[s].lines.size(); ++k)
      for (size_t j = 0; j < ds.stations[s].lines[k].raw.size(); ++j) {
        const DecodedRange r = DecodeRange(ds.stations[s].lines[k].raw[j], units);
        if (!r.valid) continue;
        const double truth = ds.truth->stations[s].lines[k].range_m[j];
        const Eigen::Vector3d& o = cloud.Viewpoint(i);
        out.push_back(o + (cloud.points[i] - o) * (truth / CorrectedRange(ds.rig.scanner, r.range_m)));
        ++i;
      }
  return out;
}

}  // namespace envrecon
