#include "sim/simulate.h"

#include <exception>
#include <functional>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <thread>

#include "recon/base/error.h"
#include "sim/line_caster.h"
#include "sim/raycaster.h"

namespace envrecon::sim {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

// SplitMix64: independent per-line streams from one seed.
uint64_t Mix(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

constexpr uint64_t kGainSeed = 0xCA3E7A5ull;

// What the sequential tilt pass hands to the parallel ray casting.
struct LinePlan {
  ScanLine line;           // timestamps and tilt readings; raw filled later
  std::vector<double> beam_tilt;  // true tilt angle at each beam's time
};

// Fills plan[0..steps) in order, telling `planned(k + 1)` after line k, so
// the ray casting can start on the first lines while the tilt (MuJoCo's
// platform, sequential) is still moving through the later ones.
void PlanSweep(const SimOptions& o, const ScannerInfo& scanner, TiltPlatform* tilt, std::vector<LinePlan>& plan,
               const std::function<void(size_t)>& planned) {
  const int beams = scanner.Beams();
  std::vector<double> offsets(static_cast<size_t>(beams));
  for (int j = 0; j < beams; ++j) offsets[j] = scanner.BeamTimeOffset(j);
  const double period = scanner.revolution_period_s, duration = scanner.LineDuration();
  tilt->Reset(o.tilt.start_rad, 0.0);
  const bool continuous = o.tilt.mode == TiltMode::kContinuous;
  const double rate = o.tilt.continuous_rate_rad_s > 0 ? o.tilt.continuous_rate_rad_s : o.tilt.step_rad / duration;
  if (continuous) tilt->Sweep(rate, 0.0);
  double t = 0.0;
  for (int k = 0; k < o.tilt.steps; ++k) {
    LinePlan& p = plan[k];
    const double commanded = o.tilt.start_rad + k * o.tilt.step_rad;
    double t_line;
    if (continuous) {
      t_line = k * duration;
    } else {
      const double settled = k == 0 ? 0.0 : tilt->MoveTo(commanded, t);
      // The mirror turns all the time: the line starts at the next revolution.
      t_line = std::ceil(settled / period - 1e-9) * period;
    }
    p.line.index = static_cast<uint32_t>(k);
    p.line.t_s = t_line;
    p.line.tilt_commanded_rad = continuous ? o.tilt.start_rad + rate * t_line : commanded;
    p.beam_tilt.resize(static_cast<size_t>(beams));
    for (int j = 0; j < beams; ++j) p.beam_tilt[j] = tilt->TrueAngle(t_line + offsets[j]);
    p.line.tilt_measured_start_rad = tilt->ReadEncoder(t_line);
    p.line.tilt_measured_end_rad = tilt->ReadEncoder(t_line + duration);
    t = t_line + duration;
    planned(static_cast<size_t>(k) + 1);
  }
}

void Count(SimStats& s, const BeamResult& r) {
  ++s.beams;
  using O = BeamResult::Outcome;
  switch (r.outcome) {
    case O::kReturn: ++s.returns; break;
    case O::kNoHit: ++s.no_hit; break;
    case O::kWeakEcho: ++s.weak; break;
    case O::kGrazing: ++s.grazing; break;
    case O::kTooClose: ++s.too_close; break;
    case O::kOverRange: ++s.over_range; break;
    case O::kRandomDropout: ++s.random_dropouts; break;
  }
  if (r.mixed && r.outcome == O::kReturn) ++s.mixed;
}

}  // namespace

uint64_t ShotNoiseSeed(uint64_t seed, size_t station, int tilt_index, int pan_index) {
  return Mix(seed ^ Mix(0x1A6E + 1000 * station + 37 * static_cast<uint64_t>(tilt_index) + static_cast<uint64_t>(pan_index)));
}

Eigen::Vector2d ShotPointingError(const CameraOptions& o, uint64_t seed, size_t station, int tilt_index, int pan_index) {
  if (o.pointing_error_rad == 0) return Eigen::Vector2d::Zero();
  std::mt19937_64 rng(Mix(ShotNoiseSeed(seed, station, tilt_index, pan_index) ^ 0x9017E11Dull));
  std::normal_distribution<double> e(0.0, o.pointing_error_rad);
  const double pan = e(rng);
  return {pan, e(rng)};
}

double ShotGain(const CameraOptions& o, uint64_t seed, size_t station, int tilt_index, int pan_index) {
  // The batch simulator draws the gains in order: station, tilt, pan.
  std::mt19937_64 rng(Mix(seed ^ kGainSeed));
  std::normal_distribution<double> log_gain(0.0, o.gain_log_sigma);
  const size_t n = station * static_cast<size_t>(o.pans * o.tilts) + static_cast<size_t>(tilt_index * o.pans + pan_index);
  for (size_t i = 0; i < n; ++i) log_gain(rng);
  return o.gain_mean * std::exp(log_gain(rng));
}

StationTruth TruthOfLines(const Scene& scene, const Rig& rig, const LaserOptions& laser, const Eigen::Isometry3d& world_from_robot,
                          const std::vector<ScanLine>& lines) {
  LaserOptions clean = laser;
  clean.noise_sigma_m = 0, clean.systematic_amplitude_m = 0, clean.dropout_probability = 0;
  const RayCaster caster(scene);
  LineCaster cast(caster, rig.scanner, rig.tilt, clean, 0.0);
  LineMeasurement m;
  StationTruth st;
  st.world_from_robot = world_from_robot;
  std::mt19937_64 rng(1);
  for (const ScanLine& l : lines) {
    const std::vector<double> tilts(static_cast<size_t>(cast.beams()), l.tilt_measured_start_rad);
    cast.Cast(world_from_robot, tilts, rng, m);
    TruthLine t;
    t.tilt_true_start_rad = l.tilt_measured_start_rad;
    t.tilt_true_end_rad = l.tilt_measured_end_rad;
    for (const BeamResult& b : m.beams) {
      t.surface.push_back(b.surface);
      t.range_m.push_back(b.true_range_m);
      t.mixed.push_back(b.mixed ? 1 : 0);
    }
    st.lines.push_back(std::move(t));
  }
  return st;
}

uint64_t StationSeed(uint64_t seed, size_t station) { return Mix(seed + 0x1000 * (station + 1)); }

uint64_t LineSeed(uint64_t seed, size_t station, size_t line) {
  return Mix(StationSeed(seed, station) ^ (line * 0x9E3779B97F4A7C15ull));
}

double SystematicPhase(uint64_t seed) {
  // One device: its systematic-error phase is fixed by the seed.
  std::mt19937_64 device_rng(Mix(seed ^ 0x5157A7E3ull));
  return std::uniform_real_distribution<double>(0, 2 * std::numbers::pi)(device_rng);
}

void SimStats::Add(const SimStats& o) {
  beams += o.beams, returns += o.returns, no_hit += o.no_hit, weak += o.weak, grazing += o.grazing;
  too_close += o.too_close, over_range += o.over_range, random_dropouts += o.random_dropouts;
  mixed += o.mixed, rays += o.rays, cast_cpu_s += o.cast_cpu_s;
}

void MountOptions::Check() const {
  if (!tilt_position_m.allFinite() || !scanner_offset_m.allFinite()) throw OptionError("mount positions must be finite");
  if (!tilt_axis.allFinite() || tilt_axis.norm() < 1e-9) throw OptionError("mount.tilt_axis must be a non-zero vector");
}

TiltInfo MountOptions::Tilt(double step_rad) const {
  TiltInfo t;
  t.axis_in_tilt = tilt_axis.normalized();
  t.robot_from_tilt = Eigen::Isometry3d::Identity();
  t.robot_from_tilt.translation() = tilt_position_m;
  t.tilt_from_scanner = Eigen::Isometry3d::Identity();
  t.tilt_from_scanner.translation() = scanner_offset_m;
  t.step_rad = step_rad;
  return t;
}

void CameraOptions::Check() const {
  if (calibration_views != 0 && (calibration_views < 3 || calibration_views > 200))
    throw OptionError("camera.calibration_views must be 0 (the true camera) or in [3, 200]");
  camera.Check();
  noise.Check();
  if (!ptu_position_m.allFinite()) throw OptionError("camera.ptu_position_m must be finite");
  if (pans < 1 || pans > 360 || tilts < 1 || tilts > 180) throw OptionError("camera.pans in [1, 360], camera.tilts in [1, 180]");
  for (double v : {scanner_tilt_rad, pan_start_rad, pan_step_rad, tilt_start_rad, tilt_step_rad})
    if (!std::isfinite(v)) throw OptionError("camera angles must be finite");
  if (std::abs(tilt_start_rad) > 1.58 || std::abs(tilt_start_rad + (tilts - 1) * tilt_step_rad) > 1.58)
    throw OptionError("camera tilts must stay within [-90, 90] deg");
  if (!(shot_interval_s >= 0)) throw OptionError("camera.shot_interval_s must not be negative");
  if (!(gain_mean > 0) || !(gain_log_sigma >= 0 && gain_log_sigma < 1)) throw OptionError("camera.gain_mean > 0, camera.gain_log_sigma in [0, 1)");
  if (!(pointing_error_rad >= 0 && pointing_error_rad <= 10 * std::numbers::pi / 180))
    throw OptionError("camera.pointing_error_deg must be in [0, 10]");
  if (supersample < 1 || supersample > 4) throw OptionError("camera.supersample must be in [1, 4]");
}

PanTiltInfo CameraOptions::PanTilt() const {
  PanTiltInfo p;
  p.camera = camera;
  p.scanner_from_ptu.translation() = ptu_position_m;
  return p;
}

void SimOptions::Check() const {
  laser.Check();
  tilt.Check();
  mount.Check();
  camera.Check();
  if (threads < 0 || threads > 256) throw OptionError("threads must be in [0, 256]");
  odometry.Check();
  robot.Check();
}

namespace {

// The webcam's shots of every station, after its sweep: a pan x tilt grid,
// each frame with its own exposure gain (seeded) and sensor noise.
// `camera_poses` (per station, shots in order), when given, are the true
// camera poses (the MuJoCo robot's); else the rig's chain from the true pose.
void TakePhotographs(const Scene& scene, const SimOptions& o, uint64_t seed, SimResult& result, const ProgressFn& progress,
                     const std::vector<std::vector<Eigen::Isometry3d>>& camera_poses) {
  const auto t0 = Clock::now();
  Dataset& ds = result.dataset;
  ds.rig.camera = o.camera.PanTilt();
  ds.truth->camera = ds.rig.camera;
  const Webcam webcam(scene, o.camera.camera, o.camera.supersample);
  std::mt19937_64 rng(Mix(seed ^ kGainSeed));
  std::normal_distribution<double> log_gain(0.0, o.camera.gain_log_sigma);
  const long long total = static_cast<long long>(ds.stations.size()) * o.camera.pans * o.camera.tilts;
  long long done = 0;
  for (size_t si = 0; si < ds.stations.size(); ++si) {
    Station& st = ds.stations[si];
    StationTruth& truth = ds.truth->stations[si];
    double t = st.lines.empty() ? 0.0 : st.lines.back().t_s + 1.0;
    for (int ti = 0; ti < o.camera.tilts; ++ti)
      for (int pi = 0; pi < o.camera.pans; ++pi) {
        CameraShot shot;
        char name[96];
        std::snprintf(name, sizeof name, "images/%s_%02d_%02d.png", st.name.c_str(), ti, pi);
        shot.file = name;
        shot.t_s = t;
        t += o.camera.shot_interval_s;
        shot.pan_rad = o.camera.pan_start_rad + pi * o.camera.pan_step_rad;
        shot.tilt_rad = o.camera.tilt_start_rad + ti * o.camera.tilt_step_rad;
        shot.scanner_tilt_rad = o.camera.scanner_tilt_rad;
        ShotTruth st_truth;  // WorldFromCamera's chain, from the true robot pose, at the angles the camera really has
        const Eigen::Vector2d pointing = ShotPointingError(o.camera, seed, si, ti, pi);
        if (si < camera_poses.size())
          st_truth.world_from_camera = camera_poses[si][static_cast<size_t>(ti * o.camera.pans + pi)];
        else
          st_truth.world_from_camera = truth.world_from_robot * RobotFromScanner(ds.rig.tilt, shot.scanner_tilt_rad) *
                                       ScannerFromCamera(*ds.rig.camera, shot.pan_rad + pointing.x(), shot.tilt_rad + pointing.y());
        st_truth.gain = o.camera.gain_mean * std::exp(log_gain(rng));
        const ImageF frame = webcam.Render(st_truth.world_from_camera, st_truth.gain);
        result.images[shot.file] = Expose(frame, o.camera.noise, ShotNoiseSeed(seed, si, ti, pi));
        st.shots.push_back(shot);
        truth.shots.push_back(st_truth);
        if (progress) progress("photograph", ++done, total);
      }
  }
  result.render_wall_s = Seconds(Clock::now() - t0);
}

}  // namespace

SimResult Simulate(const Scene& scene, const SimOptions& o, uint64_t seed, const ProgressFn& progress) {
  o.Check();
  const auto t_start = Clock::now();
  SimResult result;
  Dataset& ds = result.dataset;
  ds.rig.scanner = o.laser.Scanner();
  ds.rig.tilt = o.mount.Tilt(o.tilt.step_rad);
  ds.truth = SceneGroundTruth(scene);
  const RayCaster caster(scene);
  const ScannerInfo& scanner = ds.rig.scanner;
  const int beams = scanner.Beams();
  const double phase = SystematicPhase(seed);
  const int threads = o.threads > 0 ? o.threads : std::max(1u, std::thread::hardware_concurrency());
  result.stats.threads = threads;
  const long long total_lines = static_cast<long long>(scene.stations.size()) * o.tilt.steps;
  std::atomic<long long> lines_done{0};

  std::unique_ptr<Robot> robot;
  std::vector<std::vector<Eigen::Isometry3d>> camera_poses;  // the robot's, per station
  if (o.robot.enabled && !scene.stations.empty()) {
    RobotMount mount{o.mount.tilt_position_m, o.mount.tilt_axis, o.mount.scanner_offset_m, o.camera.ptu_position_m,
                     PanTiltInfo::DefaultHeadFromCamera()};
    robot = std::make_unique<Robot>(scene, o.robot, mount, o.tilt, o.odometry, scene.stations[0].world_from_robot);
    robot->Rest(1.0);  // settle on the wheels
  }
  for (size_t si = 0; si < scene.stations.size(); ++si) {
    const StationSpec& spec = scene.stations[si];
    const uint64_t station_seed = StationSeed(seed, si);
    Eigen::Isometry3d world_from_robot = spec.world_from_robot, estimated = spec.world_from_robot;
    std::vector<LinePlan> plan(static_cast<size_t>(o.tilt.steps));
    if (robot) {
      const auto t_drive = Clock::now();
      if (si > 0) robot->DriveTo(spec.world_from_robot, spec.name);
      world_from_robot = robot->TruePose();
      estimated = robot->OdometryPose();
      result.stats.tilt_wall_s += Seconds(Clock::now() - t_drive);
    }
    // Lines are cast as soon as the tilt pass has planned them.
    std::atomic<size_t> planned{0};
    std::atomic<bool> abort{false};
    auto wait_planned = [&](size_t k) {
      for (size_t cur; (cur = planned.load(std::memory_order_acquire)) <= k;) {
        if (abort.load()) return false;
        planned.wait(cur, std::memory_order_acquire);
      }
      return !abort.load();
    };
    StationTruth st_truth;
    st_truth.world_from_robot = world_from_robot;
    st_truth.lines.resize(plan.size());
    std::atomic<size_t> next{0};
    std::vector<SimStats> tallies(static_cast<size_t>(threads));
    auto worker = [&](int tid) {
      SimStats& s = tallies[tid];
      LineCaster line_caster(caster, scanner, ds.rig.tilt, o.laser, phase);
      LineMeasurement m;
      for (size_t k; (k = next.fetch_add(1)) < plan.size();) {
        if (!wait_planned(k)) return;
        LinePlan& p = plan[k];
        std::mt19937_64 rng(LineSeed(seed, si, k));
        s.cast_cpu_s += line_caster.Cast(world_from_robot, p.beam_tilt, rng, m);
        s.rays += static_cast<long long>(line_caster.rays());
        TruthLine& tl = st_truth.lines[k];
        tl.tilt_true_start_rad = p.beam_tilt.front();
        tl.tilt_true_end_rad = p.beam_tilt.back();
        tl.surface.resize(static_cast<size_t>(beams));
        tl.range_m.resize(static_cast<size_t>(beams));
        tl.mixed.resize(static_cast<size_t>(beams));
        p.line.raw = m.raw;
        for (int j = 0; j < beams; ++j) {
          const BeamResult& r = m.beams[j];
          tl.surface[j] = r.surface;
          tl.range_m[j] = r.true_range_m;
          tl.mixed[j] = r.mixed ? 1 : 0;
          Count(s, r);
        }
        const long long done = ++lines_done;
        if (tid == 0 && progress) progress("simulate " + spec.name, done, total_lines);
      }
    };
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) pool.emplace_back(worker, t);
    std::exception_ptr failure;
    const auto t_plan = Clock::now();
    try {
      auto publish = [&](size_t n) {
        planned.store(n, std::memory_order_release);
        planned.notify_all();
      };
      if (robot) PlanSweep(o, scanner, robot->Tilt(station_seed).get(), plan, publish);
      else PlanSweep(o, scanner, MakeTilt(o.tilt, station_seed).get(), plan, publish);
    } catch (...) {
      failure = std::current_exception();
      abort = true;
      planned.store(plan.size(), std::memory_order_release);
      planned.notify_all();
    }
    result.stats.tilt_wall_s += Seconds(Clock::now() - t_plan);
    for (auto& th : pool) th.join();
    if (failure) std::rethrow_exception(failure);
    if (robot && o.camera.enabled) {
      // The photographs: the platform to the camera's tilt and at rest, then
      // each pan-tilt pose through MuJoCo's forward kinematics.
      const auto t_shots = Clock::now();
      robot->MoveTilt(o.camera.scanner_tilt_rad, 2.0 + std::abs(o.tilt.start_rad + o.tilt.steps * o.tilt.step_rad -
                                                                 o.camera.scanner_tilt_rad) / o.tilt.max_rate_rad_s);
      std::vector<Eigen::Isometry3d> poses;
      for (int ti = 0; ti < o.camera.tilts; ++ti)
        for (int pi = 0; pi < o.camera.pans; ++pi) {
          const Eigen::Vector2d pointing = ShotPointingError(o.camera, seed, ds.stations.size(), ti, pi);
          poses.push_back(robot->WorldFromCamera(o.camera.pan_start_rad + pi * o.camera.pan_step_rad + pointing.x(),
                                                 o.camera.tilt_start_rad + ti * o.camera.tilt_step_rad + pointing.y()));
        }
      camera_poses.push_back(std::move(poses));
      result.stats.tilt_wall_s += Seconds(Clock::now() - t_shots);
    }
    double slowest = 0;
    for (const SimStats& s : tallies) {
      result.stats.Add(s);
      slowest = std::max(slowest, s.cast_cpu_s);
    }
    result.stats.cast_wall_s += slowest;
    Station st;
    st.name = spec.name;
    st.world_from_robot = o.odometry.enabled && robot ? estimated : world_from_robot;
    st.pose_source = o.odometry.enabled && robot ? PoseSource::kOdometry : PoseSource::kGroundTruth;
    st.lines.reserve(plan.size());
    for (auto& p : plan) st.lines.push_back(std::move(p.line));
    ds.stations.push_back(std::move(st));
    ds.truth->stations.push_back(std::move(st_truth));
  }
  if (progress) progress("simulate", total_lines, total_lines);
  if (o.odometry.enabled && !robot) {
    std::vector<Eigen::Isometry3d> truth_poses;
    for (const StationSpec& spec : scene.stations) truth_poses.push_back(spec.world_from_robot);
    const std::vector<Eigen::Isometry3d> est = OdometryPoses(truth_poses, o.odometry, seed);
    for (size_t si = 0; si < ds.stations.size(); ++si) {
      ds.stations[si].world_from_robot = est[si];
      ds.stations[si].pose_source = PoseSource::kOdometry;
    }
  }
  if (o.camera.enabled) TakePhotographs(scene, o, seed, result, progress, camera_poses);
  result.stats.total_wall_s = Seconds(Clock::now() - t_start);
  return result;
}

}  // namespace envrecon::sim
