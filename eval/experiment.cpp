#include "eval/experiment.h"

#include <chrono>

#include "eval/figures.h"
#include "eval/html.h"
#include "eval/report.h"
#include "recon/base/error.h"
#include "recon/base/json_io.h"
#include "recon/base/version.h"
#include "recon/io/recon_files.h"

namespace envrecon::eval {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

json ToJson(const ScanMetrics& m) {
  return {{"beams", m.beams}, {"returns", m.returns}, {"dropouts", m.dropouts}, {"no_target", m.no_target},
          {"mixed_returns", m.mixed_returns}, {"flagged_returns", m.flagged_returns},
          {"range_error_mean_m", m.range_error_mean_m}, {"range_error_sigma_m", m.range_error_sigma_m},
          {"range_error_max_abs_m", m.range_error_max_abs_m}};
}

}  // namespace

void ExperimentOptions::Check() const {
  sim.Check();
  recon.Check();
}

ExperimentResult RunExperiment(const sim::Scene& scene, const ExperimentOptions& o, const fs::path& dir,
                               const ExperimentHooks& hooks) {
  o.Check();
  ExperimentResult x;
  x.simulation = sim::SimulateDataset(scene, o.sim, o.seed, dir, std::string("envrecon ") + Version() + " run", hooks.progress);
  if (hooks.dataset_written) hooks.dataset_written(x.simulation);
  const Dataset& ds = x.simulation.result.dataset;
  const auto& images = x.simulation.result.images;
  const ImageSource from_memory = [&](const std::string& file) {
    const auto it = images.find(file);
    if (it == images.end()) throw InputError(file + ": not among the simulation's photographs");
    return it->second;
  };
  x.scan = EvaluateScans(ds);

  // The reconstruction, written and read back: it is scored from its files,
  // as `envrecon evaluate` scores it (the textures from memory, unquantised).
  x.reconstruction = ReconstructDataset(ds, from_memory, o.recon);
  if (!x.reconstruction.success) throw InputError("reconstruction failed: " + x.reconstruction.message);
  const fs::path recon_dir = dir / "recon";
  fs::create_directories(recon_dir);
  x.recon_write_s = WriteReconstruction(x.reconstruction, recon_dir);
  const ReconFolder folder = ReadReconstruction(recon_dir);
  const std::vector<PlaneTexture> none;
  const std::vector<PlaneTexture>& textures = x.reconstruction.textures ? x.reconstruction.textures->planes : none;
  EvaluateOptions eo;
  eo.seed = o.seed;
  eo.object_textures = false;  // the report's figures score them (and picture them) below
  eo.object_meshes = false;    // scored below from the reconstruction in memory
  x.evaluation = Evaluate(ds, folder, textures, &scene, from_memory, eo);

  x.metrics = ToJson(x.evaluation);
  x.metrics["scan"] = ToJson(x.scan);
  x.metrics["simulation"] = sim::ToJson(x.simulation.result.stats);
  x.metrics["table_i"] = TableIToJson(x.reconstruction.segmentation.stats);
  {
    const ObjectStats& os = x.reconstruction.objects.stats;
    x.metrics["objects"] = {{"objects", x.reconstruction.objects.objects.size()}, {"free_returns", os.free_returns}, {"in_objects", os.in_objects},
                            {"left_out", os.left_out}, {"small_clusters", os.small_clusters}};
    ObjectMeshScoreOptions so;
    so.seed = o.seed;
    x.object_scores = ScoreObjectMeshes(scene, ds, x.reconstruction, so);
    x.metrics["objects"]["meshes"] = ToJson(x.object_scores);
  }
  // The calibrations' own reports say more than the camera's errors alone.
  if (!x.simulation.camera_calibration.is_null()) x.metrics["camera_calibration"] = x.simulation.camera_calibration;
  if (!x.simulation.range_calibration.is_null()) x.metrics["range_calibration"] = x.simulation.range_calibration;
  if (x.evaluation.texture) WriteTexturePictures(*x.evaluation.texture, textures, dir / "report");
  // The pictures: the model and the truth rendered, the cloud, the contours, Table I, Fig. 17.
  const auto t_fig = std::chrono::steady_clock::now();
  FigureInputs fi;
  fi.dataset = &ds, fi.recon = &folder, fi.truth = &scene, fi.evaluation = &x.evaluation, fi.photos = &from_memory;
  x.figures = WriteReportFigures(fi, dir / "report", "report/");
  if (auto fig8 = WriteSphereFigure(x.reconstruction, dir / "report", "report/")) x.figures.pictures.push_back(*fig8);
  x.figures_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_fig).count();
  if (!x.figures.fig17.empty()) {
    nlohmann::json f = {{"plane", x.figures.fig17_plane}, {"views", nlohmann::json::array()}};
    for (const ViewAgreement& v : x.figures.fig17)
      f["views"].push_back({{"view", v.view}, {"angle_deg", v.angle_deg}, {"coverage", v.coverage}, {"psnr_db", v.psnr_db}, {"ssim", v.ssim}});
    x.metrics["fig17"] = f;
  }
  if (!x.figures.object_views.empty()) {
    x.metrics["objects"]["textures"] = ToJson(x.figures.object_views);
    // The free-form objects' textures beside the spherical mosaics' round trip (metrics "sphere", from Evaluate).
    AddObjectTextureMeans(x.figures.object_views, x.metrics["sphere"]);
  }
  if (!x.figures.fig17_objects.empty()) x.metrics["objects"]["fig17"] = ToJson(x.figures.fig17_objects);
  WriteFileAtomic(dir / "metrics.json", x.metrics.dump(2) + "\n");
  const std::string md = ExperimentReport(scene, o, x, UtcNow()) + FiguresMarkdown(x.figures, 28.0, 0.85);
  WriteFileAtomic(dir / "report.md", md);
  WriteFileAtomic(dir / "report.html", MarkdownToHtmlPage(md, "envrecon run: " + scene.name));
  return x;
}

}  // namespace envrecon::eval
