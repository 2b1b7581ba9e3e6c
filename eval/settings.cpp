#include "eval/settings.h"

#include <yaml-cpp/yaml.h>

#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <numbers>
#include <sstream>

#include "recon/base/error.h"
#include "recon/base/json_io.h"

namespace envrecon::eval {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// Numbers a setting can mean: finite and within 1e15 (a larger one is a
// slip of the keyboard, and would overflow where it is squared).
double ParseNumber(const std::string& key, const std::string& text) {
  double v = 0;
  auto res = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || res.ec != std::errc() || res.ptr != text.data() + text.size() || !std::isfinite(v))
    throw OptionError(key + ": expected a number, got '" + text + "'");
  if (std::abs(v) > 1e15) throw OptionError(key + ": " + text + " is beyond any meaningful value (at most 1e15)");
  return v;
}

int ParseInt(const std::string& key, const std::string& text) {
  long long v = 0;
  auto res = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || res.ec != std::errc() || res.ptr != text.data() + text.size() || v < -1000000000 || v > 1000000000)
    throw OptionError(key + ": expected an integer, got '" + text + "'");
  return static_cast<int>(v);
}

Eigen::Vector3d ParseVec3(const std::string& key, const std::string& text) {
  Eigen::Vector3d v;
  std::stringstream ss(text);
  std::string part;
  int i = 0;
  while (std::getline(ss, part, ',')) {
    if (i >= 3) throw OptionError(key + ": expected x,y,z, got '" + text + "'");
    v[i++] = ParseNumber(key, part);
  }
  if (i != 3) throw OptionError(key + ": expected x,y,z, got '" + text + "'");
  return v;
}

// A value in the user's units as a person would write it: 15 significant
// digits (86 deg stored in radians reads 86, not 85.99999999999999) where
// that text, set again, gives the stored value to a few ulps; all 17 where
// it would not (1/75 s is 13.333333333333334 ms, not 13.3333333333333), so
// an effective configuration set again is the configuration that ran.
double AsWritten(double stored, double scale) {
  const double v = stored / scale;
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.15g", v);
  const double short_form = std::strtod(buf, nullptr);
  const double back = short_form * scale;
  return std::abs(back - stored) <= 4 * std::numeric_limits<double>::epsilon() * std::abs(stored) ? short_form : v;
}

// Key builders over an accessor `member(options) -> field&` (const or not).
// Scaled: the user's value times `scale` is stored (deg -> rad, mm -> m).
template <typename Get>
ConfigKey Scaled(std::string key, std::string help, Get member, double scale) {
  return {key, std::move(help), 0,
          [=](Options& o, const std::string& v) { member(o) = ParseNumber(key, v) * scale; },
          [=](const Options& o) { return nlohmann::json(AsWritten(member(o), scale)); }};
}

template <typename Get>
ConfigKey Integer(std::string key, std::string help, Get member) {
  return {key, std::move(help), 0, [=](Options& o, const std::string& v) { member(o) = ParseInt(key, v); },
          [=](const Options& o) { return nlohmann::json(member(o)); }};
}

template <typename Get>
ConfigKey Vector(std::string key, std::string help, Get member) {
  return {key, std::move(help), 0, [=](Options& o, const std::string& v) { member(o) = ParseVec3(key, v); },
          [=](const Options& o) { const Eigen::Vector3d v = member(o); return nlohmann::json::array({v.x(), v.y(), v.z()}); }};
}

template <typename Get>
ConfigKey Boolean(std::string key, std::string help, Get member) {
  return {key, std::move(help), 0,
          [=](Options& o, const std::string& v) {
            if (v == "true") member(o) = true;
            else if (v == "false") member(o) = false;
            else throw OptionError(key + ": expected true or false, got '" + v + "'");
          },
          [=](const Options& o) { return nlohmann::json(static_cast<bool>(member(o))); }};
}

std::vector<ConfigKey> BuildKeys() {
  std::vector<ConfigKey> k;
#define M(path) [](auto& o) -> auto& { return o.sim.path; }
  k.push_back(Scaled("laser.fov_deg", "field of view, deg (180 or 100)", M(laser.fov_rad), kDeg));
  k.push_back(Scaled("laser.resolution_deg", "angular resolution, deg (1, 0.5; 0.25 at 100 deg fov)", M(laser.resolution_rad), kDeg));
  k.push_back({"laser.units", "range units: mm (8.191 m max) or cm (81.91 m max)", 0,
               [](Options& o, const std::string& v) {
                 auto u = ParseRangeUnits(v);
                 if (!u) throw OptionError("laser.units: expected mm or cm, got '" + v + "'");
                 o.sim.laser.units = *u;
               },
               [](const Options& o) { return nlohmann::json(ToString(o.sim.laser.units)); }});
  k.push_back(Scaled("laser.noise_sigma_mm", "random range error, 1 sigma, mm", M(laser.noise_sigma_m), 1e-3));
  k.push_back(Scaled("laser.systematic_mm", "systematic range error amplitude, mm", M(laser.systematic_amplitude_m), 1e-3));
  k.push_back(Scaled("laser.systematic_period_m", "range period of the systematic error, m", M(laser.systematic_period_m), 1.0));
  k.push_back(Integer("laser.range_calibration_distances", "distances of the flat wall the scanner's range bias is calibrated at before the sweeps (0: ranges used as measured)", M(laser.range_calibration_distances)));
  k.push_back(Scaled("laser.range_calibration_max_m", "farthest range calibration distance, m", M(laser.range_calibration_max_m), 1.0));
  k.push_back(Scaled("laser.divergence_mrad", "full beam divergence, mrad", M(laser.divergence_rad), 1e-3));
  k.push_back(Integer("laser.sub_rays", "rays per beam across its spot (1 = no divergence)", M(laser.sub_rays)));
  k.push_back(Scaled("laser.range_at_10pct_m", "detection range for 10% remission at normal incidence, m", M(laser.range_at_10pct_m), 1.0));
  k.push_back(Scaled("laser.max_incidence_deg", "incidence angle beyond which no echo returns, deg", M(laser.max_incidence_rad), kDeg));
  k.push_back(Scaled("laser.min_range_m", "closest valid range, m", M(laser.min_range_m), 1.0));
  k.push_back(Scaled("laser.dropout_probability", "extra random dropout probability per beam", M(laser.dropout_probability), 1.0));
  k.push_back(Scaled("laser.field_a_m", "field-A flag radius, m (0: off)", M(laser.field_a_m), 1.0));
  k.push_back(Scaled("laser.field_b_m", "field-B flag radius, m (0: off)", M(laser.field_b_m), 1.0));
  k.push_back(Scaled("laser.mixed_offset_m", "return displaced this far from its dominant surface is a mixed pixel in the truth, m", M(laser.mixed_offset_m), 1.0));
  k.push_back(Scaled("laser.revolution_period_ms", "mirror revolution period, ms", M(laser.revolution_period_s), 1e-3));
  k.push_back(Integer("tilt.steps", "scan lines (tilt positions) per sweep", M(tilt.steps)));
  k.push_back(Scaled("tilt.start_deg", "tilt angle of the first line, deg (+ pitches the scan plane down)", M(tilt.start_rad), kDeg));
  k.push_back(Scaled("tilt.step_deg", "stepper step, deg", M(tilt.step_rad), kDeg));
  k.push_back({"tilt.mode", "stop_and_go or continuous", 0,
               [](Options& o, const std::string& v) {
                 if (v == "stop_and_go") o.sim.tilt.mode = sim::TiltMode::kStopAndGo;
                 else if (v == "continuous") o.sim.tilt.mode = sim::TiltMode::kContinuous;
                 else throw OptionError("tilt.mode: expected stop_and_go or continuous, got '" + v + "'");
               },
               [](const Options& o) {
                 return nlohmann::json(o.sim.tilt.mode == sim::TiltMode::kStopAndGo ? "stop_and_go" : "continuous");
               }});
  k.push_back(Scaled("tilt.settle_s", "stop-and-go settle wait after each step, s", M(tilt.settle_s), 1.0));
  k.push_back(Scaled("tilt.max_rate_deg_s", "slew rate of a move, deg/s", M(tilt.max_rate_rad_s), kDeg));
  k.push_back(Scaled("tilt.continuous_rate_deg_s", "continuous sweep rate, deg/s (0: one step per line)", M(tilt.continuous_rate_rad_s), kDeg));
  k.push_back(Scaled("tilt.encoder_sigma_deg", "encoder read error, 1 sigma, deg", M(tilt.encoder_sigma_rad), kDeg));
  k.push_back(Vector("mount.tilt_position_m", "tilt axis origin in the robot frame, x,y,z m", M(mount.tilt_position_m)));
  k.push_back(Vector("mount.tilt_axis", "tilt axis direction in the robot frame, x,y,z", M(mount.tilt_axis)));
  k.push_back(Vector("mount.scanner_offset_m", "scanner origin in the tilt frame, x,y,z m", M(mount.scanner_offset_m)));
  k.push_back(Boolean("camera.enabled", "take the webcam's photographs after each sweep: true or false", M(camera.enabled)));
  k.push_back(Scaled("camera.fx", "focal length along x, pixels", M(camera.camera.fx), 1.0));
  k.push_back(Scaled("camera.fy", "focal length along y, pixels", M(camera.camera.fy), 1.0));
  k.push_back(Scaled("camera.cx", "principal point x, pixels (0: centre of the first pixel)", M(camera.camera.cx), 1.0));
  k.push_back(Scaled("camera.cy", "principal point y, pixels", M(camera.camera.cy), 1.0));
  k.push_back(Scaled("camera.k1", "radial distortion k1 (OpenCV's, of normalised coordinates)", M(camera.camera.k1), 1.0));
  k.push_back(Scaled("camera.k2", "radial distortion k2", M(camera.camera.k2), 1.0));
  k.push_back(Integer("camera.width", "image width, pixels", M(camera.camera.width)));
  k.push_back(Integer("camera.height", "image height, pixels", M(camera.camera.height)));
  k.push_back(Vector("camera.ptu_position_m", "pan-tilt unit base in the scanner frame, x,y,z m", M(camera.ptu_position_m)));
  k.push_back(Scaled("camera.scanner_tilt_deg", "the scanner's tilt while photographing, deg", M(camera.scanner_tilt_rad), kDeg));
  k.push_back(Scaled("camera.pan_start_deg", "first pan angle, deg (+: left)", M(camera.pan_start_rad), kDeg));
  k.push_back(Scaled("camera.pan_step_deg", "pan step between shots, deg", M(camera.pan_step_rad), kDeg));
  k.push_back(Integer("camera.pans", "pan positions per tilt", M(camera.pans)));
  k.push_back(Scaled("camera.tilt_start_deg", "first tilt angle, deg (+: up)", M(camera.tilt_start_rad), kDeg));
  k.push_back(Scaled("camera.tilt_step_deg", "tilt step between rows of shots, deg", M(camera.tilt_step_rad), kDeg));
  k.push_back(Integer("camera.tilts", "tilt positions", M(camera.tilts)));
  k.push_back(Scaled("camera.shot_interval_s", "time between shots, s", M(camera.shot_interval_s), 1.0));
  k.push_back(Scaled("camera.gain_mean", "mean exposure gain (pixel = gain x albedo)", M(camera.gain_mean), 1.0));
  k.push_back(Scaled("camera.gain_log_sigma", "shot-to-shot exposure change: sigma of ln(gain)", M(camera.gain_log_sigma), 1.0));
  k.push_back(Scaled("camera.pointing_error_deg", "each shot points off the unit's reported pan and tilt by N(0, this), deg (0: exact)", M(camera.pointing_error_rad), kDeg));
  k.push_back(Scaled("camera.noise_sigma", "sensor noise, 1 sigma, in [0, 1] units of the pixel range", M(camera.noise.sigma), 1.0));
  k.push_back(Integer("camera.calibration_views", "photographs of the chessboard target the rig's camera is calibrated from (0: the rig gets the true camera)", M(camera.calibration_views)));
  k.push_back(Integer("camera.supersample", "render this many times finer, then average (anti-aliasing)", M(camera.supersample)));
  k.push_back(Boolean("odometry.enabled", "give the dataset wheel odometry's station poses instead of the true ones: true or false", M(odometry.enabled)));
  k.push_back(Scaled("odometry.distance_error", "odometry's distance error, fraction of each leg (+: too long)", M(odometry.distance_error), 1.0));
  k.push_back(Scaled("odometry.heading_error_deg", "odometry's heading error over a leg of odometry.leg_reference_m, deg", M(odometry.heading_error_rad), kDeg));
  k.push_back(Scaled("odometry.leg_reference_m", "the leg length the heading error is given for, m", M(odometry.leg_reference_m), 1.0));
  k.push_back(Scaled("odometry.random_fraction", "random part of each leg's errors, 1 sigma, fraction of the errors above", M(odometry.random_fraction), 1.0));
  k.push_back(Boolean("robot.enabled", "simulate the robot in MuJoCo (tilt dynamics, driving between stations): true or false", M(robot.enabled)));
  k.push_back(Scaled("robot.timestep_ms", "MuJoCo's time step, ms", M(robot.timestep_s), 1e-3));
  k.push_back(Scaled("robot.wheel_radius_m", "wheel radius, m", M(robot.wheel_radius_m), 1.0));
  k.push_back(Scaled("robot.track_m", "distance between the wheels, m", M(robot.track_m), 1.0));
  k.push_back(Scaled("robot.drive_speed_m_s", "driving speed between stations, m/s", M(robot.drive_speed_m_s), 1.0));
  k.push_back(Scaled("robot.max_drive_s", "a leg not driven in this time fails (the robot is stuck), s", M(robot.max_drive_s), 1.0));
  k.push_back(Scaled("robot.tilt_natural_hz", "tilt platform: natural frequency of the scanner on its stepper, Hz", M(robot.tilt_natural_hz), 1.0));
  k.push_back(Scaled("robot.tilt_damping_ratio", "tilt platform: damping ratio", M(robot.tilt_damping_ratio), 1.0));
  k.push_back(Scaled("robot.tilt_accel_deg_s2", "tilt platform: the stepper's acceleration limit, deg/s^2", M(robot.tilt_accel_rad_s2), kDeg));
  k.push_back(Scaled("robot.scanner_com_offset_m", "tilt platform: the scanner's centre of mass above the axis, m", M(robot.scanner_com_offset_m), 1.0));
  k.push_back(Integer("threads", "simulation worker threads (0: all cores)", M(threads)));
  for (auto& key : k) key.scope = kSimulation;
#undef M
#define M(path) [](auto& o) -> auto& { return o.recon.path; }
  const size_t first_recon = k.size();
  k.push_back(Integer("normals.half_window", "normal box: (2k+1)^2 grid cells, equal steps in angle", M(normals.half_window)));
  k.push_back(Scaled("normals.min_half_extent_m", "smallest half-size of the normal box, m", M(normals.min_half_extent_m), 1.0));
  k.push_back(Scaled("normals.gate_factor", "neighbours beyond this many box half-widths are across a depth edge", M(normals.gate_factor), 1.0));
  k.push_back(Scaled("normals.min_gate_m", "smallest depth-edge gate, m", M(normals.min_gate_m), 1.0));
  k.push_back(Integer("normals.min_neighbours", "fewer neighbours: no normal", M(normals.min_neighbours)));
  k.push_back(Scaled("normals.min_spread_ratio", "lambda2/lambda1 below this is a line, not a plane: no normal", M(normals.min_spread_ratio), 1.0));
  k.push_back(Scaled("normals.refine_flatness", "refit without the far side of a crease above this lambda3/lambda2", M(normals.refine_flatness), 1.0));
  k.push_back(Scaled("normals.refine_min_gate_m", "crease refit: smallest distance gate, m", M(normals.refine_min_gate_m), 1.0));
  k.push_back(Scaled("normals.refine_sigmas", "crease refit: gate in sqrt(lambda3)", M(normals.refine_sigmas), 1.0));
  k.push_back(Integer("normals.refine_iterations", "crease refit: at most this many refits (0: off)", M(normals.refine_iterations)));
  k.push_back(Scaled("normals.shift_rms_m", "box fit worse than this rms (m): also try shifted and thin boxes, keep the flattest (0: off)", M(normals.shift_rms_m), 1.0));
  k.push_back(Boolean("normals.half_boxes", "where no box fits and the centred one was cut short, also try them at half the strides: true or false", M(normals.half_boxes)));
  k.push_back(Boolean("normals.inside_boxes", "move a box that would reach past the grid's border inside it: true or false", M(normals.inside_boxes)));
  k.push_back(Scaled("normals.range_noise_m", "range noise, 1 sigma along the rays (m): negative, estimated from the cloud; 0, not used", M(normals.range_noise_m), 1.0));
  k.push_back(Scaled("normals.noise_sigmas", "where this many noise sigmas exceed shift_rms_m, a box that flat is taken as a plane: no refit, no shifted boxes", M(normals.noise_sigmas), 1.0));
  k.push_back(Integer("normals.row_subsample", "evaluate every n-th row of grids twice as dense along rows (1: all)", M(normals.row_subsample)));
  k.push_back(Scaled("normals.copy_max_m", "rows between take an evaluated neighbour's normal within this distance, m", M(normals.copy_max_m), 1.0));
  k.push_back(Scaled("normals.column_copy_max_deg", "evaluated rows: fit every 4th column, the others take their neighbours' mean normal where their planes agree within this angle and hold them, deg (0, the default: all fitted; a speed setting)", M(normals.column_copy_max_rad), kDeg));
  k.push_back(Scaled("normals.max_incidence_deg", "surfaces seen at more than this incidence get no normal, deg (90: all)", M(normals.max_incidence_rad), kDeg));
  k.push_back(Integer("normals.knn", "unorganised clouds: neighbours from the k-d tree", M(normals.knn)));
  k.push_back(Scaled("normals.knn_max_radius_m", "unorganised clouds: neighbour radius, m", M(normals.knn_max_radius_m), 1.0));
  k.push_back(Scaled("segment.seed_max_flatness", "lambda3/lambda2 of a region seed", M(segment.seed_max_flatness), 1.0));
  k.push_back(Scaled("segment.grow_max_flatness", "lambda3/lambda2 of a point that joins a region", M(segment.grow_max_flatness), 1.0));
  k.push_back(Scaled("segment.grow_angle_deg", "normal agreement to join a region, deg", M(segment.grow_angle_rad), kDeg));
  k.push_back(Scaled("segment.grow_distance_m", "distance to the region's plane to join it, m", M(segment.grow_distance_m), 1.0));
  k.push_back(Integer("segment.min_region_points", "smallest initial plane", M(segment.min_region_points)));
  k.push_back(Boolean("segment.refit_within_grow_angle", "refit a growing region only where the fit stays within the growth angle of its plane: true or false", M(segment.refit_within_grow_angle)));
  k.push_back(Scaled("segment.max_region_curvature", "a region whose normals turn faster than this (1/m) is curved, not a plane", M(segment.max_region_curvature), 1.0));
  k.push_back(Scaled("segment.min_curved_turn_deg", "... along an axis across which the normals turn at least this much, deg (0: every axis; along the others the points' bow decides)", M(segment.min_curved_turn_rad), kDeg));
  k.push_back(Scaled("segment.max_plane_incidence_deg", "a plane whose points the rays met at a median incidence beyond this is dropped (a silhouette's returns spread along their rays), deg (90: off)", M(segment.max_plane_incidence_rad), kDeg));
  k.push_back(Scaled("segment.merge_angle_deg", "vicinity: planes within this angle merge, deg", M(segment.merge_angle_rad), kDeg));
  k.push_back(Scaled("segment.merge_offset_m", "vicinity: ... and this offset, m", M(segment.merge_offset_m), 1.0));
  k.push_back(Scaled("segment.merge_max_rms_m", "vicinity: a merged plane's rms must stay below, m", M(segment.merge_max_rms_m), 1.0));
  k.push_back(Integer("segment.min_plane_points", "occupation: fewest points of a plane", M(segment.min_plane_points)));
  k.push_back(Scaled("segment.occupation_cell_m", "occupation: cell of the covered-area grid, m", M(segment.occupation_cell_m), 1.0));
  k.push_back(Scaled("segment.min_area_m2", "occupation: least covered area of a plane, m^2", M(segment.min_area_m2), 1.0));
  k.push_back(Scaled("segment.min_width_m", "final: least width of a plane across its longest direction, m (0: any)", M(segment.min_width_m), 1.0));
  k.push_back(Scaled("segment.reassign_distance_m", "final: discarded points this close to a neighbouring plane join it, m", M(segment.reassign_distance_m), 1.0));
  k.push_back(Scaled("segment.spread_max_step", "final: ... reached through grid steps at most this many times the plane's sample spacing (a longer one jumps a depth edge; 0: any)", M(segment.spread_max_step), 1.0));
  k.push_back(Integer("segment.boundary_passes", "final: passes moving points beside another plane to the closer plane (0: off)", M(segment.boundary_passes)));
  k.push_back(Scaled("segment.boundary_refit_max_area_m2", "final: ... between the passes the planes covering at most this area are refitted to their points, m^2 (0: none)", M(segment.boundary_refit_max_area_m2), 1.0));
  k.push_back(Integer("segment.residual_iterations", "after occupation: at most this many RANSAC hypotheses per plane sought among the discarded points (0: no such search)", M(segment.residual_iterations)));
  k.push_back(Integer("segment.residual_failures", "... a piece of discarded points given up after this many failed planes in a row", M(segment.residual_failures)));
  k.push_back(Scaled("segment.residual_link_m", "... pieces: discarded points linked through the growth graph within this distance, m", M(segment.residual_link_m), 1.0));
  k.push_back(Integer("segment.residual_seed", "... seed of the hypotheses' random draws", M(segment.residual_seed)));
  k.push_back(Scaled("segment.voxel_m", "unorganised clouds: group voxel centroids of this size, m (0: the points)", M(segment.voxel_m), 1.0));
  k.push_back(Integer("segment.knn", "unorganised clouds: neighbours of the growth graph", M(segment.knn)));
  k.push_back(Scaled("regions.cell_m", "points thinned to one per cell of this size before triangulating, m", M(regions.cell_m), 1.0));
  k.push_back(Scaled("regions.edge_factor", "triangles longer than this x the median edge are removed...", M(regions.edge_factor), 1.0));
  k.push_back(Scaled("regions.spacing_factor", "... and longer than this x the sensor's sampling distance there", M(regions.spacing_factor), 1.0));
  k.push_back(Scaled("regions.max_grazing_stretch", "cap of 1/|cos incidence| in that sampling distance", M(regions.max_grazing_stretch), 1.0));
  k.push_back(Scaled("regions.min_edge_m", "the edge limit is never below this, m", M(regions.min_edge_m), 1.0));
  k.push_back(Scaled("regions.simplify_m", "Douglas-Peucker tolerance of the contours, m", M(regions.simplify_m), 1.0));
  k.push_back(Integer("regions.ray_fit_iterations", "planes refitted along the sensor rays (range residuals) before the outlines: iterations (0: off)", M(regions.ray_fit_iterations)));
  k.push_back(Scaled("regions.ray_fit_bearing_per_range", "... noise model: sigma_bearing / sigma_range, 1/m (0: range noise only)", M(regions.ray_fit_bearing_per_range), 1.0));
  k.push_back(Integer("objects.min_returns", "free-form objects: the fewest returns of one", M(objects.min_returns)));
  k.push_back(Scaled("objects.max_gap_m", "free-form objects: scan-grid neighbours join when nearer than this, m ...", M(objects.max_gap_m), 1.0));
  k.push_back(Scaled("objects.max_part_area_m2", "a plane of at most this area whose points cluster with an object's is the object's flat part, m2 (0: none)", M(objects.max_part_area_m2), 1.0));
  k.push_back(Scaled("objects.max_part_extent_m", "... and at most this long in its longest direction, m", M(objects.max_part_extent_m), 1.0));
  k.push_back(Scaled("objects.gap_per_range", "... or this fraction of their range", M(objects.gap_per_range), 1.0));
  k.push_back(Integer("objects.min_neighbours", "free-form objects: near free grid neighbours a return needs to join (fewer: noise, mixed pixels)", M(objects.min_neighbours)));
  k.push_back(Scaled("objects.voxel_m", "free-form objects of unorganised clouds: voxels of this size, m", M(objects.voxel_m), 1.0));
  k.push_back(Boolean("object_mesh.enabled", "free-form objects triangulated on their station's sphere: true or false", M(object_mesh.enabled)));
  k.push_back(Scaled("object_mesh.max_edge_m", "an object mesh's edge is a gap when longer than this, m ...", M(object_mesh.max_edge_m), 1.0));
  k.push_back(Scaled("object_mesh.max_edge_per_range", "... and than this fraction of its nearer end's range", M(object_mesh.max_edge_per_range), 1.0));
  k.push_back(Scaled("object_mesh.max_depth_step", "an edge spans a depth step when its ends' ranges differ by this fraction of the nearer", M(object_mesh.max_depth_step), 1.0));
  k.push_back(Scaled("object_mesh.max_incidence_deg", "object triangles seen more obliquely than this are left out, deg", M(object_mesh.max_incidence_rad), kDeg));
  k.push_back(Scaled("object_mesh.see_through_m", "an object triangle is left out where a return of its station's grid inside it lies beyond it by more than this, m (0: no test)", M(object_mesh.see_through_m), 1.0));
  k.push_back(Scaled("object_mesh.cover_depth_m", "a station's object triangle is covered where another station's mesh lies along that station's ray within this depth, m", M(object_mesh.cover_depth_m), 1.0));
  k.push_back(Scaled("object_mesh.finer_sampling", "where two stations cover a spot, the one sampling it finer (cosine over range) by this factor keeps it, else the one with more returns", M(object_mesh.finer_sampling), 1.0));
  k.push_back(Boolean("sphere.enabled", "each station's photographs stitched on a sphere (the objects' textures): true or false", M(sphere_mosaics)));
  k.push_back(Boolean("sphere.every_station", "... for every station with photographs, not only those that see an object: true or false", M(sphere_mosaics_everywhere)));
  k.push_back(Scaled("sphere.radius_px", "the sphere's radius R in photograph pixels (0: the focal length)", M(sphere.radius_px), 1.0));
  k.push_back(Scaled("sphere.theta_step", "the (theta, phi) grid's theta step on the sphere of radius R, in its units", M(sphere.theta_step), 1.0));
  k.push_back(Scaled("sphere.phi_step", "... and its phi step", M(sphere.phi_step), 1.0));
  k.push_back(Integer("sphere.max_side_px", "the spherical mosaic's longest side, pixels (the steps grow to fit)", M(sphere.max_side_px)));
  k.push_back(Scaled("texture.pixels_per_m", "texel density of the plane textures, texels/m", M(texture.pixels_per_m), 1.0));
  k.push_back(Integer("texture.max_side_px", "longest side of a texture, texels (the density drops to fit)", M(texture.max_side_px)));
  k.push_back(Scaled("texture.max_view_incidence_deg", "photographs that see a plane more obliquely than this are not used, deg",
                     M(texture.max_view_incidence_rad), kDeg));
  k.push_back(Scaled("texture.border_px", "pixels this close to a photograph's border are not used", M(texture.border_px), 1.0));
  k.push_back(Scaled("texture.depth_tolerance_m", "a texel is occluded where the model is this much nearer the camera, m", M(texture.depth_tolerance_m), 1.0));
  k.push_back(Integer("texture.depth_buffer_divisor", "the occlusion buffer is this many times coarser than the photograph", M(texture.depth_buffer_divisor)));
  k.push_back(Scaled("texture.occluder_radius_m", "points on no plane occlude as discs of this radius, m (0: points ignored)", M(texture.occluder_radius_m), 1.0));
  k.push_back(Scaled("texture.offset_search_m", "the texture plane is swept this far either side of the laser's for the photographs' best agreement, m (0: off)", M(texture.offset_search_m), 1.0));
  k.push_back(Scaled("texture.offset_step_m", "... in steps of, m", M(texture.offset_step_m), 1.0));
  k.push_back(Boolean("texture.refine_orientations", "refine the photographs' orientations by aligning neighbouring photographs first: true or false", M(view_refine.enabled)));
  k.push_back(Scaled("texture.orientation_prior_deg", "... how far the poses' orientations may be off, 1 sigma, deg", M(view_refine.prior_sigma_rad), kDeg));
  k.push_back(Boolean("texture.gain_compensation", "equalise the photographs' exposure gains: true or false", M(texture.gain_compensation)));
  k.push_back(Scaled("texture.gain_prior_sigma", "gain compensation: how far gains may stray from 1 (Brown and Lowe's sigma_g)", M(texture.gain_prior_sigma), 1.0));
  k.push_back(Scaled("texture.intensity_sigma", "gain compensation: intensity error expected in overlaps, of the pixel range (sigma_N)", M(texture.intensity_sigma), 1.0));
  k.push_back(Scaled("regions.min_region_area_m2", "smaller regions (and holes) are dropped, m^2", M(regions.min_region_area_m2), 1.0));
  k.push_back({"registration.mode", "auto (register stations whose poses are not ground truth), on or off", 0,
               [](Options& o, const std::string& v) {
                 if (v != "auto" && v != "on" && v != "off")
                   throw OptionError("registration.mode: expected auto, on or off, got '" + v + "'");
                 o.recon.registration.mode = v;
               },
               [](const Options& o) { return nlohmann::json(o.recon.registration.mode); }});
  k.push_back(Scaled("registration.voxel_m", "registration: source thinned to one point a voxel of this size (the target to half), m", M(registration.voxel_m), 1.0));
  k.push_back(Scaled("registration.max_distance_start_m", "registration: first correspondence gate (halved each stage), m", M(registration.max_distance_start_m), 1.0));
  k.push_back(Scaled("registration.max_distance_end_m", "registration: last correspondence gate, m", M(registration.max_distance_end_m), 1.0));
  k.push_back(Scaled("registration.max_normal_angle_deg", "registration: matched normals within, deg", M(registration.max_normal_angle_rad), kDeg));
  k.push_back(Scaled("registration.robust_scale_m", "registration: Cauchy kernel width, m", M(registration.robust_scale_m), 1.0));
  k.push_back(Integer("registration.max_iterations", "registration: iterations per stage", M(registration.max_iterations)));
  k.push_back(Scaled("registration.max_correction_m", "registration: a station moved farther than this from its start pose is refused (a wrong match), m", M(registration.max_correction_m), 1.0));
  k.push_back(Scaled("registration.max_correction_deg", "registration: ... or turned more than this, deg", M(registration.max_correction_rad), kDeg));
  k.push_back(Scaled("registration.min_overlap", "registration fails below this matched fraction of a station's voxels", M(registration.min_overlap), 1.0));
  k.push_back(Integer("recon.threads", "reconstruction worker threads (0: all cores)", M(threads)));
  for (size_t i = first_recon; i < k.size(); ++i) k[i].scope = kReconstruction;
#undef M
  return k;
}

const ConfigKey* FindKey(const std::string& key) {
  for (const ConfigKey& k : ConfigKeys())
    if (k.key == key) return &k;
  return nullptr;
}

std::string ScopeNames(unsigned scope) {
  std::string s;
  if (scope & kSimulation) s += "simulation";
  if (scope & kReconstruction) s += std::string(s.empty() ? "" : " or ") + "reconstruction";
  return s;
}

void ApplyYaml(Options& o, const YAML::Node& node, const std::string& prefix, const std::string& file, unsigned scope) {
  for (auto it = node.begin(); it != node.end(); ++it) {
    const std::string name = prefix.empty() ? it->first.as<std::string>() : prefix + "." + it->first.as<std::string>();
    const long line = it->first.Mark().line + 1;
    if (it->second.IsMap()) {
      ApplyYaml(o, it->second, name, file, scope);
      continue;
    }
    const ConfigKey* key = FindKey(name);
    if (!key) throw InputError::AtLine(file, line, "unknown setting '" + name + "' (see the command's --help)");
    if (!(key->scope & scope))
      throw InputError::AtLine(file, line, "'" + name + "' is a " + ScopeNames(key->scope) + " setting, not one of this command");
    std::string value;
    if (it->second.IsSequence()) {
      for (size_t i = 0; i < it->second.size(); ++i) value += (i ? "," : "") + it->second[i].as<std::string>();
    } else if (it->second.IsScalar()) {
      value = it->second.Scalar();
    } else {
      throw InputError::AtLine(file, line, name + ": expected a value");
    }
    try {
      key->set(o, value);
    } catch (const OptionError& e) {
      throw InputError::AtLine(file, line, e.what());
    }
  }
}

}  // namespace

const std::vector<ConfigKey>& ConfigKeys() {
  static const std::vector<ConfigKey> keys = BuildKeys();
  return keys;
}

void ApplySetting(Options& o, const std::string& kv, unsigned scope) {
  const size_t eq = kv.find('=');
  if (eq == std::string::npos || eq == 0) throw OptionError("--set expects key=value, got '" + kv + "'");
  const std::string key = kv.substr(0, eq), value = kv.substr(eq + 1);
  const ConfigKey* k = FindKey(key);
  if (!k) throw OptionError("--set: unknown key '" + key + "' (the command's --help lists them)");
  if (!(k->scope & scope))
    throw OptionError("--set: '" + key + "' is a " + ScopeNames(k->scope) + " setting, not one of this command");
  k->set(o, value);
}

namespace {

// The option structs' own name of a key's member, where it stores another
// unit than the user gives ("laser.noise_sigma_mm" is laser.noise_sigma_m).
std::string MemberName(const std::string& key) {
  static const std::pair<const char*, const char*> kUnits[] = {
      {"_deg_s2", "_rad_s2"}, {"_deg_s", "_rad_s"}, {"_deg", "_rad"}, {"_mm", "_m"}, {"_cm", "_m"}, {"_ms", "_s"}};
  for (const auto& [user, member] : kUnits) {
    const std::string u(user);
    if (key.size() > u.size() && key.compare(key.size() - u.size(), u.size(), u) == 0)
      return key.substr(0, key.size() - u.size()) + member;
  }
  return key;
}

// A message of the option structs' Check() in the keys the user types.
std::string InUserKeys(std::string message) {
  for (const ConfigKey& k : ConfigKeys()) {
    const std::string member = MemberName(k.key);
    if (member == k.key) continue;
    for (size_t at = message.find(member); at != std::string::npos; at = message.find(member, at + k.key.size())) {
      const size_t end = at + member.size();
      const bool word_end = end == message.size() || !(std::isalnum(static_cast<unsigned char>(message[end])) || message[end] == '_');
      const bool word_start = at == 0 || !(std::isalnum(static_cast<unsigned char>(message[at - 1])) || message[at - 1] == '_' || message[at - 1] == '.');
      if (word_start && word_end) message.replace(at, member.size(), k.key);
      else at += 1;
    }
  }
  return message;
}

}  // namespace

void CheckOptions(const Options& o, unsigned scope) {
  try {
    if (scope & kSimulation) o.sim.Check();
    if (scope & kReconstruction) o.recon.Check();
  } catch (const OptionError& e) {
    throw OptionError(InUserKeys(e.what()));
  }
}

void ApplyConfigText(Options& o, const std::string& text, const std::string& file, unsigned scope) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError::AtLine(file, e.mark.line + 1, "invalid YAML: " + e.msg);
  }
  if (root.IsNull()) return;
  if (!root.IsMap()) throw InputError::AtLine(file, 1, "a config file is a mapping of settings");
  try {
    ApplyYaml(o, root, "", file, scope);
  } catch (const YAML::Exception& e) {
    // A key or a list item that is not a plain value ("? [a, b]: 1", "k: [[1, 2]]").
    throw InputError::AtLine(file, e.mark.line + 1, "expected names and values: " + e.msg);
  }
}

void ApplyConfigFile(Options& o, const std::filesystem::path& path, unsigned scope) {
  ApplyConfigText(o, ReadWholeFile(path), path.string(), scope);
}

nlohmann::json EffectiveConfig(const Options& o, unsigned scope) {
  nlohmann::json j = nlohmann::json::object();
  for (const ConfigKey& k : ConfigKeys())
    if (k.scope & scope) j[k.key] = k.get(o);
  return j;
}

std::string ConfigKeysHelp(unsigned scope) {
  const Options defaults;
  std::string out = "Settings (--set KEY=VALUE, or nested in a --config YAML file):\n";
  for (const ConfigKey& k : ConfigKeys()) {
    if (!(k.scope & scope)) continue;
    std::string def = k.get(defaults).dump();
    out += "  " + k.key + std::string(k.key.size() < 28 ? 28 - k.key.size() : 1, ' ') + k.help + " [" + def + "]\n";
  }
  return out;
}

}  // namespace envrecon::eval
