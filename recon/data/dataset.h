// The dataset: the one contract between sim, hw and recon (docs/dataset.md).
//
// A directory holding manifest.json (format version, rig, stations, file
// names), one scan file per station (scans/NAME.scan: per scan line the
// timestamp, the tilt angle commanded and measured, and the raw LMS2xx
// range words with their flag bits) and, for simulated data, ground truth
// (ground_truth/: the scene, planes.json and per-return truth files).
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "recon/data/rig.h"

namespace envrecon {

class JsonIn;  // recon/base/json_io.h

// Version 2 adds the webcam (rig.camera, images); version 1 datasets are
// still read (they have no images).
inline constexpr int kDatasetFormatVersion = 2;

struct ScanLine {
  uint32_t index = 0;                  // 0, 1, 2, ... within its station
  double t_s = 0.0;                    // time of beam 0 of the line's first revolution
  double tilt_commanded_rad = 0.0;     // what the host asked the stepper for
  double tilt_measured_start_rad = 0.0;  // encoder reading at t_s
  double tilt_measured_end_rad = 0.0;    // encoder reading at t_s + LineDuration()
  std::vector<uint16_t> raw;           // one LMS2xx word per beam (recon/data/range_word.h)
};

enum class PoseSource { kGroundTruth, kOdometry, kManual };
std::string ToString(PoseSource source);
std::optional<PoseSource> ParsePoseSource(const std::string& name);  // ToString's names; nullopt for others

// One photograph of the webcam: taken with the scanner's tilt at rest at
// scanner_tilt_rad (its encoder reading) and the pan-tilt unit at pan, tilt.
struct CameraShot {
  std::string file;                    // images/NAME.png, relative to the dataset
  double t_s = 0.0;
  double pan_rad = 0.0, tilt_rad = 0.0;
  double scanner_tilt_rad = 0.0;
};

struct Station {
  std::string name;                    // [A-Za-z0-9_-]+, names the scan file
  Eigen::Isometry3d world_from_robot = Eigen::Isometry3d::Identity();  // pose the pipeline starts from
  PoseSource pose_source = PoseSource::kManual;
  std::vector<ScanLine> lines;
  std::vector<CameraShot> shots;       // needs rig.camera
  // Being acquired (envrecon acquire): the manifest's line count is the
  // commit point, and lines after it in the scan file (one appended when the
  // acquisition was killed before its manifest update, complete or not) are
  // not read.
  bool acquiring = false;
};

// world_from_camera of a shot from the station's pose and the rig.
Eigen::Isometry3d WorldFromCamera(const Rig& rig, const Station& station, const CameraShot& shot);

// Ground truth of one scan line: the true tilt and, per beam, what was hit.
struct TruthLine {
  double tilt_true_start_rad = 0.0;
  double tilt_true_end_rad = 0.0;
  std::vector<int32_t> surface;   // dominant surface id per beam, -1 where nothing was hit
  std::vector<float> range_m;     // noise-free range of the return (0 where none)
  std::vector<uint8_t> mixed;     // 1 where the beam's sub-rays met more than one surface
};

// Ground truth of one photograph: the true camera pose and the exposure
// gain the frame was taken with (pixel = gain x albedo before noise).
struct ShotTruth {
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
  double gain = 1.0;
};

struct StationTruth {
  Eigen::Isometry3d world_from_robot = Eigen::Isometry3d::Identity();
  std::vector<TruthLine> lines;
  std::vector<ShotTruth> shots;   // parallel to Station::shots
};

struct SurfaceTruth {
  int id = 0;
  std::string name;          // object name, with ".face" for box faces
  bool planar = false;
  int plane_id = -1;         // -1 for free-form surfaces
  std::string material;
};

struct PlaneTruth {
  int id = 0;
  std::string name;                      // name of its first surface
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit; n . x = d
  double d = 0.0;
  std::vector<int> surfaces;
  std::vector<std::vector<Eigen::Vector3d>> polygons;  // world-frame pieces
};

struct GroundTruth {
  std::string scene_file;                // relative to the dataset directory
  std::optional<PanTiltInfo> camera;     // the true webcam (the rig's is the calibrated one)
  std::vector<SurfaceTruth> surfaces;    // index == id
  std::vector<PlaneTruth> planes;        // index == id
  std::vector<StationTruth> stations;    // parallel to Dataset::stations
};

struct Dataset {
  int format_version = kDatasetFormatVersion;
  std::string created_by;                // program and version that wrote it
  Rig rig;
  std::vector<Station> stations;
  std::optional<GroundTruth> truth;
};

// Writes `dataset` into `dir` (created if needed). The manifest is written
// last and atomically, so a reader never sees a manifest without its files.
// A range correction's JSON ({"range_m": [...], "bias_m": [...]}, as the
// manifest's rig.scanner and a rig file hold it); InputError naming the
// member for a bad one.
RangeCorrection RangeCorrectionFromJson(const JsonIn& json);

void WriteDataset(const Dataset& dataset, const std::filesystem::path& dir);

// The manifest's rig section (rig.scanner, rig.tilt, optional rig.camera),
// checked; InputError naming the member.
Rig RigFromJson(const JsonIn& rig);
// A rig from a JSON file: a dataset's manifest.json (its "rig") or a file
// holding just the rig section, so a scan grid can be given to data that
// came without one (import 3dtk).
Rig ReadRigJson(const std::filesystem::path& path);

struct DatasetReadOptions {
  // Read the ground truth (ground_truth/: per beam the surface hit, its
  // noise-free range and the mixed flag: 9 bytes a beam, over four times
  // the scans' own). Off, the dataset comes without it (Dataset::truth
  // empty) and its files are neither read nor checked: what reconstruction
  // does, which never looks at the truth.
  bool ground_truth = true;
};

// Reads and checks a dataset: a missing, truncated or inconsistent part
// raises InputError naming the file and the line or field.
Dataset ReadDataset(const std::filesystem::path& dir, const DatasetReadOptions& options = {});

// The same, reading each part by its path relative to the dataset through
// `read` (which throws InputError when a part is missing); `where` prefixes
// the file names in messages. ReadDataset is this over a directory.
using DatasetFileSource = std::function<std::string(const std::string& relative_path)>;
Dataset ReadDatasetFrom(const DatasetFileSource& read, const std::string& where, const DatasetReadOptions& options = {});

// Throws InputError (naming `where`) if the dataset's parts disagree:
// beam counts, line indices, truth sizes, surface and plane ids.
void CheckDataset(const Dataset& dataset, const std::string& where);

// Scan-file text (exposed for tests and fuzzing).
std::string FormatScanFile(const Station& station);
std::string ScanFileHeader();                        // the scan file's first lines
std::string FormatScanLine(const ScanLine& line);    // one line of it, with its newline
// The manifest alone (stations, images, rig, truth references), replaced
// atomically; the scan, truth and image files are the caller's. For writers
// that add to a dataset line by line (the acquisition).
void WriteManifest(const Dataset& dataset, const std::filesystem::path& dir);
std::vector<ScanLine> ParseScanFile(std::string_view text, const std::string& file, int beams);
std::string FormatTruthFile(const StationTruth& truth);
std::vector<TruthLine> ParseTruthFile(std::string_view text, const std::string& file, int beams);

}  // namespace envrecon
