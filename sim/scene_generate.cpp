#include "sim/scene_generate.h"

#include <algorithm>
#include <numbers>
#include <random>
#include <string>

#include "recon/base/error.h"
#include "recon/data/rig.h"
#include "sim/furniture.h"

namespace envrecon::sim {
namespace {

using V = Eigen::Vector3d;

struct Builder {
  Scene scene;
  int Material(const std::string& name, double refl, V color) {
    scene.materials.push_back({name, refl, color, std::nullopt});
    return static_cast<int>(scene.materials.size()) - 1;
  }
  void Polygon(const std::string& name, int mat, std::vector<V> pts) {
    scene.objects.push_back({name, mat, PolygonShape{std::move(pts)}, 0});
  }
  void Add(const std::string& name, int mat, Shape shape) { scene.objects.push_back({name, mat, std::move(shape), 0}); }
};

struct Opening {
  double x0, x1;
  int side;  // +1 left wall (y = +w), -1 right wall
};

}  // namespace

void CorridorSpec::Check() const {
  auto pos = [](double v, const char* n) {
    if (!(v > 0) || !std::isfinite(v)) throw OptionError(std::string(n) + " must be positive");
  };
  pos(length_m, "--length");
  pos(width_m, "--width");
  pos(height_m, "--height");
  pos(door_width_m, "--door-width");
  pos(door_height_m, "--door-height");
  pos(recess_depth_m, "--recess-depth");
  if (!(station_spacing_m >= 0)) throw OptionError("--station-spacing must be >= 0");
  if (door_height_m >= height_m) throw OptionError("--door-height must be below --height");
  if (station_spacing_m + 1.0 > length_m) throw OptionError("--length must exceed --station-spacing by at least 1 m");
  if (doors < 0 || pillars < 0 || clutter < 0 || round < 0)
    throw OptionError("--doors, --pillars, --clutter and --round must be >= 0");
  if (round > 0 && (width_m < 1.4 || height_m < 2.0))
    throw OptionError("--round needs a corridor at least 1.4 m wide and 2 m high");
  // Openings need wall room: each door or pillar takes its width plus 0.3 m on a wall.
  const double need = doors * (door_width_m + 0.3) + pillars * 0.7;
  if (need > 2 * (length_m - 1.0)) throw OptionError("too many doors and pillars for a corridor this long");
}

Scene GenerateCorridor(const CorridorSpec& s, uint64_t seed) {
  s.Check();
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  Builder b;
  b.scene.name = "corridor_seed" + std::to_string(seed);
  b.scene.description = "random corridor (envrecon scene generate --seed " + std::to_string(seed) + ")";
  const int wall = b.Material("wall", 0.6, {0.86, 0.84, 0.78});
  const int floor = b.Material("floor", 0.3, {0.45, 0.45, 0.47});
  const int ceiling = b.Material("ceiling", 0.8, {0.95, 0.95, 0.95});
  const int door = b.Material("door", 0.25, {0.55, 0.36, 0.2});
  const int metal = b.Material("metal", 0.4, {0.5, 0.55, 0.6});
  const int plastic = b.Material("plastic", 0.35, {0.8, 0.1, 0.08});
  const double x0 = -0.5, x1 = s.length_m - 0.5, w = 0.5 * s.width_m, h = s.height_m;

  // Place doors and pillars on the walls without overlaps (rejection sampling).
  std::vector<Opening> doors, pillars;
  auto free_at = [&](double a, double c, int side) {
    for (const auto* list : {&doors, &pillars})
      for (const Opening& o : *list)
        if (o.side == side && a < o.x1 + 0.3 && c > o.x0 - 0.3) return false;
    return a > x0 + 0.3 && c < x1 - 0.3;
  };
  auto place = [&](double width, std::vector<Opening>& into, int count) {
    for (int i = 0, tries = 0; i < count && tries < 10000; ++tries) {
      const int side = u01(rng) < 0.5 ? 1 : -1;
      const double a = x0 + u01(rng) * (x1 - x0 - width);
      if (!free_at(a, a + width, side)) continue;
      into.push_back({a, a + width, side});
      ++i;
    }
    if (static_cast<int>(into.size()) < count) throw OptionError("could not fit all doors and pillars; make the corridor longer");
  };
  place(s.door_width_m, doors, s.doors);
  place(0.5, pillars, s.pillars);

  b.Polygon("floor", floor, {{x0, -w, 0}, {x1, -w, 0}, {x1, w, 0}, {x0, w, 0}});
  b.Polygon("ceiling", ceiling, {{x0, -w, h}, {x0, w, h}, {x1, w, h}, {x1, -w, h}});
  // Each wall: pieces between doors (full height) and above them, one plane.
  for (int side : {1, -1}) {
    const std::string tag = side > 0 ? "left" : "right";
    const double y = side * w;
    std::vector<Opening> own;
    for (const Opening& d : doors)
      if (d.side == side) own.push_back(d);
    std::sort(own.begin(), own.end(), [](const Opening& a, const Opening& c) { return a.x0 < c.x0; });
    double from = x0;
    int piece = 0;
    auto wall_piece = [&](double a, double c, double z0, double z1) {
      std::vector<V> pts = {{a, y, z0}, {a, y, z1}, {c, y, z1}, {c, y, z0}};
      if (side < 0) std::reverse(pts.begin(), pts.end());  // normal faces the corridor
      b.Polygon(tag + "_wall_" + std::to_string(piece++), wall, pts);
    };
    for (const Opening& d : own) {
      wall_piece(from, d.x0, 0, h);
      wall_piece(d.x0, d.x1, s.door_height_m, h);
      from = d.x1;
    }
    wall_piece(from, x1, 0, h);
    int k = 0;
    for (const Opening& d : own) {
      const std::string n = "door_" + tag + std::to_string(k++);
      const double ya = y, yb = side * (w + s.recess_depth_m), dh = s.door_height_m;
      auto oriented = [&](std::vector<V> pts) {
        if (side < 0) std::reverse(pts.begin(), pts.end());
        return pts;
      };
      b.Polygon(n + "_jamb_a", wall, oriented({{d.x0, ya, 0}, {d.x0, yb, 0}, {d.x0, yb, dh}, {d.x0, ya, dh}}));
      b.Polygon(n + "_jamb_b", wall, oriented({{d.x1, ya, 0}, {d.x1, ya, dh}, {d.x1, yb, dh}, {d.x1, yb, 0}}));
      b.Polygon(n + "_lintel", wall, oriented({{d.x0, ya, dh}, {d.x0, yb, dh}, {d.x1, yb, dh}, {d.x1, ya, dh}}));
      b.Polygon(n + "_panel", door, oriented({{d.x0, yb, 0}, {d.x1, yb, 0}, {d.x1, yb, dh}, {d.x0, yb, dh}}));
      b.Polygon(n + "_floor", floor, oriented({{d.x0, ya, 0}, {d.x1, ya, 0}, {d.x1, yb, 0}, {d.x0, yb, 0}}));
    }
  }
  b.Polygon("far_wall", wall, {{x1, -w, 0}, {x1, -w, h}, {x1, w, h}, {x1, w, 0}});
  b.Polygon("back_wall", wall, {{x0, -w, 0}, {x0, w, 0}, {x0, w, h}, {x0, -w, h}});
  int k = 0;
  for (const Opening& p : pillars) {
    const double depth = 0.2 + 0.2 * u01(rng);
    BoxShape box;
    box.center = {0.5 * (p.x0 + p.x1), p.side * (w - 0.5 * depth), 0.5 * h};
    box.size = {p.x1 - p.x0, depth, h};
    b.Add("pillar_" + std::to_string(k++), metal, box);
  }
  // Clutter along the walls: analytic shapes and the meshes of
  // sim/furniture.h, kept off the pillars and off each other.
  std::vector<Opening> taken = pillars;
  int furniture_material[3] = {-1, -1, -1};
  for (int i = 0; i < s.clutter; ++i) {
    const double kind = u01(rng);
    const int side = u01(rng) < 0.5 ? 1 : -1;
    const double r = 0.05 + 0.1 * u01(rng);
    const double size = 0.5 * u01(rng) + 0.5;  // in [0.5, 1): a length or a scale
    const int f = kind < 0.55 ? -1 : kind < 0.7 ? 0 : kind < 0.85 ? 1 : 2;  // furniture kind, or none
    const auto fk = static_cast<FurnitureKind>(std::max(f, 0));
    const double scale = 0.9 + 0.2 * size;
    const double reach = f < 0 ? r : scale * FurnitureSize(fk).head<2>().norm();  // radius in plan
    double x = 0;
    bool placed = false;
    for (int tries = 0; tries < 50 && !placed; ++tries) {
      x = x0 + 0.5 + u01(rng) * (x1 - x0 - 1.0);
      placed = true;
      for (const Opening& o : taken)
        if (o.side == side && x - reach < o.x1 + 0.05 && x + reach > o.x0 - 0.05) placed = false;
    }
    if (!placed) continue;  // no room left on that wall: fewer objects, never overlapping ones
    taken.push_back({x - reach, x + reach, side});
    const std::string name = "clutter_" + std::to_string(i);
    if (f >= 0) {
      if (furniture_material[f] < 0) {
        const std::string kn(FurnitureName(fk));
        furniture_material[f] = b.Material(kn, f == 1 ? 0.3 : 0.45, {1, 1, 1});
        TextureMap tex;
        tex.pattern = kn;
        tex.seed = seed + f;
        tex.world_map = false;  // mapped by the mesh's own texture coordinates
        b.scene.materials.back().texture = tex;
      }
      // Its back to the wall, its front towards the corridor, turned a little.
      const double yaw = -side * std::numbers::pi / 2 + 0.35 * (u01(rng) - 0.5);
      const double y = side * (w - reach - 0.02);
      b.Add(name, furniture_material[f], PlaceMesh(MakeFurniture(fk), {x, y, 0}, yaw, scale));
      continue;
    }
    const double y = side * (w - r - 0.02);
    if (kind < 0.25) {
      b.Add(name, plastic, CylinderShape{{x, y, 0}, V::UnitZ(), r, 0.3 + 1.8 * (size - 0.5)});
    } else if (kind < 0.4) {
      b.Add(name, plastic, SphereShape{{x, y, r + 1.2 * (size - 0.5)}, r});
    } else {
      const double z = 0.3 + 1.2 * u01(rng);
      b.Add(name, plastic, CapsuleShape{{x, y, z}, {x, y, z + 0.2 + (size - 0.5)}, r});
    }
  }
  // Round objects near the walls, drawn after everything else so that a
  // seed's other objects do not depend on --round.
  for (int i = 0; i < s.round; ++i) {
    const bool sphere = u01(rng) < 0.5;
    const int side = u01(rng) < 0.5 ? 1 : -1;
    const double r = 0.1 + 0.2 * u01(rng);
    const double gap = 0.01 + 0.09 * u01(rng);
    // A cylinder rises above the scanner (its top disc, a plane, out of
    // view); a sphere's lowest point is 0-1.5 m off the floor.
    const double lift = u01(rng);
    double x = 0;
    bool placed = false;
    for (int tries = 0; tries < 50 && !placed; ++tries) {
      x = x0 + 0.5 + r + u01(rng) * (x1 - x0 - 1.0 - 2 * r);
      placed = true;
      for (const Opening& o : taken)
        if (o.side == side && x - r < o.x1 + 0.05 && x + r > o.x0 - 0.05) placed = false;
    }
    if (!placed) continue;
    taken.push_back({x - r, x + r, side});
    const double y = side * (w - r - gap);
    const std::string name = "round_" + std::to_string(i);
    if (sphere)
      b.Add(name, plastic, SphereShape{{x, y, r + 1.5 * lift}, r});
    else
      b.Add(name, plastic, CylinderShape{{x, y, 0}, V::UnitZ(), r, 1.5 + lift * (h - 1.6)});
  }
  b.scene.stations.push_back({"s0", MakePose({0.5, 0, 0}, 0)});
  if (s.station_spacing_m > 0) b.scene.stations.push_back({"s1", MakePose({0.5 + s.station_spacing_m, 0, 0}, 0)});
  return b.scene;
}

}  // namespace envrecon::sim
