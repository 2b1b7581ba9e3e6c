#include "sim/robot.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "recon/error.h"

namespace envrecon::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;

std::string V(const Eigen::Vector3d& v) {
  char b[96];
  std::snprintf(b, sizeof b, "%.9g %.9g %.9g", v.x(), v.y(), v.z());
  return b;
}

std::string Q(const Eigen::Matrix3d& r) {
  const Eigen::Quaterniond q(r);
  char b[112];
  std::snprintf(b, sizeof b, "%.12g %.12g %.12g %.12g", q.w(), q.x(), q.y(), q.z());
  return b;
}

// A mesh asset: the polygon extruded 2 cm behind its face (MuJoCo collides
// with a mesh's convex hull, so a concave polygon stands as its hull).
void PolygonMesh(std::ostringstream& assets, const std::string& name, const std::vector<Eigen::Vector3d>& poly) {
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < poly.size(); ++i) n += poly[i].cross(poly[(i + 1) % poly.size()]);
  n.normalize();
  assets << "    <mesh name=\"" << name << "\" vertex=\"";
  for (const auto& v : poly) assets << V(v) << " " << V(v - 0.02 * n) << " ";
  assets << "\"/>\n";
}

}  // namespace

void RobotOptions::Check() const {
  for (double v : {timestep_s, wheel_radius_m, track_m, base_mass_kg, drive_speed_m_s, turn_rate_rad_s, goal_tolerance_m,
                   goal_tolerance_rad, max_drive_s, scanner_mass_kg, tilt_natural_hz, tilt_damping_ratio, tilt_accel_rad_s2})
    if (!std::isfinite(v) || v <= 0) throw OptionError("robot options must be finite and positive");
  if (!scanner_size_m.allFinite() || scanner_size_m.minCoeff() <= 0) throw OptionError("robot.scanner_size_m must be positive");
  if (!std::isfinite(scanner_com_offset_m)) throw OptionError("robot.scanner_com_offset_m must be finite");
  if (timestep_s > 0.01) throw OptionError("robot.timestep_s must be at most 0.01 s");
  if (tilt_natural_hz * timestep_s > 0.1)
    throw OptionError("robot.tilt_natural_hz x robot.timestep_s must stay below 0.1 (the step must resolve the vibration)");
  if (max_drive_s > 3600) throw OptionError("robot.max_drive_s must be at most 3600 s");
}

std::string RobotMjcf(const Scene& scene, const RobotOptions& o, const RobotMount& mount, const Eigen::Isometry3d& start) {
  std::ostringstream assets, world;
  // The ground is the plane z = 0 the stations stand on; floor-level faces
  // of the scene are left to it.
  world << "    <geom name=\"ground\" type=\"plane\" size=\"0 0 1\" friction=\"1 0.005 0.0001\"/>\n";
  int k = 0;
  for (const Object& obj : scene.objects) {
    const std::string name = "scene" + std::to_string(k++);
    if (const auto* p = std::get_if<PolygonShape>(&obj.shape)) {
      double zmax = -1e9;
      for (const auto& v : p->vertices) zmax = std::max(zmax, v.z());
      if (zmax < 0.005) continue;
      PolygonMesh(assets, name, p->vertices);
      world << "    <geom name=\"" << name << "\" type=\"mesh\" mesh=\"" << name << "\"/>\n";
    } else if (const auto* b = std::get_if<BoxShape>(&obj.shape)) {
      world << "    <geom name=\"" << name << "\" type=\"box\" pos=\"" << V(b->center) << "\" quat=\"" << Q(b->rotation)
            << "\" size=\"" << V(0.5 * b->size) << "\"/>\n";
    } else if (const auto* c = std::get_if<CylinderShape>(&obj.shape)) {
      world << "    <geom name=\"" << name << "\" type=\"cylinder\" fromto=\"" << V(c->base) << " "
            << V(c->base + c->height * c->axis) << "\" size=\"" << c->radius << "\"/>\n";
    } else if (const auto* s = std::get_if<SphereShape>(&obj.shape)) {
      world << "    <geom name=\"" << name << "\" type=\"sphere\" pos=\"" << V(s->center) << "\" size=\"" << s->radius << "\"/>\n";
    } else if (const auto* cap = std::get_if<CapsuleShape>(&obj.shape)) {
      world << "    <geom name=\"" << name << "\" type=\"capsule\" fromto=\"" << V(cap->p0) << " " << V(cap->p1) << "\" size=\""
            << cap->radius << "\"/>\n";
    } else if (const auto* m = std::get_if<MeshShape>(&obj.shape)) {
      if (m->vertices.size() < 4) continue;
      assets << "    <mesh name=\"" << name << "\" vertex=\"";
      for (const auto& v : m->vertices) assets << V(v) << " ";
      assets << "\"/>\n";
      world << "    <geom name=\"" << name << "\" type=\"mesh\" mesh=\"" << name << "\"/>\n";
    }
  }
  // The scanner's inertia about its centre (a uniform box).
  const double r = o.wheel_radius_m, half_track = 0.5 * o.track_m;
  const double omega = 2 * kPi * o.tilt_natural_hz;
  const Eigen::Vector3d s = o.scanner_size_m;
  const Eigen::Vector3d axis = mount.tilt_axis.normalized();
  const Eigen::Vector3d inertia_diag = o.scanner_mass_kg / 12.0 *
      Eigen::Vector3d(s.y() * s.y() + s.z() * s.z(), s.x() * s.x() + s.z() * s.z(), s.x() * s.x() + s.y() * s.y());
  const double com = o.scanner_com_offset_m;
  const double inertia_axis = axis.cwiseAbs2().dot(inertia_diag) + o.scanner_mass_kg * com * com;
  const double kp = inertia_axis * omega * omega;
  const double kv = 2.0 * o.tilt_damping_ratio * std::sqrt(kp * inertia_axis);
  std::ostringstream x;
  x << "<mujoco model=\"envrecon_robot\">\n"
    << "  <compiler angle=\"radian\"/>\n"
    << "  <option timestep=\"" << o.timestep_s << "\" integrator=\"implicit\"/>\n"
    << "  <asset>\n" << assets.str() << "  </asset>\n"
    << "  <worldbody>\n" << world.str()
    << "    <body name=\"base\" pos=\"" << V(start.translation()) << "\" quat=\"" << Q(start.linear()) << "\">\n"
    << "      <freejoint name=\"base\"/>\n"
    << "      <geom name=\"chassis\" type=\"box\" pos=\"-0.05 0 " << r + 0.1 << "\" size=\"0.25 " << half_track - 0.04
    << " 0.08\" mass=\"" << o.base_mass_kg << "\" contype=\"2\" conaffinity=\"1\"/>\n"
    << "      <geom name=\"caster\" type=\"sphere\" pos=\"-0.25 0 0.03\" size=\"0.03\" mass=\"0.3\" friction=\"0.001 0 0\""
    << " contype=\"2\" conaffinity=\"1\"/>\n";
  for (int side = 0; side < 2; ++side) {
    const char* nm = side == 0 ? "wheel_l" : "wheel_r";
    x << "      <body name=\"" << nm << "\" pos=\"0 " << (side == 0 ? half_track : -half_track) << " " << r << "\">\n"
      << "        <joint name=\"" << nm << "\" type=\"hinge\" axis=\"0 1 0\" damping=\"0.02\"/>\n"
      << "        <geom type=\"cylinder\" size=\"" << r << " 0.02\" quat=\"0.70710678 0.70710678 0 0\" mass=\"1.0\""
      << " friction=\"1.2 0.01 0.001\" solref=\"" << std::max(0.005, 2.5 * o.timestep_s) << " 1\" contype=\"2\" conaffinity=\"1\"/>\n"
      << "      </body>\n";
  }
  x << "      <body name=\"tilt\" pos=\"" << V(mount.tilt_position_m) << "\">\n"
    << "        <joint name=\"tilt\" type=\"hinge\" axis=\"" << V(axis) << "\" damping=\"" << kv << "\"/>\n"
    << "        <geom name=\"scanner\" type=\"box\" pos=\"0 0 " << com << "\" size=\"" << V(0.5 * s) << "\" mass=\""
    << o.scanner_mass_kg << "\" contype=\"2\" conaffinity=\"1\"/>\n"
    << "        <site name=\"scanner\" pos=\"" << V(mount.scanner_offset_m) << "\"/>\n"
    << "      </body>\n"
    << "    </body>\n"
    << "  </worldbody>\n"
    << "  <actuator>\n"
    << "    <position name=\"tilt\" joint=\"tilt\" kp=\"" << kp << "\"/>\n"
    << "    <velocity name=\"wheel_l\" joint=\"wheel_l\" kv=\"8\"/>\n"
    << "    <velocity name=\"wheel_r\" joint=\"wheel_r\" kv=\"8\"/>\n"
    << "  </actuator>\n"
    << "</mujoco>\n";
  return x.str();
}

struct Robot::Impl {
  mjModel* m = nullptr;
  mjData* d = nullptr;
  int base_body = -1, site = -1;
  int qadr_tilt = -1, qadr_wl = -1, qadr_wr = -1, qadr_base = -1;
  int act_tilt = -1, act_wl = -1, act_wr = -1;
  // The stepper's set point: a move from a0 at t0 of `dist` with the
  // acceleration limit (triangular or trapezoidal profile), or a sweep.
  double t0 = 0, a0 = 0, dist = 0, rate_max = 1, accel = 1, sweep_rate = 0;
  bool sweeping = false;
  double clock0 = 0;  // sweep time 0 in MuJoCo time
  std::vector<double> hist_t, hist_a;  // tilt angle after each step (sweep time)
  double SetPoint(double t) const {
    const double tau = t - t0;
    if (tau <= 0) return a0;
    if (sweeping) return a0 + sweep_rate * tau;
    const double sgn = dist < 0 ? -1.0 : 1.0, D = std::abs(dist);
    const double t_acc = rate_max / accel, d_acc = 0.5 * accel * t_acc * t_acc;
    double s;
    if (D <= 2 * d_acc) {  // triangular
      const double th = std::sqrt(D / accel);
      if (tau >= 2 * th) s = D;
      else if (tau < th) s = 0.5 * accel * tau * tau;
      else s = D - 0.5 * accel * (2 * th - tau) * (2 * th - tau);
    } else {
      const double t_cruise = (D - 2 * d_acc) / rate_max, T = 2 * t_acc + t_cruise;
      if (tau >= T) s = D;
      else if (tau < t_acc) s = 0.5 * accel * tau * tau;
      else if (tau < t_acc + t_cruise) s = d_acc + rate_max * (tau - t_acc);
      else s = D - 0.5 * accel * (T - tau) * (T - tau);
    }
    return a0 + sgn * s;
  }
  double MoveDuration() const {
    const double D = std::abs(dist), t_acc = rate_max / accel, d_acc = 0.5 * accel * t_acc * t_acc;
    if (D <= 2 * d_acc) return 2 * std::sqrt(D / accel);
    return 2 * t_acc + (D - 2 * d_acc) / rate_max;
  }
};

Robot::Robot(const Scene& scene, const RobotOptions& options, const RobotMount& mount, const TiltOptions& tilt,
             const OdometryOptions& odometry, const Eigen::Isometry3d& start)
    : impl_(std::make_unique<Impl>()), options_(options), tilt_(tilt), odo_(odometry), odometry_pose_(start) {
  options.Check();
  odometry.Check();
  const std::string xml = RobotMjcf(scene, options, mount, start);
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* fname = "envrecon_robot.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), fname, static_cast<int>(xml.size())) != 0)
    throw SimulationError("MuJoCo: cannot make the robot's model file in memory");
  const int idx = mj_findFileVFS(vfs.get(), fname);
  std::copy(xml.begin(), xml.end(), static_cast<char*>(vfs->filedata[idx]));
  char err[1000] = "";
  impl_->m = mj_loadXML(fname, vfs.get(), err, sizeof err);
  mj_deleteVFS(vfs.get());
  if (!impl_->m) throw SimulationError(std::string("MuJoCo could not load the robot's model: ") + err);
  impl_->d = mj_makeData(impl_->m);
  const mjModel* m = impl_->m;
  impl_->base_body = mj_name2id(m, mjOBJ_BODY, "base");
  impl_->site = mj_name2id(m, mjOBJ_SITE, "scanner");
  impl_->qadr_base = m->jnt_qposadr[mj_name2id(m, mjOBJ_JOINT, "base")];
  impl_->qadr_tilt = m->jnt_qposadr[mj_name2id(m, mjOBJ_JOINT, "tilt")];
  impl_->qadr_wl = m->jnt_qposadr[mj_name2id(m, mjOBJ_JOINT, "wheel_l")];
  impl_->qadr_wr = m->jnt_qposadr[mj_name2id(m, mjOBJ_JOINT, "wheel_r")];
  impl_->act_tilt = mj_name2id(m, mjOBJ_ACTUATOR, "tilt");
  impl_->act_wl = mj_name2id(m, mjOBJ_ACTUATOR, "wheel_l");
  impl_->act_wr = mj_name2id(m, mjOBJ_ACTUATOR, "wheel_r");
  impl_->rate_max = tilt.max_rate_rad_s;
  impl_->accel = options.tilt_accel_rad_s2;
  impl_->a0 = tilt.start_rad;
  impl_->d->qpos[impl_->qadr_tilt] = tilt.start_rad;
  impl_->d->ctrl[impl_->act_tilt] = tilt.start_rad;
  mj_forward(m, impl_->d);
}

Robot::~Robot() {
  if (impl_->d) mj_deleteData(impl_->d);
  if (impl_->m) mj_deleteModel(impl_->m);
}

double Robot::time_s() const { return impl_->d->time; }

void Robot::Step() {
  mjData* d = impl_->d;
  d->ctrl[impl_->act_tilt] = impl_->SetPoint(d->time - impl_->clock0);
  mj_step(impl_->m, d);
  ++steps_;
  if (!std::isfinite(d->qpos[impl_->qadr_tilt])) throw SimulationError("MuJoCo's simulation diverged (NaN state)");
  // Wheel odometry: each wheel's turn times the radius odometry assumes
  // (off by distance_error, and by the left-right mismatch that turns the
  // heading by heading_error_rad over leg_reference_m).
  const double wl = d->qpos[impl_->qadr_wl], wr = d->qpos[impl_->qadr_wr];
  if (odo_.enabled) {
    const double mismatch = odo_.heading_error_rad * options_.track_m / odo_.leg_reference_m;
    const double rl = options_.wheel_radius_m * (1.0 + odo_.distance_error - 0.5 * mismatch);
    const double rr = options_.wheel_radius_m * (1.0 + odo_.distance_error + 0.5 * mismatch);
    const double dl = (wl - wheel_l_) * rl, dr = (wr - wheel_r_) * rr;
    const double ds = 0.5 * (dl + dr), dth = (dr - dl) / options_.track_m;
    Eigen::Isometry3d inc = Eigen::Isometry3d::Identity();
    inc.translation() = Eigen::Vector3d(ds * std::cos(0.5 * dth), ds * std::sin(0.5 * dth), 0.0);
    inc.linear() = Eigen::AngleAxisd(dth, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    odometry_pose_ = odometry_pose_ * inc;
  } else {
    odometry_pose_ = TruePose();
  }
  wheel_l_ = wl, wheel_r_ = wr;
}

void Robot::Rest(double seconds) {
  impl_->d->ctrl[impl_->act_wl] = impl_->d->ctrl[impl_->act_wr] = 0;
  const double t_end = impl_->d->time + seconds;
  while (impl_->d->time < t_end) Step();
}

Eigen::Isometry3d Robot::TruePose() const {
  const mjData* d = impl_->d;
  const int b = impl_->base_body;
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.translation() = Eigen::Vector3d(d->xpos[3 * b], d->xpos[3 * b + 1], d->xpos[3 * b + 2]);
  p.linear() = Eigen::Quaterniond(d->xquat[4 * b], d->xquat[4 * b + 1], d->xquat[4 * b + 2], d->xquat[4 * b + 3])
                   .normalized()
                   .toRotationMatrix();
  return p;
}

double Robot::TiltAngle() const { return impl_->d->qpos[impl_->qadr_tilt]; }

Eigen::Isometry3d Robot::WorldFromScanner() const {
  const mjData* d = impl_->d;
  const int s = impl_->site;
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.translation() = Eigen::Vector3d(d->site_xpos[3 * s], d->site_xpos[3 * s + 1], d->site_xpos[3 * s + 2]);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) p.linear()(r, c) = d->site_xmat[9 * s + 3 * r + c];
  return p;
}

void Robot::DriveTo(const Eigen::Isometry3d& goal, const std::string& name) {
  mjData* d = impl_->d;
  const double t_end = d->time + options_.max_drive_s;
  const Eigen::Vector2d g = goal.translation().head<2>();
  const double goal_yaw = std::atan2(goal.linear()(1, 0), goal.linear()(0, 0));
  auto wrap = [](double a) { return std::atan2(std::sin(a), std::cos(a)); };
  int calm = 0;
  while (d->time < t_end) {
    const Eigen::Isometry3d p = TruePose();  // the controller sees the truth: a motion-capture-guided drive
    const Eigen::Vector2d e = g - p.translation().head<2>();
    const double yaw = std::atan2(p.linear()(1, 0), p.linear()(0, 0));
    const double dist = e.norm();
    double v = 0, w = 0;
    if (dist > options_.goal_tolerance_m) {
      const double bearing = wrap(std::atan2(e.y(), e.x()) - yaw);
      // Drive backwards when the goal is behind (a short correction).
      const bool back = std::abs(bearing) > kPi / 2 && dist < 0.3;
      const double b = back ? wrap(bearing + kPi) : bearing;
      w = std::clamp(3.0 * b, -options_.turn_rate_rad_s, options_.turn_rate_rad_s);
      if (std::abs(b) < 0.3) v = std::min(options_.drive_speed_m_s, 1.5 * dist) * std::cos(b) * (back ? -1 : 1);
    } else {
      w = std::clamp(3.0 * wrap(goal_yaw - yaw), -options_.turn_rate_rad_s, options_.turn_rate_rad_s);
    }
    const bool there = dist <= options_.goal_tolerance_m && std::abs(wrap(goal_yaw - yaw)) <= options_.goal_tolerance_rad;
    calm = there ? calm + 1 : 0;
    if (calm * options_.timestep_s > 0.2) {
      Rest(0.5);
      return;
    }
    const double r = options_.wheel_radius_m, ht = 0.5 * options_.track_m;
    d->ctrl[impl_->act_wl] = (v - w * ht) / r;
    d->ctrl[impl_->act_wr] = (v + w * ht) / r;
    Step();
  }
  const Eigen::Vector3d at = TruePose().translation();
  char b[200];
  std::snprintf(b, sizeof b, "the robot did not reach station %s at (%.2f, %.2f) within %.0f s: it stands at (%.3f, %.3f)",
                name.c_str(), g.x(), g.y(), options_.max_drive_s, at.x(), at.y());
  throw SimulationError(b);
}

// The tilt platform of a Robot: MuJoCo's hinge behind the TiltPlatform
// interface. Its encoder is the stepper's step count (the set point), as an
// open-loop stepper knows it, with read error; the true angle is the
// joint's, which lags and rings.
class MujocoTilt : public TiltPlatform {
 public:
  MujocoTilt(Robot& robot, double settle_s, double encoder_sigma_rad, uint64_t seed)
      : robot_(robot), settle_(settle_s), sigma_(encoder_sigma_rad), rng_(seed) {
    Robot::Impl& im = *robot_.impl_;
    im.clock0 = im.d->time;
    im.hist_t.clear(), im.hist_a.clear();
    Record();
  }
  // Moves the platform there (it really travels, in the robot's time
  // before the sweep), lets it come to rest, then starts the sweep's clock
  // so that now is t_s.
  void Reset(double angle_rad, double t_s) override {
    Robot::Impl& im = *robot_.impl_;
    const double now = im.d->time - im.clock0;
    const double from = im.SetPoint(now);
    im.sweeping = false;
    im.t0 = now, im.a0 = from, im.dist = angle_rad - from;
    AdvanceTo(now + im.MoveDuration() + 1.0);
    im.t0 = t_s, im.a0 = angle_rad, im.dist = 0;
    im.clock0 = im.d->time - t_s;
    im.hist_t.clear(), im.hist_a.clear();
    Record();
  }
  double MoveTo(double angle_rad, double t_s) override {
    AdvanceTo(t_s);
    Robot::Impl& im = *robot_.impl_;
    const double from = im.SetPoint(t_s);
    im.sweeping = false;
    im.t0 = t_s, im.a0 = from, im.dist = angle_rad - from;
    return t_s + im.MoveDuration() + settle_;
  }
  void Sweep(double rate_rad_s, double t_s) override {
    AdvanceTo(t_s);
    Robot::Impl& im = *robot_.impl_;
    im.a0 = im.SetPoint(t_s);
    im.t0 = t_s, im.sweeping = true, im.sweep_rate = rate_rad_s;
  }
  double TrueAngle(double t_s) const override {
    const_cast<MujocoTilt*>(this)->AdvanceTo(t_s);
    const Robot::Impl& im = *robot_.impl_;
    const auto it = std::lower_bound(im.hist_t.begin(), im.hist_t.end(), t_s);
    if (it == im.hist_t.begin()) return im.hist_a.front();
    if (it == im.hist_t.end()) return im.hist_a.back();
    const size_t k = static_cast<size_t>(it - im.hist_t.begin());
    const double f = (t_s - im.hist_t[k - 1]) / (im.hist_t[k] - im.hist_t[k - 1]);
    return im.hist_a[k - 1] + f * (im.hist_a[k] - im.hist_a[k - 1]);
  }
  double ReadEncoder(double t_s) override {
    const double a = robot_.impl_->SetPoint(t_s);
    return sigma_ > 0 ? a + std::normal_distribution<double>(0.0, sigma_)(rng_) : a;
  }

 private:
  void Record() {
    Robot::Impl& im = *robot_.impl_;
    im.hist_t.push_back(im.d->time - im.clock0);
    im.hist_a.push_back(im.d->qpos[im.qadr_tilt]);
  }
  void AdvanceTo(double t_s) {
    Robot::Impl& im = *robot_.impl_;
    while (im.d->time - im.clock0 < t_s) {
      robot_.Step();
      Record();
    }
  }
  Robot& robot_;
  double settle_, sigma_;
  std::mt19937_64 rng_;
};

std::unique_ptr<TiltPlatform> Robot::Tilt(uint64_t seed) {
  return std::make_unique<MujocoTilt>(*this, tilt_.settle_s, tilt_.encoder_sigma_rad, seed);
}

}  // namespace envrecon::sim
