// The reference for our grouping: CGAL 5.5's point-set region growing
// (Shape_detection, least-squares plane fit) on the same sweep, with our
// normals as its input and our thresholds (2.5 cm, 5 deg, 30 points). In its
// own translation unit: CGAL's headers are heavy.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Shape_detection/Region_growing/Region_growing.h>
#include <CGAL/Shape_detection/Region_growing/Region_growing_on_point_set.h>
#include <CGAL/property_map.h>
#include <benchmark/benchmark.h>

#include "recon/data/cloud.h"
#include "recon/geometry/normals.h"
#include "recon/geometry/segment.h"

namespace envrecon::bench {
const Cloud& SweepCloud();  // bench_recon.cpp
}

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using PointWithNormal = std::pair<K::Point_3, K::Vector_3>;
using Input = std::vector<PointWithNormal>;
using PointMap = CGAL::First_of_pair_property_map<PointWithNormal>;
using NormalMap = CGAL::Second_of_pair_property_map<PointWithNormal>;
using Neighbors = CGAL::Shape_detection::Point_set::K_neighbor_query<K, Input, PointMap>;
using Region = CGAL::Shape_detection::Point_set::Least_squares_plane_fit_region<K, Input, PointMap, NormalMap>;
using Sorting = CGAL::Shape_detection::Point_set::Least_squares_plane_fit_sorting<K, Input, Neighbors, PointMap>;
using Growing = CGAL::Shape_detection::Region_growing<Input, Neighbors, Region, typename Sorting::Seed_map>;

void BM_CgalRegionGrowing(benchmark::State& state) {
  const envrecon::Cloud& cloud = envrecon::bench::SweepCloud();
  const envrecon::Normals normals = envrecon::ComputeNormals(cloud, envrecon::NormalOptions{}, 2);
  Input input;
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (!normals.valid[i]) continue;  // CGAL needs a normal at every point
    const auto& p = cloud.points[i];
    const auto& n = normals.normal[i];
    input.emplace_back(K::Point_3(p.x(), p.y(), p.z()), K::Vector_3(n.x(), n.y(), n.z()));
  }
  size_t regions = 0;
  for (auto _ : state) {
    Neighbors neighbors(input, 12);
    Region region(input, 0.025, 5.0, 30);
    Sorting sorting(input, neighbors);
    sorting.sort();
    Growing growing(input, neighbors, region, sorting.seed_map());
    std::vector<std::vector<std::size_t>> found;
    growing.detect(std::back_inserter(found));
    regions = found.size();
    benchmark::DoNotOptimize(found.data());
  }
  state.counters["points"] = static_cast<double>(input.size());
  state.counters["regions"] = static_cast<double>(regions);
}
BENCHMARK(BM_CgalRegionGrowing)->Unit(benchmark::kMillisecond);

}  // namespace
