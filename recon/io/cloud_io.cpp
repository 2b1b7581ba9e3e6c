#include "recon/io/cloud_io.h"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <Eigen/Cholesky>

#include "recon/base/error.h"
#include "recon/base/json_io.h"
#include "recon/geometry/plane.h"
#include "recon/io/ply.h"
#include "recon/base/text_io.h"

namespace envrecon {
namespace {

std::vector<std::string_view> Words(std::string_view l) {
  std::vector<std::string_view> w;
  size_t i = 0;
  while (i < l.size()) {
    while (i < l.size() && (l[i] == ' ' || l[i] == '\t' || l[i] == '\r')) ++i;
    const size_t b = i;
    while (i < l.size() && l[i] != ' ' && l[i] != '\t' && l[i] != '\r') ++i;
    if (i > b) w.push_back(l.substr(b, i - b));
  }
  return w;
}

double ReadField(const char* p, char type, int size) {
  if (type == 'F' && size == 4) { float v; std::memcpy(&v, p, 4); return v; }
  if (type == 'F' && size == 8) { double v; std::memcpy(&v, p, 8); return v; }
  if (type == 'I') {
    if (size == 1) { int8_t v; std::memcpy(&v, p, 1); return v; }
    if (size == 2) { int16_t v; std::memcpy(&v, p, 2); return v; }
    if (size == 4) { int32_t v; std::memcpy(&v, p, 4); return v; }
    if (size == 8) { int64_t v; std::memcpy(&v, p, 8); return static_cast<double>(v); }
  }
  if (type == 'U') {
    if (size == 1) { uint8_t v; std::memcpy(&v, p, 1); return v; }
    if (size == 2) { uint16_t v; std::memcpy(&v, p, 2); return v; }
    if (size == 4) { uint32_t v; std::memcpy(&v, p, 4); return v; }
    if (size == 8) { uint64_t v; std::memcpy(&v, p, 8); return static_cast<double>(v); }
  }
  return std::nan("");
}

// Median of the angles between neighbours along rows and along columns.
double MedianAngle(const Cloud& c, const Grid& g, const Eigen::Vector3d& vp, int dr, int dc) {
  std::vector<double> a;
  for (int r = 0; r + dr < g.rows; r += std::max(1, g.rows / 64))
    for (int col = 0; col + dc < g.cols; col += std::max(1, g.cols / 64)) {
      const int32_t i = g.At(r, col), j = g.At(r + dr, col + dc);
      if (i < 0 || j < 0) continue;
      const Eigen::Vector3d u = (c.points[i] - vp).normalized(), w = (c.points[j] - vp).normalized();
      a.push_back(std::acos(std::clamp(u.dot(w), -1.0, 1.0)));
    }
  if (a.empty()) return 0;
  std::nth_element(a.begin(), a.begin() + static_cast<long>(a.size() / 2), a.end());
  return a[a.size() / 2];
}

}  // namespace

std::optional<Eigen::Vector3d> EstimateGridViewpoint(const std::vector<Eigen::Vector3d>& points, int rows, int cols,
                                                     const std::vector<int32_t>& cell, const Eigen::Vector3d& prior) {
  if (rows < 1 || cols < 1 || cell.size() != static_cast<size_t>(rows) * static_cast<size_t>(cols)) return std::nullopt;
  // Each row's and column's sums (PlaneSums: about the first point seen).
  // Some 128 rows and 128 columns, evenly, each from the rows taken: a
  // plane is well measured on a few hundred points, and the file is read
  // at 20 bytes a point.
  const int every_row = std::max(1, rows / 128), every_col = std::max(1, cols / 128);
  const size_t taken_rows = static_cast<size_t>((rows + every_row - 1) / every_row);
  std::vector<PlaneSums> lines(taken_rows + static_cast<size_t>((cols + every_col - 1) / every_col));
  for (int r = 0; r < rows; r += every_row)
    for (int c = 0; c < cols; ++c) {
      const int32_t i = cell[static_cast<size_t>(r) * static_cast<size_t>(cols) + static_cast<size_t>(c)];
      if (i < 0 || static_cast<size_t>(i) >= points.size() || !points[static_cast<size_t>(i)].allFinite()) continue;
      lines[static_cast<size_t>(r / every_row)].Add(points[static_cast<size_t>(i)]);
      if (c % every_col == 0) lines[taken_rows + static_cast<size_t>(c / every_col)].Add(points[static_cast<size_t>(i)]);
    }
  std::vector<std::pair<Eigen::Vector3d, double>> planes;  // unit normal n, offset d: n . x = d
  for (const PlaneSums& l : lines) {
    if (l.n < 20) continue;
    const Plane fit = FitPlane(l, prior);  // eigenvalues ascending; the normal's sign does not matter here
    const Eigen::Vector3d& lambda = fit.eigenvalues;
    if (!(lambda[2] > 0) || lambda[1] < 1e-3 * lambda[2] || lambda[0] > 1e-4 * lambda[1]) continue;
    planes.emplace_back(fit.normal, fit.d);
  }
  if (planes.size() < 8) return std::nullopt;
  // Least squares, a little toward `prior` (it decides only along what the
  // planes leave free).
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const auto& [n, d] : planes) a.noalias() += n * n.transpose(), b += n * d;
  const double eps = 1e-6 * a.trace();
  const Eigen::Vector3d x = (a + eps * Eigen::Matrix3d::Identity()).ldlt().solve(b + eps * prior);
  if (!x.allFinite()) return std::nullopt;
  std::vector<double> off;
  off.reserve(planes.size());
  for (const auto& [n, d] : planes) off.push_back(std::abs(n.dot(x) - d));
  std::nth_element(off.begin(), off.begin() + static_cast<ptrdiff_t>(off.size() / 2), off.end());
  if (!(off[off.size() / 2] <= 0.1)) return std::nullopt;
  return x;
}

std::string LzfDecompress(std::string_view in, size_t expected, const std::string& file, long long offset) {
  std::string out;
  out.reserve(expected);
  size_t ip = 0;
  while (ip < in.size()) {
    const unsigned ctrl = static_cast<unsigned char>(in[ip++]);
    if (ctrl < 32) {  // a literal run of ctrl + 1 bytes
      const size_t len = ctrl + 1;
      if (ip + len > in.size()) throw InputError::AtByte(file, offset + static_cast<long long>(ip), "LZF literal runs past the data");
      if (out.size() + len > expected) throw InputError::AtByte(file, offset + static_cast<long long>(ip), "LZF data longer than declared");
      out.append(in.substr(ip, len));
      ip += len;
    } else {  // a back reference
      size_t len = ctrl >> 5;
      if (len == 7) {
        if (ip >= in.size()) throw InputError::AtByte(file, offset + static_cast<long long>(ip), "LZF stream ends in a reference");
        len += static_cast<unsigned char>(in[ip++]);
      }
      if (ip >= in.size()) throw InputError::AtByte(file, offset + static_cast<long long>(ip), "LZF stream ends in a reference");
      const size_t back = ((ctrl & 0x1Fu) << 8) + static_cast<unsigned char>(in[ip++]) + 1;
      len += 2;
      if (back > out.size()) throw InputError::AtByte(file, offset + static_cast<long long>(ip), "LZF reference before the start");
      if (out.size() + len > expected) throw InputError::AtByte(file, offset + static_cast<long long>(ip), "LZF data longer than declared");
      const size_t from = out.size() - back;
      for (size_t k = 0; k < len; ++k) out.push_back(out[from + k]);  // may overlap
    }
  }
  if (out.size() != expected)
    throw InputError::AtByte(file, offset + static_cast<long long>(in.size()),
                             "LZF data gives " + std::to_string(out.size()) + " bytes, the header says " + std::to_string(expected));
  return out;
}

void OrganiseCloud(Cloud& cloud, int rows, int cols, const std::vector<int32_t>& cell, const Eigen::Vector3d& vp) {
  Grid g;
  g.rows = rows;
  g.cols = cols;
  g.cell = cell;
  cloud.grid_id.assign(cloud.size(), 0);
  cloud.row.assign(cloud.size(), -1);
  cloud.col.assign(cloud.size(), -1);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const int32_t i = g.At(r, c);
      if (i >= 0) cloud.row[i] = r, cloud.col[i] = c;
    }
  g.row_step_rad = MedianAngle(cloud, g, vp, 1, 0);
  g.col_step_rad = MedianAngle(cloud, g, vp, 0, 1);
  if (!(g.row_step_rad > 0) || !(g.col_step_rad > 0)) {
    // Too few neighbours to tell: treat it as unorganised.
    cloud.grid_id.assign(cloud.size(), -1);
    return;
  }
  cloud.grids.push_back(std::move(g));
}

Cloud ParsePcd(std::string_view bytes, const std::string& file) {
  size_t pos = 0;
  long line_no = 0;
  std::vector<std::string> fields;
  std::vector<int> sizes, counts;
  std::vector<char> types;
  long long width = -1, height = 1, points = -1;
  Eigen::Vector3d vp = Eigen::Vector3d::Zero();
  std::string data;
  auto fail = [&](const std::string& m) { throw InputError::AtLine(file, line_no, m); };
  while (data.empty()) {
    if (pos >= bytes.size()) throw InputError::AtLine(file, line_no + 1, "header ends before its DATA line");
    size_t e = bytes.find('\n', pos);
    if (e == std::string_view::npos) e = bytes.size();
    const std::string_view l = bytes.substr(pos, e - pos);
    pos = std::min(bytes.size(), e + 1);
    ++line_no;
    const auto w = Words(l);
    if (w.empty() || w[0][0] == '#') continue;
    auto ints = [&](std::vector<int>& v) {
      for (size_t k = 1; k < w.size(); ++k) {
        int x = 0;
        auto r = std::from_chars(w[k].data(), w[k].data() + w[k].size(), x);
        if (r.ec != std::errc() || x <= 0) fail("expected positive integers");
        v.push_back(x);
      }
    };
    auto one = [&](long long& v) {
      if (w.size() != 2) fail("expected one number");
      auto r = std::from_chars(w[1].data(), w[1].data() + w[1].size(), v);
      if (r.ec != std::errc() || v < 0 || v > (1ll << 32)) fail("bad number '" + Printable(w[1]) + "'");
    };
    if (w[0] == "VERSION") continue;
    else if (w[0] == "FIELDS") for (size_t k = 1; k < w.size(); ++k) fields.emplace_back(w[k]);
    else if (w[0] == "SIZE") ints(sizes);
    else if (w[0] == "COUNT") ints(counts);
    else if (w[0] == "TYPE") {
      for (size_t k = 1; k < w.size(); ++k) {
        if (w[k].size() != 1 || (w[k][0] != 'F' && w[k][0] != 'I' && w[k][0] != 'U')) fail("TYPE must be F, I or U");
        types.push_back(w[k][0]);
      }
    } else if (w[0] == "WIDTH") one(width);
    else if (w[0] == "HEIGHT") one(height);
    else if (w[0] == "POINTS") one(points);
    else if (w[0] == "VIEWPOINT") {
      if (w.size() != 8) fail("VIEWPOINT needs tx ty tz qw qx qy qz");
      for (int k = 0; k < 3; ++k) std::from_chars(w[1 + k].data(), w[1 + k].data() + w[1 + k].size(), vp[k]);
    } else if (w[0] == "DATA") {
      if (w.size() != 2) fail("expected DATA ascii, binary or binary_compressed");
      data = std::string(w[1]);
      if (data != "ascii" && data != "binary" && data != "binary_compressed") fail("unknown DATA '" + Printable(data) + "'");
    } else {
      fail("unknown header line '" + Printable(w[0]) + "'");
    }
  }
  if (counts.empty()) counts.assign(fields.size(), 1);
  if (fields.empty() || sizes.size() != fields.size() || types.size() != fields.size() || counts.size() != fields.size())
    fail("FIELDS, SIZE, TYPE and COUNT must have one entry per field");
  if (width < 0) fail("header has no WIDTH");
  if (points < 0) points = width * height;
  if (points != width * height) fail("POINTS must equal WIDTH x HEIGHT");
  int fx = -1, fy = -1, fz = -1;
  std::vector<size_t> offset(fields.size());
  size_t record = 0;
  for (size_t k = 0; k < fields.size(); ++k) {
    if (fields[k] == "x") fx = static_cast<int>(k);
    if (fields[k] == "y") fy = static_cast<int>(k);
    if (fields[k] == "z") fz = static_cast<int>(k);
    offset[k] = record;
    record += static_cast<size_t>(sizes[k]) * static_cast<size_t>(counts[k]);
  }
  if (fx < 0 || fy < 0 || fz < 0) fail("FIELDS must include x, y and z");
  for (int f : {fx, fy, fz})
    if (types[f] != 'F' || (sizes[f] != 4 && sizes[f] != 8)) fail("x, y and z must be F 4 or F 8");
  const size_t n = static_cast<size_t>(points);
  // The declared count must fit in the bytes present before anything is allocated
  // (an ascii point takes at least 6 bytes, "0 0 0\n"; compressed data is checked below).
  const size_t body_size = bytes.size() - pos;
  if (data == "ascii" && n > body_size / 6 + 1)
    throw InputError::AtLine(file, line_no, "POINTS " + std::to_string(n) + " cannot fit in the " + std::to_string(body_size) + " bytes that follow");
  if (data == "binary" && n * record > body_size)
    throw InputError::AtByte(file, static_cast<long long>(bytes.size()), "binary data ends after " +
                                 std::to_string(body_size / std::max<size_t>(1, record)) + " of " + std::to_string(n) + " points (truncated)");
  if (data == "binary_compressed" && n * record > (size_t{1} << 34))
    throw InputError::AtLine(file, line_no, "POINTS x record size is too large");
  std::vector<Eigen::Vector3d> all(n);
  if (data == "ascii") {
    TextCursor cur(bytes.substr(pos), file);
    for (size_t i = 0; i < n; ++i) {
      if (!cur.NextLine()) throw InputError::AtLine(file, line_no + cur.line_number() + 1, "file ends after " + std::to_string(i) + " of " + std::to_string(n) + " points");
      double v[3] = {0, 0, 0};
      for (size_t k = 0; k < fields.size(); ++k)
        for (int c = 0; c < counts[k]; ++c) {
          const std::string_view word = cur.Word(fields[k].c_str());
          double x = 0;
          if (word == "nan" || word == "NaN") x = std::nan("");
          else {
            auto r = std::from_chars(word.data(), word.data() + word.size(), x);
            if (r.ec != std::errc()) throw InputError::AtLine(file, line_no + cur.line_number(), "expected a number for " + fields[k] + ", found '" + Printable(word) + "'");
          }
          if (c == 0 && static_cast<int>(k) == fx) v[0] = x;
          if (c == 0 && static_cast<int>(k) == fy) v[1] = x;
          if (c == 0 && static_cast<int>(k) == fz) v[2] = x;
        }
      all[i] = {v[0], v[1], v[2]};
    }
  } else {
    static_assert(std::endian::native == std::endian::little, "PCD binary data is little-endian");
    std::string decoded;
    std::string_view body = bytes.substr(pos);
    if (data == "binary") {
      if (body.size() < n * record)
        throw InputError::AtByte(file, static_cast<long long>(pos + body.size()), "binary data ends after " +
                                     std::to_string(body.size() / std::max<size_t>(1, record)) + " of " + std::to_string(n) + " points (truncated)");
      for (size_t i = 0; i < n; ++i) {
        const char* p = body.data() + i * record;
        all[i] = {ReadField(p + offset[fx], 'F', sizes[fx]), ReadField(p + offset[fy], 'F', sizes[fy]), ReadField(p + offset[fz], 'F', sizes[fz])};
      }
    } else {
      if (body.size() < 8) throw InputError::AtByte(file, static_cast<long long>(pos), "binary_compressed data has no size header");
      uint32_t packed = 0, unpacked = 0;
      std::memcpy(&packed, body.data(), 4);
      std::memcpy(&unpacked, body.data() + 4, 4);
      if (unpacked != n * record)
        throw InputError::AtByte(file, static_cast<long long>(pos + 4), "uncompressed size " + std::to_string(unpacked) +
                                     " is not POINTS x record size " + std::to_string(n * record));
      if (body.size() < 8 + static_cast<size_t>(packed))
        throw InputError::AtByte(file, static_cast<long long>(pos + body.size()), "compressed data truncated (" +
                                     std::to_string(body.size() - 8) + " of " + std::to_string(packed) + " bytes)");
      decoded = LzfDecompress(body.substr(8, packed), unpacked, file, static_cast<long long>(pos + 8));
      // Field-major after decompression: all of field 0, then field 1, ...
      for (size_t i = 0; i < n; ++i) {
        double v[3];
        const int f3[3] = {fx, fy, fz};
        for (int a = 0; a < 3; ++a) {
          const int f = f3[a];
          const size_t base = offset[f] * n + i * static_cast<size_t>(sizes[f]) * counts[f];
          v[a] = ReadField(decoded.data() + base, 'F', sizes[f]);
        }
        all[i] = {v[0], v[1], v[2]};
      }
    }
  }
  Cloud cloud;
  std::vector<int32_t> cell(n, -1);
  for (size_t i = 0; i < n; ++i) {
    if (!all[i].allFinite()) {  // an absent cell (or point)
      ++cloud.non_finite_skipped;
      continue;
    }
    cell[i] = static_cast<int32_t>(cloud.points.size());
    cloud.points.push_back(all[i]);
  }
  // An organised cloud whose VIEWPOINT is the format's default (the origin,
  // which writers leave whatever the frame): where the grid's lines meet
  // (EstimateGridViewpoint), else the origin; any other VIEWPOINT as given.
  if (height > 1 && vp.isZero(0.0))
    vp = EstimateGridViewpoint(cloud.points, static_cast<int>(height), static_cast<int>(width), cell, vp).value_or(vp);
  cloud.SetOneViewpoint(vp);
  cloud.viewpoint_measured = true;  // the file's VIEWPOINT, or its grid's
  if (height > 1) OrganiseCloud(cloud, static_cast<int>(height), static_cast<int>(width), cell, vp);
  else cloud.grid_id.assign(cloud.size(), -1);
  return cloud;
}

Cloud ParseXyz(std::string_view text, const std::string& file) {
  Cloud cloud;
  TextCursor cur(text, file);
  while (cur.NextLine()) {
    Eigen::Vector3d p;
    p.x() = cur.Number("x");
    p.y() = cur.Number("y");
    p.z() = cur.Number("z");
    // Further columns (colour, intensity) are ignored; a point that is not finite is left out and counted.
    if (p.allFinite()) cloud.points.push_back(p);
    else ++cloud.non_finite_skipped;
  }
  if (cloud.points.empty())
    throw InputError(file + ": no points" + (cloud.non_finite_skipped ? " (" + std::to_string(cloud.non_finite_skipped) + " not finite)" : ""));
  cloud.SetOneViewpoint(Eigen::Vector3d::Zero());
  cloud.grid_id.assign(cloud.size(), -1);
  return cloud;
}

Cloud ParsePlyCloud(std::string_view bytes, const std::string& file) {
  Cloud cloud;
  PlyPoints ply = ParsePly(bytes, file);
  // A vertex that is not finite is left out and counted (on a grid: an absent cell).
  size_t kept = 0;
  for (size_t i = 0; i < ply.points.size(); ++i) {
    if (!ply.points[i].allFinite()) continue;
    ply.points[kept] = ply.points[i];
    if (!ply.scan.empty()) ply.scan[kept] = ply.scan[i], ply.beam[kept] = ply.beam[i];
    ++kept;
  }
  cloud.non_finite_skipped = ply.points.size() - kept;
  ply.points.resize(kept);
  if (!ply.scan.empty()) ply.scan.resize(kept), ply.beam.resize(kept);
  if (ply.points.empty()) throw InputError(file + ": no finite points");
  cloud.points = std::move(ply.points);
  cloud.SetOneViewpoint(Eigen::Vector3d::Zero());
  cloud.grid_id.assign(cloud.size(), -1);
  if (!ply.scan.empty()) {
    int rows = 0, cols = 0;
    for (size_t i = 0; i < cloud.size(); ++i) {
      if (ply.scan[i] < 0 || ply.beam[i] < 0 || ply.scan[i] > (1 << 20) || ply.beam[i] > (1 << 20))
        throw InputError(file + ": vertex " + std::to_string(i) + ": scan and beam must be in [0, 2^20]");
      rows = std::max(rows, ply.scan[i] + 1);
      cols = std::max(cols, ply.beam[i] + 1);
    }
    // At most 2^28 cells, and at most 1024 a point (a sweep of mostly open
    // sky still has a return in every thousandth; a few vertices cannot ask for gigabytes).
    const long long cells = static_cast<long long>(rows) * cols;
    if (cells > (1ll << 28) || cells > 1024ll * static_cast<long long>(cloud.size()) + (1ll << 20))
      throw InputError(file + ": scan x beam grid too large (" + std::to_string(rows) + " x " + std::to_string(cols) + " for " +
                       std::to_string(cloud.size()) + " points)");
    std::vector<int32_t> cell(static_cast<size_t>(rows) * cols, -1);
    for (size_t i = 0; i < cloud.size(); ++i) {
      int32_t& c = cell[static_cast<size_t>(ply.scan[i]) * cols + ply.beam[i]];
      if (c >= 0) throw InputError(file + ": vertex " + std::to_string(i) + " repeats a (scan, beam) cell");
      c = static_cast<int32_t>(i);
    }
    // A PLY has no viewpoint: the grid's own, where its lines tell it (a
    // sweep written in a world frame, its sensor off the origin), else the origin.
    const Eigen::Vector3d vp = EstimateGridViewpoint(cloud.points, rows, cols, cell, Eigen::Vector3d::Zero()).value_or(Eigen::Vector3d::Zero());
    cloud.SetOneViewpoint(vp);
    OrganiseCloud(cloud, rows, cols, cell, vp);
  }
  return cloud;
}

Cloud ReadCloudFile(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  const std::string bytes = ReadWholeFile(path);
  Cloud cloud;
  if (ext == ".pcd") {
    cloud = ParsePcd(bytes, path.string());
  } else if (ext == ".xyz" || ext == ".txt") {
    cloud = ParseXyz(bytes, path.string());
  } else if (ext == ".ply") {
    cloud = ParsePlyCloud(bytes, path.string());
  } else {
    throw InputError(path.string() + ": unknown point-cloud extension '" + ext + "' (expected .ply, .pcd or .xyz)");
  }
  return cloud;
}

}  // namespace envrecon
