#include "sim/furniture.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "recon/base/error.h"
#include "recon/base/json_io.h"

namespace envrecon::sim {
namespace {

using V3 = Eigen::Vector3d;
using V2 = Eigen::Vector2d;
constexpr double kPi = std::numbers::pi;

// Collects parametric patches into one mesh: f(a, b) for a, b in [0, 1] on
// a na x nb grid, each triangle's corners with texture coordinates from
// `uv(a, b)`. Triangles of no area (a patch's pole) are left out.
struct MeshBuilder {
  MeshShape mesh;
  using Surface = std::function<V3(double, double)>;
  using Chart = std::function<V2(double, double)>;

  // The chart [s0, s1] x [t0, t1] of the atlas, a along s and b along t.
  static Chart Rect(double s0, double t0, double s1, double t1) {
    return [=](double a, double b) { return V2(s0 + a * (s1 - s0), t0 + b * (t1 - t0)); };
  }

  // With `flip`, the triangles turn the other way (so the normal f_a x f_b
  // or its opposite points out of the part).
  void Patch(const Surface& f, int na, int nb, const Chart& uv, bool flip) {
    const int base = static_cast<int>(mesh.vertices.size());
    for (int j = 0; j <= nb; ++j)
      for (int i = 0; i <= na; ++i) mesh.vertices.push_back(f(static_cast<double>(i) / na, static_cast<double>(j) / nb));
    auto id = [&](int i, int j) { return base + j * (na + 1) + i; };
    auto tex = [&](int i, int j) { return uv(static_cast<double>(i) / na, static_cast<double>(j) / nb); };
    auto tri = [&](std::pair<int, int> p, std::pair<int, int> q, std::pair<int, int> r) {
      if (flip) std::swap(q, r);
      const V3 &a = mesh.vertices[id(p.first, p.second)], &b = mesh.vertices[id(q.first, q.second)],
               &c = mesh.vertices[id(r.first, r.second)];
      const double longest = std::max({(b - a).squaredNorm(), (c - a).squaredNorm(), (c - b).squaredNorm()});
      if (!((b - a).cross(c - a).norm() > 1e-6 * longest)) return;  // a pole or a sliver
      mesh.triangles.emplace_back(id(p.first, p.second), id(q.first, q.second), id(r.first, r.second));
      mesh.corner_uv.insert(mesh.corner_uv.end(), {tex(p.first, p.second), tex(q.first, q.second), tex(r.first, r.second)});
    };
    for (int j = 0; j < nb; ++j)
      for (int i = 0; i < na; ++i) {
        tri({i, j}, {i + 1, j}, {i + 1, j + 1});
        tri({i, j}, {i + 1, j + 1}, {i, j + 1});
      }
  }

  // A vertical tube (open), radius r, from z0 to z1 about (cx, cy).
  void Tube(double cx, double cy, double r, double z0, double z1, const Chart& uv, int around = 12) {
    Patch([=](double a, double b) { return V3(cx + r * std::cos(2 * kPi * a), cy + r * std::sin(2 * kPi * a), z0 + b * (z1 - z0)); },
          around, std::max(1, static_cast<int>(std::ceil((z1 - z0) / 0.05))), uv, false);
  }
};

// The superellipse |x/ax|^n + |y/ay|^n = 1 at angle phi (a rounded square for n = 4).
V2 Superellipse(double phi, double ax, double ay, double n) {
  const double c = std::cos(phi), s = std::sin(phi);
  auto p = [n](double v) { return std::copysign(std::pow(std::abs(v), 2.0 / n), v); };
  return {ax * p(c), ay * p(s)};
}

// A chair (seat 0.46 m high, 0.44 m square): four round legs, the rear two
// up to the top of a curved backrest shell, a domed cushion. Atlas: wood in
// s < 0.5, fabric in s >= 0.5.
MeshShape Chair() {
  MeshBuilder m;
  const auto wood = MeshBuilder::Rect(0.02, 0.02, 0.48, 0.98), fabric = MeshBuilder::Rect(0.52, 0.02, 0.98, 0.98);
  const double leg_r = 0.016, seat_z0 = 0.43, seat_z1 = 0.47, dome = 0.025, half = 0.22;
  const double back_top = 0.88;
  for (int sx : {-1, 1})
    for (int sy : {-1, 1}) m.Tube(0.18 * sx, 0.19 * sy, leg_r, 0.0, sx < 0 ? back_top : seat_z0, wood);
  // The cushion: a rounded square in plan (superellipse n = 4), domed on top and slightly below.
  const double n = 4.0;
  auto plan = [&](double a, double r) { return V2(r * Superellipse(2 * kPi * a, half, half, n)); };
  // The cushion's top and bottom: the plan mapped flat onto the fabric chart.
  auto cushion_uv = [](double a, double r) {
    const V2 p = r * Superellipse(2 * kPi * a, 1, 1, 4.0);
    return V2(0.52 + 0.23 * (p.x() + 1), 0.02 + 0.48 * (p.y() + 1));
  };
  m.Patch([&](double a, double r) { const V2 p = plan(a, r); return V3(p.x(), p.y(), seat_z1 + dome * (1 - r * r)); }, 48, 8,
          cushion_uv, true);
  m.Patch([&](double a, double r) { const V2 p = plan(a, r); return V3(p.x(), p.y(), seat_z0 - 0.01 * (1 - r * r)); }, 48, 8,
          cushion_uv, false);
  m.Patch([&](double a, double b) { const V2 p = plan(a, 1); return V3(p.x(), p.y(), seat_z0 + b * (seat_z1 - seat_z0)); }, 48, 2,
          fabric, false);
  // The backrest: a vertical shell on a circle of radius 0.7 m whose centre is
  // in front of the chair, 2 cm thick, between the rear legs.
  const double R = 0.7, t = 0.02, cx = -0.17 + R, psi = std::asin(0.165 / R), z0 = 0.55, z1 = back_top - 0.03;
  auto shell = [&](double rho, double a) {
    const double p = -psi + 2 * psi * a;
    return V2(cx - rho * std::cos(p), rho * std::sin(p));
  };
  m.Patch([&](double a, double b) { const V2 p = shell(R, a); return V3(p.x(), p.y(), z0 + b * (z1 - z0)); }, 16, 8, fabric, false);
  m.Patch([&](double a, double b) { const V2 p = shell(R + t, a); return V3(p.x(), p.y(), z0 + b * (z1 - z0)); }, 16, 8, wood, true);
  m.Patch([&](double a, double b) { const V2 p = shell(R + b * t, a); return V3(p.x(), p.y(), z1); }, 16, 1, wood, false);
  m.Patch([&](double a, double b) { const V2 p = shell(R + b * t, a); return V3(p.x(), p.y(), z0); }, 16, 1, wood, true);
  for (int side : {0, 1})
    m.Patch([&](double a, double b) { const V2 p = shell(R + a * t, side); return V3(p.x(), p.y(), z0 + b * (z1 - z0)); }, 1, 8, wood,
            side == 0);
  return m.mesh;
}

// A tapered terracotta pot (0.26 m across at the foot, 0.36 m at the rim,
// 0.34 m high) with a rolled rim, soil, a stem and a lumpy crown of leaves.
// Atlas: terracotta in t < 0.5, soil in (s < 0.5, t >= 0.5), leaves in (s >= 0.5, t >= 0.5).
MeshShape PlantPot() {
  MeshBuilder m;
  const auto clay = MeshBuilder::Rect(0.0, 0.02, 1.0, 0.48), soil = MeshBuilder::Rect(0.02, 0.52, 0.48, 0.98),
             leaves = MeshBuilder::Rect(0.52, 0.52, 0.98, 0.98);
  const double r0 = 0.13, r1 = 0.18, h = 0.34, lip = 0.015, inner = r1 - 0.015, soil_z = 0.29;
  m.Patch([&](double a, double b) {
            const double r = r0 + (r1 - r0) * b;
            return V3(r * std::cos(2 * kPi * a), r * std::sin(2 * kPi * a), h * b);
          },
          48, 8, clay, false);
  // The rim: a torus round the top edge.
  m.Patch([&](double a, double b) {
            const double rr = r1 + lip * std::cos(2 * kPi * b);
            return V3(rr * std::cos(2 * kPi * a), rr * std::sin(2 * kPi * a), h + lip * std::sin(2 * kPi * b));
          },
          48, 8, clay, false);
  m.Patch([&](double a, double b) {
            return V3(inner * std::cos(2 * kPi * a), inner * std::sin(2 * kPi * a), soil_z + b * (h - soil_z));
          },
          48, 2, clay, true);
  m.Patch([&](double a, double r) {
            const double phi = 2 * kPi * a;
            return V3(inner * r * std::cos(phi), inner * r * std::sin(phi), soil_z + 0.006 * std::sin(5 * phi) * r);
          },
          48, 4, soil, true);
  m.Tube(0, 0, 0.012, soil_z, 0.44, soil, 8);
  // The crown: a sphere of 0.2 m whose radius is modulated by smooth lobes.
  const V3 c(0, 0, 0.60);
  m.Patch([&](double a, double b) {
            const double phi = 2 * kPi * a, theta = kPi * b;
            const double r = 0.2 * (1 + 0.12 * std::sin(5 * phi) * std::sin(3 * theta) + 0.07 * std::cos(7 * phi + 2 * theta) * std::sin(theta));
            return V3(c.x() + r * std::sin(theta) * std::cos(phi), c.y() + r * std::sin(theta) * std::sin(phi), c.z() + r * std::cos(theta));
          },
          64, 32, leaves, true);
  return m.mesh;
}

// A box with rounded edges (0.30 x 0.22 x 0.20 m, edges of 5 cm radius):
// each face a grid on the outer box pulled onto the rounded surface (the
// nearest point of the inner box plus the radius along the way out). Atlas:
// the six faces in a 3 x 2 grid.
MeshShape RoundedBox() {
  MeshBuilder m;
  const V3 half(0.15, 0.11, 0.10);
  const double r = 0.05;
  const V3 core = half - V3::Constant(r);
  const V3 centre(0, 0, half.z());
  // Grid coordinates across one axis: 4 cells in each rounded band, 6 in the flat part.
  auto coord = [&](int axis, double a) {
    const int band = 4, flat = 6, cells = 2 * band + flat;
    const double x = a * cells;
    if (x <= band) return -half[axis] + r * x / band;
    if (x >= band + flat) return core[axis] + r * (x - band - flat) / band;
    return -core[axis] + 2 * core[axis] * (x - band) / flat;
  };
  int face = 0;
  for (int k = 0; k < 3; ++k)
    for (int s : {1, -1}) {
      const int i = s > 0 ? (k + 1) % 3 : (k + 2) % 3, j = s > 0 ? (k + 2) % 3 : (k + 1) % 3;
      const double s0 = (face % 3) / 3.0, t0 = (face / 3) / 2.0;
      m.Patch([&, i, j, k, s](double a, double b) {
                V3 q;
                q[k] = s * half[k];
                q[i] = coord(i, a);
                q[j] = coord(j, b);
                const V3 inner = q.cwiseMax(-core).cwiseMin(core);
                return V3(centre + inner + r * (q - inner).normalized());
              },
              14, 14, MeshBuilder::Rect(s0 + 0.01, t0 + 0.01, s0 + 1.0 / 3 - 0.01, t0 + 0.5 - 0.01), false);
      ++face;
    }
  return m.mesh;
}

}  // namespace

std::string_view FurnitureName(FurnitureKind kind) {
  switch (kind) {
    case FurnitureKind::kChair: return "chair";
    case FurnitureKind::kPlantPot: return "plant_pot";
    case FurnitureKind::kRoundedBox: return "rounded_box";
  }
  throw std::logic_error("FurnitureName: unknown kind");
}

Eigen::Vector3d FurnitureSize(FurnitureKind kind) {
  switch (kind) {
    case FurnitureKind::kChair: return {0.23, 0.23, 0.88};
    case FurnitureKind::kPlantPot: return {0.24, 0.24, 0.815};
    case FurnitureKind::kRoundedBox: return {0.15, 0.11, 0.20};
  }
  throw std::logic_error("FurnitureSize: unknown kind");
}

namespace {
std::string FileOf(FurnitureKind kind) { return "objects/" + std::string(FurnitureName(kind)) + ".obj"; }
}  // namespace

MeshShape MakeFurniture(FurnitureKind kind) {
  MeshShape m = kind == FurnitureKind::kChair ? Chair() : kind == FurnitureKind::kPlantPot ? PlantPot() : RoundedBox();
  m.file = FileOf(kind);
  return m;
}

MeshShape PlaceMesh(const MeshShape& local, const Eigen::Vector3d& position, double yaw_rad, double scale) {
  MeshShape m = local;
  m.position = position;
  m.rotation = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  m.scale = scale;
  for (auto& v : m.vertices) v = position + m.rotation * (scale * v);
  return m;
}

std::vector<std::string> WriteFurnitureFiles(const Scene& scene, const std::filesystem::path& dir) {
  std::vector<std::string> written;
  for (FurnitureKind k : {FurnitureKind::kChair, FurnitureKind::kPlantPot, FurnitureKind::kRoundedBox}) {
    const std::string file = FileOf(k);
    const bool used = std::any_of(scene.objects.begin(), scene.objects.end(), [&](const Object& o) {
      const auto* mesh = std::get_if<MeshShape>(&o.shape);
      return mesh && mesh->file == file;
    });
    if (used) {
      const MeshShape local = MakeFurniture(k);
      std::filesystem::create_directories((dir / local.file).parent_path());
      WriteFileAtomic(dir / local.file, ObjText(local, "envrecon sim::MakeFurniture: " + std::string(FurnitureName(k)) +
                                                           " (texture atlas: the pattern '" + std::string(FurnitureName(k)) + "')"));
      written.push_back(local.file);
    }
  }
  return written;
}

std::string ObjText(const MeshShape& local, std::string_view comment) {
  if (local.corner_uv.size() != 3 * local.triangles.size())
    throw OptionError("ObjText: the mesh needs texture coordinates for every triangle corner");
  std::ostringstream o;
  o.precision(9);
  o << "# " << comment << "\n";
  for (const V3& v : local.vertices) o << "v " << v.x() << ' ' << v.y() << ' ' << v.z() << "\n";
  for (const V2& t : local.corner_uv) o << "vt " << t.x() << ' ' << 1.0 - t.y() << "\n";
  for (size_t t = 0; t < local.triangles.size(); ++t) {
    o << 'f';
    for (int c = 0; c < 3; ++c) o << ' ' << local.triangles[t][c] + 1 << '/' << 3 * t + c + 1;
    o << "\n";
  }
  return o.str();
}

}  // namespace envrecon::sim
