// Free-form objects from the returns on no plane, against the simulator's
// truth: the corridor's fire extinguisher (the one free-form object of the
// reference scene) is one object, of its own returns, on the scan grid and
// without it (voxels); a scene of planes only gives none; isolated returns
// are left out.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <string>

#include "recon/base/error.h"
#include "recon/geometry/objects.h"
#include "recon/pipeline.h"
#include "sim/scene_generate.h"
#include "sim/scene_io.h"
#include "sim/simulate.h"

namespace envrecon {
namespace {

struct Scanned {
  Dataset ds;
  Reconstruction r;
  std::vector<int32_t> truth;  // per point: its true surface
};

Scanned Scan(size_t stations, std::optional<sim::Scene> given = std::nullopt, ReconOptions ro = {}) {
  {
    Scanned x;
    sim::Scene scene = given ? *given : sim::ParseScene(sim::EmbeddedCartifCorridor(), "cartif_corridor.yaml", ".");
    scene.stations.resize(stations);
    sim::SimOptions o;
    o.camera.enabled = false;
    x.ds = sim::Simulate(scene, o, 1).dataset;
    x.truth = TruthSurfaces(x.ds);
    ro.threads = 2;
    x.r = ReconstructCloud(AssembleCloud(x.ds), ro);
    return x;
  }
}

const Scanned& Corridor() {
  static const Scanned s = Scan(1);
  return s;
}

// The share of `object`'s returns on free-form truth, and of the free returns on free-form truth it holds.
std::pair<double, double> PrecisionRecall(const Scanned& s, const FreeFormObject& object) {
  const auto free_form = [&](int32_t i) { return s.truth[i] >= 0 && !s.ds.truth->surfaces[s.truth[i]].planar; };
  long long hit = 0, total = 0;
  for (int32_t i : object.points) hit += free_form(i);
  for (size_t i = 0; i < s.truth.size(); ++i) total += free_form(static_cast<int32_t>(i)) && s.r.segmentation.label[i] < 0;
  return {double(hit) / double(object.points.size()), total ? double(hit) / double(total) : 0.0};
}

TEST(Objects, TheExtinguisherIsOneObjectOfItsOwnReturnsOnTheGrid) {
  const Scanned& s = Corridor();
  ASSERT_TRUE(s.r.success);
  const ObjectClusters c = ClusterObjects(s.r.cloud, s.r.segmentation.label, ObjectOptions{});
  ASSERT_FALSE(c.objects.empty());
  const auto [precision, recall] = PrecisionRecall(s, c.objects.front());
  EXPECT_GE(precision, 0.95) << c.objects.front().points.size() << " returns";
  EXPECT_GE(recall, 0.85);
  EXPECT_EQ(c.objects.front().grid, 0);
  // No other object is of the extinguisher, and each has at least 50 returns.
  for (size_t k = 1; k < c.objects.size(); ++k) {
    EXPECT_LT(PrecisionRecall(s, c.objects[k]).second, 0.05) << k;
    EXPECT_GE(c.objects[k].points.size(), 50u);
  }
  EXPECT_EQ(c.stats.in_objects + c.stats.in_small_clusters + c.stats.left_out, c.stats.free_returns);
  // Its centroid is where the scene hangs it (scenes/cartif_corridor.yaml): the body's axis at x 5.5, y 0.99,
  // radius 0.09 m, seen from s0 down the corridor, so on the half of it toward -x.
  const Eigen::Vector3d& m = c.objects.front().centroid;
  EXPECT_GT(m.x(), 5.41);
  EXPECT_LT(m.x(), 5.5);
  EXPECT_NEAR(m.y(), 0.99, 0.04);
  EXPECT_GT(m.z(), 0.6);
  EXPECT_LT(m.z(), 1.17);
}

TEST(Objects, SeenFromBothStationsItIsStillOneObject) {
  const Scanned s = Scan(2);
  ASSERT_TRUE(s.r.success);
  const ObjectClusters c = ClusterObjects(s.r.cloud, s.r.segmentation.label, ObjectOptions{});
  ASSERT_EQ(c.objects.size(), 1u);
  const auto [precision, recall] = PrecisionRecall(s, c.objects.front());
  EXPECT_GE(precision, 0.95);
  EXPECT_GE(recall, 0.9);
  EXPECT_EQ(c.objects.front().grid, -1);  // both stations' grids
}

TEST(Objects, EachPieceOfClutterOfAGeneratedCorridorIsAnObjectOfItsOwn) {
  sim::CorridorSpec spec;
  spec.clutter = 6, spec.pillars = 2;
  const Scanned s = Scan(2, sim::GenerateCorridor(spec, 11));
  ASSERT_TRUE(s.r.success);
  const ObjectClusters c = ClusterObjects(s.r.cloud, s.r.segmentation.label, ObjectOptions{});
  // Per free-form true surface (one piece of clutter): its free returns, and the object that holds most of them.
  std::map<int32_t, long long> free_of;
  for (size_t i = 0; i < s.truth.size(); ++i)
    if (s.truth[i] >= 0 && !s.ds.truth->surfaces[s.truth[i]].planar && s.r.segmentation.label[i] < 0) ++free_of[s.truth[i]];
  int scored = 0;
  for (const auto& [surface, count] : free_of) {
    if (count < 300) continue;
    ++scored;
    double best_recall = 0, its_precision = 0;
    for (const FreeFormObject& o : c.objects) {
      long long mine = 0;
      for (int32_t i : o.points) mine += s.truth[i] == surface;
      if (double(mine) / double(count) > best_recall) best_recall = double(mine) / double(count), its_precision = double(mine) / double(o.points.size());
    }
    EXPECT_GE(best_recall, 0.85) << s.ds.truth->surfaces[surface].name;
    EXPECT_GE(its_precision, 0.9) << s.ds.truth->surfaces[surface].name;
  }
  EXPECT_GE(scored, 3);
}

TEST(Objects, WithoutTheGridVoxelsFindTheSameObject) {
  const Scanned& s = Corridor();
  Cloud loose = s.r.cloud;
  loose.grids.clear(), loose.row.clear(), loose.col.clear();
  loose.grid_id.assign(loose.size(), -1);
  const ObjectClusters c = ClusterObjects(loose, s.r.segmentation.label, ObjectOptions{});
  ASSERT_FALSE(c.objects.empty());
  const auto [precision, recall] = PrecisionRecall(s, c.objects.front());
  EXPECT_GE(precision, 0.9);
  EXPECT_GE(recall, 0.85);
  EXPECT_EQ(c.objects.front().grid, -1);
}

TEST(Objects, IsolatedReturnsAndPlanesGiveNoObject) {
  // A 20 x 20 grid, every return labelled a plane but a scattering of single free returns far apart.
  Cloud cloud;
  Grid g;
  g.rows = g.cols = 20;
  g.row_step_rad = g.col_step_rad = 0.01;
  std::vector<int32_t> label;
  for (int r = 0; r < 20; ++r)
    for (int c = 0; c < 20; ++c) {
      g.cell.push_back(static_cast<int32_t>(cloud.points.size()));
      const bool lone = r % 5 == 2 && c % 5 == 2;
      cloud.points.emplace_back(0.01 * c, 0.01 * r, lone ? 0.5 : 2.0);  // a lone return stands 1.5 m before the plane
      cloud.grid_id.push_back(0), cloud.row.push_back(r), cloud.col.push_back(c);
      label.push_back(lone ? -1 : 0);
    }
  cloud.SetOneViewpoint(Eigen::Vector3d(0, 0, -1));
  cloud.grids.push_back(g);
  const ObjectClusters c = ClusterObjects(cloud, label, ObjectOptions{});
  EXPECT_TRUE(c.objects.empty());
  EXPECT_EQ(c.stats.free_returns, 16);
  EXPECT_EQ(c.stats.left_out, 16);
  // An empty cloud, and labels that do not fit it.
  EXPECT_TRUE(ClusterObjects(Cloud{}, {}, ObjectOptions{}).objects.empty());
  EXPECT_THROW(ClusterObjects(cloud, {1, 2}, ObjectOptions{}), InputError);
  ObjectOptions bad;
  bad.min_returns = 0;
  EXPECT_THROW(ClusterObjects(cloud, label, bad), OptionError);
}

// A small plane that is an object's flat part (a seat above a curved
// back) goes to the object; the same plane alone before the wall, or
// larger than the options allow, stays a plane; removing it renumbers the
// others.
TEST(Objects, ASmallPlaneOnAnObjectIsTheObjectsFlatPart) {
  auto scene = [](double free_z) {
    std::pair<Cloud, std::vector<int32_t>> out;
    Cloud& cloud = out.first;
    std::vector<int32_t>& label = out.second;
    Grid g;
    g.rows = g.cols = 60;
    g.row_step_rad = g.col_step_rad = 0.01;
    for (int r = 0; r < 60; ++r)
      for (int c = 0; c < 60; ++c) {
        g.cell.push_back(static_cast<int32_t>(cloud.points.size()));
        const bool seat = r >= 20 && r < 30 && c >= 20 && c < 40, back = r >= 30 && r < 40 && c >= 20 && c < 40;
        const double z = seat ? 2.0 : back ? free_z + 0.1 * std::pow((c - 30) / 10.0, 2) : 3.0;
        cloud.points.emplace_back(0.02 * c - 0.6, 0.02 * r - 0.6, z);
        cloud.grid_id.push_back(0), cloud.row.push_back(r), cloud.col.push_back(c);
        label.push_back(seat ? 1 : back ? -1 : 0);
      }
    cloud.SetOneViewpoint(Eigen::Vector3d::Zero());
    cloud.grids.push_back(g);
    return out;
  };
  std::vector<Plane> planes(2);
  planes[0].normal = planes[1].normal = Eigen::Vector3d::UnitZ();
  planes[0].d = -3, planes[1].d = -2;
  const std::vector<double> area = {1.3, 0.08};
  const auto [cloud, label] = scene(2.0);
  EXPECT_EQ(ObjectPartPlanes(cloud, label, planes, area, ObjectOptions{}), (std::vector<int>{1}));
  // Alone: the curved part half a metre behind it.
  const auto [apart, apart_label] = scene(2.5);
  EXPECT_TRUE(ObjectPartPlanes(apart, apart_label, planes, area, ObjectOptions{}).empty());
  // Too large for the options: its area, its extent (0.4 m).
  ObjectOptions o;
  o.max_part_area_m2 = 0.05;
  EXPECT_TRUE(ObjectPartPlanes(cloud, label, planes, area, o).empty());
  o = ObjectOptions{};
  o.max_part_extent_m = 0.3;
  EXPECT_TRUE(ObjectPartPlanes(cloud, label, planes, area, o).empty());
  o.max_part_extent_m = 0.45;
  EXPECT_EQ(ObjectPartPlanes(cloud, label, planes, area, o), (std::vector<int>{1}));
  o.max_part_area_m2 = 0;  // none
  EXPECT_TRUE(ObjectPartPlanes(cloud, label, planes, area, o).empty());
  EXPECT_THROW(ObjectPartPlanes(cloud, {0, 1}, planes, area, ObjectOptions{}), InputError);
  std::vector<Plane> no_normal = planes;
  no_normal[1].normal = Eigen::Vector3d(std::nan(""), 0, 0);
  EXPECT_THROW(ObjectPartPlanes(cloud, label, no_normal, area, ObjectOptions{}), InputError);
  // Removed: its points discarded, the wall keeps id 0; the wall removed instead, the seat is 0.
  Segmentation seg;
  seg.label = label, seg.planes = planes, seg.area_m2 = area;
  seg.stats.final_planes = 2, seg.stats.final_discarded = 200;
  Segmentation wall_gone = seg;
  RemovePlanes(seg, {1});
  EXPECT_EQ(seg.planes.size(), 1u);
  EXPECT_EQ(seg.area_m2, (std::vector<double>{1.3}));
  EXPECT_EQ(seg.stats.final_planes, 1);
  EXPECT_EQ(seg.stats.final_discarded, 400);
  EXPECT_EQ(std::count(seg.label.begin(), seg.label.end(), -1), 400);
  EXPECT_EQ(std::count(seg.label.begin(), seg.label.end(), 0), 3200);
  RemovePlanes(wall_gone, {0});
  EXPECT_DOUBLE_EQ(wall_gone.planes[0].d, -2);
  EXPECT_EQ(std::count(wall_gone.label.begin(), wall_gone.label.end(), 0), 200);
  EXPECT_THROW(RemovePlanes(wall_gone, {3}), InputError);
}

// On a generated corridor with chairs, the chairs' seats and backs are the
// chairs' (before, 39% of a chair's returns were on planes of its own),
// and no true plane is lost.
TEST(Objects, AGeneratedCorridorsChairsKeepTheirSeats) {
  sim::CorridorSpec spec;
  spec.clutter = 6, spec.pillars = 2;
  const sim::Scene scene = sim::GenerateCorridor(spec, 8);
  std::set<std::string> chairs;  // the objects in the chair's material
  for (const sim::Object& o : scene.objects)
    if (scene.materials.at(o.material).name.find("chair") != std::string::npos) chairs.insert(o.name);
  ASSERT_FALSE(chairs.empty());
  // Per free-form surface of ≥ 500 returns: its returns, and those on planes.
  auto on_planes = [&](const Scanned& s) {
    std::map<std::string, std::pair<long long, long long>> of;
    for (size_t i = 0; i < s.truth.size(); ++i)
      if (s.truth[i] >= 0 && !s.ds.truth->surfaces[s.truth[i]].planar) {
        auto& n = of[s.ds.truth->surfaces[s.truth[i]].name];
        ++n.first;
        n.second += s.r.segmentation.label[i] >= 0;
      }
    std::erase_if(of, [](const auto& e) { return e.second.first < 500; });
    return of;
  };
  const Scanned s = Scan(2, scene);
  ASSERT_TRUE(s.r.success);
  int scored_chairs = 0, scored = 0;
  for (const auto& [name, n] : on_planes(s)) {
    ++scored;
    // (The floor takes a box's or a pot's lowest rows: up to 9%.)
    const bool chair = chairs.count(name) > 0;
    EXPECT_LE(double(n.second) / double(n.first), chair ? 0.05 : 0.12) << name << ": " << n.second << " of " << n.first << " returns on planes";
    scored_chairs += chair;
  }
  EXPECT_GE(scored, 4);
  EXPECT_GE(scored_chairs, 1);
  EXPECT_GE(s.r.objects.stats.part_planes, 1);
  // Without it (objects.max_part_area_m2 0) the seat and back are planes of their own.
  ReconOptions none;
  none.objects.max_part_area_m2 = 0;
  const Scanned flat = Scan(2, scene, none);
  double worst_chair = 0;
  for (const auto& [name, n] : on_planes(flat))
    if (chairs.count(name)) worst_chair = std::max(worst_chair, double(n.second) / double(n.first));
  EXPECT_GT(worst_chair, 0.2);
  EXPECT_EQ(flat.r.objects.stats.part_planes, 0);
}

// On a generated corridor (seed 4) a plant pot stands between two pillars
// whose faces toward the corridor fit one plane, 3 cm apart. That plane,
// extended, cuts through the pot, and its final spreading into the
// discarded points reached the pot over a chain of stray returns in the gap
// and took a vertical strip of it (631 of its 3,210 returns when found).
// A step far longer than the plane's own sample spacing is a jump across a
// depth edge, and the spreading stops there (segment.spread_max_step).
TEST(Objects, APotBeforeAPillarKeepsTheStripThePillarsPlaneCutsThroughIt) {
  sim::CorridorSpec spec;
  spec.clutter = 6, spec.pillars = 2;
  const sim::Scene scene = sim::GenerateCorridor(spec, 4);
  auto pot_on_planes = [&](const Scanned& s) {
    long long returns = 0, on_planes = 0;
    for (size_t i = 0; i < s.truth.size(); ++i)
      if (s.truth[i] >= 0 && s.ds.truth->surfaces[s.truth[i]].name == "clutter_0") ++returns, on_planes += s.r.segmentation.label[i] >= 0;
    return std::pair{returns, on_planes};
  };
  const auto pot = std::find_if(scene.objects.begin(), scene.objects.end(), [](const sim::Object& o) { return o.name == "clutter_0"; });
  ASSERT_NE(pot, scene.objects.end());
  ASSERT_NE(scene.materials.at(pot->material).name.find("pot"), std::string::npos);
  const Scanned s = Scan(2, scene);
  ASSERT_TRUE(s.r.success);
  const auto [returns, on_planes] = pot_on_planes(s);
  ASSERT_GT(returns, 2000);
  // (The floor takes its lowest rows.)
  EXPECT_LE(double(on_planes) / double(returns), 0.05) << on_planes << " of " << returns;
  ReconOptions any_step;
  any_step.segment.spread_max_step = 0;
  const Scanned jumped = Scan(2, scene, any_step);
  const auto [returns_jumped, on_planes_jumped] = pot_on_planes(jumped);
  EXPECT_EQ(returns_jumped, returns);
  std::printf("the pot: %lld of %lld returns on planes; with any step %lld\n", on_planes, returns, on_planes_jumped);
  EXPECT_GT(double(on_planes_jumped) / double(returns_jumped), 0.12) << on_planes_jumped << " of " << returns_jumped;
  // The planes are the same ones: the rule takes nothing from them but the strip.
  EXPECT_EQ(s.r.segmentation.planes.size(), jumped.r.segmentation.planes.size());
}

}  // namespace
}  // namespace envrecon
