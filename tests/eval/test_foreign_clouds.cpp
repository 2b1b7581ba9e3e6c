// Clouds that are not ours: sensors other than the tilting SICK (a depth
// camera, a terrestrial laser scanner), a scene other than the corridor
// (scenes/office_room.yaml), files written the way other tools write them
// (an organised binary_compressed PCD, an unorganised binary PLY in shuffled
// order), read and reconstructed by the library as `envrecon reconstruct`
// does (envrecon::Reconstruct of the file), and held to the geometry floors
// of the corridor.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdio>
#include <numbers>
#include <numeric>
#include <random>

#include "eval/evaluate.h"
#include "recon/pipeline.h"
#include "sim/range_sensors.h"
#include "sim/scene_generate.h"
#include "sim/scene_io.h"
#include "tests/support/foreign_clouds.h"
#include "tests/support/test_support.h"

namespace envrecon {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// A cloud file reconstructed as `envrecon reconstruct FILE` reconstructs it.
Reconstruction ReconstructFile(const std::filesystem::path& file) {
  Reconstruction r = Reconstruct(file, ReconOptions{});
  EXPECT_TRUE(r.success) << file << ": " << r.message;
  return r;
}

// The valid returns of range images, in file order, with their truth.
struct Truth {
  std::vector<Eigen::Vector3d> points, true_points;
  std::vector<int32_t> surface;
  void Add(const sim::RangeImage& img, const std::vector<size_t>& order) {
    for (size_t k : order) {
      if (!img.points[k].allFinite()) continue;
      points.push_back(img.points[k]);
      true_points.push_back(img.true_points[k]);
      surface.push_back(img.surface[k]);
    }
  }
};

// One line of scores; the planes missed and the worst dimensions by name.
void PrintScore(const eval::HooverScore& h, const GroundTruth* gt = nullptr) {
  std::printf("scored %d correct %d normal %.3f deg offset %.1f mm dimension %.1f mm discarded %.1f%% free-form on planes %.1f%% missed:",
              h.true_regions, h.correct, h.mean_normal_error_rad / kDeg, h.mean_offset_error_m * 1e3,
              h.mean_dimension_error_m * 1e3, 100.0 * h.on_true_planes_discarded / std::max<long long>(1, h.on_true_planes),
              100.0 * h.free_form_on_planes / std::max<long long>(1, h.free_form));
  for (int m : h.missed_planes) gt ? std::printf(" %s", gt->planes[m].name.c_str()) : std::printf(" %d", m);
  if (gt)
    for (const auto& m : h.matches)
      if (m.dimension_error_m > 0.02) std::printf(" [%s %.0f mm]", gt->planes[m.true_plane].name.c_str(), m.dimension_error_m * 1e3);
  std::printf("\n");
}

// The corridor's floors (issue: geometry), on a cloud reconstructed by the
// library; `min_located` the fraction of planes correctly detected (the floor:
// 0.95).
void ExpectGeometryFloors(const eval::HooverScore& h, int min_scored, double min_located = 0.95,
                          const GroundTruth* gt = nullptr) {
  PrintScore(h, gt);
  EXPECT_GE(h.true_regions, min_scored);
  EXPECT_GE(h.correct, min_located * h.true_regions) << h.correct << " of " << h.true_regions << " planes correct; over "
                                               << h.over << ", under " << h.under << ", missed " << h.missed;
  EXPECT_LE(h.mean_normal_error_rad, 0.5 * kDeg);
  EXPECT_LE(h.mean_offset_error_m, 0.01);
  EXPECT_GE(h.mean_dimension_error_m, 0.0);  // measured
  EXPECT_LE(h.mean_dimension_error_m, 0.02);
  EXPECT_LE(static_cast<double>(h.on_true_planes_discarded) / h.on_true_planes, 0.10);
  ASSERT_GT(h.free_form, 0);
  EXPECT_LE(static_cast<double>(h.free_form_on_planes) / h.free_form, 0.10);
}

TEST(ForeignClouds, AnOrganisedDepthCameraPcdOfAnOfficeMeetsTheGeometryFloors) {
  const sim::Scene scene = sim::LoadScene(std::string(ENVRECON_SOURCE_DIR) + "/scenes/office_room.yaml");
  const GroundTruth gt = sim::SceneGroundTruth(scene);
  // From the south-east corner toward the cabinet and the west wall; the
  // views chosen by rule are the next test.
  const Eigen::Vector3d eye(5.4, 0.5, 1.5);
  const sim::RangeImage img = sim::RenderDepthCamera(scene, test::LookAt(eye, {1.5, 3.5, 0.9}), {}, 11);
  std::vector<size_t> order(img.points.size());
  std::iota(order.begin(), order.end(), 0);
  Truth t;
  t.Add(img, order);
  test::TempDir tmp;
  test::WriteFile(tmp / "office.pcd", test::PcdOfGrid(img.rows, img.cols, img.points, "binary_compressed", eye));
  const Reconstruction r = ReconstructFile(tmp / "office.pcd");
  const std::vector<Eigen::Vector3d> views(t.points.size(), eye);
  const eval::HooverScore h = eval::ScoreReconstruction(gt, t.surface, t.true_points, r, &views);
  ExpectGeometryFloors(h, 5);
}

// Scores of several clouds taken together: the planes of every view count
// once per view, the means are over every correct detection.
struct Pooled {
  eval::HooverScore all;
  double normal_sum = 0, offset_sum = 0, dimension_sum = 0;
  int dimensions = 0;
  void Add(const eval::HooverScore& h) {
    all.true_regions += h.true_regions, all.correct += h.correct, all.over += h.over, all.under += h.under;
    all.missed += h.missed;
    all.missed_planes.insert(all.missed_planes.end(), h.missed_planes.begin(), h.missed_planes.end());
    all.on_true_planes += h.on_true_planes, all.on_true_planes_discarded += h.on_true_planes_discarded;
    all.free_form += h.free_form, all.free_form_on_planes += h.free_form_on_planes;
    for (const auto& m : h.matches) {
      all.matches.push_back(m);
      normal_sum += m.normal_error_rad, offset_sum += m.offset_error_m;
      if (m.dimensions_measured > 0) dimension_sum += m.dimension_error_m, ++dimensions;
    }
    const size_t n = std::max<size_t>(1, all.matches.size());
    all.mean_normal_error_rad = normal_sum / n, all.mean_offset_error_m = offset_sum / n;
    all.mean_dimension_error_m = dimensions ? dimension_sum / dimensions : -1;
  }
};

// Depth-camera views of the office from places chosen by rule, not by their
// scores: from 0.4 m inside each corner toward the room's centre, from the
// middle of each wall toward the middle of the wall across, and from each of
// the scene's two stations along its heading; the camera 1.5 m high (a
// person holding it), looking at 1 m. Each view is its own organised PCD,
// reconstructed on its own, and the views are scored together.
//
// 67 of the 69 planes are found (97.1%). Still missed: the pillar's south
// face seen at 88 deg incidence (3 pixels wide, its returns spread half a
// metre along the rays), and the glass as a strip 4 to 8 pixels wide at one
// view's border beside the reveal, which takes half of it.
TEST(ForeignClouds, DepthCameraViewsFromAroundAnOfficeMeetTheGeometryFloors) {
  const sim::Scene scene = sim::LoadScene(std::string(ENVRECON_SOURCE_DIR) + "/scenes/office_room.yaml");
  const GroundTruth gt = sim::SceneGroundTruth(scene);
  const double X = 6.0, Y = 4.5, in = 0.4, h = 1.5, look = 1.0;
  const Eigen::Vector3d centre(X / 2, Y / 2, look);
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> views;  // eye, target
  for (double x : {in, X - in})
    for (double y : {in, Y - in}) views.push_back({{x, y, h}, centre});
  views.push_back({{X / 2, in, h}, {X / 2, Y, look}});
  views.push_back({{X / 2, Y - in, h}, {X / 2, 0, look}});
  views.push_back({{in, Y / 2, h}, {X, Y / 2, look}});
  views.push_back({{X - in, Y / 2, h}, {0, Y / 2, look}});
  for (const auto& st : scene.stations) {
    const Eigen::Vector3d p = st.world_from_robot.translation() + Eigen::Vector3d(0, 0, h);
    const Eigen::Vector3d ahead = st.world_from_robot.linear().col(0);
    views.push_back({p, p + 3.0 * ahead + Eigen::Vector3d(0, 0, look - h)});
  }
  Pooled pooled;
  test::TempDir tmp;
  for (size_t v = 0; v < views.size(); ++v) {
    const auto& [eye, target] = views[v];
    const sim::RangeImage img = sim::RenderDepthCamera(scene, test::LookAt(eye, target), {}, 100 + v);
    std::vector<size_t> order(img.points.size());
    std::iota(order.begin(), order.end(), 0);
    Truth t;
    t.Add(img, order);
    const auto file = tmp / ("view" + std::to_string(v) + ".pcd");
    test::WriteFile(file, test::PcdOfGrid(img.rows, img.cols, img.points, "binary_compressed", eye));
    const Reconstruction r = ReconstructFile(file);
    const std::vector<Eigen::Vector3d> vp(t.points.size(), eye);
    const eval::HooverScore s = eval::ScoreReconstruction(gt, t.surface, t.true_points, r, &vp);
    std::printf("view %zu from (%.1f, %.1f): ", v, eye.x(), eye.y());
    PrintScore(s, &gt);
    pooled.Add(s);
  }
  std::printf("all %zu views: ", views.size());
  ExpectGeometryFloors(pooled.all, 60, 0.95, &gt);
}

// Two stations' spherical scans of `scene`, shuffled together into one
// binary PLY (nothing of the scan order survives in the file), reconstructed
// and scored.
eval::HooverScore ReconstructTlsPly(const sim::Scene& scene, const GroundTruth& gt) {
  Truth t;
  std::mt19937_64 rng(5);
  for (const auto& st : scene.stations) {
    const sim::RangeImage img = sim::ScanSpherical(scene, st.world_from_robot.translation() + Eigen::Vector3d(0, 0, 1.3), {}, 21 + t.points.size());
    std::vector<size_t> order(img.points.size());
    std::iota(order.begin(), order.end(), 0);
    std::shuffle(order.begin(), order.end(), rng);
    t.Add(img, order);
  }
  test::TempDir tmp;
  test::WriteFile(tmp / "scan.ply", test::BinaryPlyOf(t.points));
  return eval::ScoreReconstruction(gt, t.surface, t.true_points, ReconstructFile(tmp / "scan.ply"));
}

TEST(ForeignClouds, AnUnorganisedTwoStationTlsPlyOfAnOfficeMeetsTheGeometryFloors) {
  const sim::Scene scene = sim::LoadScene(std::string(ENVRECON_SOURCE_DIR) + "/scenes/office_room.yaml");
  const GroundTruth gt = sim::SceneGroundTruth(scene);
  ExpectGeometryFloors(ReconstructTlsPly(scene, gt), 12, 0.95, &gt);
}

// A third indoor scene: a corridor unlike the CARTIF one (`envrecon scene
// generate`: 14 m, five door recesses, two pillars, four free-form objects).
// 20 of its 21 planes are found (95.2%). The pillar's side seen at 85 deg
// from the nearer station needs the planes carried back from the voxels to
// spread to the crease (CarryToPoints): without, 22% of its points stay on
// the perpendicular face and it is missed. Still missed: a door jamb seen
// three scan columns across, two thirds of its returns discarded.
TEST(ForeignClouds, AnUnorganisedTwoStationTlsPlyOfAGeneratedCorridorMeetsTheGeometryFloors) {
  sim::CorridorSpec spec;
  spec.length_m = 14, spec.width_m = 2.4, spec.doors = 5, spec.pillars = 2, spec.clutter = 4;
  const sim::Scene scene = sim::GenerateCorridor(spec, 4);
  const GroundTruth gt = sim::SceneGroundTruth(scene);
  ExpectGeometryFloors(ReconstructTlsPly(scene, gt), 20, 0.95, &gt);
}

}  // namespace
}  // namespace envrecon
