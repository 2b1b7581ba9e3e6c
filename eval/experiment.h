// The reference experiment as one library call, as `envrecon run` makes it:
// simulate the scene into a dataset (its rig calibrated first), reconstruct
// it, score the reconstruction against the truth, and write the report.
//
//   DIR/            the dataset (manifest.json, scans/, images/, ground_truth/)
//   DIR/recon/      the reconstruction (recon/io/recon_files.h)
//   DIR/metrics.json, DIR/report.md, DIR/report.html, DIR/report/*.png (eval/figures.h)
//
// run.json (the provenance) is the caller's: `dataset_written` is called as
// soon as the dataset is on disk, so a folder interrupted later is still
// one a rerun may write into.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "eval/evaluate.h"
#include "eval/object_metrics.h"
#include "eval/figures.h"
#include "eval/scan_metrics.h"
#include "recon/base/log.h"
#include "recon/pipeline.h"
#include "sim/scene.h"
#include "sim/simulate.h"
#include "sim/simulate_dataset.h"

namespace envrecon::eval {

struct ExperimentOptions {
  sim::SimOptions sim;
  ReconOptions recon;
  uint64_t seed = 1;
  void Check() const;  // throws OptionError
};

struct ExperimentResult {
  sim::SimulationRun simulation;
  ScanMetrics scan;
  Reconstruction reconstruction;
  double recon_write_s = 0;  // writing DIR/recon/
  Evaluation evaluation;
  std::vector<ObjectMeshScore> object_scores;  // the free-form objects' meshes against their true surfaces
  nlohmann::json metrics;  // metrics.json as written
  ReportFigures figures;   // the report's pictures (DIR/report/), Fig. 17's measurements
  double figures_s = 0;    // making them
};

struct ExperimentHooks {
  ProgressFn progress;                                              // the simulation's progress
  std::function<void(const sim::SimulationRun&)> dataset_written;  // the dataset is complete on disk
};

// `dir` must be ready to write into (PrepareOutputDir). Throws InputError or
// OptionError naming what failed; what was written up to then stays.
ExperimentResult RunExperiment(const sim::Scene& scene, const ExperimentOptions& options, const std::filesystem::path& dir,
                               const ExperimentHooks& hooks = {});

}  // namespace envrecon::eval
