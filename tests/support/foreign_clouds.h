// Point-cloud files the way other tools write them (PCL's PCD, a binary
// PLY), for tests of the readers and of clouds that are not ours.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace envrecon::test {

// A camera at `eye` looking at `target` (z forward, y down, x right).
inline Eigen::Isometry3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear().col(0) = x, t.linear().col(1) = y, t.linear().col(2) = z;
  t.translation() = eye;
  return t;
}

// A small LZF compressor: literal runs, plus back references where the next
// bytes repeat ones 1, 4 or 8 back (the format's two forms).
inline std::string LzfCompress(const std::string& in) {
  std::string out, lit;
  auto flush = [&]() {
    for (size_t k = 0; k < lit.size(); k += 32) {
      const size_t n = std::min<size_t>(32, lit.size() - k);
      out.push_back(static_cast<char>(n - 1));
      out.append(lit, k, n);
    }
    lit.clear();
  };
  size_t i = 0;
  while (i < in.size()) {
    size_t best_len = 0, best_back = 0;
    for (size_t back : {1u, 4u, 8u}) {
      if (back > i) continue;
      size_t len = 0;
      while (i + len < in.size() && len < 264 && in[i + len] == in[i + len - back]) ++len;
      if (len > best_len) best_len = len, best_back = back;
    }
    if (best_len >= 3) {
      flush();
      const size_t len = best_len - 2, off = best_back - 1;
      if (len < 7) {
        out.push_back(static_cast<char>((len << 5) | (off >> 8)));
      } else {
        out.push_back(static_cast<char>((7 << 5) | (off >> 8)));
        out.push_back(static_cast<char>(len - 7));
      }
      out.push_back(static_cast<char>(off & 0xFF));
      i += best_len;
    } else {
      lit.push_back(in[i++]);
    }
  }
  flush();
  return out;
}

// An organised PCD (fields x y z intensity, float) of a rows x cols grid in
// row-major order; NaN points are absent cells. data: ascii, binary or
// binary_compressed.
inline std::string PcdOfGrid(int rows, int cols, const std::vector<Eigen::Vector3d>& grid, const std::string& data,
                             const Eigen::Vector3d& viewpoint = Eigen::Vector3d::Zero()) {
  const size_t n = static_cast<size_t>(rows) * cols;
  std::vector<float> f(n * 4, std::nanf(""));
  for (size_t k = 0; k < n; ++k) {
    if (!grid[k].allFinite()) continue;
    for (int a = 0; a < 3; ++a) f[k * 4 + a] = static_cast<float>(grid[k][a]);
    f[k * 4 + 3] = 1.0f;
  }
  std::string out = "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\n"
                    "TYPE F F F F\nCOUNT 1 1 1 1\nWIDTH " + std::to_string(cols) + "\nHEIGHT " + std::to_string(rows) +
                    "\nVIEWPOINT " + std::to_string(viewpoint.x()) + " " + std::to_string(viewpoint.y()) + " " +
                    std::to_string(viewpoint.z()) + " 1 0 0 0\nPOINTS " + std::to_string(n) + "\nDATA " + data + "\n";
  if (data == "ascii") {
    for (size_t k = 0; k < n; ++k) {
      for (int a = 0; a < 4; ++a)
        out += (a ? " " : "") + (std::isnan(f[k * 4 + a]) ? std::string("nan") : std::to_string(f[k * 4 + a]));
      out += "\n";
    }
  } else if (data == "binary") {
    out.append(reinterpret_cast<const char*>(f.data()), f.size() * 4);
  } else {  // binary_compressed: field-major, LZF
    std::string soa(n * 16, '\0');
    for (size_t k = 0; k < n; ++k)
      for (int a = 0; a < 4; ++a) std::memcpy(&soa[a * n * 4 + k * 4], &f[k * 4 + a], 4);
    const std::string z = LzfCompress(soa);
    const uint32_t sizes[2] = {static_cast<uint32_t>(z.size()), static_cast<uint32_t>(soa.size())};
    out.append(reinterpret_cast<const char*>(sizes), 8);
    out += z;
  }
  return out;
}

// A binary little-endian PLY of bare vertices (float x y z, uchar colour),
// no grid: an unorganised cloud as a meshing or TLS tool exports it.
inline std::string BinaryPlyOf(const std::vector<Eigen::Vector3d>& points) {
  std::string out = "ply\nformat binary_little_endian 1.0\ncomment written by a test, like any TLS export\nelement vertex " +
                    std::to_string(points.size()) +
                    "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
                    "property uchar blue\nend_header\n";
  for (const auto& p : points) {
    const float v[3] = {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
    out.append(reinterpret_cast<const char*>(v), 12);
    out.append(3, static_cast<char>(128));
  }
  return out;
}

}  // namespace envrecon::test
