#include "recon/io/ply.h"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <stdexcept>

#include "recon/base/error.h"
#include "recon/base/json_io.h"
#include "recon/base/text_io.h"

namespace envrecon {
namespace {

enum class Type { kI8, kU8, kI16, kU16, kI32, kU32, kF32, kF64 };

bool ParseType(std::string_view s, Type& t) {
  static const struct { const char* a; const char* b; Type t; } kNames[] = {
      {"char", "int8", Type::kI8},    {"uchar", "uint8", Type::kU8},   {"short", "int16", Type::kI16},
      {"ushort", "uint16", Type::kU16}, {"int", "int32", Type::kI32},  {"uint", "uint32", Type::kU32},
      {"float", "float32", Type::kF32}, {"double", "float64", Type::kF64}};
  for (const auto& n : kNames)
    if (s == n.a || s == n.b) return t = n.t, true;
  return false;
}

size_t Size(Type t) {
  switch (t) {
    case Type::kI8: case Type::kU8: return 1;
    case Type::kI16: case Type::kU16: return 2;
    case Type::kI32: case Type::kU32: case Type::kF32: return 4;
    case Type::kF64: return 8;
  }
  return 0;
}

struct Property {
  std::string name;
  Type type = Type::kF32;
  bool list = false;
  Type count_type = Type::kU8;
};

struct Element {
  std::string name;
  long long count = 0;
  std::vector<Property> props;
};

double ReadBinary(const char* p, Type t, bool swap) {
  char buf[8];
  const size_t n = Size(t);
  std::memcpy(buf, p, n);
  if (swap) std::reverse(buf, buf + n);
  switch (t) {
    case Type::kI8: { int8_t v; std::memcpy(&v, buf, 1); return v; }
    case Type::kU8: { uint8_t v; std::memcpy(&v, buf, 1); return v; }
    case Type::kI16: { int16_t v; std::memcpy(&v, buf, 2); return v; }
    case Type::kU16: { uint16_t v; std::memcpy(&v, buf, 2); return v; }
    case Type::kI32: { int32_t v; std::memcpy(&v, buf, 4); return v; }
    case Type::kU32: { uint32_t v; std::memcpy(&v, buf, 4); return v; }
    case Type::kF32: { float v; std::memcpy(&v, buf, 4); return v; }
    case Type::kF64: { double v; std::memcpy(&v, buf, 8); return v; }
  }
  return 0;
}

}  // namespace

PlyPoints ParsePly(std::string_view bytes, const std::string& file) {
  // Header: text lines up to "end_header".
  size_t pos = 0;
  long line_no = 0;
  auto next_line = [&]() -> std::string_view {
    if (pos >= bytes.size()) throw InputError::AtLine(file, line_no + 1, "header ends before end_header");
    size_t e = bytes.find('\n', pos);
    if (e == std::string_view::npos) throw InputError::AtLine(file, line_no + 1, "header ends before end_header");
    std::string_view l = bytes.substr(pos, e - pos);
    if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
    pos = e + 1;
    ++line_no;
    return l;
  };
  auto words = [](std::string_view l) {
    std::vector<std::string_view> w;
    size_t i = 0;
    while (i < l.size()) {
      while (i < l.size() && (l[i] == ' ' || l[i] == '\t')) ++i;
      size_t b = i;
      while (i < l.size() && l[i] != ' ' && l[i] != '\t') ++i;
      if (i > b) w.push_back(l.substr(b, i - b));
    }
    return w;
  };
  if (next_line() != "ply") throw InputError::AtLine(file, 1, "not a PLY file (first line must be 'ply')");
  enum { kAscii, kLittle, kBig } format = kAscii;
  bool have_format = false;
  std::vector<Element> elements;
  for (;;) {
    const std::string_view l = next_line();
    const auto w = words(l);
    if (w.empty() || w[0] == "comment" || w[0] == "obj_info") continue;
    if (w[0] == "end_header") break;
    auto fail = [&](const std::string& m) { throw InputError::AtLine(file, line_no, m); };
    if (w[0] == "format") {
      if (w.size() != 3) fail("expected 'format <type> 1.0'");
      if (w[1] == "ascii") format = kAscii;
      else if (w[1] == "binary_little_endian") format = kLittle;
      else if (w[1] == "binary_big_endian") format = kBig;
      else fail("unknown format '" + Printable(w[1]) + "'");
      have_format = true;
    } else if (w[0] == "element") {
      if (w.size() != 3) fail("expected 'element <name> <count>'");
      Element e;
      e.name = w[1];
      auto r = std::from_chars(w[2].data(), w[2].data() + w[2].size(), e.count);
      if (r.ec != std::errc() || r.ptr != w[2].data() + w[2].size() || e.count < 0 || e.count > (1ll << 34))
        fail("bad element count '" + Printable(w[2]) + "'");
      elements.push_back(e);
    } else if (w[0] == "property") {
      if (elements.empty()) fail("property before any element");
      Property p;
      if (w.size() == 5 && w[1] == "list") {
        p.list = true;
        if (!ParseType(w[2], p.count_type) || !ParseType(w[3], p.type)) fail("unknown property type");
        p.name = w[4];
      } else if (w.size() == 3) {
        if (!ParseType(w[1], p.type)) fail("unknown property type '" + Printable(w[1]) + "'");
        p.name = w[2];
      } else {
        fail("expected 'property <type> <name>' or 'property list <count type> <type> <name>'");
      }
      elements.back().props.push_back(p);
    } else {
      fail("unknown header keyword '" + Printable(w[0]) + "'");
    }
  }
  if (!have_format) throw InputError::AtLine(file, line_no, "header has no format line");
  PlyPoints out;
  bool found_vertex = false;
  const bool swap = (format == kBig) == (std::endian::native == std::endian::little);
  for (const Element& e : elements) {
    const bool vertex = e.name == "vertex";
    int ix = -1, iy = -1, iz = -1, iscan = -1, ibeam = -1, iplane = -1;
    for (size_t k = 0; k < e.props.size(); ++k) {
      const std::string& n = e.props[k].name;
      const int kk = static_cast<int>(k);
      if (n == "x") ix = kk; else if (n == "y") iy = kk; else if (n == "z") iz = kk;
      else if (n == "scan") iscan = kk; else if (n == "beam") ibeam = kk; else if (n == "plane") iplane = kk;
      if (vertex && e.props[k].list && (kk == ix || kk == iy || kk == iz))
        throw InputError(file + ": vertex coordinate '" + n + "' must not be a list");
    }
    if (vertex) {
      if (found_vertex) throw InputError(file + ": more than one vertex element");
      found_vertex = true;
      if (ix < 0 || iy < 0 || iz < 0) throw InputError(file + ": the vertex element needs x, y and z properties");
      // Reserve no more than the bytes left can hold (a header may lie).
      const size_t can = std::min<size_t>(static_cast<size_t>(e.count), (bytes.size() - pos) / 2 + 1);
      out.points.reserve(can);
      if (iscan >= 0 && ibeam >= 0) out.scan.reserve(can), out.beam.reserve(can);
      if (iplane >= 0) out.plane.reserve(can);
    }
    // Binary records of fixed size (no lists): the needed fields read at
    // their offsets, the file's length checked once.
    const bool fixed = format != kAscii && std::none_of(e.props.begin(), e.props.end(), [](const Property& p) { return p.list; });
    if (fixed) {
      std::vector<size_t> offset(e.props.size());
      size_t stride = 0;
      for (size_t k = 0; k < e.props.size(); ++k) offset[k] = stride, stride += Size(e.props[k].type);
      const size_t left = bytes.size() - pos;
      if (stride > 0 && static_cast<unsigned long long>(e.count) > left / stride) {
        const long long whole = static_cast<long long>(left / stride);
        // The byte of the first field the file ends inside, as the record-by-record reading names it.
        size_t at = pos + static_cast<size_t>(whole) * stride, rem = left % stride;
        for (size_t k = 0; k < e.props.size() && offset[k] + Size(e.props[k].type) <= rem; ++k) at = pos + static_cast<size_t>(whole) * stride + offset[k] + Size(e.props[k].type);
        throw InputError::AtByte(file, static_cast<long long>(at),
                                 "file ends inside " + e.name + " record " + std::to_string(whole) + " of " + std::to_string(e.count) +
                                     " (truncated)");
      }
      if (vertex) {
        const char* base = bytes.data() + pos;
        const size_t n = static_cast<size_t>(e.count);
        auto field = [&](int k, size_t r) { return ReadBinary(base + r * stride + offset[k], e.props[k].type, swap); };
        out.points.resize(n);
        const bool grid = iscan >= 0 && ibeam >= 0;
        if (grid) out.scan.resize(n), out.beam.resize(n);
        if (iplane >= 0) out.plane.resize(n);
        const bool f32 = !swap && e.props[ix].type == Type::kF32 && e.props[iy].type == Type::kF32 && e.props[iz].type == Type::kF32 &&
                         offset[iy] == offset[ix] + 4 && offset[iz] == offset[ix] + 8;
        for (size_t r = 0; r < n; ++r) {
          if (f32) {  // the common case: float x y z side by side, the file's byte order the machine's
            float xyz[3];
            std::memcpy(xyz, base + r * stride + offset[ix], 12);
            out.points[r] = Eigen::Vector3d(xyz[0], xyz[1], xyz[2]);
          } else {
            out.points[r] = Eigen::Vector3d(field(ix, r), field(iy, r), field(iz, r));
          }
          if (grid) out.scan[r] = static_cast<int32_t>(field(iscan, r)), out.beam[r] = static_cast<int32_t>(field(ibeam, r));
          if (iplane >= 0) out.plane[r] = static_cast<int32_t>(field(iplane, r));
        }
      }
      pos += static_cast<size_t>(e.count) * stride;
      continue;
    }
    std::vector<double> v(e.props.size());
    for (long long r = 0; r < e.count; ++r) {
      if (format == kAscii) {
        if (pos >= bytes.size()) throw InputError::AtLine(file, line_no + 1, "file ends after " + std::to_string(r) + " of " + std::to_string(e.count) + " " + e.name + " records");
        size_t end = bytes.find('\n', pos);
        if (end == std::string_view::npos) end = bytes.size();
        TextCursor cur(bytes.substr(pos, end - pos), file, line_no + 1);
        pos = end + 1;
        ++line_no;
        if (!cur.NextLine()) throw InputError::AtLine(file, line_no, "empty " + e.name + " record");
        for (size_t k = 0; k < e.props.size(); ++k) {
          if (e.props[k].list) {
            const long long cnt = cur.Int("list count", 0, 1 << 20);
            for (long long c = 0; c < cnt; ++c) cur.Number("list value");
            continue;
          }
          // Any number, NaN too: a point that is not finite is the reader's to skip (recon/io/cloud_io.h).
          v[k] = cur.Number(e.props[k].name.c_str());
        }
      } else {
        for (size_t k = 0; k < e.props.size(); ++k) {
          const Property& p = e.props[k];
          auto need = [&](size_t n) {
            if (pos + n > bytes.size())
              throw InputError::AtByte(file, static_cast<long long>(pos), "file ends inside " + e.name + " record " +
                                                                              std::to_string(r) + " of " + std::to_string(e.count) + " (truncated)");
          };
          if (p.list) {
            need(Size(p.count_type));
            const double cnt = ReadBinary(bytes.data() + pos, p.count_type, swap);
            pos += Size(p.count_type);
            if (cnt < 0 || cnt > (1 << 20)) throw InputError::AtByte(file, static_cast<long long>(pos), "bad list count");
            need(static_cast<size_t>(cnt) * Size(p.type));
            pos += static_cast<size_t>(cnt) * Size(p.type);
            continue;
          }
          need(Size(p.type));
          v[k] = ReadBinary(bytes.data() + pos, p.type, swap);
          pos += Size(p.type);
        }
      }
      if (!vertex) continue;
      out.points.emplace_back(v[ix], v[iy], v[iz]);
      if (iscan >= 0 && ibeam >= 0) {
        out.scan.push_back(static_cast<int32_t>(v[iscan]));
        out.beam.push_back(static_cast<int32_t>(v[ibeam]));
      }
      if (iplane >= 0) out.plane.push_back(static_cast<int32_t>(v[iplane]));
    }
  }
  if (!found_vertex) throw InputError(file + ": no vertex element");
  return out;
}

PlyPoints ReadPly(const std::filesystem::path& path) { return ParsePly(ReadWholeFile(path), path.string()); }

void WriteLabelsPly(const std::filesystem::path& path, const std::vector<Eigen::Vector3d>& points,
                    const std::vector<int32_t>& plane) {
  if (plane.size() != points.size()) throw std::invalid_argument("WriteLabelsPly: points and labels differ in length");
  AtomicFileWriter out(path);
  out.Write("ply\nformat binary_little_endian 1.0\ncomment envrecon labels: plane id per point, -1 discarded\n"
            "element vertex " + std::to_string(points.size()) +
            "\nproperty float x\nproperty float y\nproperty float z\nproperty int plane\nend_header\n");
  // In pieces of 64k vertices (1 MB): a file of 50 MB for 3 million points
  // need not be held in memory beside the points.
  static_assert(std::endian::native == std::endian::little, "the writer assumes a little-endian host");
  constexpr size_t kPiece = size_t{1} << 16;
  std::vector<char> buf(std::min(points.size(), kPiece) * 16);
  for (size_t b = 0; b < points.size(); b += kPiece) {
    const size_t e = std::min(points.size(), b + kPiece);
    char* p = buf.data();
    for (size_t i = b; i < e; ++i) {
      const float xyz[3] = {static_cast<float>(points[i].x()), static_cast<float>(points[i].y()), static_cast<float>(points[i].z())};
      std::memcpy(p, xyz, 12);
      std::memcpy(p + 12, &plane[i], 4);
      p += 16;
    }
    out.Write(buf.data(), (e - b) * 16);
  }
  out.Commit();
}

}  // namespace envrecon
