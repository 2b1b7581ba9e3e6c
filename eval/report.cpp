#include "eval/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <optional>

#include "recon/base/version.h"
#include "recon/data/range_word.h"
#include "recon/io/image_io.h"

namespace envrecon::eval {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr double kDegPerRad = 180.0 / std::numbers::pi;

std::string Pct(double num, double den) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f%%", den > 0 ? 100.0 * num / den : 0.0);
  return buf;
}

}  // namespace

std::string Fixed(double v, int digits) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

// A floor's cell: the floor, and whether this run meets it, marked where it does not.
std::string ObjectScoreMarkdown(const std::vector<ObjectMeshScore>& scores) {
  if (scores.empty()) return "";
  std::string r = "Each free-form object's mesh (its points triangulated on the sphere of the station that saw it best: "
                  "recon/geometry/object_mesh.h) against its true surface: accuracy (mesh to truth) and completeness (the surface the beams "
                  "reached, to the mesh), medians, and the F-score at 1 and 2 cm (Knapitsch et al. 2017). Floors, for every object a station "
                  "sees with at least 500 returns: F at 2 cm at least 0.90, at 1 cm at least 0.75. Returns the grouping put on planes "
                  "are not the object's any more: its mesh cannot cover them.\n\n";
  r += "| true object | returns (most from one station) | on planes | triangles | accuracy, mm | completeness, mm | F at 1 cm | F at 2 cm |\n";
  r += "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n";
  for (const ObjectMeshScore& s : scores) {
    const bool floored = s.Floored();
    r += "| " + s.name + " | " + std::to_string(s.returns) + " (" + std::to_string(s.most_from_one_station) + ") | " +
         Fixed(s.returns > 0 ? 100.0 * static_cast<double>(s.on_planes) / static_cast<double>(s.returns) : 0.0, 1) + "% | " +
         std::to_string(s.triangles) + " | " + Fixed(s.accuracy_median_m * 1000, 1) + " | " + Fixed(s.completeness_median_m * 1000, 1) +
         " | " + Under(Fixed(s.f_1cm, 3), floored && s.f_1cm < ObjectMeshScore::kFloorF1cm, "0.75") + " | " +
         Under(Fixed(s.f_2cm, 3), floored && s.f_2cm < ObjectMeshScore::kFloorF2cm, "0.90") +
         " |\n";
  }
  return r + "\n";
}

std::string TextureFloorMarkdown(const TextureScore& t, const std::string& column) {
  std::string r = "| | " + column + " | floor |\n|---|---|---|\n";
  if (t.texels == 0)
    return r + "| PSNR and SSIM, textured walls, floor and ceiling | no textured true plane under the model's textures (a scene of plain "
               "colours has none; each plane is scored below) | at least 28 dB and 0.85 (nothing to score) |\n\n";
  r += "| PSNR, textured walls, floor and ceiling | " + Fixed(t.psnr_db, 2) + " dB over " + std::to_string(t.texels) + " texels | " +
       Floor(t.psnr_db >= 28, "at least 28 dB") + " |\n";
  return r + "| SSIM, the same | " + Fixed(t.ssim, 3) + " | " + Floor(t.ssim >= 0.85, "at least 0.85") + " |\n\n";
}

std::string Floor(bool met, const std::string& floor) { return floor + (met ? " (met)" : " (**NOT MET**)"); }
// A value under its floor, marked in place (the tables of single planes).
std::string Under(const std::string& value, bool under, const std::string& floor) {
  return under ? "**" + value + "** (under " + floor + ")" : value;
}

std::string TableIMarkdown(const SegmentStats& ts) {
  const double pts = static_cast<double>(std::max<long long>(1, ts.points));
  std::string r;
  r += "## Planes: the paper's Table I\n\n";
  r += "| stage | parameter | the paper | this run |\n|---|---|---|---|\n";
  r += "| initial | scene points | 32400 | " + std::to_string(ts.points) + " |\n";
  r += "| | initial planes | 56 | " + std::to_string(ts.initial_planes) + " |\n";
  r += "| | discarded points | 6510 (40%) | " + std::to_string(ts.initial_discarded) + " (" + Pct(double(ts.initial_discarded), pts) + ") |\n";
  r += "| simplification | vicinity | 18 planes | " + std::to_string(ts.vicinity_planes) + " planes |\n";
  r += "| | occupation | 15 planes | " + std::to_string(ts.occupation_planes) + " planes |\n";
  r += "| | found among the discarded points (ours) | | " + std::to_string(ts.residual_planes) + " planes |\n";
  r += "| | dropped (ours): regions grown on curved surfaces | | " + std::to_string(ts.curved_regions) + " |\n";
  r += "| | ... planes seen edge-on | | " + std::to_string(ts.edge_on_planes) + " |\n";
  r += "| | ... planes the final moves left too small or too narrow | | " + std::to_string(ts.unoccupied_final_planes) + " |\n";
  r += "| final result | located planes | 14 | " + std::to_string(ts.final_planes) + " |\n";
  r += "| | discarded points | 4120 (25.4%) | " + std::to_string(ts.final_discarded) + " (" + Pct(double(ts.final_discarded), pts) + ") |\n\n";
  return r;
}

std::string PlaneScoreMarkdown(const HooverScore& score, const GroundTruth* gt) {
  std::string r;
  r += "## Planes against the ground truth (Hoover et al. 1996, T = " + Fixed(score.tolerance, 1) + ")\n\n";
  r += "| | this run | the paper | floor |\n|---|---|---|---|\n";
  r += "| true planes with at least " + std::to_string(score.min_true_points) + " returns | " + std::to_string(score.true_regions) + " | 18 in the scene | |\n";
  r += "| correctly detected | " + std::to_string(score.correct) + " (" + Pct(score.correct, score.true_regions) + ") | about 80% located | " + Floor(score.correct >= 0.95 * score.true_regions, "at least 95%") + " |\n";
  r += "| over- / under-segmented, missed, noise | " + std::to_string(score.over) + " / " + std::to_string(score.under) + ", " +
       std::to_string(score.missed) + ", " + std::to_string(score.noise) + " | | |\n";
  r += "| mean normal error | " + Fixed(score.mean_normal_error_rad * kDegPerRad, 3) + " deg (max " + Fixed(score.max_normal_error_rad * kDegPerRad, 3) + ") | | " + Floor(score.mean_normal_error_rad * kDegPerRad <= 0.5, "at most 0.5 deg") + " |\n";
  r += "| mean offset error | " + Fixed(score.mean_offset_error_m * 1000, 1) + " mm (max " + Fixed(score.max_offset_error_m * 1000, 1) + ") | | " + Floor(score.mean_offset_error_m <= 0.010, "at most 10 mm") + " |\n";
  r += "| mean dimension error (true extents of the pieces seen whole) | " + Fixed(score.mean_dimension_error_m * 1000, 1) + " mm (max " + Fixed(score.max_dimension_error_m * 1000, 1) + ") | under 4 cm | " + Floor(score.mean_dimension_error_m <= 0.020, "at most 20 mm") + " |\n";
  r += "| returns on true planes discarded | " + Pct(double(score.on_true_planes_discarded), double(score.on_true_planes)) + " | | " +
       Floor(double(score.on_true_planes_discarded) <= 0.10 * double(score.on_true_planes), "at most 10%") + " |\n";
  r += "| free-form returns put on planes | " + Pct(double(score.free_form_on_planes), double(score.free_form)) + " | | " +
       Floor(double(score.free_form_on_planes) <= 0.10 * double(score.free_form), "at most 10%") + " |\n\n";
  // Each plane found against its true plane; a value over the floor of the
  // mean (or, for the dimensions, over the paper's 4 cm) marked where it stands.
  if (!score.matches.empty()) {
    auto over = [](const std::string& v, bool is_over, const std::string& floor) {
      return is_over ? "**" + v + " (over " + floor + ")**" : v;
    };
    r += "| plane | true plane | returns (true, found, shared) | normal error (deg) | offset error (mm) | dimension error (mm) |\n"
         "|---|---|---|---|---|---|\n";
    std::vector<PlaneMatch> m = score.matches;
    std::sort(m.begin(), m.end(), [](const PlaneMatch& a, const PlaneMatch& b) { return a.est_plane < b.est_plane; });
    for (const PlaneMatch& p : m) {
      const std::string name = gt && p.true_plane >= 0 && static_cast<size_t>(p.true_plane) < gt->planes.size() ? gt->planes[p.true_plane].name
                                                                                                             : std::to_string(p.true_plane);
      r += "| " + std::to_string(p.est_plane) + " | " + name + " | " + std::to_string(p.true_points) + ", " + std::to_string(p.est_points) + ", " +
           std::to_string(p.overlap) + " | " + over(Fixed(p.normal_error_rad * kDegPerRad, 3), p.normal_error_rad * kDegPerRad > 0.5, "0.5 deg") +
           " | " + over(Fixed(p.offset_error_m * 1000, 1), p.offset_error_m > 0.010, "10 mm") + " | " +
           (p.dimension_error_m < 0 ? std::string("not measured")
                                    : over(Fixed(p.dimension_error_m * 1000, 1), p.dimension_error_m > 0.040, "the paper's 4 cm") +
                                          " (" + std::to_string(p.dimensions_measured) + " extents)") +
           " |\n";
    }
    r += "\n";
  }
  return r;
}

std::string ExperimentReport(const sim::Scene& scene, const ExperimentOptions& o, const ExperimentResult& x,
                             const std::string& utc) {
  const Dataset& ds = x.simulation.result.dataset;
  const sim::SimStats& s = x.simulation.result.stats;
  const ScanMetrics& m = x.scan;
  const Reconstruction& rec = x.reconstruction;
  const HooverScore& score = x.evaluation.planes;
  const json& metrics = x.metrics;
  const std::optional<MosaicScore>& mosaic = x.evaluation.mosaic;
  const std::optional<MosaicScore>& mosaic8 = x.evaluation.mosaic_8_parameter;
  const std::optional<TextureScore>& tex_score = x.evaluation.texture;
  const GroundTruth& gt = *ds.truth;
  // Returns per true plane, to say which planes the sweep really saw.
  std::vector<long long> per_plane(gt.planes.size(), 0);
  long long free_form = 0;
  for (size_t st = 0; st < ds.stations.size(); ++st)
    for (size_t k = 0; k < ds.stations[st].lines.size(); ++k)
      for (size_t j = 0; j < ds.stations[st].lines[k].raw.size(); ++j) {
        const int sid = gt.stations[st].lines[k].surface[j];
        if (sid < 0 || !DecodeRange(ds.stations[st].lines[k].raw[j], ds.rig.scanner.units).valid) continue;
        if (gt.surfaces[sid].planar) ++per_plane[gt.surfaces[sid].plane_id];
        else ++free_form;
      }
  int seen300 = 0;
  for (long long c : per_plane) seen300 += c >= 300;
  std::string r;
  r += "# envrecon run: " + scene.name + "\n\n";
  r += "Seed " + std::to_string(o.seed) + ", envrecon " + Version() + " (" + GitCommit() + "), " + utc +
       ". Effective configuration, seed and versions: `run.json`; numbers: `metrics.json`; dataset: this folder (`manifest.json`).\n\n";
  r += "## Acquisition\n\n";
  r += "| | this run | the paper (section IV) |\n|---|---|---|\n";
  r += "| stations | " + std::to_string(ds.stations.size()) + " (" + Fixed((ds.stations.back().world_from_robot.translation() - ds.stations.front().world_from_robot.translation()).norm(), 2) + " m apart) | 2 (4 m apart) |\n";
  r += "| tilt steps per sweep | " + std::to_string(o.sim.tilt.steps) + " x " + Fixed(o.sim.tilt.step_rad * 180 / std::numbers::pi, 3) + " deg | 1000 x 0.09 deg |\n";
  r += "| beams per line | " + std::to_string(ds.rig.scanner.Beams()) + " (" + Fixed(ds.rig.scanner.fov_rad * 180 / std::numbers::pi, 0) + " deg, " + Fixed(ds.rig.scanner.resolution_rad * 180 / std::numbers::pi, 2) + " deg, " + ToString(ds.rig.scanner.units) + ") | 180 deg field of view |\n";
  r += "| returns | " + std::to_string(m.returns) + " of " + std::to_string(m.beams) + " beams (" + Pct(double(m.returns), double(m.beams)) + ") | 32400 scene points |\n";
  r += "| true planes in the scene | " + std::to_string(gt.planes.size()) + ", " + std::to_string(seen300) + " with at least 300 returns | 18 planes |\n";
  r += "| returns on free-form objects | " + std::to_string(free_form) + " | (fire extinguisher) |\n\n";
  r += "Beams without a valid range: " + std::to_string(s.no_hit) + " hit nothing, " + std::to_string(s.over_range) +
       " beyond the " + ToString(ds.rig.scanner.units) + "-mode maximum, " + std::to_string(s.weak) + " too weak an echo, " +
       std::to_string(s.grazing) + " grazing, " + std::to_string(s.too_close) + " too close, " + std::to_string(s.random_dropouts) + " random.\n\n";
  r += "## Range accuracy against the ground truth\n\n";
  r += "Over the " + std::to_string(m.returns - m.mixed_returns) + " returns that are not mixed pixels: mean error " +
       Fixed(m.range_error_mean_m * 1000, 2) + " mm, sigma " + Fixed(m.range_error_sigma_m * 1000, 2) + " mm, largest " +
       Fixed(m.range_error_max_abs_m * 1000, 1) + " mm (model: " + Fixed(o.sim.laser.noise_sigma_m * 1000, 1) +
       " mm random, up to " + Fixed(o.sim.laser.systematic_amplitude_m * 1000, 1) + " mm systematic, " +
       ToString(ds.rig.scanner.units) + " quantisation). " + std::to_string(m.mixed_returns) +
       " returns are mixed pixels at depth edges; " + std::to_string(m.flagged_returns) + " carry field flag bits.\n\n";
  r += "## Timing\n\n";
  r += "Ray casting " + Fixed(s.cast_wall_s, 3) + " s wall on " + std::to_string(s.threads) + " threads for " +
       std::to_string(s.rays) + " rays (" + Fixed(s.cast_cpu_s > 0 ? s.rays / s.cast_cpu_s / 1e6 : 0, 2) +
       " M rays/s per core); whole simulation " + Fixed(s.total_wall_s, 3) + " s. The report's pictures (rendered with OSMesa) took " +
       Fixed(x.figures_s, 2) + " s.\n\n";
  const SegmentStats& ts = rec.segmentation.stats;
  r += TableIMarkdown(ts);
  {
    const ObjectStats& os = rec.objects.stats;
    r += "Free-form objects (the returns on no plane, clustered on the scan grid: recon/geometry/objects.h): " +
         std::to_string(rec.objects.objects.size()) + " objects of " + std::to_string(os.in_objects) + " returns, in `recon/objects.json`; of the " +
         std::to_string(os.free_returns) + " returns on no plane " + std::to_string(os.left_out) + " were left out (isolated returns, mixed pixels) and " +
         std::to_string(os.in_small_clusters) + " were in " + std::to_string(os.small_clusters) + " clusters of fewer than " +
         std::to_string(o.recon.objects.min_returns) + " returns" +
         (os.part_planes > 0 ? "; " + std::to_string(os.part_planes) + " small planes (" + std::to_string(os.in_part_planes) +
                                   " returns) were the objects' flat parts and went to them"
                             : std::string()) +
         ".\n\n";
    r += ObjectScoreMarkdown(x.object_scores);
  }
  r += PlaneScoreMarkdown(score, &gt);
  r += "Reconstruction timing: assembly " + Fixed(rec.times.assemble_s, 3) + " s, normals " + Fixed(rec.times.normals_s, 3) +
       " s, grouping " + Fixed(rec.times.segment_s, 3) + " s (growing " + Fixed(ts.grow_s, 3) + ", vicinity " + Fixed(ts.vicinity_s, 3) +
       ", occupation " + Fixed(ts.occupation_s, 3) + ", among the discarded " + Fixed(ts.residual_s, 3) + ", final " + Fixed(ts.final_s, 3) + "), regions and contours " +
       Fixed(rec.times.regions_s, 3) + " s, writing " + Fixed(x.recon_write_s, 3) +
       " s. Outputs: `recon/labels.ply`, `recon/planes.json` (planes with their region polygons), `recon/model.wrl` "
       "(VRML 2.0), `recon/model.obj` (with `model.mtl`), `recon/stats.json`.\n\n";
  if (metrics.contains("range_calibration")) {
    const json& rc = metrics["range_calibration"];
    r += "## Scanner range calibration against the device's true systematic error\n\n";
    r += "Before the sweeps the scanner stood level in front of a flat wall at " + std::to_string(rc["distances_m"].size()) +
         " known distances (0.5 to " + Fixed(rc["distances_m"].back().get<double>(), 1) + " m, " +
         std::to_string(rc["lines_per_distance"].get<int>()) + " scan lines each); the bias (measured minus true range) was fitted as a "
         "piecewise-linear curve of range and the reconstruction corrects every range by it (recon/range_calib.h). "
         "Without it (`--set laser.range_calibration_distances=0`) each station's cloud is stretched about its own origin by the "
         "device's range-dependent error and registration cannot tell that from the distance between stations "
         "(docs/registration.md).\n\n";
    r += "| | this run |\n|---|---|\n";
    r += "| true systematic error, largest | " + Fixed(1000 * rc["true_bias_max_abs_m"].get<double>(), 1) + " mm |\n";
    r += "| fitted curve against it, RMS (largest) | " + Fixed(1000 * rc["bias_error_rms_m"].get<double>(), 2) + " mm (" +
         Fixed(1000 * rc["bias_error_max_abs_m"].get<double>(), 2) + " mm) over " +
         Fixed(rc["covered_range_m"][0].get<double>(), 2) + " to " + Fixed(rc["covered_range_m"][1].get<double>(), 2) + " m |\n";
    r += "| residual of the returns about the curve | " + Fixed(1000 * rc["residual_rms_m"].get<double>(), 2) + " mm RMS over " +
         std::to_string(rc["samples"].get<size_t>()) + " returns |\n\n";
  }
  if (metrics.contains("camera_calibration") && metrics["camera_calibration"].contains("views_used")) {
    const json& cc = metrics["camera_calibration"];
    r += "## Camera calibration against the true camera\n\n";
    r += "The rig's webcam calibrated (Zhang's planar method) from " + std::to_string(cc["views_used"].get<int>()) +
         " rendered photographs of a 9 x 6 chessboard; the texturing uses the calibrated camera.\n\n";
    r += "| | error | floor |\n|---|---|---|\n";
    r += "| fx, fy | " + Fixed(100 * cc["fx_relative_error"].get<double>(), 3) + "%, " + Fixed(100 * cc["fy_relative_error"].get<double>(), 3) +
         "% | " + Floor(std::abs(cc["fx_relative_error"].get<double>()) <= 0.003 && std::abs(cc["fy_relative_error"].get<double>()) <= 0.003, "within 0.3%") + " |\n";
    r += "| principal point | (" + Fixed(cc["cx_error_px"].get<double>(), 3) + ", " + Fixed(cc["cy_error_px"].get<double>(), 3) +
         ") px | " + Floor(std::abs(cc["cx_error_px"].get<double>()) <= 1 && std::abs(cc["cy_error_px"].get<double>()) <= 1, "within 1 px") + " |\n";
    r += "| k1, k2 | " + Fixed(cc["k1_error"].get<double>(), 4) + ", " + Fixed(cc["k2_error"].get<double>(), 4) + " | |\n";
    r += "| reprojection RMS | " + Fixed(cc["reprojection_rms_px"].get<double>(), 3) + " px | " +
         Floor(cc["reprojection_rms_px"].get<double>() <= 0.3, "at most 0.3 px") + " |\n\n";
  }
  if (mosaic && mosaic8) {
    r += "## Mosaic registration against the true homographies\n\n";
    r += "Neighbouring photographs of each tilt row (" + std::to_string(mosaic->pairs.size()) +
         " pairs): a 4-point homography from corners placed up to 3 px off (the paper's manual step), refined by "
         "Levenberg-Marquardt on the luminance error (eq. 11-13), against the homography of the true poses. A pair whose "
         "result is too uncertain (too little texture) is refused.\n\n";
    r += "| model | pairs accepted | RMS, accepted pairs | RMS, every pair | floor |\n|---|---|---|---|---|\n";
    for (const auto* ms : {&*mosaic, &*mosaic8})
      r += std::string(ms == &*mosaic ? "| camera turn K R K^-1, 3 angles" : "| 8-parameter homography (the paper's)") + " | " +
           std::to_string(ms->pairs.size() - static_cast<size_t>(ms->failed)) + " of " + std::to_string(ms->pairs.size()) + " | " +
           Fixed(ms->rms_px, 3) + " px | " + Fixed(ms->all_rms_px, 3) + " px | " + Floor(ms->rms_px <= 0.3, "at most 0.3 px (accepted pairs)") + " |\n";
    r += "\n";
  }
  if (tex_score) {
    const TextureResult& tr = *rec.textures;
    size_t frames = 0;
    for (const Station& st : ds.stations) frames += st.shots.size();
    r += "## Textures against the true textures\n\n";
    r += std::to_string(frames) + " photographs (" + std::to_string(o.sim.camera.camera.width) + " x " +
         std::to_string(o.sim.camera.camera.height) + ", " + std::to_string(o.sim.camera.pans) + " pans x " +
         std::to_string(o.sim.camera.tilts) + " tilts per station), rendered in " + Fixed(x.simulation.result.render_wall_s, 2) +
         " s; textures at " + Fixed(o.recon.texture.pixels_per_m, 0) + " texels/m, gain-compensated over " +
         std::to_string(tr.overlap_pairs) + " overlapping pairs and blended (eq. 14) in " + Fixed(tr.seconds, 2) +
         " s. One brightness scale for the whole model: " + Fixed(tex_score->scale, 3) + ".\n\n";
    r += TextureFloorMarkdown(*tex_score, "this run");
    if (metrics.contains("view_orientations")) {
      const json& vo = metrics["view_orientations"];
      r += "Before texturing, the photographs' orientations were refined by aligning neighbouring photographs (the camera-turn "
           "model, " + std::to_string(vo["pairs_used"].get<int>()) + " of " + std::to_string(vo["pairs_tried"].get<int>()) +
           " pairs accepted, " + std::to_string(vo["views_refined"].get<int>()) + " of " + std::to_string(vo["views"].get<size_t>()) +
           " photographs refined): orientation error against the true cameras " + Fixed(vo["rms_error_before_deg"].get<double>(), 3) +
           " deg RMS (worst " + Fixed(vo["max_error_before_deg"].get<double>(), 3) + ") from the poses, " +
           Fixed(vo["rms_error_after_deg"].get<double>(), 3) + " deg RMS (worst " + Fixed(vo["max_error_after_deg"].get<double>(), 3) +
           ") refined (simulated pointing error of the pan-tilt unit: " +
           Fixed(o.sim.camera.pointing_error_rad * kDegPerRad, 2) + " deg, 1 sigma).\n\n";
    }
    r += "| plane | true plane | texels | PSNR (dB) | SSIM | recovered (left), true (right) |\n|---|---|---|---|---|---|\n";
    for (const auto& p : tex_score->planes)
      r += "| " + std::to_string(p.plane) + " | " + gt.planes[p.true_plane].name + (p.true_textured ? "" : " (flat colour)") + " | " +
           std::to_string(p.texels) + " | " + Under(Fixed(p.psnr_db, 2), p.psnr_db < 28, "the 28 dB floor") + " | " +
           Under(Fixed(p.ssim, 3), p.ssim < 0.85, "the 0.85 floor") + " | ![plane " + std::to_string(p.plane) +
           "](report/plane_" + std::to_string(p.plane) + ".png) |\n";
    r += "\nTextured model: `recon/model.wrl` (ImageTexture), `recon/model.obj` (map_Kd), textures in `recon/textures/`.\n\n";
  }
  return r;
}

void WriteTexturePictures(const TextureScore& score, const std::vector<PlaneTexture>& textures, const fs::path& dir) {
  fs::create_directories(dir);
  for (const auto& p : score.planes) {
    const PlaneTexture* t = nullptr;
    for (const auto& q : textures)
      if (q.plane == p.plane) t = &q;
    if (!t) continue;
    const int w = t->rgb.width, h = t->rgb.height, gap = 8;
    Image8 pic(2 * w + gap, h, 3, 255);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (int k = 0; k < 3; ++k) {
          const bool seen = t->mask.at(x, y) != 0;
          pic.at(x, y, k) = seen ? static_cast<uint8_t>(std::lround(std::clamp(score.scale * t->rgb.at(x, y, k), 0.0, 1.0) * 255)) : 0;
          pic.at(w + gap + x, y, k) = seen ? static_cast<uint8_t>(std::lround(std::clamp(p.truth.at(x, y, k), 0.0f, 1.0f) * 255)) : 0;
        }
    WriteImage(dir / ("plane_" + std::to_string(p.plane) + ".png"), pic);
  }
}

}  // namespace envrecon::eval
