// envrecon: the command line. The only place that parses flags.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>

#include "app/commands.h"
#include "app/config.h"
#include "sim/scene_io.h"
#include "recon/base/error.h"
#include "recon/base/log.h"
#include "recon/base/memory.h"

namespace {

using envrecon::app::CommonArgs;

// The options every pipeline command shares; `scope` picks the settings it takes.
void AddCommonArgs(CLI::App* cmd, CommonArgs& a, unsigned scope) {
  if (scope & envrecon::app::kSimulation)
    cmd->add_option("--seed", a.seed, "seed of every random draw (noise, dropouts, encoder)")->capture_default_str();
  cmd->add_option("--set", a.settings, "KEY=VALUE setting, repeatable (keys listed below)")->take_all();
  cmd->add_option("--config", a.config_file, "YAML file of settings (nested keys); --set overrides it")->check(CLI::ExistingFile);
  cmd->add_flag("-q,--quiet", a.quiet, "no progress display");
  cmd->footer(envrecon::app::ConfigKeysHelp(scope));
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

  using envrecon::app::kReconstruction;
  using envrecon::app::kSimulation;
  CommonArgs sim_args;
  auto* simulate = app.add_subcommand("simulate", "scan a scene with the virtual tilting SICK and write a dataset");
  simulate->add_option("scene", sim_args.input, "scene file (scenes/*.yaml)")->required();
  AddCommonArgs(simulate, sim_args, kSimulation);
  simulate->add_option("-o,--output", sim_args.out, "dataset directory to write")->required();

  CommonArgs rec_args;
  auto* reconstruct = app.add_subcommand("reconstruct", "find the planes of a dataset: labels.ply, planes.json, model.wrl, stats.json");
  reconstruct->add_option("input", rec_args.input, "dataset directory, or a point cloud (.ply, .pcd, .xyz)")
      ->required()
      ->check(CLI::ExistingPath);
  AddCommonArgs(reconstruct, rec_args, kReconstruction);
  reconstruct->add_option("-o,--output", rec_args.out, "output directory")->required();

  std::string eval_dataset, eval_recon, eval_out;
  bool eval_quiet = false;
  auto* evaluate = app.add_subcommand("evaluate", "score a reconstruction against its dataset's ground truth: metrics.json");
  evaluate->add_option("dataset", eval_dataset, "simulated dataset directory")->required()->check(CLI::ExistingDirectory);
  evaluate->add_option("recon", eval_recon, "directory written by envrecon reconstruct")->required()->check(CLI::ExistingDirectory);
  evaluate->add_option("-o,--output", eval_out, "output directory")->required();
  evaluate->add_flag("-q,--quiet", eval_quiet, "no summary lines");

  CommonArgs run_args;
  auto* run = app.add_subcommand("run", "the reference experiment: simulate, reconstruct, evaluate and report");
  run->add_option("scene", run_args.input, "scene file (default: the embedded cartif corridor)");
  AddCommonArgs(run, run_args, kSimulation | kReconstruction);
  std::string run_out;
  run->add_option("-o,--output", run_out, "results directory (default: results/runs/<scene name>)");

  envrecon::app::CalibrateArgs cal;
  auto* calibrate = app.add_subcommand("calibrate", "camera calibration from control points (Tsai; multi-view planar) or photographs: CAMERA.yaml in OpenCV's FileStorage format; or the scanner's range calibration (--range-target)");
  calibrate->add_option("points", cal.points, "control-point files, one per view: one point a line, xw yw zw Xf Yf (mm, pixels)")
      ->check(CLI::ExistingFile);
  calibrate->add_option("--images", cal.images, "instead: a folder of photographs of a chessboard target (planar calibration; "
                                                "a true_camera.yaml beside them, as `envrecon target` writes, is scored)");
  std::string board = "9x6";
  calibrate->add_option("--board", board, "with --images: the chessboard's inner corners, COLSxROWS")->capture_default_str();
  calibrate->add_option("--square-mm", cal.square_mm, "with --images: the side of a square, mm")->capture_default_str();
  calibrate->add_option("-o,--output", cal.out, "camera file (or, with --range-target, range calibration file) to write (YAML)")->required();
  calibrate->add_option("--method", cal.method, "tsai: Tsai's method on one view (coplanar or not, from the points); "
                                                "planar: several views of a flat target (zw = 0), Zhang's method; "
                                                "willson: Tsai's method staged as Willson's reference code (MINPACK, his "
                                                "tolerances): his published results, where tsai goes on to the optimum")
      ->check(CLI::IsMember({"tsai", "planar", "willson"}))->capture_default_str();
  std::string image_size = "576x384";
  calibrate->add_option("--image-size", image_size, "image size WxH, pixels")->capture_default_str();
  std::vector<double> sensor, center;
  calibrate->add_option("--sensor", sensor, "NCX,NFX,DX,DY: sensor elements, frame pixels per line, element size in mm "
                                            "(default 576,576,0.023,0.023: Photometrics Star I)")->delimiter(',')->expected(4);
  calibrate->add_option("--center", center, "CX,CY: starting principal point, pixels (default: the image centre)")
      ->delimiter(',')->expected(2);
  calibrate->add_option("--range-target", cal.range_target,
                        "instead: the scanner's range calibration from scans of a flat wall, DISTANCE_M=FILE.csv per distance "
                        "(FILE: `envrecon decode` of the scanner facing the wall, the distance from its origin along the wall's "
                        "normal); writes the correction a rig file's scanner.range_correction takes");
  calibrate->add_flag("--range-units-cm", cal.range_units_cm, "with --range-target: the scanner was in cm mode");
  calibrate->add_flag("-q,--quiet", cal.quiet, "no summary line");

  envrecon::app::TargetArgs tgt;
  auto* target = app.add_subcommand("target", "photographs of a chessboard calibration target by the simulated webcam "
                                               "(camera.* settings), with true_camera.yaml beside them");
  AddCommonArgs(target, tgt.common, kSimulation);
  target->add_option("-o,--output", tgt.common.out, "folder to write the photographs into")->required();
  target->add_option("--views", tgt.views, "photographs, each from its own seeded pose")->capture_default_str();
  target->add_option("--cols", tgt.cols, "the chessboard's inner corners across")->capture_default_str();
  target->add_option("--rows", tgt.rows, "the chessboard's inner corners down")->capture_default_str();
  target->add_option("--square-mm", tgt.square_mm, "the side of a square, mm")->capture_default_str();

  envrecon::app::DecodeArgs dec;
  auto* decode = app.add_subcommand("decode", "print the scan lines in a raw scanner capture as CSV (one row per scan line)");
  decode->add_option("capture", dec.capture, "the bytes read from the scanner's port or socket, or a pcapng capture")
      ->required()->check(CLI::ExistingFile);
  decode->add_option("--protocol", dec.protocol, "lms2xx (SICK LMS2xx serial telegrams), cola-a or cola-b (SICK CoLa over TCP); "
                                                 "default: guessed from the bytes")
      ->check(CLI::IsMember({"lms2xx", "cola-a", "cola-b"}));
  decode->add_option("--measuring-mode", dec.measuring_mode, "LMS2xx measuring mode (the configuration's byte: 0-2 8 m/80 m, "
                                                             "3-4 16 m, 5-6 and 15 32 m, 63 reflectivity): which bits are range")
      ->capture_default_str();
  decode->add_option("--fov", dec.fov_deg, "LMS2xx angular range, deg (100 or 180; 0: from the number of values)")->capture_default_str();
  decode->add_option("-o,--output", dec.out, "CSV file to write (default: standard output)");
  decode->add_flag("-q,--quiet", dec.quiet, "no summary line unless frames were bad");

  envrecon::app::AcquireArgs acq;
  auto* acquire = app.add_subcommand("acquire", "the stop-and-go sweep and photographs of one station through the device drivers, "
                                                "written crash-safe into a dataset");
  acquire->add_option("--rig", acq.rig, "rig file (YAML): the devices' ports and the stations (docs/hardware.md)")
      ->required()->check(CLI::ExistingFile);
  acquire->add_option("--station", acq.station, "the station the robot stands at (default: the rig's first)");
  acquire->add_flag("--resume", acq.resume, "continue an interrupted acquisition of the station");
  AddCommonArgs(acquire, acq.common, kSimulation);
  acquire->remove_option(acquire->get_option("--seed"));
  acquire->add_option("-o,--output", acq.common.out, "dataset directory (created, or added to)")->required();

  envrecon::app::EmulateArgs emu;
  auto* emulate = app.add_subcommand("emulate", "serve emulated devices (their real protocols on ptys, CoLa on TCP) that answer "
                                                "from the simulator, until Ctrl-C");
  emulate->add_option("devices", emu.devices, "sick-lms2xx, sick-cola, tmcl, ptu (several share one tilt)")
      ->required()->check(CLI::IsMember({"sick-lms2xx", "sick-cola", "tmcl", "ptu"}));
  emulate->add_option("--scene", emu.common.input, "scene file (default: the embedded cartif corridor)");
  emulate->add_option("--station", emu.station, "the scene's station the robot stands at (default: the first)");
  AddCommonArgs(emulate, emu.common, kSimulation);
  emulate->add_option("--write-rig", emu.write_rig, "write a rig file naming the emulated devices, for envrecon acquire");
  emulate->add_option("--pace", emu.pace, "1: bytes at the real baud rates; 0: as fast as possible")->capture_default_str();
  emulate->add_option("--microsteps", emu.microsteps_per_step, "stepper microsteps per tilt step")->capture_default_str();
  emulate->add_option("--port", emu.port, "TCP port of sick-cola (0: any free one)")->capture_default_str();
  emulate->add_option("--corrupt", emu.corrupt, "fault: fraction of the bytes sent that are corrupted (in bursts)")->capture_default_str();
  emulate->add_option("--burst", emu.burst, "fault: bytes per burst of corruption or loss")->capture_default_str();
  emulate->add_option("--drop", emu.drop, "fault: fraction of the bytes sent that are lost (in bursts)")->capture_default_str();
  emulate->add_option("--stall", emu.stall, "fault: probability that a request stalls the device")->capture_default_str();
  emulate->add_option("--stall-s", emu.stall_s, "fault: a stall's length before the device answers after all, s (0: never)")
      ->capture_default_str();
  emulate->add_option("--reset-after", emu.reset_after, "fault: the scanner resets once after this many scans "
                                                        "(CoLa: drops the connection); -1: never")->capture_default_str();
  emulate->add_option("--timeout-scale", emu.timeout_scale, "the drivers' timeouts in the rig file, times the devices' documented ones")
      ->capture_default_str();
  emulate->add_option("--duration", emu.duration_s, "seconds to serve (0: until Ctrl-C)")->capture_default_str();

  auto* scene = app.add_subcommand("scene", "scene tools");
  scene->require_subcommand(1);
  envrecon::sim::CorridorSpec spec;
  uint64_t gen_seed = 1;
  std::string gen_out;
  auto* generate = scene->add_subcommand("generate", "write a random corridor scene for sweeps");
  generate->add_option("--seed", gen_seed, "seed of the random layout")->required();
  generate->add_option("-o,--output", gen_out, "scene file to write")->required();
  generate->add_option("--length", spec.length_m, "corridor length, m")->capture_default_str();
  generate->add_option("--width", spec.width_m, "corridor width, m")->capture_default_str();
  generate->add_option("--height", spec.height_m, "corridor height, m")->capture_default_str();
  generate->add_option("--doors", spec.doors, "door recesses")->capture_default_str();
  generate->add_option("--pillars", spec.pillars, "pillars standing out of the walls")->capture_default_str();
  generate->add_option("--clutter", spec.clutter, "free-form objects along the walls")->capture_default_str();
  generate->add_option("--door-width", spec.door_width_m, "door width, m")->capture_default_str();
  generate->add_option("--door-height", spec.door_height_m, "door height, m")->capture_default_str();
  generate->add_option("--recess-depth", spec.recess_depth_m, "door recess depth, m")->capture_default_str();
  generate->add_option("--station-spacing", spec.station_spacing_m, "distance between the two stations, m (0: one)")
      ->capture_default_str();
  std::string check_path;
  auto* check = scene->add_subcommand("check", "read a scene and list its ground-truth planes");
  check->add_option("scene", check_path, "scene file (default: the embedded cartif corridor)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    if (simulate->parsed()) return envrecon::app::RunSimulate(sim_args);
    if (reconstruct->parsed()) return envrecon::app::RunReconstruct(rec_args);
    if (evaluate->parsed()) return envrecon::app::RunEvaluate(eval_dataset, eval_recon, eval_out, eval_quiet);
    if (run->parsed()) {
      if (run_out.empty()) {
        const std::string name = envrecon::sim::LoadSceneOrEmbedded(run_args.input).name;
        run_out = "results/runs/" + name;
      }
      run_args.out = run_out;
      return envrecon::app::RunExperiment(run_args);
    }
    if (calibrate->parsed()) {
      if (std::sscanf(image_size.c_str(), "%dx%d", &cal.width, &cal.height) != 2)
        throw envrecon::OptionError("calibrate: --image-size must be WxH, got '" + image_size + "'");
      if (std::sscanf(board.c_str(), "%dx%d", &cal.board_cols, &cal.board_rows) != 2)
        throw envrecon::OptionError("calibrate: --board must be COLSxROWS, got '" + board + "'");
      for (size_t k = 0; k < sensor.size() && k < 4; ++k) cal.sensor[k] = sensor[k];
      if (center.size() == 2) cal.center[0] = center[0], cal.center[1] = center[1], cal.center_set = true;
      return envrecon::app::RunCalibrate(cal);
    }
    if (decode->parsed()) return envrecon::app::RunDecode(dec);
    if (target->parsed()) return envrecon::app::RunTarget(tgt);
    if (acquire->parsed()) return envrecon::app::RunAcquire(acq);
    if (emulate->parsed()) return envrecon::app::RunEmulate(emu);
    if (generate->parsed()) return envrecon::app::RunSceneGenerate(spec, gen_seed, gen_out);
    if (check->parsed()) return envrecon::app::RunSceneCheck(check_path);
  } catch (const envrecon::InputError& e) {
    std::fprintf(stderr, "envrecon: error: %s\n", e.what());
    return 1;
  } catch (const envrecon::OptionError& e) {
    std::fprintf(stderr, "envrecon: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "envrecon: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
