#include "recon/data/dataset.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

#include "recon/base/json_io.h"
#include "recon/base/text_io.h"

namespace envrecon {
namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

namespace {

constexpr const char* kScanHeader = "envrecon-scan";
constexpr const char* kTruthHeader = "envrecon-truth";
constexpr const char* kManifest = "manifest.json";

bool ValidStationName(const std::string& name) {
  if (name.empty() || name.size() > 64) return false;
  return std::all_of(name.begin(), name.end(),
                     [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-'; });
}

void AppendFloat(std::string& out, float v) {
  char buf[24];
  auto res = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, res.ptr);
}

constexpr int kPartFormatVersion = 1;  // scan files, truth files, planes.json

void ExpectHeader(TextCursor& cur, const char* header) {
  if (!cur.NextLine()) cur.Fail(std::string("empty file, expected header '") + header + " 1'");
  std::string_view word = cur.Word("header");
  if (word != header) cur.Fail(std::string("expected header '") + header + "', found '" + std::string(word) + "'");
  // Scan and truth files are unchanged since dataset version 1.
  long long version = cur.Int("format version", 0, 1000000);
  if (version != kPartFormatVersion)
    cur.Fail("format version " + std::to_string(version) + " is not the one this envrecon reads (" +
             std::to_string(kPartFormatVersion) + ")");
  cur.ExpectEndOfLine();
}

void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  out.flush();
  if (!out) throw InputError(path.string() + ": write failed");
}

json ScannerToJson(const ScannerInfo& s) {
  json j = {{"model", s.model},
          {"fov_rad", s.fov_rad},
          {"resolution_rad", s.resolution_rad},
          {"start_angle_rad", s.StartAngle()},
          {"beams", s.Beams()},
          {"range_units", ToString(s.units)},
          {"range_bits", 13},
          {"revolution_period_s", s.revolution_period_s},
          {"interlace", s.interlace}};
  if (!s.range_correction.empty())
    j["range_correction"] = {{"range_m", s.range_correction.range_m}, {"bias_m", s.range_correction.bias_m}};
  return j;
}

}  // namespace

RangeCorrection RangeCorrectionFromJson(const JsonIn& rc) {
  RangeCorrection out;
  const JsonIn r = rc["range_m"], b = rc["bias_m"];
  if (r.Size() < 2) r.Fail("a range correction has two knots at least");
  if (b.Size() != r.Size()) b.Fail("needs one bias per knot (" + std::to_string(r.Size()) + ")");
  for (size_t k = 0; k < r.Size(); ++k) {
    out.range_m.push_back(r.At(k).Num());
    out.bias_m.push_back(b.At(k).Num());
  }
  try {
    out.Check();
  } catch (const OptionError& e) {
    rc.Fail(e.what());
  }
  return out;
}

namespace {

ScannerInfo ScannerFromJson(const JsonIn& j) {
  ScannerInfo s;
  s.model = j["model"].Str();
  s.fov_rad = j["fov_rad"].Num();
  s.resolution_rad = j["resolution_rad"].Num();
  std::string units = j["range_units"].Str();
  auto parsed = ParseRangeUnits(units);
  if (!parsed) j["range_units"].Fail("expected \"mm\" or \"cm\", found \"" + units + "\"");
  s.units = *parsed;
  if (j["range_bits"].Int(0, 64) != 13) j["range_bits"].Fail("only the LMS2xx 13-bit range layout is supported");
  s.revolution_period_s = j["revolution_period_s"].Num();
  s.interlace = static_cast<int>(j["interlace"].Int(1, 4));
  if (j.Has("range_correction")) s.range_correction = RangeCorrectionFromJson(j["range_correction"]);
  try {
    s.Check();
  } catch (const OptionError& e) {
    j.Fail(e.what());
  }
  // Derived fields must agree with the ones they derive from.
  if (j["beams"].Int(1, 100000) != s.Beams()) j["beams"].Fail("disagrees with fov_rad / resolution_rad + 1");
  if (std::abs(j["start_angle_rad"].Num() - s.StartAngle()) > 1e-9) j["start_angle_rad"].Fail("must be -fov_rad / 2");
  return s;
}

json TiltToJson(const TiltInfo& t) {
  return {{"axis_in_tilt", Vec3ToJson(t.axis_in_tilt)},
          {"robot_from_tilt", PoseToJson(t.robot_from_tilt)},
          {"tilt_from_scanner", PoseToJson(t.tilt_from_scanner)},
          {"step_rad", t.step_rad}};
}

TiltInfo TiltFromJson(const JsonIn& j) {
  TiltInfo t;
  t.axis_in_tilt = j["axis_in_tilt"].Vec3();
  if (std::abs(t.axis_in_tilt.norm() - 1.0) > 1e-6) j["axis_in_tilt"].Fail("must be a unit vector");
  t.robot_from_tilt = j["robot_from_tilt"].Pose();
  t.tilt_from_scanner = j["tilt_from_scanner"].Pose();
  t.step_rad = j["step_rad"].Num();
  if (!(t.step_rad > 0)) j["step_rad"].Fail("must be positive");
  return t;
}

// images/NAME.png with NAME of [A-Za-z0-9_-], 1 to 64 characters.
// The header and the first `count` data lines of a scan file being
// acquired: what its manifest committed (anything after is not read).
std::string CommittedLines(const std::string& text, long long count) {
  size_t at = 0;
  long long data = 0;
  while (at < text.size() && data < count) {
    const size_t nl = text.find('\n', at);
    if (nl == std::string::npos) break;  // a partial line: the parser names it
    if (text[at] != '#' && text.compare(at, std::strlen(kScanHeader), kScanHeader) != 0) ++data;
    at = nl + 1;
  }
  return text.substr(0, data == count ? at : text.size());
}

bool ValidImagePath(const std::string& f) {
  constexpr std::string_view kDir = "images/", kExt = ".png";
  if (f.size() <= kDir.size() + kExt.size() || f.compare(0, kDir.size(), kDir) != 0 ||
      f.compare(f.size() - kExt.size(), kExt.size(), kExt) != 0)
    return false;
  return ValidStationName(f.substr(kDir.size(), f.size() - kDir.size() - kExt.size()));
}

json CameraToJson(const PanTiltInfo& c) {
  const PinholeCamera& k = c.camera;
  return {{"model", "opencv_pinhole_radial"},
          {"width", k.width}, {"height", k.height},
          {"fx", k.fx}, {"fy", k.fy}, {"cx", k.cx}, {"cy", k.cy}, {"k1", k.k1}, {"k2", k.k2},
          {"scanner_from_ptu", PoseToJson(c.scanner_from_ptu)},
          {"head_from_camera", PoseToJson(c.head_from_camera)}};
}

PanTiltInfo CameraFromJson(const JsonIn& j) {
  if (j["model"].Str() != "opencv_pinhole_radial") j["model"].Fail("expected \"opencv_pinhole_radial\"");
  PanTiltInfo c;
  PinholeCamera& k = c.camera;
  k.width = static_cast<int>(j["width"].Int(1, 16384));
  k.height = static_cast<int>(j["height"].Int(1, 16384));
  k.fx = j["fx"].Num(), k.fy = j["fy"].Num(), k.cx = j["cx"].Num(), k.cy = j["cy"].Num();
  k.k1 = j["k1"].Num(), k.k2 = j["k2"].Num();
  c.scanner_from_ptu = j["scanner_from_ptu"].Pose();
  c.head_from_camera = j["head_from_camera"].Pose();
  try {
    c.Check();
  } catch (const OptionError& e) {
    j.Fail(e.what());
  }
  return c;
}

std::string ScanPath(const Station& s) { return "scans/" + s.name + ".scan"; }
std::string TruthPath(const Station& s) { return "ground_truth/" + s.name + ".truth"; }
constexpr const char* kPlanesPath = "ground_truth/planes.json";

json PlanesToJson(const GroundTruth& gt) {
  json surfaces = json::array();
  for (const auto& s : gt.surfaces)
    surfaces.push_back({{"id", s.id}, {"name", s.name}, {"planar", s.planar}, {"plane_id", s.plane_id},
                        {"material", s.material}});
  json planes = json::array();
  for (const auto& p : gt.planes) {
    json polys = json::array();
    for (const auto& poly : p.polygons) {
      json pts = json::array();
      for (const auto& v : poly) pts.push_back(Vec3ToJson(v));
      polys.push_back(pts);
    }
    planes.push_back({{"id", p.id}, {"name", p.name}, {"normal", Vec3ToJson(p.normal)}, {"d", p.d},
                      {"surfaces", p.surfaces}, {"polygons", polys}});
  }
  return {{"format", "envrecon-planes"}, {"version", kPartFormatVersion}, {"surfaces", surfaces}, {"planes", planes}};
}

void PlanesFromJson(const JsonIn& j, GroundTruth& gt) {
  JsonIn surfaces = j["surfaces"];
  for (size_t i = 0; i < surfaces.Size(); ++i) {
    JsonIn s = surfaces.At(i);
    SurfaceTruth st;
    st.id = static_cast<int>(s["id"].Int(0, 1 << 30));
    if (st.id != static_cast<int>(i)) s["id"].Fail("surface ids must be 0, 1, 2, ... in order");
    st.name = s["name"].Str();
    st.planar = s["planar"].Bool();
    st.plane_id = static_cast<int>(s["plane_id"].Int(-1, 1 << 30));
    if (st.planar != (st.plane_id >= 0)) s["plane_id"].Fail("planar surfaces have a plane id, free-form ones -1");
    st.material = s["material"].Str();
    gt.surfaces.push_back(std::move(st));
  }
  JsonIn planes = j["planes"];
  for (size_t i = 0; i < planes.Size(); ++i) {
    JsonIn p = planes.At(i);
    PlaneTruth pt;
    pt.id = static_cast<int>(p["id"].Int(0, 1 << 30));
    if (pt.id != static_cast<int>(i)) p["id"].Fail("plane ids must be 0, 1, 2, ... in order");
    pt.name = p["name"].Str();
    pt.normal = p["normal"].Vec3();
    if (std::abs(pt.normal.norm() - 1.0) > 1e-6) p["normal"].Fail("must be a unit vector");
    pt.d = p["d"].Num();
    JsonIn ids = p["surfaces"];
    for (size_t k = 0; k < ids.Size(); ++k) {
      int sid = static_cast<int>(ids.At(k).Int(0, static_cast<long long>(gt.surfaces.size()) - 1));
      if (gt.surfaces[sid].plane_id != pt.id) ids.At(k).Fail("surface does not name this plane as its plane_id");
      pt.surfaces.push_back(sid);
    }
    JsonIn polys = p["polygons"];
    for (size_t k = 0; k < polys.Size(); ++k) {
      JsonIn poly = polys.At(k);
      std::vector<Eigen::Vector3d> pts;
      for (size_t m = 0; m < poly.Size(); ++m) pts.push_back(poly.At(m).Vec3());
      if (pts.size() < 3) poly.Fail("a polygon needs at least 3 vertices");
      pt.polygons.push_back(std::move(pts));
    }
    gt.planes.push_back(std::move(pt));
  }
}

}  // namespace

std::optional<PoseSource> ParsePoseSource(const std::string& s) {
  if (s == "ground_truth") return PoseSource::kGroundTruth;
  if (s == "odometry") return PoseSource::kOdometry;
  if (s == "manual") return PoseSource::kManual;
  return std::nullopt;
}

std::string ToString(PoseSource source) {
  switch (source) {
    case PoseSource::kGroundTruth: return "ground_truth";
    case PoseSource::kOdometry: return "odometry";
    case PoseSource::kManual: return "manual";
  }
  return "manual";
}

std::string ScanFileHeader() {
  return std::string(kScanHeader) + " 1\n# index t_s tilt_commanded_rad tilt_measured_start_rad tilt_measured_end_rad count raw[count]\n";
}

std::string FormatScanLine(const ScanLine& line) {
  std::string out;
  out.reserve(line.raw.size() * 6 + 80);
  AppendInt(out, line.index);
  for (double v : {line.t_s, line.tilt_commanded_rad, line.tilt_measured_start_rad, line.tilt_measured_end_rad}) {
    out += ' ';
    AppendDouble(out, v);
  }
  out += ' ';
  AppendInt(out, static_cast<long long>(line.raw.size()));
  for (uint16_t w : line.raw) {
    out += ' ';
    AppendInt(out, w);
  }
  out += '\n';
  return out;
}

std::string FormatScanFile(const Station& station) {
  std::string out;
  out.reserve(station.lines.size() * (station.lines.empty() ? 0 : station.lines[0].raw.size() * 6 + 80) + 200);
  out += ScanFileHeader();
  for (const ScanLine& line : station.lines) out += FormatScanLine(line);
  return out;
}

std::vector<ScanLine> ParseScanFile(std::string_view text, const std::string& file, int beams) {
  TextCursor cur(text, file);
  ExpectHeader(cur, kScanHeader);
  std::vector<ScanLine> lines;
  while (cur.NextLine()) {
    ScanLine line;
    line.index = static_cast<uint32_t>(cur.Int("line index", 0, 0xFFFFFFFFll));
    if (line.index != lines.size())
      cur.Fail("line index " + std::to_string(line.index) + " out of sequence, expected " + std::to_string(lines.size()));
    line.t_s = cur.Double("timestamp t_s");
    if (!lines.empty() && line.t_s < lines.back().t_s) cur.Fail("timestamp goes backwards");
    line.tilt_commanded_rad = cur.Double("tilt_commanded_rad");
    line.tilt_measured_start_rad = cur.Double("tilt_measured_start_rad");
    line.tilt_measured_end_rad = cur.Double("tilt_measured_end_rad");
    long long count = cur.Int("count", 0, 100000);
    if (count != beams) cur.Fail("count " + std::to_string(count) + " disagrees with the manifest's " +
                                 std::to_string(beams) + " beams");
    line.raw.resize(static_cast<size_t>(count));
    for (auto& w : line.raw) w = static_cast<uint16_t>(cur.Int("range word", 0, 0xFFFF));
    cur.ExpectEndOfLine();
    if (cur.line_unterminated()) cur.Fail("last line has no newline: file truncated");
    lines.push_back(std::move(line));
  }
  return lines;
}

std::string FormatTruthFile(const StationTruth& truth) {
  std::string out;
  out += kTruthHeader;
  out += " 1\n# index tilt_true_start_rad tilt_true_end_rad count surface[count] range_m[count] mixed[count]\n";
  for (size_t i = 0; i < truth.lines.size(); ++i) {
    const TruthLine& t = truth.lines[i];
    AppendInt(out, static_cast<long long>(i));
    out += ' ';
    AppendDouble(out, t.tilt_true_start_rad);
    out += ' ';
    AppendDouble(out, t.tilt_true_end_rad);
    out += ' ';
    AppendInt(out, static_cast<long long>(t.surface.size()));
    for (int32_t s : t.surface) { out += ' '; AppendInt(out, s); }
    for (float r : t.range_m) { out += ' '; AppendFloat(out, r); }
    for (uint8_t m : t.mixed) { out += ' '; out += m ? '1' : '0'; }
    out += '\n';
  }
  return out;
}

std::vector<TruthLine> ParseTruthFile(std::string_view text, const std::string& file, int beams) {
  TextCursor cur(text, file);
  ExpectHeader(cur, kTruthHeader);
  std::vector<TruthLine> lines;
  while (cur.NextLine()) {
    TruthLine t;
    long long index = cur.Int("line index", 0, 0xFFFFFFFFll);
    if (index != static_cast<long long>(lines.size()))
      cur.Fail("line index " + std::to_string(index) + " out of sequence, expected " + std::to_string(lines.size()));
    t.tilt_true_start_rad = cur.Double("tilt_true_start_rad");
    t.tilt_true_end_rad = cur.Double("tilt_true_end_rad");
    long long count = cur.Int("count", 0, 100000);
    if (count != beams) cur.Fail("count " + std::to_string(count) + " disagrees with the manifest's " +
                                 std::to_string(beams) + " beams");
    t.surface.resize(static_cast<size_t>(count));
    t.range_m.resize(static_cast<size_t>(count));
    t.mixed.resize(static_cast<size_t>(count));
    for (auto& s : t.surface) s = static_cast<int32_t>(cur.Int("surface id", -1, 1 << 30));
    for (auto& r : t.range_m) {
      double v = cur.Double("true range");
      if (v < 0) cur.Fail("true range must not be negative");
      r = static_cast<float>(v);
    }
    for (auto& m : t.mixed) m = static_cast<uint8_t>(cur.Int("mixed flag", 0, 1));
    cur.ExpectEndOfLine();
    if (cur.line_unterminated()) cur.Fail("last line has no newline: file truncated");
    lines.push_back(std::move(t));
  }
  return lines;
}

void CheckDataset(const Dataset& ds, const std::string& where) {
  auto fail = [&](const std::string& field, const std::string& msg) { throw InputError::AtField(where, field, msg); };
  try {
    ds.rig.Check();
  } catch (const OptionError& e) {
    fail("rig", e.what());
  }
  const size_t beams = static_cast<size_t>(ds.rig.scanner.Beams());
  std::vector<std::string> names, images;
  for (size_t s = 0; s < ds.stations.size(); ++s) {
    const Station& st = ds.stations[s];
    const std::string f = "stations[" + std::to_string(s) + "]";
    if (!ValidStationName(st.name)) fail(f + ".name", "'" + st.name + "' is not a valid name ([A-Za-z0-9_-], 1-64 chars)");
    if (std::find(names.begin(), names.end(), st.name) != names.end()) fail(f + ".name", "duplicate station " + st.name);
    names.push_back(st.name);
    for (size_t i = 0; i < st.lines.size(); ++i) {
      const ScanLine& l = st.lines[i];
      if (l.index != i) fail(f + ".lines[" + std::to_string(i) + "]", "index out of sequence");
      if (l.raw.size() != beams) fail(f + ".lines[" + std::to_string(i) + "]", "beam count disagrees with the rig");
    }
    if (!st.shots.empty() && !ds.rig.camera) fail(f + ".shots", "images need rig.camera");
    for (size_t i = 0; i < st.shots.size(); ++i) {
      const CameraShot& c = st.shots[i];
      const std::string g = "images of " + st.name + "[" + std::to_string(i) + "]";
      if (!ValidImagePath(c.file)) fail(g + ".file", "'" + c.file + "' is not images/NAME.png ([A-Za-z0-9_-])");
      if (std::find(images.begin(), images.end(), c.file) != images.end()) fail(g + ".file", "duplicate image " + c.file);
      images.push_back(c.file);
      if (!std::isfinite(c.t_s) || !std::isfinite(c.pan_rad) || !std::isfinite(c.tilt_rad) || !std::isfinite(c.scanner_tilt_rad))
        fail(g, "angles and time must be finite");
    }
  }
  if (!ds.truth) return;
  const GroundTruth& gt = *ds.truth;
  if (gt.stations.size() != ds.stations.size()) fail("ground_truth.stations", "count disagrees with stations");
  const long long n_surf = static_cast<long long>(gt.surfaces.size());
  for (size_t s = 0; s < gt.stations.size(); ++s) {
    const std::string f = "ground_truth.stations[" + std::to_string(s) + "]";
    if (gt.stations[s].lines.size() != ds.stations[s].lines.size()) fail(f, "line count disagrees with the scans");
    if (gt.stations[s].shots.size() != ds.stations[s].shots.size()) fail(f + ".images", "count disagrees with the images");
    for (const ShotTruth& t : gt.stations[s].shots)
      if (!(t.gain > 0) || !std::isfinite(t.gain)) fail(f + ".images", "gain must be positive");
    for (const TruthLine& t : gt.stations[s].lines) {
      if (t.surface.size() != beams || t.range_m.size() != beams || t.mixed.size() != beams)
        fail(f, "beam count disagrees with the rig");
      for (int32_t id : t.surface)
        if (id < -1 || id >= n_surf) fail(f, "surface id " + std::to_string(id) + " is not in planes.json");
    }
  }
}

void WriteDataset(const Dataset& ds, const fs::path& dir) {
  CheckDataset(ds, dir.string());
  fs::create_directories(dir / "scans");
  for (const Station& st : ds.stations) WriteText(dir / ScanPath(st), FormatScanFile(st));
  if (ds.truth) {
    fs::create_directories(dir / "ground_truth");
    WriteText(dir / kPlanesPath, PlanesToJson(*ds.truth).dump(1) + "\n");
    for (size_t s = 0; s < ds.truth->stations.size(); ++s)
      WriteText(dir / TruthPath(ds.stations[s]), FormatTruthFile(ds.truth->stations[s]));
  }
  WriteManifest(ds, dir);
}

void WriteManifest(const Dataset& ds, const fs::path& dir) {
  CheckDataset(ds, dir.string());
  json stations = json::array(), images = json::array();
  for (const Station& st : ds.stations) {
    for (const CameraShot& c : st.shots)
      images.push_back({{"file", c.file}, {"station", st.name}, {"t_s", c.t_s}, {"pan_rad", c.pan_rad},
                        {"tilt_rad", c.tilt_rad}, {"scanner_tilt_rad", c.scanner_tilt_rad}});
    json sj = {{"name", st.name},
               {"world_from_robot", PoseToJson(st.world_from_robot)},
               {"pose_source", ToString(st.pose_source)},
               {"scans", ScanPath(st)},
               {"lines", st.lines.size()}};
    if (st.acquiring) sj["acquiring"] = true;
    stations.push_back(std::move(sj));
  }
  json manifest = {{"format", "envrecon-dataset"},
                   {"version", ds.format_version},
                   {"created_by", ds.created_by},
                   {"rig", {{"scanner", ScannerToJson(ds.rig.scanner)}, {"tilt", TiltToJson(ds.rig.tilt)}}},
                   {"stations", stations},
                   {"images", images}};
  if (ds.rig.camera) manifest["rig"]["camera"] = CameraToJson(*ds.rig.camera);
  if (ds.truth) {
    const GroundTruth& gt = *ds.truth;
    json gts = json::array();
    for (size_t s = 0; s < gt.stations.size(); ++s) {
      json shots = json::array();
      for (const ShotTruth& t : gt.stations[s].shots)
        shots.push_back({{"world_from_camera", PoseToJson(t.world_from_camera)}, {"gain", t.gain}});
      gts.push_back({{"name", ds.stations[s].name},
                     {"world_from_robot", PoseToJson(gt.stations[s].world_from_robot)},
                     {"returns", TruthPath(ds.stations[s])},
                     {"images", shots}});
    }
    manifest["ground_truth"] = {{"scene", gt.scene_file}, {"planes", kPlanesPath}, {"stations", gts}};
    if (gt.camera) manifest["ground_truth"]["camera"] = CameraToJson(*gt.camera);
  }
  WriteFileAtomic(dir / kManifest, manifest.dump(2) + "\n");
}

Rig RigFromJson(const JsonIn& j) {
  Rig rig;
  rig.scanner = ScannerFromJson(j["scanner"]);
  rig.tilt = TiltFromJson(j["tilt"]);
  if (j.Has("camera")) rig.camera = CameraFromJson(j["camera"]);
  return rig;
}

Rig ReadRigJson(const fs::path& path) {
  const nlohmann::json doc = ReadJsonFile(path);
  JsonIn j(doc, path.string());
  if (!doc.is_object()) j.Fail("expected a JSON object: a dataset's manifest.json, or its rig section");
  return RigFromJson(j.Has("rig") ? j["rig"] : j);
}

Dataset ReadDataset(const fs::path& dir, const DatasetReadOptions& options) {
  if (!fs::is_directory(dir)) throw InputError(dir.string() + ": not a dataset directory");
  return ReadDatasetFrom([&](const std::string& rel) { return ReadWholeFile(dir / rel); }, dir.string(), options);
}

Dataset ReadDatasetFrom(const DatasetFileSource& read, const std::string& where, const DatasetReadOptions& options) {
  auto name = [&](const std::string& rel) { return (fs::path(where) / rel).string(); };
  auto parse_json = [&](const std::string& rel) { return ParseJson(read(rel), name(rel)); };
  const std::string manifest_name = name(kManifest);
  const nlohmann::json manifest = parse_json(kManifest);
  JsonIn m(manifest, manifest_name);
  if (m["format"].Str() != "envrecon-dataset") m["format"].Fail("expected \"envrecon-dataset\"");
  Dataset ds;
  ds.format_version = static_cast<int>(m["version"].Int(0, 1000000));
  if (ds.format_version < 1 || ds.format_version > kDatasetFormatVersion)
    m["version"].Fail("format version " + std::to_string(ds.format_version) + " is not one this envrecon reads (1 to " +
                      std::to_string(kDatasetFormatVersion) + ")");
  ds.created_by = m["created_by"].Str();
  ds.rig = RigFromJson(m["rig"]);
  const int beams = ds.rig.scanner.Beams();
  JsonIn stations = m["stations"];
  for (size_t i = 0; i < stations.Size(); ++i) {
    JsonIn sj = stations.At(i);
    Station st;
    st.name = sj["name"].Str();
    if (!ValidStationName(st.name)) sj["name"].Fail("not a valid station name ([A-Za-z0-9_-], 1-64 chars)");
    st.world_from_robot = sj["world_from_robot"].Pose();
    auto src = ParsePoseSource(sj["pose_source"].Str());
    if (!src) sj["pose_source"].Fail("expected ground_truth, odometry or manual");
    st.pose_source = *src;
    const std::string scans = sj["scans"].Str();
    if (scans != ScanPath(st)) sj["scans"].Fail("expected \"" + ScanPath(st) + "\"");
    long long declared = sj["lines"].Int(0, 1ll << 31);
    st.acquiring = sj.Has("acquiring") && sj["acquiring"].Bool();
    std::string text = read(scans);
    if (st.acquiring) text = CommittedLines(text, declared);
    st.lines = ParseScanFile(text, name(scans), beams);
    if (declared != static_cast<long long>(st.lines.size()))
      sj["lines"].Fail("manifest says " + std::to_string(declared) + " lines, " + scans + " has " +
                       std::to_string(st.lines.size()));
    ds.stations.push_back(std::move(st));
  }
  JsonIn images = m["images"];
  if (ds.format_version == 1 && images.Size() != 0) images.Fail("format version 1 has no images; must be empty");
  for (size_t i = 0; i < images.Size(); ++i) {
    JsonIn ij = images.At(i);
    CameraShot c;
    c.file = ij["file"].Str();
    if (!ValidImagePath(c.file)) ij["file"].Fail("'" + c.file + "' is not images/NAME.png ([A-Za-z0-9_-])");
    c.t_s = ij["t_s"].Num();
    c.pan_rad = ij["pan_rad"].Num();
    c.tilt_rad = ij["tilt_rad"].Num();
    c.scanner_tilt_rad = ij["scanner_tilt_rad"].Num();
    const std::string station = ij["station"].Str();
    auto it = std::find_if(ds.stations.begin(), ds.stations.end(), [&](const Station& s) { return s.name == station; });
    if (it == ds.stations.end()) ij["station"].Fail("no station '" + station + "'");
    it->shots.push_back(std::move(c));
  }
  if (options.ground_truth && m.Has("ground_truth")) {
    JsonIn g = m["ground_truth"];
    GroundTruth gt;
    gt.scene_file = g["scene"].Str();
    read(gt.scene_file);  // must exist and be readable
    const std::string planes = g["planes"].Str();
    const nlohmann::json pj = parse_json(planes);
    PlanesFromJson(JsonIn(pj, name(planes)), gt);
    JsonIn gs = g["stations"];
    if (gs.Size() != ds.stations.size()) gs.Fail("count disagrees with stations");
    for (size_t i = 0; i < gs.Size(); ++i) {
      JsonIn sj = gs.At(i);
      if (sj["name"].Str() != ds.stations[i].name) sj["name"].Fail("expected " + ds.stations[i].name);
      StationTruth st;
      st.world_from_robot = sj["world_from_robot"].Pose();
      const std::string returns = sj["returns"].Str();
      st.lines = ParseTruthFile(read(returns), name(returns), beams);
      if (sj.Has("images")) {
        JsonIn shots = sj["images"];
        for (size_t k = 0; k < shots.Size(); ++k) {
          ShotTruth t;
          t.world_from_camera = shots.At(k)["world_from_camera"].Pose();
          t.gain = shots.At(k)["gain"].Num();
          st.shots.push_back(t);
        }
      }
      if (st.lines.size() != ds.stations[i].lines.size())
        sj["returns"].Fail(returns + " has " + std::to_string(st.lines.size()) + " lines, the scans " +
                           std::to_string(ds.stations[i].lines.size()));
      gt.stations.push_back(std::move(st));
    }
    if (g.Has("camera")) gt.camera = CameraFromJson(g["camera"]);
    ds.truth = std::move(gt);
  }
  CheckDataset(ds, manifest_name);
  return ds;
}

Eigen::Isometry3d WorldFromCamera(const Rig& rig, const Station& station, const CameraShot& shot) {
  if (!rig.camera) throw InputError("station " + station.name + ": an image without rig.camera");
  return station.world_from_robot * RobotFromScanner(rig.tilt, shot.scanner_tilt_rad) *
         ScannerFromCamera(*rig.camera, shot.pan_rad, shot.tilt_rad);
}

}  // namespace envrecon
