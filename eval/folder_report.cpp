#include "eval/folder_report.h"

#include <cmath>
#include <cstdio>
#include <numbers>
#include <optional>

#include "eval/evaluate.h"
#include "eval/figures.h"
#include "eval/html.h"
#include "eval/report.h"
#include "recon/base/error.h"
#include "recon/base/json_io.h"
#include "recon/base/version.h"
#include "recon/data/dataset.h"
#include "recon/geometry/regions.h"
#include "recon/io/recon_files.h"
#include "sim/scene_io.h"

namespace envrecon::eval {
namespace fs = std::filesystem;

namespace {


// The plane's extent: the regions' outer rings in the plane's own frame, width x height.
std::pair<double, double> Extent(const PlaneRecord& p) {
  Eigen::Vector3d u, v;
  PlaneBasis(p.plane.normal.normalized(), u, v);
  // Level planes measured along x and y; others across and up.
  if (std::abs(p.plane.normal.z()) < 0.9) {
    v = Eigen::Vector3d::UnitZ() - p.plane.normal.normalized() * p.plane.normal.normalized().z();
    if (v.norm() > 1e-9) v.normalize(), u = v.cross(p.plane.normal.normalized());
  }
  double u0 = INFINITY, u1 = -INFINITY, v0 = INFINITY, v1 = -INFINITY;
  for (const PlaneRegion& r : p.regions)
    for (const auto& q : r.outer) u0 = std::min(u0, q.dot(u)), u1 = std::max(u1, q.dot(u)), v0 = std::min(v0, q.dot(v)), v1 = std::max(v1, q.dot(v));
  if (!std::isfinite(u0)) return {0, 0};
  return {u1 - u0, v1 - v0};
}

}  // namespace

FolderReportResult WriteFolderReport(const fs::path& recon_dir, const fs::path& dataset_dir, const fs::path& out) {
  const ReconFolder folder = ReadReconstruction(recon_dir);
  std::optional<Dataset> ds;
  std::optional<sim::Scene> truth;
  std::optional<Evaluation> ev;
  if (!dataset_dir.empty()) {
    ds = ReadDataset(dataset_dir);
    if (ds->truth) {
      ev = EvaluateFolders(dataset_dir, recon_dir, true);
      if (!ds->truth->scene_file.empty() && fs::exists(dataset_dir / ds->truth->scene_file)) truth = sim::LoadScene(dataset_dir / ds->truth->scene_file);
    }
  }
  fs::create_directories(out);
  FigureInputs fi;
  fi.recon = &folder;
  fi.dataset = ds ? &*ds : nullptr;
  fi.truth = truth ? &*truth : nullptr;
  fi.evaluation = ev ? &*ev : nullptr;
  const ImageSource photos = [&](const std::string& f) { return ReadImage8(dataset_dir / f); };
  if (ds) fi.photos = &photos;
  const ReportFigures figs = WriteReportFigures(fi, out / "report", "report/");

  const SegmentStats& ts = folder.stats.table_i;
  std::string r = "# envrecon report: " + recon_dir.filename().string() + "\n\n";
  r += "The reconstruction in `" + recon_dir.string() + "`" + (ds ? ", of the dataset `" + dataset_dir.string() + "`" : "") +
       "; written by envrecon " + Version() + " (" + GitCommit() + ") at " + UtcNow() + ". " +
       (ev ? "Scored against the dataset's ground truth." : ds ? "The dataset has no ground truth: nothing is scored."
                                                              : "No dataset given: nothing is scored, and the views from the stations are left out.") +
       "\n\n";
  r += TableIMarkdown(ts);
  if (fs::exists(recon_dir / "objects.json")) {
    const nlohmann::json oj = ReadJsonFile(recon_dir / "objects.json");
    if (oj.contains("objects") && oj["objects"].is_array()) {
      long long returns = 0;
      for (const auto& o : oj["objects"]) returns += o.value("returns", 0ll);
      r += "Free-form objects (the returns on no plane, clustered): " + std::to_string(oj["objects"].size()) + " objects of " +
           std::to_string(returns) + " returns (`objects.json`).\n\n";
    }
  }
  // The planes as found: what a real scan's report can say without truth.
  r += "## Planes\n\n| plane | points | normal | d (m) | RMS residual (mm) | area (m2) | regions | extent (m) | texture seen |\n"
       "|---|---|---|---|---|---|---|---|---|\n";
  for (size_t p = 0; p < folder.planes.size(); ++p) {
    const PlaneRecord& pr = folder.planes[p];
    const auto [w, h] = Extent(pr);
    std::string tex = "none";
    if (pr.texture && pr.texture->width > 0)
      tex = Fixed(100.0 * double(pr.texture->texels_seen) / (double(pr.texture->width) * pr.texture->height), 0) + "% of " +
            std::to_string(pr.texture->width) + " x " + std::to_string(pr.texture->height);
    r += "| " + std::to_string(p) + " | " + std::to_string(pr.plane.count) + " | (" + Fixed(pr.plane.normal.x(), 3) + ", " + Fixed(pr.plane.normal.y(), 3) + ", " +
         Fixed(pr.plane.normal.z(), 3) + ") | " + Fixed(pr.plane.d, 3) + " | " + Fixed(pr.plane.rms_m * 1000, 2) + " | " + Fixed(pr.area_m2, 2) + " | " +
         std::to_string(pr.regions.size()) + " | " + Fixed(w, 2) + " x " + Fixed(h, 2) + " | " + tex + " |\n";
  }
  r += "\n";
  if (!folder.stats.times_s.empty()) {
    r += "Reconstruction times (s):";
    for (const auto& [k, v] : folder.stats.times_s) r += " " + k + " " + Fixed(v, 3) + ",";
    r.back() = '.';
    r += "\n\n";
  }
  if (ev) {
    r += ObjectScoreMarkdown(ev->object_meshes);
    r += PlaneScoreMarkdown(ev->planes, &*ds->truth);
    if (ev->texture) {
      const TextureScore& t = *ev->texture;
      r += "## Textures against the true textures\n\n" + TextureFloorMarkdown(t, "this reconstruction");
      r += "| plane | texels | PSNR (dB) | SSIM |\n|---|---|---|---|\n";
      for (const auto& p : t.planes)
        r += "| " + std::to_string(p.plane) + " | " + std::to_string(p.texels) + " | " +
             Under(Fixed(p.psnr_db, 2), p.psnr_db < 28, "the 28 dB floor") + " | " + Under(Fixed(p.ssim, 3), p.ssim < 0.85, "the 0.85 floor") +
             " |\n";
      r += "\n";
    }
  }
  r += FiguresMarkdown(figs, 28.0, 0.85);
  FolderReportResult res;
  res.markdown = out / "report.md", res.html = out / "report.html";
  res.pictures = figs.pictures.size(), res.scored = ev.has_value();
  WriteFileAtomic(res.markdown, r);
  WriteFileAtomic(res.html, MarkdownToHtmlPage(r, "envrecon report: " + recon_dir.filename().string()));
  return res;
}

}  // namespace envrecon::eval
