// The envrecon subcommands: each parses nothing (main.cpp does), calls the
// library, prints, and writes the run's provenance (run.json).
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "eval/settings.h"
#include "recon/io/bag.h"
#include "sim/scene_generate.h"

namespace envrecon::app {

// The settings are the library's (eval/settings.h); the commands name them unqualified.
using eval::ApplyConfigFile;
using eval::ApplyConfigText;
using eval::ApplySetting;
using eval::CheckOptions;
using eval::ConfigKey;
using eval::ConfigKeys;
using eval::ConfigKeysHelp;
using eval::EffectiveConfig;
using eval::kReconstruction;
using eval::kSimulation;
using eval::Options;
using eval::Scope;

struct CommonArgs {
  std::string input;                 // scene file (empty: the embedded corridor) or dataset directory
  std::filesystem::path out;
  uint64_t seed = 1;
  std::vector<std::string> settings; // --set key=value, in order
  std::string config_file;           // --config
  bool quiet = false;
  bool allow_partial = false;        // reconstruct: take a station still being acquired
  bool frames_3dtk = false;          // reconstruct: a 3DTK directory's poses from scanNNN.frames
};

// Options from defaults, then the config file, then --set (later wins);
// only settings of `scope` (eval/settings.h) are accepted.
Options BuildOptions(const CommonArgs& args, unsigned scope);

// run.json's text: its arguments as given, bytes that are not UTF-8 (a
// path on a disk of another locale) replaced rather than refused.
std::string RunJsonText(const nlohmann::json& run);

// The progress line on stderr (none when quiet).
ProgressFn MakeProgress(bool quiet);

int RunSimulate(const CommonArgs& args);
int RunReconstruct(const CommonArgs& args);
int RunReport(const std::string& recon_dir, const std::string& dataset, const std::filesystem::path& out, bool quiet);     // input: a dataset directory or a point-cloud file
int RunEvaluate(const std::string& dataset, const std::string& recon_dir, const std::filesystem::path& out, bool quiet,
                bool allow_partial);
int RunExperiment(const CommonArgs& args);      // `envrecon run`: simulate, reconstruct, evaluate, report
// `envrecon export 3dtk DATASET -o DIR` and `envrecon import 3dtk DIR --rig FILE -o DATASET`.
int RunExport3dtk(const std::string& dataset_dir, const std::filesystem::path& out, bool quiet);
int RunImport3dtk(const std::string& scan_dir, const std::string& rig_file, const std::filesystem::path& out, bool frames,
                  bool quiet);
// `envrecon export bag DATASET -o BAG` and `envrecon import bag BAG -o DATASET ...`.
int RunExportBag(const std::string& dataset_dir, const std::filesystem::path& out, const BagExportOptions& options, bool quiet);
struct ImportBagArgs {
  std::string bag, rig_file;
  std::filesystem::path out;
  BagImportOptions options;
  bool quiet = false;
};
int RunImportBag(const ImportBagArgs& args);
int RunSceneGenerate(const sim::CorridorSpec& spec, uint64_t seed, const std::filesystem::path& out, bool quiet);
int RunSceneCheck(const std::string& path, bool quiet);

struct CalibrateArgs {
  std::vector<std::string> points;   // control-point files (xw yw zw Xf Yf), one per view
  std::filesystem::path out;         // CAMERA.yaml
  std::string method = "tsai";       // tsai (one view), planar (several views of a flat target), willson
  int width = 576, height = 384;     // image size (the defaults: Willson's Photometrics Star I)
  double sensor[4] = {576, 576, 0.023, 0.023};  // Ncx, Nfx, dx, dy (mm)
  double center[2] = {0, 0};         // starting principal point, pixels
  bool center_set = false;           // else the image centre
  std::filesystem::path images;      // or: a folder of chessboard photographs
  int board_cols = 9, board_rows = 6;  // the chessboard's inner corners
  double square_mm = 40.0;
  std::vector<std::string> range_target;  // or: DISTANCE_M=CSV views of a flat wall (the scanner's range calibration)
  bool range_units_cm = false;            // the scanner reported cm (largest valid range 81.82 m, not 8.182)
  bool quiet = false;
};
int RunCalibrate(const CalibrateArgs& args);

// `envrecon target`: photographs of a chessboard target by the simulated
// webcam (camera.* settings), with the true camera and poses beside them.
struct TargetArgs {
  CommonArgs common;
  int views = 20;
  int cols = 9, rows = 6;  // inner corners
  double square_mm = 40.0;
};
int RunTarget(const TargetArgs& args);

// envrecon decode: the scan lines in a raw device capture as CSV.
struct DecodeArgs {
  std::filesystem::path capture;  // bytes read from a port or socket, or a pcapng capture
  std::string protocol;           // lms2xx, cola-a, cola-b; empty: guessed from the bytes
  int measuring_mode = 0;         // LMS2xx measuring mode (configuration byte), 0: 8 m, fields A, B, dazzle
  int fov_deg = 0;                // LMS2xx angular range; 0: from the number of values
  std::filesystem::path out;      // CSV file; empty: standard output
  bool quiet = false;
};
int RunDecode(const DecodeArgs& args);

// envrecon acquire: one station's stop-and-go sweep and photographs through
// the device drivers, into a dataset (new, added to, or --resume'd).
struct AcquireArgs {
  std::filesystem::path rig;   // RIG.yaml: the devices, the stations
  std::string station;         // empty: the rig's first
  bool resume = false;
  CommonArgs common;           // out, --set, --config, quiet
};
int RunAcquire(const AcquireArgs& args);

// envrecon emulate: the devices' wire protocols on ptys (TCP for CoLa),
// answering from the simulator, until Ctrl-C or the duration.
struct EmulateArgs {
  std::vector<std::string> devices;  // sick-lms2xx, sick-cola, tmcl, ptu
  CommonArgs common;                 // input: the scene; seed; --set
  std::string station;               // the scene's station the robot stands at (empty: the first)
  int microsteps_per_step = 16;
  double pace = 1.0;                 // 1: the real baud rates; 0: as fast as possible
  int port = 0;                      // CoLa's TCP port (0: any free one)
  double corrupt = 0, drop = 0, stall = 0;  // per reply, per reply, per request
  double stall_s = 0;                // a stall's length before the late answer (0: never answered)
  double burst_ms = 1;               // a burst of line noise or loss
  long reset_after = -1;             // the scanner resets (CoLa: disconnects) once after this many scans
  long replug_after = -1;            // the serial lines are unplugged once after this many scans
  double replug_s = 2;               // for this long
  double duration_s = 0;             // 0: until Ctrl-C
  double timeout_scale = 1.0;        // written into the rig file for acquire
  std::filesystem::path write_rig;   // a rig file naming the emulated devices, for acquire
};
int RunEmulate(const EmulateArgs& args);

// Ctrl-C and SIGTERM set g_stop instead of killing the process: the command
// ends its current step cleanly (acquire: the line; sweep: the running cells).
extern std::atomic<bool> g_stop;
void CatchStopSignals();

struct SweepArgs {
  std::filesystem::path spec;       // SPEC.yaml
  std::filesystem::path out;        // the sweep folder
  std::filesystem::path aggregate;  // --aggregate DIR: only the summary and report, from the cells there
  int jobs = 0;                     // 0: the core count
  bool resume = false, quiet = false;
  std::string backend = "local";    // local | slurm
  int max_tasks = 0, cpus_per_task = 1;
  std::string partition;
  std::vector<std::string> sbatch_args;
  bool dry_run = false, wait = false;
  std::string task;  // a SLURM task: "sim" or "cell", with index and threads
  long index = -1;
  int threads = 0;
};
int RunSweep(const SweepArgs& args);

std::string VersionString();

}  // namespace envrecon::app
