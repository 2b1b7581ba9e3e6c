// 3DTK scan directories (The 3D Toolkit, slam6d/show; its "uos" format):
// scanNNN.3d holds one point a line, "x y z" and optionally more columns
// (reflectance: "uosr"), after an optional "W x H" first line; scanNNN.pose
// holds the scan's pose, "tx ty tz" then "rx ry rz"; scanNNN.frames, written
// by slam6d, one 4x4 matrix a line (16 numbers, column-major, then a type
// number), the registered pose being the last. 3DTK's frames are left-handed,
// in centimetres: x right, y up, z forward (its xyz importer maps ours as
// x3dtk = -100 y, y3dtk = 100 z, z3dtk = 100 x), angles in degrees, and a pose
// is the matrix Rx(rx) Ry(ry) Rz(rz) with the translation (3DTK's
// EulerToMatrix4). Here everything is converted to REP-103 metres.
//
// Three ways through envrecon (docs/dataset.md, "3DTK scans"):
//   Read3dtkDirectory + CloudFrom3dtk   a 3DTK directory as a cloud (reconstruct)
//   ScansFromDataset + Write3dtkDirectory   a dataset written for 3DTK (export 3dtk)
//   DatasetFrom3dtk   3DTK scans back onto a rig's scan grid: a dataset (import 3dtk)
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "recon/data/cloud.h"
#include "recon/data/dataset.h"

namespace envrecon {

// One scan of a 3DTK directory, in REP-103 metres.
struct Scan3dtk {
  int number = 0;                                                     // NNN of scanNNN
  Eigen::Isometry3d world_from_scan = Eigen::Isometry3d::Identity();  // the pose (or the last frame)
  std::vector<Eigen::Vector3d> points;                                // scan frame, file order
  size_t non_finite_skipped = 0;                                      // NaN / inf points left out
};

// The file name of scan `number` with `suffix` (".3d", ".pose", ".frames"): scan007.3d.
std::string Scan3dtkFileName(int number, const std::string& suffix);

// One scanNNN.3d file's points (REP-103 metres, file order). Columns after
// the third are ignored; points that are not finite are left out and
// counted in `non_finite`. InputError naming the file and the line.
std::vector<Eigen::Vector3d> Parse3dtkPoints(std::string_view text, const std::string& file, size_t* non_finite = nullptr);
// A scanNNN.pose file (six numbers); InputError naming the file and line.
Eigen::Isometry3d Parse3dtkPose(std::string_view text, const std::string& file);
// A scanNNN.frames file: its last matrix (the registered pose); InputError
// for a line that is not 16 numbers and a type, or a matrix that is not a
// rigid motion.
Eigen::Isometry3d Parse3dtkFrames(std::string_view text, const std::string& file);

// Pose conversions between REP-103 metres and 3DTK's six pose numbers
// (cm and degrees), exact to rounding.
Eigen::Isometry3d PoseFrom3dtk(const double pose[6]);
void PoseTo3dtk(const Eigen::Isometry3d& world_from_scan, double pose[6]);

// File texts as Write3dtkDirectory writes them: numbers with the shortest
// text that reads back to the same double.
std::string Format3dtkPoints(const std::vector<Eigen::Vector3d>& points);
std::string Format3dtkPose(const Eigen::Isometry3d& world_from_scan);

struct Read3dtkOptions {
  // Take each scan's pose from scanNNN.frames (its last matrix: slam6d's
  // registration) instead of scanNNN.pose.
  bool frames = false;
};

// Whether `dir` is a 3DTK scan directory: it has scanNNN.3d files and no
// envrecon manifest.json.
bool Is3dtkDirectory(const std::filesystem::path& dir);

// Every scanNNN.3d of `dir` (NNN: three or more digits), in number order,
// each with its pose. InputError naming the file for a scan without its pose
// (or frames), a malformed file, and a directory with no scan or no point.
std::vector<Scan3dtk> Read3dtkDirectory(const std::filesystem::path& dir, const Read3dtkOptions& options = {});

// Writes scanNNN.3d and scanNNN.pose for each scan (the directory created
// if needed); InputError if a scan file is already there.
void Write3dtkDirectory(const std::filesystem::path& dir, const std::vector<Scan3dtk>& scans);

// The scans as one cloud in the world frame, unorganised (3DTK keeps no scan
// grid), each point's viewpoint its scan's origin.
Cloud CloudFrom3dtk(const std::vector<Scan3dtk>& scans);

// A dataset's stations as 3DTK scans, numbered from 0: each station's valid
// returns (AssembleCloud's points, in its order: line by line, beams
// increasing) in the robot frame, and world_from_robot as the pose.
std::vector<Scan3dtk> ScansFromDataset(const Dataset& dataset);

struct Import3dtkReport {
  size_t points = 0;             // put on the grid
  size_t no_range = 0;           // points at the scanner's origin (range 0: 3DTK's stand-in for no return), left out
  double max_beam_offset_rad = 0;  // largest angle between a point and the beam it was put on
};

// 3DTK scans put back on `rig`'s scan grid (the way a tilting scanner took
// them): each point's tilt (the one that puts it in the scan plane),
// beam and range, solved from the rig's geometry; a new scan line starts
// where the beam index stops increasing or the tilt jumps by more than half
// a tilt step. The scans must be in the order the scanner took them
// (ScansFromDataset's order; a tilting robot's own). Each line's tilt at
// its start and end is fitted to its beams' tilts and times (a moving tilt);
// its timestamp is made up (line index x line duration). Beams without a
// point are no-return words (8191). Stations are named scanNNN, posed by the
// scans, with pose source `manual`. The points are taken as measured through
// the rig's range correction where it has one (as envrecon's own points
// are), so the correction is inverted for the range words. InputError naming
// the scan file and point for a point the rig cannot have measured (off
// every beam by more than a quarter of the resolution, beyond the range
// units' reach, or in no scan plane of the tilt).
Dataset DatasetFrom3dtk(const std::vector<Scan3dtk>& scans, const Rig& rig, Import3dtkReport* report = nullptr);

}  // namespace envrecon
