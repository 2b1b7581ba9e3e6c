#include "sim/texture.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "recon/base/error.h"

namespace envrecon::sim {
namespace {

// SplitMix64 (Steele, Lea and Flood 2014): a lattice hash for value noise.
uint64_t Mix(uint64_t z) {
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double Lattice(int64_t x, int64_t y, uint64_t seed) {
  const uint64_t h = Mix(seed ^ Mix(static_cast<uint64_t>(x) * 0x1F1F1F1Full ^ Mix(static_cast<uint64_t>(y))));
  return static_cast<double>(h >> 11) * 0x1.0p-53;
}

// Smooth value noise in [0, 1] with a period of `period` cells (tileable).
double ValueNoise(double x, double y, int period, uint64_t seed) {
  const double fx = std::floor(x), fy = std::floor(y);
  const double tx = x - fx, ty = y - fy;
  const double sx = tx * tx * (3 - 2 * tx), sy = ty * ty * (3 - 2 * ty);
  auto at = [&](int64_t i, int64_t j) {
    return Lattice(((i % period) + period) % period, ((j % period) + period) % period, seed);
  };
  const int64_t i = static_cast<int64_t>(fx), j = static_cast<int64_t>(fy);
  const double a = at(i, j) + sx * (at(i + 1, j) - at(i, j));
  const double b = at(i, j + 1) + sx * (at(i + 1, j + 1) - at(i, j + 1));
  return a + sy * (b - a);
}

// Fractal sum of octaves over the unit square (u, v in [0, 1)), tileable.
double Fbm(double u, double v, int base_cells, int octaves, uint64_t seed) {
  double sum = 0, amp = 0.5, norm = 0;
  for (int o = 0; o < octaves; ++o) {
    const int cells = base_cells << o;
    sum += amp * ValueNoise(u * cells, v * cells, cells, seed + 977 * o);
    norm += amp;
    amp *= 0.5;
  }
  return sum / norm;
}

void Put(ImageF& img, int x, int y, const Eigen::Vector3d& c) {
  for (int k = 0; k < 3; ++k) img.at(x, y, k) = static_cast<float>(std::clamp(c[k], 0.0, 1.0));
}

}  // namespace

bool IsPatternKind(const std::string& k) {
  return k == "plaster" || k == "tiles" || k == "posters" || k == "wood" || k == "checkerboard" || k == "chair" ||
         k == "plant_pot" || k == "rounded_box";
}

ImageF MakePattern(const std::string& kind, uint64_t seed, int w, int h) {
  if (!IsPatternKind(kind))
    throw OptionError("texture pattern '" + kind + "': expected plaster, tiles, posters, wood, checkerboard, chair, plant_pot or rounded_box");
  if (w < 8 || h < 8 || w > 8192 || h > 8192) throw OptionError("texture pattern: pixels must be in [8, 8192]");
  ImageF img(w, h, 3);
  if (kind == "checkerboard") {
    // Squares of kCheckerSquarePx with a white margin one square wide.
    const int s = kCheckerSquarePx;
    if (w % s || h % s || w < 4 * s || h < 4 * s)
      throw OptionError("checkerboard pattern: pixels must be multiples of " + std::to_string(s) + ", at least 4 squares a side");
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const int i = x / s, j = y / s;
        const bool margin = i == 0 || j == 0 || i == w / s - 1 || j == h / s - 1;
        Put(img, x, y, Eigen::Vector3d::Constant(!margin && (i + j) % 2 == 0 ? 0.05 : 0.95));
      }
    return img;
  }
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(0, 1);
  // Sheets and discs for posters, drawn over the mottled base.
  struct Sheet { double u0, v0, u1, v1; bool disc; Eigen::Vector3d colour; };
  std::vector<Sheet> sheets;
  if (kind == "posters") {
    for (int k = 0; k < 14; ++k) {
      const double su = 0.05 + 0.12 * uni(rng), sv = 0.08 + 0.2 * uni(rng);
      const double u0 = uni(rng) * (1 - su), v0 = uni(rng) * (1 - sv);
      Eigen::Vector3d c(0.2 + 0.8 * uni(rng), 0.2 + 0.8 * uni(rng), 0.2 + 0.8 * uni(rng));
      sheets.push_back({u0, v0, u0 + su, v0 + sv, k % 3 == 2, c});
    }
  }
  const int tiles_u = 8, tiles_v = std::max(1, static_cast<int>(std::lround(8.0 * h / w)));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double u = (x + 0.5) / w, v = (y + 0.5) / h;
      const double mottle = Fbm(u, v, 4, 5, seed);
      Eigen::Vector3d c;
      if (kind == "plaster") {
        c = Eigen::Vector3d::Constant(0.55 + 0.4 * mottle);
        c.x() += 0.05 * (Fbm(u, v, 3, 3, seed + 5) - 0.5);
      } else if (kind == "tiles") {
        const double tu = u * tiles_u, tv = v * tiles_v;
        const int iu = static_cast<int>(tu), iv = static_cast<int>(tv);
        const double gu = tu - iu, gv = tv - iv;
        const double tone = Lattice(iu, iv, seed + 17);
        const bool grout = gu < 0.04 || gu > 0.96 || gv < 0.04 || gv > 0.96;
        c = grout ? Eigen::Vector3d(0.3, 0.3, 0.32)
                  : Eigen::Vector3d(0.55 + 0.35 * tone, 0.5 + 0.3 * tone, 0.45 + 0.25 * tone) * (0.85 + 0.3 * mottle);
      } else if (kind == "wood") {
        const double grain = std::sin(2 * std::numbers::pi * (u * 18 + 3 * Fbm(u, v, 2, 3, seed + 3)));
        c = Eigen::Vector3d(0.55, 0.38, 0.22) * (0.8 + 0.15 * grain + 0.2 * mottle);
      } else if (kind == "chair") {
        // The furniture atlases (sim/furniture.h): wood in s < 0.5, a woven
        // fabric with a check in s >= 0.5.
        if (u < 0.5) {
          const double grain = std::sin(2 * std::numbers::pi * (u * 36 + 3 * Fbm(u, v, 2, 3, seed + 3)));
          c = Eigen::Vector3d(0.5, 0.32, 0.18) * (0.8 + 0.15 * grain + 0.2 * mottle);
        } else {
          const double weave = std::sin(2 * std::numbers::pi * u * 96) * std::sin(2 * std::numbers::pi * v * 96);
          const bool check = (static_cast<int>(u * 12) + static_cast<int>(v * 12)) % 2 == 0;
          c = (check ? Eigen::Vector3d(0.18, 0.42, 0.48) : Eigen::Vector3d(0.55, 0.62, 0.5)) * (0.85 + 0.08 * weave + 0.25 * mottle);
        }
      } else if (kind == "plant_pot") {
        // Terracotta with painted bands and a zigzag in t < 0.5; soil and leaves below.
        if (v < 0.5) {
          const double band = std::fmod(v * 10, 1.0);
          const double zig = std::abs(std::fmod(u * 24, 2.0) - 1.0);
          const bool paint = (band > 0.45 && band < 0.6) || std::abs(std::fmod(v * 10, 5.0) - 2.5 - 0.8 * (zig - 0.5)) < 0.12;
          c = paint ? Eigen::Vector3d(0.92, 0.86, 0.7) * (0.9 + 0.1 * mottle) : Eigen::Vector3d(0.72, 0.38, 0.24) * (0.8 + 0.3 * mottle);
        } else if (u < 0.5) {
          c = Eigen::Vector3d(0.3, 0.2, 0.12) * (0.5 + 0.9 * Fbm(u, v, 16, 3, seed + 7));
        } else {
          const double veins = std::abs(std::sin(2 * std::numbers::pi * (u * 20 + 2 * Fbm(u, v, 4, 2, seed + 9))));
          c = Eigen::Vector3d(0.2, 0.5, 0.15) * (0.5 + 0.5 * Fbm(u, v, 12, 3, seed + 13) + 0.3 * veins);
        }
      } else if (kind == "rounded_box") {
        // Orange plastic with ribs, a white label with lines of print, one per face chart (3 x 2).
        const double fu = std::fmod(u * 3, 1.0), fv = std::fmod(v * 2, 1.0);
        const bool rib = std::fmod(fv * 12, 1.0) < 0.12;
        c = Eigen::Vector3d(0.88, 0.52, 0.14) * ((rib ? 0.7 : 0.9) + 0.2 * mottle);
        if (fu > 0.25 && fu < 0.75 && fv > 0.3 && fv < 0.7) {
          const bool print = std::fmod((fv - 0.3) * 25, 1.0) < 0.45 && Lattice(static_cast<int>(fu * 40), static_cast<int>(fv * 25), seed + 21) < 0.7;
          c = print ? Eigen::Vector3d(0.1, 0.1, 0.12) : Eigen::Vector3d(0.93, 0.93, 0.9);
        }
      } else {  // posters
        c = Eigen::Vector3d::Constant(0.6 + 0.3 * mottle);
        for (const Sheet& s : sheets) {
          bool in;
          if (s.disc) {
            const double cu = 0.5 * (s.u0 + s.u1), cv = 0.5 * (s.v0 + s.v1), r = 0.5 * std::min(s.u1 - s.u0, (s.v1 - s.v0) * h / w);
            in = std::hypot(u - cu, (v - cv) * h / w) < r;
          } else {
            in = u >= s.u0 && u < s.u1 && v >= s.v0 && v < s.v1;
          }
          if (in) c = s.colour * (0.8 + 0.4 * Fbm(u, v, 8, 2, seed + 11));
        }
      }
      Put(img, x, y, c);
    }
  return img;
}

Eigen::Vector3d SampleRepeat(const ImageF& img, double s, double t) {
  const double x = (s - std::floor(s)) * img.width - 0.5, y = (t - std::floor(t)) * img.height - 0.5;
  const double fx = std::floor(x), fy = std::floor(y);
  const double ax = x - fx, ay = y - fy;
  auto wrap = [](int i, int n) { return ((i % n) + n) % n; };
  const int x0 = wrap(static_cast<int>(fx), img.width), x1 = wrap(static_cast<int>(fx) + 1, img.width);
  const int y0 = wrap(static_cast<int>(fy), img.height), y1 = wrap(static_cast<int>(fy) + 1, img.height);
  Eigen::Vector3d out;
  for (int k = 0; k < 3; ++k) {
    const int c = std::min(k, img.channels - 1);
    const double a = img.at(x0, y0, c) + ax * (img.at(x1, y0, c) - img.at(x0, y0, c));
    const double b = img.at(x0, y1, c) + ax * (img.at(x1, y1, c) - img.at(x0, y1, c));
    out[k] = a + ay * (b - a);
  }
  return out;
}

SceneTextures::SceneTextures(const Scene& scene) : scene_(&scene), images_(scene.materials.size()) {
  const std::filesystem::path base = scene.source_file.empty() ? std::filesystem::path() : scene.source_file.parent_path();
  for (size_t m = 0; m < scene.materials.size(); ++m) {
    const auto& t = scene.materials[m].texture;
    if (!t) continue;
    images_[m] = t->pattern.empty() ? ReadImageF(base / t->image) : MakePattern(t->pattern, t->seed, t->pixels.x(), t->pixels.y());
  }
}

Eigen::Vector2d SceneTextures::Coordinates(int m, const Eigen::Vector3d& p) const {
  const TextureMap& t = *scene_->materials[m].texture;
  const Eigen::Vector3d q = p - t.origin;
  return {q.dot(t.u_axis) / t.size_m.x(), q.dot(t.v_axis) / t.size_m.y()};
}

Eigen::Vector3d SceneTextures::Albedo(int m, const Eigen::Vector3d& p, double footprint_m) const {
  const Material& mat = scene_->materials[m];
  if (!mat.texture || images_[m].empty()) return mat.color;
  const TextureMap& t = *mat.texture;
  if (!(footprint_m > 0)) {
    const Eigen::Vector2d st = Coordinates(m, p);
    return mat.color.cwiseProduct(SampleRepeat(images_[m], st.x(), st.y()));
  }
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      const Eigen::Vector3d q = p + footprint_m * (((i + 0.5) / 4 - 0.5) * t.u_axis + ((j + 0.5) / 4 - 0.5) * t.v_axis);
      const Eigen::Vector2d st = Coordinates(m, q);
      sum += SampleRepeat(images_[m], st.x(), st.y());
    }
  return mat.color.cwiseProduct(sum / 16.0);
}

}  // namespace envrecon::sim
