// PLY point clouds (ascii, binary_little_endian, binary_big_endian): the
// vertex element's x y z, optional int `scan` and `beam` (grid position)
// and `plane` (a label), any scalar types. Other elements are skipped.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace envrecon {

struct PlyPoints {
  std::vector<Eigen::Vector3d> points;
  std::vector<int32_t> scan, beam;   // empty unless the file has both
  std::vector<int32_t> plane;        // empty unless the file has it
};

// Throws InputError: "file:LINE: ..." in the header and ascii data, "file: byte N: ..." in binary data.
PlyPoints ParsePly(std::string_view bytes, const std::string& file);
PlyPoints ReadPly(const std::filesystem::path& path);

// Binary little-endian PLY with float x y z and int plane, in point order.
void WriteLabelsPly(const std::filesystem::path& path, const std::vector<Eigen::Vector3d>& points,
                    const std::vector<int32_t>& plane);

}  // namespace envrecon
