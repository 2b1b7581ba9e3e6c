// The evaluation of a reconstruction (eval/evaluate.h) and the reference
// experiment (eval/experiment.h), called as a library: analytic pose and
// orientation errors, and a small simulated experiment scored end to end.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "eval/evaluate.h"
#include "eval/experiment.h"
#include "eval/report.h"
#include "recon/base/json_io.h"
#include "recon/io/recon_files.h"
#include "recon/pipeline.h"
#include "sim/simulate_dataset.h"
#include "tests/support/test_support.h"

namespace envrecon {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

using test::kSmallScene;

Eigen::Isometry3d Pose(const Eigen::Vector3d& t, double angle, const Eigen::Vector3d& axis) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  p.translation() = t;
  return p;
}

// Two stations whose dataset poses are off the truth by known amounts.
Dataset TwoStations() {
  Dataset ds;
  ds.truth.emplace();
  for (const char* name : {"a", "b"}) {
    Station st;
    st.name = name;
    ds.stations.push_back(st);
    ds.truth->stations.emplace_back();
  }
  ds.truth->stations[1].world_from_robot = Pose({4, 0, 0}, 0.0, Eigen::Vector3d::UnitZ());
  ds.stations[1].world_from_robot = Pose({4.3, 0.4, 0}, 2 * kDeg, Eigen::Vector3d::UnitZ());
  ds.stations[1].pose_source = PoseSource::kOdometry;
  return ds;
}

// Table I in the report: each stage's count, and the planes dropped on the way.
TEST(Evaluate, TableIShowsEveryStagesCountAndThePlanesDropped) {
  SegmentStats s;
  s.points = 1000, s.initial_planes = 9, s.initial_discarded = 250, s.vicinity_planes = 7, s.occupation_planes = 5;
  s.residual_planes = 2, s.curved_regions = 11, s.edge_on_planes = 3, s.unoccupied_final_planes = 4;
  s.final_planes = 6, s.final_discarded = 120;
  const std::string t = eval::TableIMarkdown(s);
  EXPECT_NE(t.find("| | initial planes | 56 | 9 |"), std::string::npos) << t;
  EXPECT_NE(t.find("| | discarded points | 6510 (40%) | 250 (25.0%) |"), std::string::npos) << t;
  EXPECT_NE(t.find("| | found among the discarded points (ours) | | 2 planes |"), std::string::npos) << t;
  EXPECT_NE(t.find("| | dropped (ours): regions grown on curved surfaces | | 11 |"), std::string::npos) << t;
  EXPECT_NE(t.find("| | ... planes seen edge-on | | 3 |"), std::string::npos) << t;
  EXPECT_NE(t.find("| | ... planes the final moves left too small or too narrow | | 4 |"), std::string::npos) << t;
  EXPECT_NE(t.find("| final result | located planes | 14 | 6 |"), std::string::npos) << t;
}

TEST(Evaluate, PoseErrorsAreTheDistanceAndTheAngleBetween) {
  const eval::PoseError e = eval::PoseDifference(Pose({3, 4, 0}, 0.3, {1, 1, 0}), Pose({0, 0, 0}, 0.0, {0, 0, 1}));
  EXPECT_NEAR(e.translation_m, 5.0, 1e-12);
  EXPECT_NEAR(e.rotation_rad, 0.3, 1e-12);

  const Dataset ds = TwoStations();
  // Not registered: the dataset's poses before and after.
  eval::PoseScore p = eval::ScorePoses(ds, {});
  EXPECT_FALSE(p.registered);
  EXPECT_NEAR(p.worst_before.translation_m, 0.5, 1e-12);
  EXPECT_NEAR(p.worst_before.rotation_rad, 2 * kDeg, 1e-12);
  EXPECT_NEAR(p.worst_after.translation_m, 0.5, 1e-12);
  // Registered onto the truth but for 1 cm and 0.1 deg.
  std::vector<StationPose> reg(2);
  reg[0].name = "a", reg[1].name = "b";
  reg[1].registered = Pose({4, 0.01, 0}, 0.1 * kDeg, Eigen::Vector3d::UnitX());
  p = eval::ScorePoses(ds, reg);
  EXPECT_TRUE(p.registered);
  EXPECT_NEAR(p.stations[1].after.translation_m, 0.01, 1e-12);
  EXPECT_NEAR(p.stations[1].after.rotation_rad, 0.1 * kDeg, 1e-12);
  EXPECT_NEAR(p.stations[1].before.translation_m, 0.5, 1e-12);
  const nlohmann::json j = eval::ToJson(p);
  EXPECT_NEAR(j["max_rotation_error_before_deg"].get<double>(), 2.0, 1e-9);
  EXPECT_EQ(j["stations"][1]["pose_source"], "odometry");
  // A registration of other stations is refused, naming it.
  reg[1].name = "c";
  test::ExpectInputError([&] { eval::ScorePoses(ds, reg); }, "registration.json: station 1 is c");
  reg.pop_back();
  test::ExpectInputError([&] { eval::ScorePoses(ds, reg); }, "registration.json has 1 stations");
}

TEST(Evaluate, PhotographOrientationsAreScoredBeforeAndAfterTheirRefinement) {
  Dataset ds = TwoStations();
  ViewsRecord views;
  for (int k = 0; k < 3; ++k) {
    CameraShot shot;
    shot.file = "images/a_" + std::to_string(k) + ".png";
    ds.stations[0].shots.push_back(shot);
    const Eigen::Isometry3d truth = Pose({0, 0, 1}, 0.4 * k, Eigen::Vector3d::UnitZ());
    ds.truth->stations[0].shots.push_back({truth, 1.0});
    // The poses 0.5 deg off (about x), the refinement 0.1 deg off (about y).
    views.views.push_back({shot.file, truth * Pose({0, 0, 0}, 0.5 * kDeg, Eigen::Vector3d::UnitX()),
                           truth * Pose({0, 0, 0}, 0.1 * kDeg, Eigen::Vector3d::UnitY()), 0.0});
  }
  views.pairs_tried = 2, views.pairs_used = 2, views.views_refined = 3;
  const eval::ViewOrientationScore v = eval::ScoreViewOrientations(ds, views);
  EXPECT_EQ(v.views, 3u);
  EXPECT_NEAR(v.rms_before_deg, 0.5, 1e-9);
  EXPECT_NEAR(v.max_after_deg, 0.1, 1e-9);
  views.views[1].file = "images/other.png";
  test::ExpectInputError([&] { eval::ScoreViewOrientations(ds, views); }, "not the dataset's photograph images/a_1.png");
  views.views.pop_back();
  test::ExpectInputError([&] { eval::ScoreViewOrientations(ds, views); }, "views.json has 2 views");
}

TEST(Evaluate, PerfectLabelsScoreEveryPlaneWithoutError) {
  // The scene's own truth as labels: every scored plane correct, no error.
  const sim::Scene scene = test::SceneFromYaml(kSmallScene);
  sim::SimOptions o;
  o.tilt.steps = 150, o.tilt.step_rad = 0.6 * kDeg, o.camera.enabled = false;
  o.laser.noise_sigma_m = 0, o.laser.systematic_amplitude_m = 0;
  const Dataset ds = sim::Simulate(scene, o, 2).dataset;
  const Cloud cloud = AssembleCloud(ds);
  const std::vector<int32_t> truth = TruthSurfaces(ds);
  const std::vector<Eigen::Vector3d> true_points = TruthPoints(ds, cloud);
  std::vector<int32_t> labels(truth.size(), -1);
  std::vector<Plane> planes;
  for (const PlaneTruth& p : ds.truth->planes) {
    Plane pl;
    pl.normal = p.normal, pl.d = p.d;
    planes.push_back(pl);
  }
  for (size_t i = 0; i < truth.size(); ++i)
    if (truth[i] >= 0 && ds.truth->surfaces[truth[i]].planar) labels[i] = ds.truth->surfaces[truth[i]].plane_id;
  const eval::HooverScore h = eval::ScoreLabelledPoints(*ds.truth, truth, true_points, cloud.points, labels, planes, nullptr, "t");
  EXPECT_EQ(h.true_regions, 2);
  EXPECT_EQ(h.correct, 2);
  EXPECT_LT(h.max_normal_error_rad, 1e-9);
  EXPECT_LT(h.max_offset_error_m, 1e-6);
  EXPECT_EQ(h.free_form_on_planes, 0);
  // Labels that do not fit the truth are refused, naming where.
  labels.pop_back();
  test::ExpectInputError([&] { eval::ScoreLabelledPoints(*ds.truth, truth, true_points, cloud.points, labels, planes, nullptr, "t"); },
                         "t: has");
  labels.push_back(7);
  test::ExpectInputError([&] { eval::ScoreLabelledPoints(*ds.truth, truth, true_points, cloud.points, labels, planes, nullptr, "t"); },
                         "plane label 7 names no plane");
}

TEST(Evaluate, ADatasetReconstructedWrittenAndReadBackIsScoredLikeTheExperiment) {
  const sim::Scene scene = test::SceneFromYaml(kSmallScene);
  eval::ExperimentOptions o;
  o.sim.tilt.steps = 200, o.sim.tilt.step_rad = 0.45 * kDeg;
  o.sim.camera.pans = 4, o.sim.camera.tilts = 1, o.sim.camera.calibration_views = 0;
  o.sim.laser.range_calibration_distances = 0;
  o.seed = 3;
  test::TempDir tmp;
  bool dataset_was_there = false;
  eval::ExperimentHooks hooks;
  hooks.dataset_written = [&](const sim::SimulationRun& s) {
    dataset_was_there = std::filesystem::exists(tmp / "manifest.json") && !std::filesystem::exists(tmp / "recon");
    EXPECT_EQ(s.result.images.size(), 8u);
  };
  const eval::ExperimentResult x = eval::RunExperiment(scene, o, tmp.path(), hooks);
  EXPECT_TRUE(dataset_was_there);
  // The floor and the front wall (the post is free-form), found and textured.
  EXPECT_EQ(x.evaluation.planes.true_regions, 2);
  EXPECT_EQ(x.evaluation.planes.correct, 2);
  EXPECT_LT(x.evaluation.planes.mean_normal_error_rad, 0.5 * kDeg);
  ASSERT_TRUE(x.evaluation.texture);
  ASSERT_FALSE(x.evaluation.texture->planes.empty());  // flat colours here: scored per plane, not pooled
  for (const auto& p : x.evaluation.texture->planes) EXPECT_GT(p.psnr_db, 20.0) << "plane " << p.plane;
  ASSERT_TRUE(x.evaluation.mosaic);
  EXPECT_GT(x.evaluation.mosaic->pairs.size(), 0u);
  // What was written is what was returned.
  EXPECT_EQ(ReadJsonFile(tmp / "metrics.json"), x.metrics);
  for (const char* key : {"planes", "poses", "scan", "simulation", "table_i", "texture", "mosaic", "mosaic_8_parameter"})
    EXPECT_TRUE(x.metrics.contains(key)) << key;
  // The post (the free-form object): its mesh scored against the true
  // cylinder. This rig's photographs look away from it (down and back), so
  // it has no texture: its model part is untextured and no view scores it.
  ASSERT_EQ(x.object_scores.size(), 1u);
  EXPECT_EQ(x.object_scores[0].name, "post");
  EXPECT_GT(x.object_scores[0].triangles, 100);
  EXPECT_GT(x.object_scores[0].f_2cm, 0.9);
  ASSERT_TRUE(x.metrics["objects"].contains("meshes"));
  EXPECT_TRUE(x.figures.object_views.empty());
  const std::vector<ModelObject> parts = ParseObjectMeshesJson(test::ReadFile(tmp / "recon/object_meshes.json"), "object_meshes.json");
  ASSERT_FALSE(parts.empty());
  for (const ModelObject& p : parts) EXPECT_TRUE(p.corner_st.empty()) << p.name;
  const std::string report = test::ReadFile(tmp / "report.md");
  EXPECT_NE(report.find("## Planes: the paper's Table I"), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(tmp / "report" / "plane_0.png"));
  // Every floor says whether this run meets it; a value under its floor is marked where it stands.
  EXPECT_NE(report.find("| at least 95% (met) |"), std::string::npos) << report;  // 2 of 2 planes
  for (const auto& p : x.evaluation.texture->planes) {
    char v[32];
    std::snprintf(v, sizeof v, "%.2f", p.psnr_db);
    const bool marked = report.find("**" + std::string(v) + "** (under the 28 dB floor)") != std::string::npos;
    EXPECT_EQ(marked, p.psnr_db < 28) << "plane " << p.plane << " at " << v << " dB";
  }

  // `envrecon evaluate`'s path: the folder read back, its textures from
  // their files (8 bits), the photographs and the dataset from its folder
  // (its text files give the shots' angles to the last digit or two). The
  // planes score the same; the mosaics to the digits the files keep, the
  // textures within their quantisation.
  const Dataset ds = ReadDataset(tmp.path());
  const ReconFolder folder = ReadReconstruction(tmp / "recon");
  const std::vector<PlaneTexture> textures = ReadTextures(folder);
  size_t seen = 0;
  for (const PlaneTexture& t : x.reconstruction.textures->planes) seen += t.texels_seen > 0;
  EXPECT_EQ(textures.size(), seen);
  const eval::Evaluation e = eval::Evaluate(ds, folder, textures, &scene,
                                            [&](const std::string& f) { return ReadImage8(tmp / f); }, {o.seed});
  EXPECT_EQ(eval::ToJson(e.planes), x.metrics["planes"]);
  ASSERT_EQ(e.mosaic->pairs.size(), x.evaluation.mosaic->pairs.size());
  EXPECT_EQ(e.mosaic->failed, x.evaluation.mosaic->failed);
  EXPECT_NEAR(e.mosaic->rms_px, x.evaluation.mosaic->rms_px, 1e-6);
  ASSERT_EQ(e.texture->planes.size(), x.evaluation.texture->planes.size());
  // 8 bits add at most about their own error, (1/255)^2 / 12 per channel,
  // times the brightness scale squared, to the mean squared error.
  const double q2 = std::pow(e.texture->scale / 255.0, 2) / 12.0;
  for (size_t k = 0; k < e.texture->planes.size(); ++k) {
    const double mse_files = std::pow(10.0, -e.texture->planes[k].psnr_db / 10);
    const double mse_memory = std::pow(10.0, -x.evaluation.texture->planes[k].psnr_db / 10);
    EXPECT_NEAR(mse_files, mse_memory, 2 * q2) << "plane " << e.texture->planes[k].plane;
  }
  // Textures without the scene they are scored against are refused.
  test::ExpectInputError([&] { eval::Evaluate(ds, folder, textures, nullptr, {}); }, "no scene");
  // A dataset without ground truth cannot be scored.
  Dataset no_truth = ds;
  no_truth.truth.reset();
  test::ExpectInputError([&] { eval::ScoreDatasetPlanes(no_truth, folder); }, "no ground truth");
}

}  // namespace
}  // namespace envrecon
