// Point-cloud files as reconstruction input, so data from other scanners
// works: PLY (recon/io/ply.h; int `scan` and `beam` give the grid), PCD (ascii,
// binary, binary_compressed; organised when HEIGHT > 1, NaN points kept as
// absent cells) and plain XYZ text (x y z per line). Errors name the file and
// the line or byte where it breaks. Points that are not finite (NaN, inf) are
// left out and counted in Cloud::non_finite_skipped, in every format: an
// organised cloud's are absent cells.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "recon/data/cloud.h"

namespace envrecon {

Cloud ParsePcd(std::string_view bytes, const std::string& file);
Cloud ParseXyz(std::string_view text, const std::string& file);
// By extension: .ply, .pcd, .xyz (or .txt).
Cloud ReadCloudFile(const std::filesystem::path& path);

// LZF decompression (the format of PCD's binary_compressed data); throws
// InputError naming `file` if the stream is corrupt or does not give `expected` bytes.
std::string LzfDecompress(std::string_view in, size_t expected, const std::string& file, long long offset);

// Makes a grid of an organised cloud (rows x cols, cell -> point or -1) and
// estimates its angular steps from the points as seen from `viewpoint`.
void OrganiseCloud(Cloud& cloud, int rows, int cols, const std::vector<int32_t>& cell, const Eigen::Vector3d& viewpoint);

}  // namespace envrecon
