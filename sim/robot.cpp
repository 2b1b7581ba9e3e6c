#include "sim/robot.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <sstream>

#include "recon/base/error.h"

namespace envrecon::sim {

namespace {

constexpr double kPi = std::numbers::pi;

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

// The stepper holding the scanner: stiffness I omega^2 and damping
// 2 zeta sqrt(k I) about the tilt axis, I the scanner's (a uniform box,
// its centre of mass scanner_com_offset_m above the axis).
struct TiltServo {
  double kp = 0, kv = 0;
};

TiltServo Servo(const RobotOptions& o, const RobotMount& mount) {
  const Eigen::Vector3d s = o.scanner_size_m;
  const Eigen::Vector3d axis = mount.tilt_axis.normalized();
  const Eigen::Vector3d inertia_diag = o.scanner_mass_kg / 12.0 *
      Eigen::Vector3d(s.y() * s.y() + s.z() * s.z(), s.x() * s.x() + s.z() * s.z(), s.x() * s.x() + s.y() * s.y());
  const double com = o.scanner_com_offset_m;
  const double inertia_axis = axis.cwiseAbs2().dot(inertia_diag) + o.scanner_mass_kg * com * com;
  const double omega = 2 * kPi * o.tilt_natural_hz;
  TiltServo t;
  t.kp = inertia_axis * omega * omega;
  t.kv = 2.0 * o.tilt_damping_ratio * std::sqrt(t.kp * inertia_axis);
  return t;
}

// The tilt body: hinge, scanner box, the scanner's site; in the whole
// robot (`full`) also the webcam's pan-tilt unit and camera site.
std::string TiltBody(const RobotOptions& o, const RobotMount& mount, const TiltServo& servo, bool full) {
  std::ostringstream x;
  x << "      <body name=\"tilt\" pos=\"" << V(mount.tilt_position_m) << "\">\n"
    << "        <joint name=\"tilt\" type=\"hinge\" axis=\"" << V(mount.tilt_axis.normalized()) << "\" damping=\""
    << servo.kv << "\"/>\n"
    << "        <geom name=\"scanner\" type=\"box\" pos=\"0 0 " << o.scanner_com_offset_m << "\" size=\""
    << V(0.5 * o.scanner_size_m) << "\" mass=\"" << o.scanner_mass_kg << "\""
    << (full ? " contype=\"2\" conaffinity=\"1\"" : " contype=\"0\" conaffinity=\"0\"") << "/>\n"
    << "        <site name=\"scanner\" pos=\"" << V(mount.scanner_offset_m) << "\"/>\n";
  if (!full) {
    x << "      </body>\n";
    return x.str();
  }
  x
    // The pan-tilt unit: pan about the scanner's z, tilt about the head's -y
    // (recon/data/camera.cpp's ScannerFromCamera), near massless.
    << "        <body name=\"ptu\" pos=\"" << V(mount.scanner_offset_m + mount.ptu_position_m) << "\">\n"
    << "          <inertial pos=\"0 0 0\" mass=\"0.001\" diaginertia=\"1e-7 1e-7 1e-7\"/>\n"
    << "          <joint name=\"pan\" type=\"hinge\" axis=\"0 0 1\" armature=\"0.001\" damping=\"0.05\"/>\n"
    << "          <body name=\"ptu_head\">\n"
    << "            <inertial pos=\"0 0 0\" mass=\"0.001\" diaginertia=\"1e-7 1e-7 1e-7\"/>\n"
    << "            <joint name=\"ptu_tilt\" type=\"hinge\" axis=\"0 -1 0\" armature=\"0.001\" damping=\"0.05\"/>\n"
    << "            <site name=\"camera\" pos=\"" << V(mount.head_from_camera.translation()) << "\" quat=\""
    << Q(mount.head_from_camera.linear()) << "\"/>\n"
    << "          </body>\n"
    << "        </body>\n"
    << "      </body>\n";
  return x.str();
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
    } else if (const auto* co = std::get_if<ConeShape>(&obj.shape)) {
      // (MuJoCo has no cone geom: the cylinder about it stands in for the wheels' contacts.)
      world << "    <geom name=\"" << name << "\" type=\"cylinder\" fromto=\"" << V(co->base) << " "
            << V(co->base + co->height * co->axis) << "\" size=\"" << std::max(co->radius, co->top_radius) << "\"/>\n";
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
  const double r = o.wheel_radius_m, half_track = 0.5 * o.track_m;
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
  const TiltServo servo = Servo(o, mount);
  x << TiltBody(o, mount, servo, true)
    << "    </body>\n"
    << "  </worldbody>\n"
    << "  <actuator>\n"
    << "    <position name=\"tilt\" joint=\"tilt\" kp=\"" << servo.kp << "\"/>\n"
    << "    <position name=\"pan\" joint=\"pan\" kp=\"1\"/>\n"
    << "    <position name=\"ptu_tilt\" joint=\"ptu_tilt\" kp=\"1\"/>\n"
    << "    <velocity name=\"wheel_l\" joint=\"wheel_l\" kv=\"8\"/>\n"
    << "    <velocity name=\"wheel_r\" joint=\"wheel_r\" kv=\"8\"/>\n"
    << "  </actuator>\n"
    << "</mujoco>\n";
  return x.str();
}

std::string PlatformMjcf(const RobotOptions& o, const RobotMount& mount, const Eigen::Isometry3d& world_from_robot) {
  const TiltServo servo = Servo(o, mount);
  std::ostringstream x;
  x << "<mujoco model=\"envrecon_tilt_platform\">\n"
    << "  <compiler angle=\"radian\"/>\n"
    << "  <option timestep=\"" << PlatformTimestep(o) << "\" integrator=\"Euler\">\n"
    << "    <flag contact=\"disable\" constraint=\"disable\" energy=\"disable\" warmstart=\"disable\"/>\n"
    << "  </option>\n"
    << "  <worldbody>\n"
    << "    <body name=\"base\" pos=\"" << V(world_from_robot.translation()) << "\" quat=\"" << Q(world_from_robot.linear())
    << "\">\n"
    << TiltBody(o, mount, servo, false) << "    </body>\n"
    << "  </worldbody>\n"
    << "  <actuator>\n"
    << "    <position name=\"tilt\" joint=\"tilt\" kp=\"" << servo.kp << "\"/>\n"
    << "  </actuator>\n"
    << "</mujoco>\n";
  return x.str();
}

double PlatformTimestep(const RobotOptions& o) { return std::min(0.005, 1.0 / (20.0 * o.tilt_natural_hz)); }

namespace {

// A site's world pose in the state's forward kinematics.
Eigen::Isometry3d SitePose(const mjData* d, int s) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.translation() = Eigen::Vector3d(d->site_xpos[3 * s], d->site_xpos[3 * s + 1], d->site_xpos[3 * s + 2]);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) p.linear()(r, c) = d->site_xmat[9 * s + 3 * r + c];
  return p;
}

// Loads MJCF text through MuJoCo's virtual file system.
mjModel* LoadMjcf(const std::string& xml, const char* fname) {
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  if (mj_makeEmptyFileVFS(vfs.get(), fname, static_cast<int>(xml.size())) != 0)
    throw SimulationError("MuJoCo: cannot make the model file in memory");
  const int idx = mj_findFileVFS(vfs.get(), fname);
  std::copy(xml.begin(), xml.end(), static_cast<char*>(vfs->filedata[idx]));
  char err[1000] = "";
  mjModel* m = mj_loadXML(fname, vfs.get(), err, sizeof err);
  mj_deleteVFS(vfs.get());
  if (!m) throw SimulationError(std::string("MuJoCo could not load ") + fname + ": " + err);
  return m;
}

// The stepper's set point: a move from a0 at t0 of `dist` with the
// acceleration limit (triangular or trapezoidal profile), or a sweep.
struct Profile {
  double t0 = 0, a0 = 0, dist = 0, rate_max = 1, accel = 1, sweep_rate = 0;
  bool sweeping = false;
  double At(double t) const {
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
  // From now on hold still at the set point of time `t`.
  void Hold(double t) {
    a0 = At(t), t0 = t, dist = 0, sweeping = false;
  }
};

}  // namespace

struct Robot::Impl {
  mjModel* m = nullptr;
  mjData* d = nullptr;
  int base_body = -1, site = -1;
  int qadr_tilt = -1, qadr_wl = -1, qadr_wr = -1, qadr_base = -1;
  int act_tilt = -1, act_wl = -1, act_wr = -1;
  Profile profile;    // the full model's tilt set point, in its time
  bool sweeping = false;  // a platform model is out (its state is the tilt's)
};

Robot::Robot(const Scene& scene, const RobotOptions& options, const RobotMount& mount, const TiltOptions& tilt,
             const OdometryOptions& odometry, const Eigen::Isometry3d& start)
    : impl_(std::make_unique<Impl>()), options_(options), mount_(mount), tilt_(tilt), odo_(odometry), odometry_pose_(start) {
  options.Check();
  odometry.Check();
  impl_->m = LoadMjcf(RobotMjcf(scene, options, mount, start), "envrecon_robot.xml");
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
  impl_->profile.rate_max = tilt.max_rate_rad_s;
  impl_->profile.accel = options.tilt_accel_rad_s2;
  impl_->profile.a0 = tilt.start_rad;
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
  if (impl_->sweeping) throw std::logic_error("Robot: the platform is out for a sweep; drop it before moving the robot");
  mjData* d = impl_->d;
  d->ctrl[impl_->act_tilt] = impl_->profile.At(d->time);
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

double Robot::MoveTilt(double angle_rad, double seconds) {
  const Eigen::Isometry3d before = TruePose();
  impl_->profile.Hold(impl_->d->time);
  impl_->profile.dist = angle_rad - impl_->profile.a0;
  impl_->d->ctrl[impl_->act_wl] = impl_->d->ctrl[impl_->act_wr] = 0;
  const double t_end = impl_->d->time + seconds;
  double worst = 0;
  while (impl_->d->time < t_end) {
    Step();
    const Eigen::Isometry3d now = TruePose();
    worst = std::max({worst, (now.translation() - before.translation()).norm(),
                      Eigen::AngleAxisd(before.linear().transpose() * now.linear()).angle()});
  }
  return worst;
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

Eigen::Isometry3d Robot::WorldFromCamera(double pan_rad, double tilt_rad) {
  mjModel* m = impl_->m;
  mjData* d = impl_->d;
  // The unit's servos hold the pose from now on.
  d->qpos[m->jnt_qposadr[mj_name2id(m, mjOBJ_JOINT, "pan")]] = pan_rad;
  d->qpos[m->jnt_qposadr[mj_name2id(m, mjOBJ_JOINT, "ptu_tilt")]] = tilt_rad;
  d->ctrl[mj_name2id(m, mjOBJ_ACTUATOR, "pan")] = pan_rad;
  d->ctrl[mj_name2id(m, mjOBJ_ACTUATOR, "ptu_tilt")] = tilt_rad;
  mj_kinematics(m, d);
  return SitePose(d, mj_name2id(m, mjOBJ_SITE, "camera"));
}

Eigen::Isometry3d Robot::WorldFromScanner() const { return SitePose(impl_->d, impl_->site); }

void Robot::DriveTo(const Eigen::Isometry3d& goal, const std::string& name) {
  mjData* d = impl_->d;
  const double t_end = d->time + options_.max_drive_s;
  const Eigen::Vector2d g = goal.translation().head<2>();
  const double goal_yaw = std::atan2(goal.linear()(1, 0), goal.linear()(0, 0));
  auto wrap = [](double a) { return std::atan2(std::sin(a), std::cos(a)); };
  // Two phases: drive to the goal's position; then turn to its heading,
  // going back to driving only if the turn on the spot carried the robot
  // more than four tolerances away (hysteresis: the wheels slip a little).
  int calm = 0;
  bool turning = false;
  while (d->time < t_end) {
    const Eigen::Isometry3d p = TruePose();  // the controller sees the truth: a motion-capture-guided drive
    const Eigen::Vector2d e = g - p.translation().head<2>();
    const double yaw = std::atan2(p.linear()(1, 0), p.linear()(0, 0));
    const double dist = e.norm();
    if (!turning && dist <= options_.goal_tolerance_m) turning = true;
    if (turning && dist > 4 * options_.goal_tolerance_m) turning = false;
    double v = 0, w = 0;
    if (!turning) {
      const double bearing = wrap(std::atan2(e.y(), e.x()) - yaw);
      // Drive backwards when the goal is behind (a short correction).
      const bool back = std::abs(bearing) > kPi / 2 && dist < 0.3;
      const double b = back ? wrap(bearing + kPi) : bearing;
      w = std::clamp(3.0 * b, -options_.turn_rate_rad_s, options_.turn_rate_rad_s);
      if (std::abs(b) < 0.3) v = std::min(options_.drive_speed_m_s, 1.5 * dist) * std::cos(b) * (back ? -1 : 1);
    } else {
      w = std::clamp(3.0 * wrap(goal_yaw - yaw), -options_.turn_rate_rad_s, options_.turn_rate_rad_s);
    }
    const bool there = turning && std::abs(wrap(goal_yaw - yaw)) <= options_.goal_tolerance_rad;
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

// The tilt platform of a standing Robot: the hinge, stepped in a model of
// the platform alone on the base where the robot stands (no contacts, a
// step of 1/20 of the platform's period), behind the TiltPlatform interface.
// Its encoder is the stepper's step count (the set point), as an open-loop
// stepper knows it, with read error; the true angle is the joint's, which
// lags and rings. Handing the state back to the robot when done.
class MujocoTilt : public TiltPlatform {
 public:
  MujocoTilt(Robot& robot, const RobotOptions& o, const RobotMount& mount, const TiltOptions& tilt, uint64_t seed)
      : robot_(robot), settle_(tilt.settle_s), sigma_(tilt.encoder_sigma_rad), rng_(seed) {
    Robot::Impl& im = *robot_.impl_;
    if (im.sweeping) throw std::logic_error("Robot::Tilt: a sweep is already out");
    m_ = LoadMjcf(PlatformMjcf(o, mount, robot_.TruePose()), "envrecon_tilt_platform.xml");
    d_ = mj_makeData(m_);
    const int j = mj_name2id(m_, mjOBJ_JOINT, "tilt");
    q_ = m_->jnt_qposadr[j], v_ = m_->jnt_dofadr[j], act_ = mj_name2id(m_, mjOBJ_ACTUATOR, "tilt");
    full_dof_ = im.m->jnt_dofadr[mj_name2id(im.m, mjOBJ_JOINT, "tilt")];
    d_->qpos[q_] = im.d->qpos[im.qadr_tilt];
    d_->qvel[v_] = im.d->qvel[full_dof_];
    profile_ = im.profile;
    profile_.Hold(im.d->time);
    profile_.t0 = 0;  // this model's time starts at 0
    mj_forward(m_, d_);
    im.sweeping = true;
    Record();
  }
  ~MujocoTilt() override {
    // The robot's own model takes the platform's state and holds its set point.
    Robot::Impl& im = *robot_.impl_;
    im.d->qpos[im.qadr_tilt] = d_->qpos[q_];
    im.d->qvel[full_dof_] = d_->qvel[v_];
    im.profile.a0 = profile_.At(d_->time - clock0_);
    im.profile.t0 = im.d->time, im.profile.dist = 0, im.profile.sweeping = false;
    mj_forward(im.m, im.d);
    im.sweeping = false;
    mj_deleteData(d_);
    mj_deleteModel(m_);
  }
  MujocoTilt(const MujocoTilt&) = delete;
  MujocoTilt& operator=(const MujocoTilt&) = delete;

  // Moves the platform there (it really travels, before the sweep), lets it
  // come to rest, then starts the sweep's clock so that now is t_s.
  void Reset(double angle_rad, double t_s) override {
    const double now = d_->time - clock0_;
    profile_.Hold(now);
    profile_.dist = angle_rad - profile_.a0;
    AdvanceTo(now + profile_.MoveDuration() + 1.0);
    profile_.t0 = t_s, profile_.a0 = angle_rad, profile_.dist = 0, profile_.sweeping = false;
    clock0_ = d_->time - t_s;
    hist_t_.clear(), hist_a_.clear();
    Record();
  }
  double MoveTo(double angle_rad, double t_s) override {
    AdvanceTo(t_s);
    profile_.Hold(t_s);
    profile_.dist = angle_rad - profile_.a0;
    return t_s + profile_.MoveDuration() + settle_;
  }
  void Sweep(double rate_rad_s, double t_s) override {
    AdvanceTo(t_s);
    profile_.Hold(t_s);
    profile_.sweeping = true, profile_.sweep_rate = rate_rad_s;
  }
  double TrueAngle(double t_s) const override {
    const_cast<MujocoTilt*>(this)->AdvanceTo(t_s);
    const auto it = std::lower_bound(hist_t_.begin(), hist_t_.end(), t_s);
    if (it == hist_t_.begin()) return hist_a_.front();
    if (it == hist_t_.end()) return hist_a_.back();
    const size_t k = static_cast<size_t>(it - hist_t_.begin());
    const double f = (t_s - hist_t_[k - 1]) / (hist_t_[k] - hist_t_[k - 1]);
    return hist_a_[k - 1] + f * (hist_a_[k] - hist_a_[k - 1]);
  }
  double ReadEncoder(double t_s) override {
    const double a = profile_.At(t_s);
    return sigma_ > 0 ? a + std::normal_distribution<double>(0.0, sigma_)(rng_) : a;
  }

 private:
  void Record() {
    hist_t_.push_back(d_->time - clock0_);
    hist_a_.push_back(d_->qpos[q_]);
  }
  void AdvanceTo(double t_s) {
    while (d_->time - clock0_ < t_s) {
      d_->ctrl[act_] = profile_.At(d_->time - clock0_);
      mj_step(m_, d_);
      ++robot_.steps_;
      if (!std::isfinite(d_->qpos[q_])) throw SimulationError("MuJoCo's tilt platform diverged (NaN state)");
      Record();
    }
  }
  Robot& robot_;
  mjModel* m_ = nullptr;
  mjData* d_ = nullptr;
  int q_ = 0, v_ = 0, act_ = 0, full_dof_ = 0;
  Profile profile_;
  double clock0_ = 0;  // model time of the sweep's t = 0
  std::vector<double> hist_t_, hist_a_;  // the joint's angle after each step, sweep time
  double settle_, sigma_;
  std::mt19937_64 rng_;
};

std::unique_ptr<TiltPlatform> Robot::Tilt(uint64_t seed) {
  return std::make_unique<MujocoTilt>(*this, options_, mount_, tilt_, seed);
}

}  // namespace envrecon::sim
