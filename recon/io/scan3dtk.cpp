#include "recon/io/scan3dtk.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>

#include "recon/base/error.h"
#include "recon/base/json_io.h"
#include "recon/base/text_io.h"

namespace envrecon {
namespace fs = std::filesystem;

namespace {

constexpr double kDegPerRad = 180.0 / std::numbers::pi;

// 3DTK's axes from ours (its xyz importer, scanio/helper.cc:
// x3dtk = -y, y3dtk = z, z3dtk = x): a reflection, det -1.
Eigen::Matrix3d AxesFromRep103() {
  Eigen::Matrix3d c;
  c << 0, -1, 0,  //
      0, 0, 1,    //
      1, 0, 0;
  return c;
}

Eigen::Vector3d PointFrom3dtk(const Eigen::Vector3d& p) { return AxesFromRep103().transpose() * p * 0.01; }
Eigen::Vector3d PointTo3dtk(const Eigen::Vector3d& p) { return AxesFromRep103() * p * 100.0; }

// The rotation of a 3DTK pose (EulerToMatrix4, slam6d/globals.icc): Rx Ry Rz.
Eigen::Matrix3d EulerXyz(double rx, double ry, double rz) {
  return (Eigen::AngleAxisd(rx, Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(ry, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rz, Eigen::Vector3d::UnitZ()))
      .toRotationMatrix();
}

// A 3DTK-frame rigid motion (rotation R, translation t in cm) in REP-103 metres.
Eigen::Isometry3d MotionFrom3dtk(const Eigen::Matrix3d& r, const Eigen::Vector3d& t) {
  const Eigen::Matrix3d c = AxesFromRep103();
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = Eigen::Quaterniond(c.transpose() * r * c).normalized().toRotationMatrix();
  out.translation() = c.transpose() * t * 0.01;
  return out;
}

// The first line when it is the "W x H" header some uos files start with
// (3DTK's uosHeaderTest): its length with the newline, else 0.
size_t UosHeaderLength(std::string_view text) {
  size_t i = 0;
  auto digits = [&] {
    const size_t start = i;
    while (i < text.size() && std::isdigit(static_cast<unsigned char>(text[i]))) ++i;
    return i > start;
  };
  if (!digits()) return 0;
  if (text.substr(i, 3) != " x ") return 0;
  i += 3;
  if (!digits()) return 0;
  if (i < text.size() && text[i] == '\r') ++i;
  if (i == text.size()) return i;
  return text[i] == '\n' ? i + 1 : 0;
}

// NNN of "scanNNN.3d" (three or more digits), or -1.
int ScanNumber(const std::string& name) {
  if (name.size() < 10 || name.compare(0, 4, "scan") != 0 || name.compare(name.size() - 3, 3, ".3d") != 0) return -1;
  const std::string digits = name.substr(4, name.size() - 7);
  if (digits.size() > 9 || !std::all_of(digits.begin(), digits.end(), [](unsigned char c) { return std::isdigit(c); }))
    return -1;
  return std::stoi(digits);
}

}  // namespace

std::string Scan3dtkFileName(int number, const std::string& suffix) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "scan%03d", number);
  return buf + suffix;
}

std::vector<Eigen::Vector3d> Parse3dtkPoints(std::string_view text, const std::string& file, size_t* non_finite) {
  const size_t header = UosHeaderLength(text);
  TextCursor cur(text.substr(header), file, header ? 2 : 1);
  std::vector<Eigen::Vector3d> points;
  points.reserve(text.size() / 24);
  size_t skipped = 0;
  while (cur.NextLine()) {
    Eigen::Vector3d p;
    p.x() = cur.Number("x (cm)");
    p.y() = cur.Number("y (cm)");
    p.z() = cur.Number("z (cm)");
    // Further columns (reflectance, colour) are not used.
    if (p.allFinite()) points.push_back(PointFrom3dtk(p));
    else ++skipped;
  }
  if (non_finite) *non_finite = skipped;
  return points;
}

Eigen::Isometry3d PoseFrom3dtk(const double pose[6]) {
  return MotionFrom3dtk(EulerXyz(pose[3] / kDegPerRad, pose[4] / kDegPerRad, pose[5] / kDegPerRad),
                        Eigen::Vector3d(pose[0], pose[1], pose[2]));
}

void PoseTo3dtk(const Eigen::Isometry3d& world_from_scan, double pose[6]) {
  const Eigen::Matrix3d c = AxesFromRep103();
  const Eigen::Matrix3d r = c * world_from_scan.linear() * c.transpose();
  const Eigen::Vector3d t = c * world_from_scan.translation() * 100.0;
  // R = Rx Ry Rz: R(0,2) = sin ry, R(1,2) = -sin rx cos ry, R(2,2) = cos rx cos ry,
  // R(0,1) = -cos ry sin rz, R(0,0) = cos ry cos rz (3DTK's Matrix4ToEuler).
  const double sy = std::clamp(r(0, 2), -1.0, 1.0);
  double rx, ry = std::asin(sy), rz;
  if (std::abs(sy) < 1.0 - 1e-12) {
    rx = std::atan2(-r(1, 2), r(2, 2));
    rz = std::atan2(-r(0, 1), r(0, 0));
  } else {
    // Gimbal lock: only rx + rz (or rx - rz) is defined; rx = 0.
    rx = 0.0;
    rz = std::atan2(r(1, 0), r(1, 1));
  }
  pose[0] = t.x(), pose[1] = t.y(), pose[2] = t.z();
  pose[3] = rx * kDegPerRad, pose[4] = ry * kDegPerRad, pose[5] = rz * kDegPerRad;
}

Eigen::Isometry3d Parse3dtkPose(std::string_view text, const std::string& file) {
  // 3DTK reads six numbers whatever the line breaks (usually three and three).
  TextCursor cur(text, file);
  double pose[6];
  int n = 0;
  static const char* kWhat[6] = {"tx (cm)", "ty (cm)", "tz (cm)", "rx (deg)", "ry (deg)", "rz (deg)"};
  while (n < 6 && cur.NextLine())
    while (n < 6 && !cur.AtEndOfLine()) {
      pose[n] = cur.Double(kWhat[n]);
      ++n;
    }
  if (n < 6) throw InputError(file + ": expected six numbers (tx ty tz in cm, rx ry rz in degrees), found " + std::to_string(n));
  if (!cur.AtEndOfLine()) cur.Fail("unexpected extra text after the six pose numbers");
  if (cur.NextLine()) cur.Fail("unexpected extra text after the six pose numbers");
  return PoseFrom3dtk(pose);
}

Eigen::Isometry3d Parse3dtkFrames(std::string_view text, const std::string& file) {
  TextCursor cur(text, file);
  bool any = false;
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  long line = 0;
  while (cur.NextLine()) {
    for (int k = 0; k < 16; ++k) m(k % 4, k / 4) = cur.Double("a matrix entry (16, column-major)");
    cur.Double("the frame's type");
    cur.ExpectEndOfLine();
    any = true;
    line = cur.line_number();
  }
  if (!any) throw InputError(file + ": no frame (expected lines of 16 matrix entries and a type)");
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  const double orth = (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (!(orth < 1e-4) || !(r.determinant() > 0) || m.row(3).head<3>().cwiseAbs().maxCoeff() > 1e-9 ||
      std::abs(m(3, 3) - 1.0) > 1e-9)
    throw InputError::AtLine(file, line, "the last frame is not a rigid motion (rotation off by " + FormatDouble(orth) + ")");
  return MotionFrom3dtk(r, m.topRightCorner<3, 1>());
}

std::string Format3dtkPoints(const std::vector<Eigen::Vector3d>& points) {
  std::string out;
  out.reserve(points.size() * 40);
  for (const Eigen::Vector3d& p : points) {
    const Eigen::Vector3d q = PointTo3dtk(p);
    AppendDouble(out, q.x());
    out += ' ';
    AppendDouble(out, q.y());
    out += ' ';
    AppendDouble(out, q.z());
    out += '\n';
  }
  return out;
}

std::string Format3dtkPose(const Eigen::Isometry3d& world_from_scan) {
  double pose[6];
  PoseTo3dtk(world_from_scan, pose);
  std::string out;
  for (int k = 0; k < 6; ++k) {
    AppendDouble(out, pose[k]);
    out += k == 2 || k == 5 ? '\n' : ' ';
  }
  return out;
}

bool Is3dtkDirectory(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec) || fs::exists(dir / "manifest.json", ec)) return false;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec))
    if (ScanNumber(e.path().filename().string()) >= 0) return true;
  return false;
}

std::vector<Scan3dtk> Read3dtkDirectory(const fs::path& dir, const Read3dtkOptions& options) {
  if (!fs::is_directory(dir)) throw InputError(dir.string() + ": not a directory of 3DTK scans");
  std::map<int, fs::path> files;
  for (const fs::directory_entry& e : fs::directory_iterator(dir)) {
    const int n = ScanNumber(e.path().filename().string());
    if (n < 0) continue;
    if (!files.emplace(n, e.path()).second)
      throw InputError(e.path().string() + ": a second file for scan " + std::to_string(n) + " (" +
                       files[n].filename().string() + ")");
  }
  if (files.empty()) throw InputError(dir.string() + ": no scanNNN.3d files (3DTK's uos format)");
  std::vector<Scan3dtk> scans;
  size_t points = 0, non_finite = 0;
  for (const auto& [n, path] : files) {
    Scan3dtk s;
    s.number = n;
    const std::string stem = path.filename().string().substr(0, path.filename().string().size() - 3);
    const fs::path pose = dir / (stem + (options.frames ? ".frames" : ".pose"));
    if (!fs::exists(pose))
      throw InputError(pose.string() + ": missing (every scan needs its " + (options.frames ? "frames" : "pose") + " file)");
    s.world_from_scan = options.frames ? Parse3dtkFrames(ReadWholeFile(pose), pose.string())
                                       : Parse3dtkPose(ReadWholeFile(pose), pose.string());
    s.points = Parse3dtkPoints(ReadWholeFile(path), path.string(), &s.non_finite_skipped);
    points += s.points.size();
    non_finite += s.non_finite_skipped;
    scans.push_back(std::move(s));
  }
  if (points == 0)
    throw InputError(dir.string() + ": no points in its " + std::to_string(files.size()) + " scans" +
                     (non_finite ? " (" + std::to_string(non_finite) + " not finite)" : ""));
  return scans;
}

void Write3dtkDirectory(const fs::path& dir, const std::vector<Scan3dtk>& scans) {
  fs::create_directories(dir);
  for (const Scan3dtk& s : scans)
    for (const char* suffix : {".3d", ".pose"})
      if (fs::exists(dir / Scan3dtkFileName(s.number, suffix)))
        throw InputError((dir / Scan3dtkFileName(s.number, suffix)).string() + ": exists; not overwritten");
  // The poses last: a reader takes a scan only with its pose.
  for (const Scan3dtk& s : scans) WriteFileAtomic(dir / Scan3dtkFileName(s.number, ".3d"), Format3dtkPoints(s.points));
  for (const Scan3dtk& s : scans)
    WriteFileAtomic(dir / Scan3dtkFileName(s.number, ".pose"), Format3dtkPose(s.world_from_scan));
}

Cloud CloudFrom3dtk(const std::vector<Scan3dtk>& scans) {
  Cloud cloud;
  size_t total = 0;
  for (const Scan3dtk& s : scans) total += s.points.size();
  cloud.points.reserve(total);
  cloud.viewpoint_of.reserve(total);
  for (const Scan3dtk& s : scans) {
    const auto v = static_cast<int32_t>(cloud.viewpoints.size());
    cloud.viewpoints.push_back(s.world_from_scan.translation());
    for (const Eigen::Vector3d& p : s.points) {
      cloud.points.push_back(s.world_from_scan * p);
      cloud.viewpoint_of.push_back(v);
    }
    cloud.non_finite_skipped += s.non_finite_skipped;
  }
  // The scan's origin is the robot's, not the scanner's own (3DTK files do not carry it).
  cloud.viewpoint_measured = false;
  cloud.grid_id.assign(cloud.size(), -1);
  return cloud;
}

std::vector<Scan3dtk> ScansFromDataset(const Dataset& dataset) {
  // The stations at the identity pose: the points in the robot frame, by
  // AssembleCloud's own arithmetic.
  Dataset local;
  local.rig = dataset.rig;
  local.stations = dataset.stations;
  for (Station& st : local.stations) st.world_from_robot = Eigen::Isometry3d::Identity(), st.shots.clear();
  local.rig.camera.reset();
  const Cloud cloud = AssembleCloud(local);
  std::vector<Scan3dtk> scans(dataset.stations.size());
  for (size_t s = 0; s < scans.size(); ++s) {
    scans[s].number = static_cast<int>(s);
    scans[s].world_from_scan = dataset.stations[s].world_from_robot;
  }
  for (size_t i = 0; i < cloud.size(); ++i) scans[cloud.grid_id[i]].points.push_back(cloud.points[i]);
  return scans;
}

namespace {

// A point on the rig's grid: the tilt, beam and range that measure it.
struct GridPoint {
  double tilt = 0, range = 0, beam_offset = 0;
  int beam = -1;
};

// The tilt that puts robot-frame point `p` in the scan plane, and the beam
// and range of it there. With the tilt frame's point q = tilt_from_robot p,
// the scanner's plane normal n and offset t in the tilt frame and the unit
// axis a, the scanner-frame z of q turned by -theta about a (Rodrigues) is
//   A cos(theta) + B sin(theta) + C,  A = n.q - (a.q)(a.n),
//   B = -n.(a x q),  C = (a.q)(a.n) - n.t,
// zero at theta = atan2(B, A) +- acos(-C / hypot(A, B)). Of the two the one
// inside the field of view is taken (the other sees the point behind the
// scanner), nearer to `previous` when both are.
bool SolveGridPoint(const Rig& rig, const Eigen::Vector3d& p, double previous, GridPoint& out) {
  const TiltInfo& tilt = rig.tilt;
  const ScannerInfo& sc = rig.scanner;
  const Eigen::Vector3d q = tilt.robot_from_tilt.inverse() * p;
  const Eigen::Vector3d& a = tilt.axis_in_tilt;
  const Eigen::Vector3d n = tilt.tilt_from_scanner.linear().col(2);
  const Eigen::Vector3d t = tilt.tilt_from_scanner.translation();
  const double A = n.dot(q) - a.dot(q) * a.dot(n), B = -n.dot(a.cross(q)), C = a.dot(q) * a.dot(n) - n.dot(t);
  const double h = std::hypot(A, B);
  if (!(h > 1e-12) || std::abs(C) > h * (1 + 1e-12)) return false;
  const double phi = std::atan2(B, A), delta = std::acos(std::clamp(-C / h, -1.0, 1.0));
  bool found = false;
  for (double theta : {phi + delta, phi - delta}) {
    theta = previous + std::remainder(theta - previous, 2 * std::numbers::pi);  // the turn nearest the last
    const Eigen::Vector3d s = RobotFromScanner(tilt, theta).inverse() * p;
    const double angle = std::atan2(s.y(), s.x());
    const int beam = static_cast<int>(std::lround((angle - sc.StartAngle()) / sc.resolution_rad));
    if (beam < 0 || beam >= sc.Beams()) continue;
    GridPoint g{theta, std::hypot(s.x(), s.y()), std::abs(angle - sc.BeamAngle(beam)), beam};
    if (!found || std::abs(theta - previous) < std::abs(out.tilt - previous)) out = g;
    found = true;
  }
  return found;
}

// The measured range the scanner's range correction turns into `range_m`
// (CorrectedRange's inverse): the fixed point of m = range + bias(m), which
// converges as a calibration's bias changes far slower than the range.
double MeasuredRange(const ScannerInfo& sc, double range_m) {
  if (sc.range_correction.empty()) return range_m;
  double m = range_m;
  for (int k = 0; k < 100; ++k) {
    const double next = range_m + sc.range_correction.Bias(m);
    if (std::abs(next - m) < 1e-13) return next;
    m = next;
  }
  return m;
}

// A scan line's tilt as a straight line in time, tilt = start + f (end -
// start) with f the beam's share of the line's duration (a moving tilt;
// AssembleCloud's model), fitted by least squares to its beams' tilts as
// they are added; one tilt where they agree (a line taken at rest).
class LineTiltFit {
 public:
  void Add(double f, double tilt) {
    const double u = 1 - f;
    s00_ += u * u, s01_ += u * f, s11_ += f * f, b0_ += u * tilt, b1_ += f * tilt;
    lo_ = n_ ? std::min(lo_, tilt) : tilt, hi_ = n_ ? std::max(hi_, tilt) : tilt;
    first_ = n_ ? first_ : tilt;
    sum_ += tilt;
    ++n_;
  }
  size_t size() const { return n_; }
  // Start and end; false where the beams give no slope (fewer than two).
  bool Solve(double& start, double& end) const {
    const double det = s00_ * s11_ - s01_ * s01_;
    if (n_ < 2 || !(std::abs(det) > 1e-12 * s00_ * s11_)) return false;
    start = (s11_ * b0_ - s01_ * b1_) / det;
    end = (s00_ * b1_ - s01_ * b0_) / det;
    return true;
  }
  void Store(ScanLine& line) const {
    double start = first_, end = first_;
    if (hi_ - lo_ >= 1e-12 && !Solve(start, end)) start = end = sum_ / static_cast<double>(n_);
    line.tilt_measured_start_rad = start, line.tilt_measured_end_rad = end;
    line.tilt_commanded_rad = start;
  }

 private:
  double s00_ = 0, s01_ = 0, s11_ = 0, b0_ = 0, b1_ = 0, lo_ = 0, hi_ = 0, first_ = 0, sum_ = 0;
  size_t n_ = 0;
};

}  // namespace

Dataset DatasetFrom3dtk(const std::vector<Scan3dtk>& scans, const Rig& rig_in, Import3dtkReport* report) {
  Dataset ds;
  ds.rig = rig_in;
  ds.rig.camera.reset();
  ds.rig.Check();
  const ScannerInfo& sc = ds.rig.scanner;
  const int beams = sc.Beams();
  const double unit = MetresPerCount(sc.units), duration = sc.LineDuration();
  const double jump = 0.5 * ds.rig.tilt.step_rad;
  Import3dtkReport rep;
  for (const Scan3dtk& scan : scans) {
    const std::string file = Scan3dtkFileName(scan.number, ".3d");
    Station st;
    st.name = Scan3dtkFileName(scan.number, "");
    st.world_from_robot = scan.world_from_scan;
    st.pose_source = PoseSource::kManual;
    ScanLine line;
    LineTiltFit fit;
    int last_beam = -1;
    double previous = 0;
    auto close_line = [&] {
      if (!fit.size()) return;
      fit.Store(line);
      line.index = static_cast<uint32_t>(st.lines.size());
      line.t_s = line.index * duration;
      st.lines.push_back(std::move(line));
      line = ScanLine{};
      fit = LineTiltFit{};
    };
    for (size_t i = 0; i < scan.points.size(); ++i) {
      const Eigen::Vector3d& p = scan.points[i];
      auto fail = [&](const std::string& why) {
        throw InputError(file + ": point " + std::to_string(i) + " (" + FormatDouble(p.x()) + ", " + FormatDouble(p.y()) +
                         ", " + FormatDouble(p.z()) + " m): " + why);
      };
      if (p.norm() < 0.5 * unit) {  // (0, 0, 0): some 3DTK writers' no-return
        ++rep.no_range;
        continue;
      }
      GridPoint g;
      if (!SolveGridPoint(ds.rig, p, previous, g)) fail("in no scan plane of the rig's tilt within its field of view");
      if (g.beam_offset > 0.25 * sc.resolution_rad)
        fail(FormatDouble(g.beam_offset * kDegPerRad) + " deg off the rig's nearest beam (resolution " +
             FormatDouble(sc.resolution_rad * kDegPerRad) + " deg): the rig does not match the scan");
      const long long count = std::llround(MeasuredRange(sc, g.range) / unit);
      if (count < 1 || count > kMaxRangeCount)
        fail("range " + FormatDouble(g.range) + " m is outside what " + ToString(sc.units) + " units measure (" +
             FormatDouble(unit) + " to " + FormatDouble(kMaxRangeCount * unit) + " m)");
      const double f = sc.BeamTimeOffset(g.beam) / duration;
      // A new line where the beams start over, or where the tilt leaves the
      // line's course (fitted once it has two beams) by half a step.
      double start, end;
      if (fit.size() && (g.beam <= last_beam || (fit.Solve(start, end) && std::abs(start + f * (end - start) - g.tilt) > jump)))
        close_line();
      if (!fit.size()) line.raw.assign(static_cast<size_t>(beams), kCodeNoEcho);
      line.raw[g.beam] = EncodeRangeWord(static_cast<uint16_t>(count), false, false, false);
      fit.Add(f, g.tilt);
      last_beam = g.beam;
      previous = g.tilt;
      rep.max_beam_offset_rad = std::max(rep.max_beam_offset_rad, g.beam_offset);
      ++rep.points;
    }
    close_line();
    ds.stations.push_back(std::move(st));
  }
  if (report) *report = rep;
  return ds;
}

}  // namespace envrecon
