#include "recon/io/bag.h"

#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cerrno>
#include <cstring>
#include <string_view>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>

#include "recon/base/error.h"
#include "recon/base/module.h"
#include "recon/base/text_io.h"
#include "recon/data/range_word.h"
#include "recon/io/bag_module.h"

#ifndef ENVRECON_BAG_MODULE
#error "ENVRECON_BAG_MODULE (the built bag module's path) must be defined by the build"
#endif

namespace envrecon {
namespace fs = std::filesystem;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

template <typename F>
F Function(const char* symbol) {
  return reinterpret_cast<F>(ModuleSymbol(ENVRECON_BAG_MODULE, "recon", "libenvrecon_bag.so", symbol));
}

Eigen::Isometry3d PoseOf(const double* v) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = Eigen::Quaterniond(v[6], v[3], v[4], v[5]).normalized().toRotationMatrix();
  p.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  return p;
}

bag::Transform TransformOf(double stamp, const std::string& parent, const std::string& child, const Eigen::Isometry3d& p,
                           bool is_static) {
  bag::Transform t;
  t.stamp = stamp, t.parent = parent, t.child = child, t.is_static = is_static;
  const Eigen::Quaterniond q(p.linear());
  const Eigen::Vector3d x = p.translation();
  for (int k = 0; k < 3; ++k) t.translation[k] = x[k];
  t.rotation_xyzw[0] = q.x(), t.rotation_xyzw[1] = q.y(), t.rotation_xyzw[2] = q.z(), t.rotation_xyzw[3] = q.w();
  return t;
}

// tf's target_from_source at `times` (nullopt where tf has no answer).
std::vector<std::optional<Eigen::Isometry3d>> Lookup(const bag::Contents& c, const std::string& target, const std::string& source,
                                                     const std::vector<double>& times, std::string* why) {
  static const auto lookup = Function<decltype(&envrecon_tf_lookup)>("envrecon_tf_lookup");
  std::vector<double> poses(times.size() * 7);
  std::vector<unsigned char> ok(times.size());
  char message[1024] = "";
  lookup(&c, target.c_str(), source.c_str(), times.data(), times.size(), poses.data(), ok.data(), message, sizeof message);
  if (why) *why = message;
  std::vector<std::optional<Eigen::Isometry3d>> out(times.size());
  std::vector<double> retry;
  for (size_t i = 0; i < times.size(); ++i)
    if (ok[i]) out[i] = PoseOf(&poses[7 * i]);
    else retry.push_back(times[i] - 2e-9);
  // tf does not extrapolate, and ROS stamps are whole nanoseconds: a time
  // computed from a stamp (a line's end) may fall a nanosecond past the last
  // transform. Once more 2 ns earlier.
  if (!retry.empty() && retry.size() < times.size()) {
    std::vector<double> again(retry.size() * 7);
    std::vector<unsigned char> ok2(retry.size());
    lookup(&c, target.c_str(), source.c_str(), retry.data(), retry.size(), again.data(), ok2.data(), message, sizeof message);
    for (size_t i = 0, k = 0; i < times.size(); ++i)
      if (!ok[i] && ok2[k++]) out[i] = PoseOf(&again[7 * (k - 1)]);
  }
  return out;
}

// The scanner a LaserScan's angles describe: an LMS2xx where they are one's
// (180 or 100 deg at 1, 0.5 or 0.25 deg), else a scanner of that field and
// resolution ("LaserScan", its beams time_increment apart); mm units up to
// 8.2 m of range_max, else cm.
ScannerInfo ScannerOfScan(const bag::Scan& s, const std::string& where) {
  const double res = s.angle_increment, fov = res * (static_cast<double>(s.ranges.size()) - 1);
  if (!(res > 0) || s.ranges.size() < 2)
    throw InputError(where + ": " + std::to_string(s.ranges.size()) + " beams " + FormatDouble(res / kDeg) +
                     " deg apart: a scan needs two beams or more, counter-clockwise (a positive angle_increment)");
  auto snap = [](double v, std::initializer_list<double> set) {
    for (double x : set)
      if (std::abs(v - x * kDeg) < 1e-5) return x * kDeg;
    return 0.0;
  };
  ScannerInfo sc;
  sc.resolution_rad = snap(res, {1.0, 0.5, 0.25});
  sc.fov_rad = snap(fov, {180.0, 100.0});
  sc.interlace = sc.resolution_rad > 0.75 * kDeg ? 1 : sc.resolution_rad > 0.375 * kDeg ? 2 : 4;
  if (sc.resolution_rad == 0 || sc.fov_rad == 0 || (sc.resolution_rad < 0.3 * kDeg && sc.fov_rad > 150 * kDeg)) {
    sc.model = "LaserScan";
    sc.resolution_rad = res;
    sc.fov_rad = fov;
    sc.interlace = 1;
    // Beam j at j * time_increment: a mirror turning once in 2 pi / res * time_increment.
    sc.revolution_period_s = s.time_increment > 0 ? s.time_increment * 2 * std::numbers::pi / res
                             : s.scan_time > 0    ? s.scan_time
                                                  : 1.0 / 40;
  }
  sc.units = s.range_max > 8.2 ? RangeUnits::kCentimetre : RangeUnits::kMillimetre;
  try {
    sc.Check();
  } catch (const OptionError& e) {
    throw InputError(where + ": " + e.what());
  }
  return sc;
}

// A LaserScan's range as an LMS2xx word (REP-117: +inf beyond range or no
// return, -inf too close, NaN an error).
uint16_t WordOf(float r, const bag::Scan& s, RangeUnits units) {
  if (std::isnan(r)) return kCodeNoEcho;
  if (std::isinf(r)) return r > 0 ? kCodeOverRange : kCodeNoEcho;
  if (r < s.range_min || r <= 0) return kCodeNoEcho;
  if (r > s.range_max) return kCodeOverRange;
  return EncodeRangeWord(QuantiseRange(r, units), false, false, false);
}

// Linear interpolation in sorted samples; nullopt outside them or across a
// gap longer than `max_gap`.
std::optional<double> Interpolate(const std::vector<bag::JointSample>& s, double t, double max_gap) {
  auto hi = std::lower_bound(s.begin(), s.end(), t, [](const bag::JointSample& a, double v) { return a.stamp < v; });
  // Within 2 ns of a sample is at it: ROS stamps are whole nanoseconds, and
  // a time computed from one (a line's end) may miss its sample by one.
  if (hi != s.end() && hi->stamp - t < 2e-9) return hi->position;
  if (hi != s.begin() && t - (hi - 1)->stamp < 2e-9) return (hi - 1)->position;
  if (hi == s.end() || hi == s.begin()) return std::nullopt;
  const auto lo = hi - 1;
  if (hi->stamp - lo->stamp > max_gap) return std::nullopt;
  const double f = (t - lo->stamp) / (hi->stamp - lo->stamp);
  return lo->position + f * (hi->position - lo->position);
}

// The signed angle of rotation `r` about unit axis `a` (r assumed to turn about it).
double AngleAbout(const Eigen::Matrix3d& r, const Eigen::Vector3d& a) {
  const Eigen::AngleAxisd aa(r);
  return aa.angle() * (aa.axis().dot(a) >= 0 ? 1.0 : -1.0);
}

// The tilt's geometry from tf, without a rig: the scanner's mounting
// (tilt_frame <- the scans' frame), and the tilt frame's axis and zero from
// its poses in the base frame over the scans (`r0`, at the lines' starts):
// the axis of its largest turn from the first pose; the zero where the
// joint reads 0 (`tilt0`, with a joint) or at the first scan (without).
TiltInfo TiltFromTf(const bag::Contents& c, const BagImportOptions& o, const bag::Scan& first,
                    const std::vector<std::optional<Eigen::Isometry3d>>& r0, const std::vector<std::optional<double>>& tilt0,
                    const std::string& file) {
  std::string why;
  const auto mount = Lookup(c, o.tilt_frame, first.frame_id, {first.stamp}, &why);
  if (!mount[0]) throw InputError(file + ": tf gives no " + o.tilt_frame + " <- " + first.frame_id + " (the scanner's mounting): " + why);
  const bool joint = !o.tilt_joint.empty();
  size_t ref = 0;
  while (ref < r0.size() && !(r0[ref] && (!joint || tilt0[ref]))) ++ref;
  if (ref == r0.size()) throw InputError(file + ": tf gives no " + o.base_frame + " <- " + o.tilt_frame + " at any scan");
  const Eigen::Matrix3d rref = r0[ref]->linear();
  size_t far = ref;
  double far_angle = 0;
  for (size_t i = ref; i < r0.size(); ++i) {
    if (!r0[i]) continue;
    const double a = joint ? (tilt0[i] ? std::abs(*tilt0[i] - *tilt0[ref]) : 0.0)
                           : Eigen::AngleAxisd(rref.transpose() * r0[i]->linear()).angle();
    if (a > far_angle) far_angle = a, far = i;
  }
  if (far_angle < 1e-4)
    throw InputError(file + ": the tilt never turns (" + o.base_frame + " <- " + o.tilt_frame + "): no axis to find; give --rig");
  const Eigen::AngleAxisd turn(rref.transpose() * r0[far]->linear());
  Eigen::Vector3d axis = turn.axis();
  double ref_tilt = 0;
  if (!joint) {
    if (axis.y() < 0) axis = -axis;  // positive tilt about +y pitches down (docs/dataset.md)
  } else {
    if (*tilt0[far] - *tilt0[ref] < 0) axis = -axis;
    if (std::abs(turn.angle() - far_angle) > 1e-3)
      throw InputError(file + ": " + o.tilt_frame + " turns " + FormatDouble(turn.angle() / kDeg) + " deg where joint " +
                       o.tilt_joint + " moved " + FormatDouble(far_angle / kDeg) + " deg: the joint is not that frame's tilt");
    ref_tilt = *tilt0[ref];
  }
  TiltInfo t;
  t.axis_in_tilt = axis;
  t.robot_from_tilt = *r0[ref];
  t.robot_from_tilt.linear() = rref * Eigen::AngleAxisd(-ref_tilt, axis).toRotationMatrix();
  t.tilt_from_scanner = *mount[0];
  return t;
}

}  // namespace

Dataset ImportBag(const fs::path& path, const BagImportOptions& o, BagImportReport* report_out) {
  if (o.tilt_joint.empty() && o.tilt_frame.empty())
    throw OptionError("import bag: the tilt is --tilt-joint NAME or --tilt-frame FRAME (or both: the joint's angle, the frame's geometry)");
  if (!o.tilt_joint.empty() && o.tilt_frame.empty() && !o.rig)
    throw OptionError("import bag: with --tilt-joint the tilt's geometry comes from --rig FILE, or from tf with --tilt-frame FRAME");
  if (!(o.station_gap_s > 0) || !(o.max_tilt_gap_s > 0) || o.min_station_lines < 1)
    throw OptionError("import bag: station gap, tilt gap and station lines must be positive");
  const std::string file = path.string();
  if (!fs::is_regular_file(path)) throw InputError(file + ": no such bag file");
  bag::Query query;
  query.scan_topic = o.scan_topic;
  query.joint_name = o.tilt_joint;
  const bag::Contents c = ReadBagContents(path, query);
  BagImportReport rep;
  rep.scans = c.scans.size();
  if (c.scans.empty()) {
    std::string topics;
    for (const std::string& t : c.topics) topics += (topics.empty() ? "" : ", ") + t;
    throw InputError(file + ": no sensor_msgs/LaserScan on " + o.scan_topic + " (the bag has: " + (topics.empty() ? "nothing" : topics) + ")");
  }
  // One scanner throughout.
  const bag::Scan& first = c.scans.front();
  auto where = [&](const bag::Scan& s) {
    return file + ": " + o.scan_topic + " message " + std::to_string(s.index) + " (stamp " + FormatDouble(s.stamp) + " s)";
  };
  for (const bag::Scan& s : c.scans) {
    if (s.ranges.size() != first.ranges.size())
      throw InputError(where(s) + ": " + std::to_string(s.ranges.size()) + " beams, the first scan had " +
                       std::to_string(first.ranges.size()) + " (one scanner setting per bag)");
    if (std::abs(s.angle_min - first.angle_min) > 1e-6 || std::abs(s.angle_increment - first.angle_increment) > 1e-7)
      throw InputError(where(s) + ": its beam angles differ from the first scan's");
    if (s.frame_id != first.frame_id)
      throw InputError(where(s) + ": frame " + s.frame_id + ", the first scan's was " + first.frame_id);
  }
  Dataset ds;
  ds.rig.scanner = o.rig ? o.rig->scanner : ScannerOfScan(first, where(first));
  const ScannerInfo& sc = ds.rig.scanner;
  if (sc.Beams() != static_cast<int>(first.ranges.size()) || std::abs(sc.resolution_rad - std::abs(first.angle_increment)) > 1e-5)
    throw InputError(where(first) + ": " + std::to_string(first.ranges.size()) + " beams " +
                     FormatDouble(first.angle_increment / kDeg) + " deg apart; the rig's scanner has " +
                     std::to_string(sc.Beams()) + " of " + FormatDouble(sc.resolution_rad / kDeg) + " deg");
  if (first.angle_increment < 0)
    throw InputError(where(first) + ": beams clockwise (negative angle_increment); envrecon's go counter-clockwise");
  const double duration = sc.LineDuration();
  // The scans in stamp order (a bag is in the order messages were received).
  std::vector<const bag::Scan*> scans;
  for (const bag::Scan& s : c.scans) scans.push_back(&s);
  rep.reordered = !std::is_sorted(scans.begin(), scans.end(), [](auto a, auto b) { return a->stamp < b->stamp; });
  std::stable_sort(scans.begin(), scans.end(), [](auto a, auto b) { return a->stamp < b->stamp; });
  std::vector<double> starts, ends;
  for (const bag::Scan* s : scans) starts.push_back(s->stamp), ends.push_back(s->stamp + duration);

  // The tilt at each line's start and end, and the tilt's geometry.
  std::vector<std::optional<double>> tilt0(scans.size()), tilt1(scans.size());
  std::string why;
  if (!o.tilt_joint.empty()) {
    std::vector<bag::JointSample> js = c.joint;
    if (js.empty())
      throw InputError(file + ": no sensor_msgs/JointState gives joint " + o.tilt_joint + " (" + std::to_string(c.joint_messages) +
                       " JointState messages read)");
    std::stable_sort(js.begin(), js.end(), [](const auto& a, const auto& b) { return a.stamp < b.stamp; });
    for (size_t i = 0; i < scans.size(); ++i)
      tilt0[i] = Interpolate(js, starts[i], o.max_tilt_gap_s), tilt1[i] = Interpolate(js, ends[i], o.max_tilt_gap_s);
    why = "no " + o.tilt_joint + " position within " + FormatDouble(o.max_tilt_gap_s) + " s on both sides";
  }
  // The tilt frame in the base frame at each line's start and end, where tf
  // gives the tilt or the geometry.
  using Poses = std::vector<std::optional<Eigen::Isometry3d>>;
  Poses r0(scans.size()), r1(scans.size());
  if (o.tilt_joint.empty() || !o.rig) {
    std::string tf_why;
    r0 = Lookup(c, o.base_frame, o.tilt_frame, starts, &tf_why), r1 = Lookup(c, o.base_frame, o.tilt_frame, ends, nullptr);
    if (o.tilt_joint.empty()) why = tf_why;
  }
  ds.rig.tilt = o.rig ? o.rig->tilt : TiltFromTf(c, o, first, r0, tilt0, file);
  const Eigen::Vector3d& axis = ds.rig.tilt.axis_in_tilt;
  if (o.tilt_joint.empty()) {
    const Eigen::Matrix3d zero = ds.rig.tilt.robot_from_tilt.linear().transpose();
    for (size_t i = 0; i < scans.size(); ++i) {
      if (r0[i]) tilt0[i] = AngleAbout(zero * r0[i]->linear(), axis);
      if (r1[i]) tilt1[i] = AngleAbout(zero * r1[i]->linear(), axis);
    }
  }
  if (!o.rig) {
    // Every pose of the tilt frame is a turn about that axis.
    for (size_t i = 0; i < scans.size(); ++i) {
      if (!r0[i] || !tilt0[i]) continue;
      const Eigen::Matrix3d model = ds.rig.tilt.robot_from_tilt.linear() * Eigen::AngleAxisd(*tilt0[i], axis).toRotationMatrix();
      if ((model - r0[i]->linear()).cwiseAbs().maxCoeff() > 1e-3 ||
          (r0[i]->translation() - ds.rig.tilt.robot_from_tilt.translation()).norm() > 1e-3)
        throw InputError(where(*scans[i]) + ": " + o.tilt_frame + " is not turned about one fixed axis in " + o.base_frame +
                         " (a tilt joint's frame is)");
    }
    // The step: the median change between consecutive lines.
    std::vector<double> steps;
    for (size_t i = 1; i < scans.size(); ++i)
      if (tilt0[i] && tilt0[i - 1] && std::abs(*tilt0[i] - *tilt0[i - 1]) > 1e-9) steps.push_back(std::abs(*tilt0[i] - *tilt0[i - 1]));
    if (!steps.empty()) {
      std::nth_element(steps.begin(), steps.begin() + steps.size() / 2, steps.end());
      ds.rig.tilt.step_rad = steps[steps.size() / 2];
    }
  }
  // The beams' angles in the scanner frame: a scan whose beam 0 is not at -fov/2
  // has its frame turned about z to make it so.
  const double offset = first.angle_min - sc.StartAngle();
  if (std::abs(offset) > 1e-9) ds.rig.tilt.tilt_from_scanner = ds.rig.tilt.tilt_from_scanner * Eigen::AngleAxisd(offset, Eigen::Vector3d::UnitZ());
  ds.rig.camera.reset();
  ds.rig.Check();

  // The base's pose at each scan (fixed frame set).
  std::vector<std::optional<Eigen::Isometry3d>> base(scans.size(), Eigen::Isometry3d::Identity());
  std::string pose_why;
  if (!o.fixed_frame.empty()) base = Lookup(c, o.fixed_frame, o.base_frame, starts, &pose_why);

  // Stations: runs of scans with a tilt and a still base, split at pauses.
  struct Group {
    std::vector<size_t> scans;
    Eigen::Isometry3d pose;
  };
  std::vector<Group> groups;
  double last_stamp = -1e300;
  auto skip = [&](size_t& counter, size_t i, const std::string& reason) {
    ++counter;
    if (rep.first_skip_reason.empty()) rep.first_skip_reason = where(*scans[i]) + ": " + reason;
  };
  for (size_t i = 0; i < scans.size(); ++i) {
    // A pause in the recording (not in the scans kept) ends a station.
    const bool pause = starts[i] - last_stamp > o.station_gap_s;
    last_stamp = starts[i];
    if (pause && !groups.empty() && !groups.back().scans.empty()) groups.push_back({{}, Eigen::Isometry3d::Identity()});
    if (!tilt0[i] || !tilt1[i]) {
      skip(rep.skipped_no_tilt, i, why.empty() ? "no tilt" : why);
      continue;
    }
    if (!base[i]) {
      skip(rep.skipped_no_pose, i, "tf gives no " + o.fixed_frame + " <- " + o.base_frame + ": " + pose_why);
      continue;
    }
    if (!groups.empty() && groups.back().scans.empty()) groups.back().pose = *base[i];
    bool fresh = groups.empty();
    if (!fresh) {
      const Eigen::Isometry3d d = groups.back().pose.inverse() * *base[i];
      fresh = d.translation().norm() > o.move_tolerance_m || Eigen::AngleAxisd(d.linear()).angle() > o.move_tolerance_deg * kDeg;
    }
    if (fresh) groups.push_back({{}, *base[i]});
    groups.back().scans.push_back(i);
  }
  std::erase_if(groups, [](const Group& g) { return g.scans.empty(); });
  for (const Group& g : groups) {
    if (static_cast<int>(g.scans.size()) < o.min_station_lines) {
      for (size_t i : g.scans) skip(rep.skipped_moving, i, "in a run of " + std::to_string(g.scans.size()) + " scans (the robot moving?)");
      continue;
    }
    Station st;
    st.name = "s" + std::to_string(ds.stations.size());
    st.world_from_robot = g.pose;
    st.pose_source = o.fixed_frame.empty() ? PoseSource::kManual : PoseSource::kOdometry;
    const double t0 = starts[g.scans.front()];
    for (size_t i : g.scans) {
      ScanLine line;
      line.index = static_cast<uint32_t>(st.lines.size());
      line.t_s = starts[i] - t0;
      line.tilt_commanded_rad = line.tilt_measured_start_rad = *tilt0[i];
      line.tilt_measured_end_rad = *tilt1[i];
      line.raw.reserve(scans[i]->ranges.size());
      for (float r : scans[i]->ranges) line.raw.push_back(WordOf(r, *scans[i], sc.units));
      st.lines.push_back(std::move(line));
    }
    rep.lines += st.lines.size();
    ds.stations.push_back(std::move(st));
  }
  if (ds.stations.empty())
    throw InputError(file + ": no station: of " + std::to_string(scans.size()) + " scans none made a run of " +
                     std::to_string(o.min_station_lines) + " with a tilt" + (rep.first_skip_reason.empty() ? "" : " (" + rep.first_skip_reason + ")"));
  if (report_out) *report_out = rep;
  return ds;
}

namespace {

// The contents through a pipe, as the child process of ReadBagContents
// sends them: numbers as their bytes, strings and arrays after their length.
class Packer {
 public:
  template <typename T>
  void Put(const T& v) {
    out.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  void Str(const std::string& s) {
    Put<uint64_t>(s.size());
    out += s;
  }
  std::string out;
};

class Unpacker {
 public:
  explicit Unpacker(std::string_view in) : in_(in) {}
  template <typename T>
  T Get() {
    T v;
    Take(&v, sizeof v);
    return v;
  }
  std::string Str() {
    const uint64_t n = Get<uint64_t>();
    if (n > in_.size() - pos_) throw std::runtime_error("short");
    std::string s(in_.substr(pos_, n));
    pos_ += n;
    return s;
  }
  void Take(void* p, size_t n) {
    if (n > in_.size() - pos_) throw std::runtime_error("short");
    std::memcpy(p, in_.data() + pos_, n);
    pos_ += n;
  }
  size_t Count(size_t item_size) {
    const uint64_t n = Get<uint64_t>();
    if (item_size && n > (in_.size() - pos_) / item_size) throw std::runtime_error("short");
    return n;
  }

 private:
  std::string_view in_;
  size_t pos_ = 0;
};

std::string Pack(const bag::Contents& c) {
  Packer p;
  p.Put<uint64_t>(c.scans.size());
  for (const bag::Scan& s : c.scans) {
    p.Put(s.stamp);
    p.Str(s.frame_id);
    for (double v : {s.angle_min, s.angle_max, s.angle_increment, s.time_increment, s.scan_time, s.range_min, s.range_max, s.bag_time})
      p.Put(v);
    p.Put<uint64_t>(s.index);
    p.Put<uint64_t>(s.ranges.size());
    p.out.append(reinterpret_cast<const char*>(s.ranges.data()), s.ranges.size() * sizeof(float));
  }
  p.Put<uint64_t>(c.joint.size());
  for (const bag::JointSample& j : c.joint) p.Put(j.stamp), p.Put(j.position);
  p.Put<uint64_t>(c.transforms.size());
  for (const bag::Transform& t : c.transforms) {
    p.Put(t.stamp);
    p.Str(t.parent);
    p.Str(t.child);
    for (double v : t.translation) p.Put(v);
    for (double v : t.rotation_xyzw) p.Put(v);
    p.Put<uint8_t>(t.is_static);
  }
  p.Put<uint64_t>(c.joint_messages);
  p.Put<uint64_t>(c.topics.size());
  for (const std::string& t : c.topics) p.Str(t);
  return p.out;
}

bag::Contents Unpack(std::string_view bytes) {
  Unpacker u(bytes);
  bag::Contents c;
  c.scans.resize(u.Count(8));
  for (bag::Scan& s : c.scans) {
    s.stamp = u.Get<double>();
    s.frame_id = u.Str();
    for (double* v : {&s.angle_min, &s.angle_max, &s.angle_increment, &s.time_increment, &s.scan_time, &s.range_min, &s.range_max,
                      &s.bag_time})
      *v = u.Get<double>();
    s.index = u.Get<uint64_t>();
    s.ranges.resize(u.Count(sizeof(float)));
    u.Take(s.ranges.data(), s.ranges.size() * sizeof(float));
  }
  c.joint.resize(u.Count(16));
  for (bag::JointSample& j : c.joint) j.stamp = u.Get<double>(), j.position = u.Get<double>();
  c.transforms.resize(u.Count(8));
  for (bag::Transform& t : c.transforms) {
    t.stamp = u.Get<double>();
    t.parent = u.Str();
    t.child = u.Str();
    for (double& v : t.translation) v = u.Get<double>();
    for (double& v : t.rotation_xyzw) v = u.Get<double>();
    t.is_static = u.Get<uint8_t>() != 0;
  }
  c.joint_messages = u.Get<uint64_t>();
  c.topics.resize(u.Count(8));
  for (std::string& t : c.topics) t = u.Str();
  return c;
}

}  // namespace

// rosbag trusts the offsets in a bag's index and records: a corrupt one can
// make it read out of bounds (seen: a segfault in Bag::readHeaderFromBuffer
// on a bag with a few random bytes changed). So the bag is read in a child
// process, whose contents come back through a pipe; its crash is an error
// naming the bag, not ours.
bag::Contents ReadBagContents(const fs::path& path, const bag::Query& query) {
  static const auto read = Function<decltype(&envrecon_bag_read)>("envrecon_bag_read");
  const std::string file = path.string();
  int fds[2];
  if (::pipe(fds) != 0) throw std::runtime_error("pipe: " + std::string(std::strerror(errno)));
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]), ::close(fds[1]);
    throw std::runtime_error("fork: " + std::string(std::strerror(errno)));
  }
  if (pid == 0) {
    ::close(fds[0]);
    std::string out;
    int rc = 1;
    try {
      bag::Contents c;
      char message[2048] = "";
      rc = read(file.c_str(), &query, &c, message, sizeof message);
      out = rc == 0 ? Pack(c) : std::string(message);
    } catch (const std::exception& e) {
      out = file + ": " + e.what();
    }
    for (size_t done = 0; done < out.size();) {
      const ssize_t n = ::write(fds[1], out.data() + done, out.size() - done);
      if (n <= 0) ::_exit(3);
      done += static_cast<size_t>(n);
    }
    ::_exit(rc == 0 ? 0 : 1);
  }
  ::close(fds[1]);
  // A reader lost in a corrupt bag is stopped: a minute and a second per 20 MB.
  std::error_code ec;
  const double limit_s = 60.0 + static_cast<double>(fs::file_size(path, ec)) / 20e6;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(limit_s);
  std::string bytes;
  char buf[1 << 16];
  bool timed_out = false;
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count();
    if (left <= 0) {
      timed_out = true;
      break;
    }
    pollfd p{fds[0], POLLIN, 0};
    const int ready = ::poll(&p, 1, static_cast<int>(std::min<long long>(left, 1000)));
    if (ready < 0 && errno != EINTR) break;
    if (ready <= 0) continue;
    const ssize_t n = ::read(fds[0], buf, sizeof buf);
    if (n > 0) bytes.append(buf, static_cast<size_t>(n));
    else if (n == 0 || errno != EINTR) break;
  }
  ::close(fds[0]);
  if (timed_out) ::kill(pid, SIGKILL);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (timed_out)
    throw InputError(file + ": a corrupt bag (rosbag did not finish reading it in " + FormatDouble(std::round(limit_s)) + " s)");
  if (WIFSIGNALED(status))
    throw InputError(file + ": a corrupt bag (rosbag crashed reading it, signal " + std::to_string(WTERMSIG(status)) + ")");
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw InputError(bytes.empty() ? file + ": a corrupt bag (rosbag stopped reading it without an answer, exit status " +
                                         std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : status) + ")"
                                   : bytes);
  try {
    return Unpack(bytes);
  } catch (const std::exception&) {
    throw InputError(file + ": the bag reader's answer was cut short");
  }
}

void WriteBagContents(const fs::path& path, const bag::Query& query, const bag::Contents& c) {
  const std::string file = path.string();
  if (fs::exists(path)) throw InputError(file + ": exists; not overwritten");
  static const auto write = Function<decltype(&envrecon_bag_write)>("envrecon_bag_write");
  // Written beside, renamed into place when complete: never a partial bag at `path`.
  const fs::path tmp = file + ".partial";
  char message[2048];
  if (write(tmp.string().c_str(), &query, &c, message, sizeof message) != 0) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw InputError(std::string(message));
  }
  fs::rename(tmp, path);
}

void ExportBag(const Dataset& ds, const fs::path& path, const BagExportOptions& o) {
  if (fs::exists(path)) throw InputError(path.string() + ": exists; not overwritten");
  bag::Query q;
  q.scan_topic = o.scan_topic, q.joint_name = o.tilt_joint, q.joint_topic = o.joint_topic, q.compression = o.compression;
  WriteBagContents(path, q, BagContentsOf(ds, o));
}

bag::Contents BagContentsOf(const Dataset& ds, const BagExportOptions& o) {
  const ScannerInfo& sc = ds.rig.scanner;
  const TiltInfo& tilt = ds.rig.tilt;
  const double duration = sc.LineDuration(), unit = MetresPerCount(sc.units);
  bag::Contents c;
  auto tilt_pose = [&](double angle) {
    Eigen::Isometry3d r = Eigen::Isometry3d::Identity();
    r.linear() = Eigen::AngleAxisd(angle, tilt.axis_in_tilt).toRotationMatrix();
    return tilt.robot_from_tilt * r;
  };
  double start = o.start_s;
  for (const Station& st : ds.stations) {
    if (st.lines.empty()) continue;
    const double t0 = start - st.lines.front().t_s;
    if (c.transforms.empty())
      c.transforms.push_back(TransformOf(start, o.tilt_frame, o.laser_frame, tilt.tilt_from_scanner, true));
    for (const ScanLine& line : st.lines) {
      const double t = t0 + line.t_s;
      bag::Scan s;
      s.stamp = t;
      s.frame_id = o.laser_frame;
      s.angle_min = sc.StartAngle();
      s.angle_max = sc.BeamAngle(sc.Beams() - 1);
      s.angle_increment = sc.resolution_rad;
      s.time_increment = sc.revolution_period_s * sc.resolution_rad / (2 * std::numbers::pi);
      s.scan_time = duration;
      s.range_min = unit;
      s.range_max = kMaxRangeCount * unit;
      s.ranges.reserve(line.raw.size());
      for (uint16_t w : line.raw) {
        const DecodedRange r = DecodeRange(w, sc.units);
        const bool none = r.code == kCodeNoEcho || r.code == kCodeOverRange;
        s.ranges.push_back(r.valid ? static_cast<float>(r.range_m)
                                   : none ? std::numeric_limits<float>::infinity() : std::numeric_limits<float>::quiet_NaN());
      }
      c.scans.push_back(std::move(s));
      c.joint.push_back({t, line.tilt_measured_start_rad});
      c.joint.push_back({t + duration, line.tilt_measured_end_rad});
      c.transforms.push_back(TransformOf(t, o.base_frame, o.tilt_frame, tilt_pose(line.tilt_measured_start_rad), false));
      c.transforms.push_back(TransformOf(t + duration, o.base_frame, o.tilt_frame, tilt_pose(line.tilt_measured_end_rad), false));
      c.transforms.push_back(TransformOf(t, o.fixed_frame, o.base_frame, st.world_from_robot, false));
    }
    start = t0 + st.lines.back().t_s + duration + o.station_gap_s;
  }
  return c;
}

}  // namespace envrecon
