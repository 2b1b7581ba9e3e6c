// ROS 1 bags in and out (docs/dataset.md, "ROS bags"): a tilting-laser
// robot's recording (sensor_msgs/LaserScan on a scan topic, the tilt in
// sensor_msgs/JointState or in /tf) made into an envrecon dataset, and a
// dataset written back as such a bag, so the simulator's sweeps feed ROS
// tools. The bags are read and written by Debian's rosbag storage library and
// tf is looked up by tf2's BufferCore, in a module loaded on first use
// (recon/io/bag_module.h).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "recon/data/dataset.h"
#include "recon/io/bag_module.h"

namespace envrecon {

struct BagImportOptions {
  std::string scan_topic = "/scan";
  // The tilt: a joint's positions (any sensor_msgs/JointState topic), or the
  // rotation of a tf frame in base_frame about the tilt axis. With both, the
  // joint gives the angle and the frame (without a rig) the geometry.
  std::string tilt_joint;
  std::string tilt_frame;
  std::string base_frame = "base_link";
  // Stations posed by tf fixed_frame <- base_frame at their first scan, and
  // split where the base moves; empty: stations split by time gaps only, at
  // the identity pose (`reconstruct` registers them).
  std::string fixed_frame;
  double station_gap_s = 2.0;          // a new station after a pause in the scans this long
  double max_tilt_gap_s = 0.5;         // a scan whose tilt samples are further apart is skipped
  double move_tolerance_m = 0.01;      // ... and where the base moved more than this since the station's first scan
  double move_tolerance_deg = 0.2;     // ... or turned more than this
  int min_station_lines = 10;          // groups of fewer lines (the robot driving) are left out
  // The scanner and tilt geometry; without it the scanner comes from the
  // scans (an LMS2xx's field of view and resolution) and the tilt from tf
  // (tilt_frame's axis and offsets in base_frame, the scanner's in tilt_frame).
  std::optional<Rig> rig;
};

struct BagImportReport {
  size_t scans = 0;                    // LaserScans on the topic
  size_t lines = 0;                    // made into scan lines
  size_t skipped_no_tilt = 0;          // no tilt sample on both sides within max_tilt_gap_s
  size_t skipped_no_pose = 0;          // tf could not pose the base (fixed_frame set)
  size_t skipped_moving = 0;           // in groups of fewer than min_station_lines
  bool reordered = false;              // scans were not in stamp order in the bag (sorted)
  std::string first_skip_reason;       // why the first skipped scan was skipped
};

// InputError naming the bag and the message for a bag that cannot be read
// (truncated, not a bag), no scans on the topic, no tilt samples, scans
// whose beam count or angles change, a scanner that is not an LMS2xx's
// field and resolution, and tf that cannot give the geometry.
Dataset ImportBag(const std::filesystem::path& bag, const BagImportOptions& options, BagImportReport* report = nullptr);

struct BagExportOptions {
  std::string scan_topic = "/scan";
  std::string joint_topic = "/joint_states";
  std::string tilt_joint = "tilt_joint";
  std::string fixed_frame = "world", base_frame = "base_link", tilt_frame = "tilt_link", laser_frame = "laser";
  double start_s = 1000.0;             // ROS time of the first station's t = 0 (ROS has no time <= 0)
  double station_gap_s = 10.0;         // pause between one station's last line and the next's first
  std::string compression = "lz4";     // the bag's chunks: none, lz4 or bz2
};

// What ExportBag writes, as the bag module's plain data (recon/io/bag_module.h).
bag::Contents BagContentsOf(const Dataset& dataset, const BagExportOptions& options = {});
// A bag's raw contents: the scan topic's LaserScans, the joint's positions,
// /tf and /tf_static (InputError naming the file for a bag that cannot be read).
bag::Contents ReadBagContents(const std::filesystem::path& bag, const bag::Query& query);
// Writes `contents` as a new bag at `bag` (written beside and renamed, so
// never a partial bag there); InputError if it exists or cannot be written.
void WriteBagContents(const std::filesystem::path& bag, const bag::Query& query, const bag::Contents& contents);

// The dataset as a bag: per scan line a LaserScan (the measured ranges, as
// the scanner reported them; +inf for "no echo" and "beyond range", NaN for
// the other codes), the tilt at the line's start and end as JointState and as
// tf (base_frame <- tilt_frame), the scanner's mounting (tilt_frame <-
// laser_frame) on /tf_static, and the station's pose (fixed_frame <-
// base_frame) at each line. InputError if `bag` exists.
void ExportBag(const Dataset& dataset, const std::filesystem::path& bag, const BagExportOptions& options = {});

}  // namespace envrecon
