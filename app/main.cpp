// envrecon: the command line. The only place that parses flags.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "app/commands.h"
#include "eval/settings.h"
#include "hw/drivers.h"
#include "hw/transport.h"
#include "sim/scene_io.h"
#include "recon/base/error.h"
#include "recon/base/log.h"
#include "recon/base/memory.h"

namespace {

using envrecon::app::CommonArgs;

// The options every pipeline command shares; `scope` picks the settings it takes.
void AddCommonArgs(CLI::App* cmd, CommonArgs& a, unsigned scope) {
  if (scope & envrecon::app::kSimulation)
    cmd->add_option("--seed", a.seed, "seed of every random draw (noise, dropouts, encoder)")
        ->check(CLI::NonNegativeNumber)
        ->capture_default_str();
  cmd->add_option("--set", a.settings, "KEY=VALUE setting, repeatable (keys listed below)")->take_all();
  cmd->add_option("--config", a.config_file, "YAML file of settings (nested keys); --set overrides it")->check(CLI::ExistingFile);
  cmd->add_flag("-q,--quiet", a.quiet, "no progress display");
  cmd->footer(envrecon::app::ConfigKeysHelp(scope));
}

// The exit codes of every command (README, `envrecon --help`).
constexpr int kExitOk = 0, kExitInput = 1, kExitUsage = 2, kExitDevice = 3;  // 130: interrupted (acquire)
constexpr const char* kExitCodes =
    "Exit codes: 0 done; 1 bad input or data (a file, a dataset, a scene: the message names it and where); "
    "2 bad usage or settings (an option, a --set key or value, a config file's setting); "
    "3 a device failed (acquire, emulate: the message names the device and the command); "
    "130 interrupted (Ctrl-C or SIGTERM during acquire or sweep: what was done stays valid, --resume continues).";

// A subcommand and what runs it once it is parsed.
struct Command {
  CLI::App* cmd;
  std::function<int()> run;
};

using envrecon::app::kReconstruction;
using envrecon::app::kSimulation;

// envrecon simulate SCENE -o DATASET
Command Simulate(CLI::App& app) {
  auto a = std::make_shared<CommonArgs>();
  auto* cmd = app.add_subcommand("simulate", "scan a scene with the virtual tilting SICK and write a dataset");
  cmd->add_option("scene", a->input, "scene file (scenes/*.yaml)")->required();
  AddCommonArgs(cmd, *a, kSimulation);
  cmd->add_option("-o,--output", a->out, "dataset directory to write")->required();
  return {cmd, [a] { return envrecon::app::RunSimulate(*a); }};
}

// envrecon reconstruct INPUT -o OUT
Command Reconstruct(CLI::App& app) {
  auto a = std::make_shared<CommonArgs>();
  auto* cmd = app.add_subcommand("reconstruct", "find the planes of a dataset: labels.ply, planes.json, model.wrl, stats.json");
  cmd->add_option("input", a->input, "dataset directory, 3DTK scan directory (scanNNN.3d, scanNNN.pose), or a point cloud (.ply, .pcd, .xyz)")
      ->required()
      ->check(CLI::ExistingPath);
  AddCommonArgs(cmd, *a, kReconstruction);
  cmd->add_option("-o,--output", a->out, "output directory")->required();
  cmd->add_flag("--allow-partial", a->allow_partial, "reconstruct a station still being acquired as it is (else refused)");
  cmd->add_flag("--frames", a->frames_3dtk, "a 3DTK scan directory's poses from scanNNN.frames (slam6d's registration) "
                                             "instead of scanNNN.pose");
  return {cmd, [a] { return envrecon::app::RunReconstruct(*a); }};
}

// envrecon evaluate DATASET RECON -o OUT
Command Evaluate(CLI::App& app) {
  struct Args {
    std::string dataset, recon, out;
    bool quiet = false, allow_partial = false;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("evaluate", "score a reconstruction against its dataset's ground truth: metrics.json");
  cmd->add_option("dataset", a->dataset, "simulated dataset directory")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("recon", a->recon, "directory written by envrecon reconstruct")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("-o,--output", a->out, "output directory")->required();
  cmd->add_flag("-q,--quiet", a->quiet, "no summary lines");
  cmd->add_flag("--allow-partial", a->allow_partial, "score a dataset with a station still being acquired (else refused)");
  return {cmd, [a] { return envrecon::app::RunEvaluate(a->dataset, a->recon, a->out, a->quiet, a->allow_partial); }};
}

// envrecon report RECON_DIR [DATASET] [-o DIR]
Command Report(CLI::App& app) {
  struct Args {
    std::string recon, dataset, out;
    bool quiet = false;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("report", "report.md and report.html with pictures for a reconstruction folder; scored when its "
                                           "dataset has a ground truth");
  cmd->add_option("recon", a->recon, "directory written by envrecon reconstruct")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("dataset", a->dataset, "its dataset (the views from its stations; the scores, with a ground truth)")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("-o,--output", a->out, "where report.md, report.html and report/ go (default: the reconstruction's folder)");
  cmd->add_flag("-q,--quiet", a->quiet, "no summary line");
  return {cmd, [a] { return envrecon::app::RunReport(a->recon, a->dataset, a->out.empty() ? a->recon : a->out, a->quiet); }};
}

// envrecon run [SCENE] [-o DIR]: the reference experiment
Command Run(CLI::App& app) {
  struct Args : CommonArgs {
    std::string out_arg;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("run", "the reference experiment: simulate, reconstruct, evaluate and report");
  cmd->add_option("scene", a->input, "scene file (default: the embedded cartif corridor)");
  AddCommonArgs(cmd, *a, kSimulation | kReconstruction);
  cmd->add_option("-o,--output", a->out_arg, "results directory (default: results/runs/<scene name>)");
  return {cmd, [a] {
            // The default folder names the scene.
            a->out = a->out_arg.empty() ? "results/runs/" + envrecon::sim::LoadSceneOrEmbedded(a->input).name : a->out_arg;
            return envrecon::app::RunExperiment(*a);
          }};
}

// envrecon calibrate POINTS... -o CAMERA.yaml (or --images DIR, --range-target)
Command Calibrate(CLI::App& app) {
  struct Args : envrecon::app::CalibrateArgs {
    std::string board = "9x6", image_size = "576x384";
    std::vector<double> sensor_list, center_list;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("calibrate", "camera calibration from control points (Tsai; multi-view planar) or photographs: CAMERA.yaml in OpenCV's FileStorage format; or the scanner's range calibration (--range-target)");
  cmd->add_option("points", a->points, "control-point files, one per view: one point a line, xw yw zw Xf Yf (mm, pixels)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--images", a->images, "instead: a folder of photographs of a chessboard target (planar calibration; "
                                                "a true_camera.yaml beside them, as `envrecon target` writes, is scored)");
  cmd->add_option("--a->board", a->board, "with --images: the chessboard's inner corners, COLSxROWS")->capture_default_str();
  cmd->add_option("--square-mm", a->square_mm, "with --images: the side of a square, mm")->capture_default_str();
  cmd->add_option("-o,--output", a->out, "camera file (or, with --range-target, range calibration file) to write (YAML)")->required();
  cmd->add_option("--method", a->method, "tsai: Tsai's method on one view (coplanar or not, from the points); "
                                                "planar: several views of a flat target (zw = 0), Zhang's method; "
                                                "willson: Tsai's method staged as Willson's reference code (MINPACK, his "
                                                "tolerances): his published results, where tsai goes on to the optimum")
      ->check(CLI::IsMember({"tsai", "planar", "willson"}))->capture_default_str();
  cmd->add_option("--image-size", a->image_size, "image size WxH, pixels")->capture_default_str();
  cmd->add_option("--sensor", a->sensor_list, "NCX,NFX,DX,DY: sensor elements, frame pixels per line, element size in mm "
                                            "(default 576,576,0.023,0.023: Photometrics Star I)")->delimiter(',')->expected(4);
  cmd->add_option("--center", a->center_list, "CX,CY: starting principal point, pixels (default: the image centre)")
      ->delimiter(',')->expected(2);
  cmd->add_option("--range-target", a->range_target,
                        "instead: the scanner's range calibration from scans of a flat wall, DISTANCE_M=FILE.csv per distance "
                        "(FILE: `envrecon decode` of the scanner facing the wall, the distance from its origin along the wall's "
                        "normal); writes the correction a rig file's scanner.range_correction takes");
  cmd->add_flag("--range-units-cm", a->range_units_cm, "with --range-target: the scanner was in cm mode");
  cmd->add_flag("-q,--quiet", a->quiet, "no summary line");
  return {cmd, [a] {
            if (std::sscanf(a->image_size.c_str(), "%dx%d", &a->width, &a->height) != 2)
              throw envrecon::OptionError("calibrate: --image-size must be WxH, got '" + a->image_size + "'");
            if (std::sscanf(a->board.c_str(), "%dx%d", &a->board_cols, &a->board_rows) != 2)
              throw envrecon::OptionError("calibrate: --board must be COLSxROWS, got '" + a->board + "'");
            for (size_t k = 0; k < a->sensor_list.size() && k < 4; ++k) a->sensor[k] = a->sensor_list[k];
            if (a->center_list.size() == 2) a->center[0] = a->center_list[0], a->center[1] = a->center_list[1], a->center_set = true;
            return envrecon::app::RunCalibrate(*a);
          }};
}

// envrecon target -o DIR: photographs of the simulated chessboard target
Command Target(CLI::App& app) {
  auto a = std::make_shared<envrecon::app::TargetArgs>();
  auto* cmd = app.add_subcommand("target", "photographs of a chessboard calibration target by the simulated webcam "
                                               "(camera.* settings), with true_camera.yaml beside them");
  AddCommonArgs(cmd, a->common, kSimulation);
  cmd->add_option("-o,--output", a->common.out, "folder to write the photographs into")->required();
  cmd->add_option("--views", a->views, "photographs, each from its own seeded pose")->capture_default_str();
  cmd->add_option("--cols", a->cols, "the chessboard's inner corners across")->capture_default_str();
  cmd->add_option("--rows", a->rows, "the chessboard's inner corners down")->capture_default_str();
  cmd->add_option("--square-mm", a->square_mm, "the side of a square, mm")->capture_default_str();
  return {cmd, [a] { return envrecon::app::RunTarget(*a); }};
}

// envrecon decode CAPTURE
Command Decode(CLI::App& app) {
  auto a = std::make_shared<envrecon::app::DecodeArgs>();
  auto* cmd = app.add_subcommand("decode", "print the scan lines in a raw scanner capture as CSV (one row per scan line)");
  cmd->add_option("capture", a->capture, "the bytes read from the scanner's port or socket, or a pcapng capture")
      ->required()->check(CLI::ExistingFile);
  cmd->add_option("--protocol", a->protocol, "lms2xx (SICK LMS2xx serial telegrams), cola-a or cola-b (SICK CoLa over TCP); "
                                                 "default: guessed from the bytes")
      ->check(CLI::IsMember({"lms2xx", "cola-a", "cola-b"}));
  cmd->add_option("--measuring-mode", a->measuring_mode, "LMS2xx measuring mode (the configuration's byte: 0-2 8 m/80 m, "
                                                             "3-4 16 m, 5-6 and 15 32 m, 63 reflectivity): which bits are range")
      ->capture_default_str();
  cmd->add_option("--fov", a->fov_deg, "LMS2xx angular range, deg (100 or 180; 0: from the number of values)")->capture_default_str();
  cmd->add_option("-o,--output", a->out, "CSV file to write (default: standard output)");
  cmd->add_flag("-q,--quiet", a->quiet, "no summary line unless frames were bad");
  return {cmd, [a] { return envrecon::app::RunDecode(*a); }};
}

// envrecon acquire --rig RIG -o DATASET
Command Acquire(CLI::App& app) {
  auto a = std::make_shared<envrecon::app::AcquireArgs>();
  auto* cmd = app.add_subcommand("acquire", "the stop-and-go sweep and photographs of one station through the device drivers, "
                                                "written crash-safe into a dataset");
  cmd->add_option("--rig", a->rig, "rig file (YAML): the devices' ports and the stations (docs/hardware.md)")
      ->required()->check(CLI::ExistingFile);
  cmd->add_option("--station", a->station, "the station the robot stands at (default: the rig's first)");
  cmd->add_flag("--resume", a->resume, "continue an interrupted acquisition of the station");
  AddCommonArgs(cmd, a->common, kSimulation);
  cmd->remove_option(cmd->get_option("--seed"));
  cmd->add_option("-o,--output", a->common.out, "dataset directory (created, or added to)")->required();
  return {cmd, [a] { return envrecon::app::RunAcquire(*a); }};
}

// envrecon emulate DEVICES...
Command Emulate(CLI::App& app) {
  auto a = std::make_shared<envrecon::app::EmulateArgs>();
  auto* cmd = app.add_subcommand("emulate", "serve emulated devices (their real protocols on ptys, CoLa on TCP) that answer "
                                                "from the simulator, until Ctrl-C");
  cmd->add_option("devices", a->devices, "sick-lms2xx, sick-cola, tmcl, ptu (several share one tilt)")
      ->required()->check(CLI::IsMember({"sick-lms2xx", "sick-cola", "tmcl", "ptu"}));
  cmd->add_option("--scene", a->common.input, "scene file (default: the embedded cartif corridor)");
  cmd->add_option("--station", a->station, "the scene's station the robot stands at (default: the first)");
  AddCommonArgs(cmd, a->common, kSimulation);
  cmd->add_option("--write-rig", a->write_rig, "write a rig file naming the emulated devices, for envrecon acquire");
  cmd->add_option("--pace", a->pace, "1: bytes at the real baud rates; 0: as fast as possible")->capture_default_str();
  cmd->add_option("--microsteps", a->microsteps_per_step, "stepper microsteps per tilt step")->capture_default_str();
  cmd->add_option("--port", a->port, "TCP port of sick-cola (0: any free one)")->capture_default_str();
  cmd->add_option("--corrupt", a->corrupt, "fault: probability that line noise hits a reply (a burst of --burst-ms)")
      ->capture_default_str();
  cmd->add_option("--drop", a->drop, "fault: probability that a reply loses the bytes of a burst")->capture_default_str();
  cmd->add_option("--burst-ms", a->burst_ms, "fault: a burst's length, ms (1 ms: 1 byte at 9600 baud, 50 at 500000)")
      ->capture_default_str();
  cmd->add_option("--stall", a->stall, "fault: probability that the device misses a request")->capture_default_str();
  cmd->add_option("--stall-s", a->stall_s, "fault: a missed request's answer comes this late after all, s (0: never)")
      ->capture_default_str();
  cmd->add_option("--reset-after", a->reset_after, "fault: the scanner resets once after this many scans "
                                                        "(CoLa: drops the connection); -1: never")->capture_default_str();
  cmd->add_option("--replug-after", a->replug_after, "fault: every serial line is unplugged once after this many scans "
                                                          "(a USB re-plug; needs --write-rig); -1: never")->capture_default_str();
  cmd->add_option("--replug-s", a->replug_s, "fault: how long the lines stay unplugged, s")->capture_default_str();
  cmd->add_option("--timeout-scale", a->timeout_scale, "the drivers' timeouts in the rig file, times the devices' documented ones")
      ->capture_default_str();
  cmd->add_option("--duration", a->duration_s, "seconds to serve (0: until Ctrl-C)")->capture_default_str();
  return {cmd, [a] { return envrecon::app::RunEmulate(*a); }};
}

// envrecon sweep SPEC.yaml -o DIR
Command Sweep(CLI::App& app) {
  auto a = std::make_shared<envrecon::app::SweepArgs>();
  auto* cmd = app.add_subcommand("sweep", "a parameter sweep: the experiment at every cell of a spec's axes, seeds and scenes; "
                                              "summary.csv, report.html (docs/sweeps.md)");
  cmd->add_option("spec", a->spec, "the sweep's spec (YAML)")->check(CLI::ExistingFile);
  cmd->add_option("-o,--out", a->out, "the sweep's folder (cells/, sims/, summary.csv, report.html)");
  cmd->add_option("--jobs", a->jobs, "cells at a time (0: the core count)")->check(CLI::Range(0, 1024))->capture_default_str();
  cmd->add_flag("--resume", a->resume, "continue a stopped sweep: only the cells not done (and those that failed) run");
  cmd->add_option("--aggregate", a->aggregate, "only write the summary and report again, from the cells in this sweep folder")
      ->check(CLI::ExistingDirectory);
  cmd->add_flag("-q,--quiet", a->quiet, "no progress display");
  cmd->add_option("--backend", a->backend, "local (this machine) or slurm (job arrays through sbatch; SLURM_CONF names the cluster)")
      ->check(CLI::IsMember({"local", "slurm"}))
      ->capture_default_str();
  cmd->add_option("--max-tasks", a->max_tasks, "slurm: the arrays' %K, tasks at a time (0: the spec's slurm.max_tasks, or no limit)")
      ->check(CLI::Range(0, 100000));
  cmd->add_option("--cpus-per-task", a->cpus_per_task, "slurm: cores (and threads) of each task")->check(CLI::Range(1, 1024))->capture_default_str();
  cmd->add_option("--partition", a->partition, "slurm: the partition (default: the cluster's)");
  cmd->add_option("--sbatch-arg", a->sbatch_args, "slurm: one more sbatch option for every job, e.g. --sbatch-arg=--account=lab (repeatable)");
  cmd->add_flag("--dry-run", a->dry_run, "slurm: print the batch scripts and the sbatch commands; submit nothing, write nothing");
  cmd->add_flag("--wait", a->wait, "slurm: return when the sweep has ended (its aggregation job), with the local backend's exit status");
  cmd->add_option("--task", a->task, "(a SLURM task's own entry) run one 'sim' or 'cell' of the sweep in -o DIR")
      ->check(CLI::IsMember({"sim", "cell"}));
  cmd->add_option("--index", a->index, "(with --task) the line of DIR/slurm/sims.txt or cells.txt, from 0");
  cmd->add_option("--threads", a->threads, "(with --task) worker threads for settings that leave them at 0 (0: all cores)")
      ->check(CLI::Range(0, 1024));
  cmd->callback([a] {
    if (!a->task.empty()) {
      if (a->out.empty() || a->index < 0) throw CLI::ValidationError("sweep", "--task needs --index I and -o DIR");
    } else if (a->aggregate.empty() && (a->spec.empty() || a->out.empty())) {
      throw CLI::ValidationError("sweep", "needs SPEC and -o DIR (or --aggregate DIR)");
    }
    if (a->backend != "slurm" && (a->dry_run || a->wait || a->max_tasks || !a->partition.empty() || !a->sbatch_args.empty()))
      throw CLI::ValidationError("sweep", "--dry-run, --wait, --max-tasks, --partition and --sbatch-arg are for --backend slurm");
  });
  return {cmd, [a] { return envrecon::app::RunSweep(*a); }};
}

// envrecon scene generate | check
std::vector<Command> Scene(CLI::App& app) {
  struct Args {
    envrecon::sim::CorridorSpec spec;
    uint64_t seed = 1;
    std::string out, check_path;
    bool quiet = false;
  };
  auto a = std::make_shared<Args>();
  auto* scene = app.add_subcommand("scene", "scene tools");
  scene->require_subcommand(1);
  auto* generate = scene->add_subcommand("generate", "write a random corridor scene for sweeps");
  generate->add_option("--seed", a->seed, "seed of the random layout")->required()->check(CLI::NonNegativeNumber);
  generate->add_option("-o,--output", a->out, "scene file to write")->required();
  generate->add_option("--length", a->spec.length_m, "corridor length, m")->capture_default_str();
  generate->add_option("--width", a->spec.width_m, "corridor width, m")->capture_default_str();
  generate->add_option("--height", a->spec.height_m, "corridor height, m")->capture_default_str();
  generate->add_option("--doors", a->spec.doors, "door recesses")->capture_default_str();
  generate->add_option("--pillars", a->spec.pillars, "pillars standing out of the walls")->capture_default_str();
  generate->add_option("--clutter", a->spec.clutter, "free-form objects along the walls")->capture_default_str();
  generate->add_option("--round", a->spec.round,
                       "round objects near the walls: standing cylinders and spheres, 0.1-0.3 m in radius")
      ->capture_default_str();
  generate->add_option("--door-width", a->spec.door_width_m, "door width, m")->capture_default_str();
  generate->add_option("--door-height", a->spec.door_height_m, "door height, m")->capture_default_str();
  generate->add_option("--recess-depth", a->spec.recess_depth_m, "door recess depth, m")->capture_default_str();
  generate->add_option("--station-spacing", a->spec.station_spacing_m, "distance between the two stations, m (0: one)")
      ->capture_default_str();
  generate->add_flag("-q,--quiet", a->quiet, "no summary line");
  auto* check = scene->add_subcommand("check", "read a scene and list its ground-truth planes");
  check->add_option("scene", a->check_path, "scene file (default: the embedded cartif corridor)");
  check->add_flag("-q,--quiet", a->quiet, "no listing: the exit code says whether the scene is good");
  return {{generate, [a] { return envrecon::app::RunSceneGenerate(a->spec, a->seed, a->out, a->quiet); }},
          {check, [a] { return envrecon::app::RunSceneCheck(a->check_path, a->quiet); }}};
}

// envrecon export 3dtk|bag, import 3dtk|bag: other tools' scan formats
std::vector<Command> ImportExport(CLI::App& app) {
  struct Args {
    std::string input, rig, out;
    bool frames = false, quiet = false;
  };
  auto a = std::make_shared<Args>();
  auto* exp = app.add_subcommand("export", "write a dataset in another tool's format");
  exp->require_subcommand(1);
  auto* exp3 = exp->add_subcommand("3dtk", "a dataset as a 3DTK scan directory: scanNNN.3d and scanNNN.pose per station "
                                           "(3DTK's left-handed centimetre frames; docs/dataset.md)");
  exp3->add_option("dataset", a->input, "dataset directory")->required()->check(CLI::ExistingDirectory);
  exp3->add_option("-o,--output", a->out, "directory to write the scans into (scan files already there are not overwritten)")
      ->required();
  exp3->add_flag("-q,--quiet", a->quiet, "no summary line");
  auto* imp = app.add_subcommand("import", "make a dataset of another tool's scans");
  imp->require_subcommand(1);
  auto* imp3 = imp->add_subcommand("3dtk", "a 3DTK scan directory (scanNNN.3d, scanNNN.pose) put back on a tilting scanner's "
                                           "grid: a dataset whose scan lines the reconstruction uses (docs/dataset.md)");
  imp3->add_option("scans", a->input, "the 3DTK scan directory")->required()->check(CLI::ExistingDirectory);
  imp3->add_option("--rig", a->rig, "the scanner and tilt that took the scans: a dataset's manifest.json, or a JSON file "
                                     "with its rig section")
      ->required()->check(CLI::ExistingFile);
  imp3->add_option("-o,--output", a->out, "dataset directory to write (new or empty)")->required();
  imp3->add_flag("--frames", a->frames, "poses from scanNNN.frames (slam6d's registration) instead of scanNNN.pose");
  imp3->add_flag("-q,--quiet", a->quiet, "no summary line");
  // bag
  auto eb = std::make_shared<envrecon::BagExportOptions>();
  auto* expb = exp->add_subcommand("bag", "a dataset as a ROS 1 bag: LaserScan, the tilt as JointState and tf, the stations as tf "
                                          "(docs/dataset.md, \"ROS bags\")");
  expb->add_option("dataset", a->input, "dataset directory")->required()->check(CLI::ExistingDirectory);
  expb->add_option("-o,--output", a->out, "bag file to write (not overwritten)")->required();
  expb->add_option("--scan-topic", eb->scan_topic, "LaserScan topic")->capture_default_str();
  expb->add_option("--joint-topic", eb->joint_topic, "JointState topic")->capture_default_str();
  expb->add_option("--tilt-joint", eb->tilt_joint, "the tilt's joint name")->capture_default_str();
  expb->add_option("--fixed-frame", eb->fixed_frame, "tf frame of the stations' poses")->capture_default_str();
  expb->add_option("--base-frame", eb->base_frame, "tf frame of the robot")->capture_default_str();
  expb->add_option("--tilt-frame", eb->tilt_frame, "tf frame turned by the tilt")->capture_default_str();
  expb->add_option("--laser-frame", eb->laser_frame, "the LaserScans' frame")->capture_default_str();
  expb->add_option("--compression", eb->compression, "the bag's chunks")->check(CLI::IsMember({"none", "lz4", "bz2"}))->capture_default_str();
  expb->add_flag("-q,--quiet", a->quiet, "no summary line");
  auto ib = std::make_shared<envrecon::app::ImportBagArgs>();
  auto* impb = imp->add_subcommand("bag", "a tilting-laser robot's ROS 1 bag (LaserScan, the tilt as JointState or tf) as a dataset "
                                          "(docs/dataset.md, \"ROS bags\")");
  impb->add_option("bag", ib->bag, "the bag file")->required()->check(CLI::ExistingFile);
  impb->add_option("-o,--output", ib->out, "dataset directory to write (new or empty)")->required();
  impb->add_option("--scan-topic", ib->options.scan_topic, "LaserScan topic")->capture_default_str();
  auto* joint = impb->add_option("--tilt-joint", ib->options.tilt_joint, "the tilt is this joint's position (sensor_msgs/JointState)");
  auto* frame = impb->add_option("--tilt-frame", ib->options.tilt_frame, "the tilt is this tf frame's turn in the base frame (and, "
                                                                         "without --rig, the geometry comes from tf)");
  (void)joint, (void)frame;
  impb->add_option("--base-frame", ib->options.base_frame, "the robot's tf frame")->capture_default_str();
  impb->add_option("--fixed-frame", ib->options.fixed_frame, "pose the stations by tf FIXED <- base, and split them where the base moves");
  impb->add_option("--station-gap", ib->options.station_gap_s, "a new station after a pause in the scans this long, s")->capture_default_str();
  impb->add_option("--rig", ib->rig_file, "the scanner and tilt geometry: a dataset's manifest.json, or a JSON file with its rig section")
      ->check(CLI::ExistingFile);
  impb->add_flag("-q,--quiet", ib->quiet, "no summary line");
  return {{exp3, [a] { return envrecon::app::RunExport3dtk(a->input, a->out, a->quiet); }},
          {imp3, [a] { return envrecon::app::RunImport3dtk(a->input, a->rig, a->out, a->frames, a->quiet); }},
          {expb, [a, eb] { return envrecon::app::RunExportBag(a->input, a->out, *eb, a->quiet); }},
          {impb, [ib] { return envrecon::app::RunImportBag(*ib); }}};
}

}  // namespace

int main(int argc, char** argv) {
  envrecon::KeepFreedMemoryForReuse();
  envrecon::SetLogSink([](envrecon::LogLevel level, const std::string& msg) {
    if (level >= envrecon::LogLevel::kWarning) std::fprintf(stderr, "envrecon: %s\n", msg.c_str());
  });
  CLI::App app{"envrecon: textured 3D models of indoor environments from a tilting 2D laser scanner.\n"
               "Simulation-first: virtual SICK LMS2xx on a tilt platform, datasets with ground truth."};
  app.require_subcommand(1);
  app.set_version_flag("--version", envrecon::app::VersionString());
  std::vector<Command> commands = {Simulate(app), Reconstruct(app), Evaluate(app), Report(app), Run(app), Calibrate(app),
                                   Target(app), Decode(app), Acquire(app), Emulate(app), Sweep(app)};
  for (Command& c : Scene(app)) commands.push_back(std::move(c));
  for (Command& c : ImportExport(app)) commands.push_back(std::move(c));
  app.footer(kExitCodes);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version are not errors; every other word the parser
    // refuses is bad usage.
    return app.exit(e) == 0 ? kExitOk : kExitUsage;
  }
  try {
    for (const Command& c : commands)
      if (c.cmd->parsed()) return c.run();
  } catch (const envrecon::InputError& e) {
    std::fprintf(stderr, "envrecon: error: %s\n", e.what());
    return kExitInput;
  } catch (const envrecon::OptionError& e) {
    std::fprintf(stderr, "envrecon: error: %s\n", e.what());
    return kExitUsage;
  } catch (const envrecon::hw::DeviceError& e) {
    std::fprintf(stderr, "envrecon: error: %s\n", e.what());
    return kExitDevice;
  } catch (const envrecon::hw::TransportError& e) {
    std::fprintf(stderr, "envrecon: error: %s\n", e.what());
    return kExitDevice;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "envrecon: error: %s\n", e.what());
    return kExitInput;
  }
  return kExitOk;
}
