// Point-cloud files as reconstruction input, so data from other scanners
// works: PLY (recon/io/ply.h; int `scan` and `beam` give the grid), PCD (ascii,
// binary, binary_compressed; organised when HEIGHT > 1, NaN points kept as
// absent cells) and plain XYZ text (x y z per line). A PLY's grid, and an
// organised PCD whose VIEWPOINT is the format's default, are seen from
// EstimateGridViewpoint's point (else the origin). Errors name the file and
// the line or byte where it breaks. Points that are not finite (NaN, inf) are
// left out and counted in Cloud::non_finite_skipped, in every format: an
// organised cloud's are absent cells.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "recon/data/cloud.h"

namespace envrecon {

Cloud ParsePcd(std::string_view bytes, const std::string& file);

// Where a scan grid was seen from, from the grid alone (for files that
// carry no viewpoint). The returns of one scan line of a line scanner
// (tilting or spinning) lie in one plane through its optical centre,
// whatever they hit, and so do the rays of a camera's image row or column:
// the point nearest, in least squares, to the planes of every grid row and
// column whose returns are coplanar (across under 1e-4 of their spread, and
// spread in two directions) is the centre. Where those planes leave a line
// free (a tilting scanner's scan planes all contain its tilt axis) the
// point of it nearest `prior`. nullopt where fewer than 8 lines are coplanar
// or their planes pass farther than 0.1 m from the point (median): not a
// scanner's grid. `cell`: rows x cols point indices, -1 absent.
std::optional<Eigen::Vector3d> EstimateGridViewpoint(const std::vector<Eigen::Vector3d>& points, int rows, int cols,
                                                     const std::vector<int32_t>& cell, const Eigen::Vector3d& prior);
Cloud ParseXyz(std::string_view text, const std::string& file);
// A PLY's vertices as a cloud: non-finite ones left out and counted, a
// grid from int `scan` and `beam` where it has them (each cell once), its
// viewpoint from EstimateGridViewpoint (else the origin).
Cloud ParsePlyCloud(std::string_view bytes, const std::string& file);
// By extension: .ply, .pcd, .xyz (or .txt).
Cloud ReadCloudFile(const std::filesystem::path& path);

// LZF decompression (the format of PCD's binary_compressed data); throws
// InputError naming `file` if the stream is corrupt or does not give `expected` bytes.
std::string LzfDecompress(std::string_view in, size_t expected, const std::string& file, long long offset);

// Makes a grid of an organised cloud (rows x cols, cell -> point or -1) and
// estimates its angular steps from the points as seen from `viewpoint`.
void OrganiseCloud(Cloud& cloud, int rows, int cols, const std::vector<int32_t>& cell, const Eigen::Vector3d& viewpoint);

}  // namespace envrecon
