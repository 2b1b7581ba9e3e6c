#include "emu/emulators.h"

#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <numbers>
#include <thread>

#include "hw/acquire.h"
#include "hw/cola.h"
#include "hw/lms2xx.h"
#include "hw/ptu.h"
#include "hw/tmcl.h"
#include "hw/transport.h"
#include "recon/base/error.h"
#include "sim/line_caster.h"
#include "sim/raycaster.h"
#include "sim/simulate.h"
#include "sim/webcam.h"

namespace envrecon::emu {
// The emulators speak the device protocols of hw/.
using namespace envrecon::hw;  // NOLINT(google-build-using-namespace)

namespace {

using Clock = std::chrono::steady_clock;

uint64_t Mix(uint64_t x) {  // SplitMix64
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// Waits up to `ms` for input; reads what came. -1: the peer is gone.
long ReadSome(int fd, uint8_t* buf, size_t n, int ms) {
  if (fd < 0) {  // unplugged: nothing comes
    std::this_thread::sleep_for(std::chrono::milliseconds(ms));
    return 0;
  }
  pollfd p{fd, POLLIN, 0};
  const int r = ::poll(&p, 1, ms);
  if (r <= 0) return 0;
  const ssize_t got = ::read(fd, buf, n);
  if (got > 0) return got;
  if (got < 0 && (errno == EAGAIN || errno == EINTR || errno == EIO)) {
    // A pty master reads EIO while no slave is open: the driver is reconnecting.
    if (errno == EIO) std::this_thread::sleep_for(std::chrono::milliseconds(ms > 0 ? ms : 1));
    return 0;
  }
  return -1;
}

// Writes all bytes, paced at `baud` x pace; false when the peer is gone.
bool Send(int fd, const std::vector<uint8_t>& bytes, int baud, double pace, const std::atomic<bool>& stop) {
  if (fd < 0) return true;  // the line is unplugged: the bytes are lost
  constexpr size_t kChunk = 64;
  for (size_t at = 0; at < bytes.size() && !stop;) {
    const size_t n = std::min(kChunk, bytes.size() - at);
    // The line's time passes before the bytes are there: the host cannot have
    // a reply before the device could have sent it.
    if (pace > 0) PaceBytes(static_cast<size_t>(static_cast<double>(n) / pace), baud);
    const ssize_t w = ::write(fd, bytes.data() + at, n);
    if (w < 0 && (errno == EAGAIN || errno == EINTR)) {
      pollfd p{fd, POLLOUT, 0};
      ::poll(&p, 1, 10);
      continue;
    }
    if (w < 0 && errno == EIO) return true;  // no slave open: the bytes fall on the floor, as on an unplugged line
    if (w <= 0) return false;
    at += static_cast<size_t>(w);
  }
  return true;
}

// The baud rate the other end has set on a pty (its termios is shared); 0 for a socket.
int LineBaud(int fd) {
  termios t{};
  if (fd < 0) return 0;
  if (::tcgetattr(fd, &t) != 0) return 0;
  return BaudFromConstant(static_cast<unsigned>(::cfgetospeed(&t)));
}

}  // namespace

void EmulatorFaults::Check() const {
  auto prob = [](double v, const char* n) {
    if (!(v >= 0 && v <= 0.5)) throw OptionError(std::string("emulator fault ") + n + " must be in [0, 0.5]");
  };
  prob(corrupt_probability, "corrupt_probability");
  prob(drop_probability, "drop_probability");
  prob(stall_probability, "stall_probability");
  if (!(burst_s > 0 && burst_s <= 1)) throw OptionError("emulator fault burst_s must be in (0, 1] s");
  if (!(reset_silence_s >= 0 && reset_silence_s < 60)) throw OptionError("emulator fault reset_silence_s must be in [0, 60) s");
  if (!(stall_s >= 0 && stall_s < 60)) throw OptionError("emulator fault stall_s must be in [0, 60) s");
}

namespace {

// What every emulated device's options share: a pace, a baud rate the
// devices have, a sweep to draw the simulator's noise for.
void CheckPace(double pace, const char* device) {
  if (!(pace >= 0 && pace <= 100)) throw OptionError(std::string(device) + " emulator: pace must be in [0, 100]");
}
void CheckBaud(int baud, const char* device) {
  if (baud != 9600 && baud != 19200 && baud != 38400 && baud != 57600 && baud != 115200 && baud != 500000)
    throw OptionError(std::string(device) + " emulator: baud " + std::to_string(baud) +
                      " is not one of 9600, 19200, 38400, 57600, 115200, 500000");
}
void CheckSweep(int steps, double start_rad, const char* device) {
  if (steps < 1 || steps > 1000000 || !std::isfinite(start_rad))
    throw OptionError(std::string(device) + " emulator: the sweep needs 1 to 1000000 steps from a finite start");
}

}  // namespace

void Lms2xxEmulatorOptions::Check() const {
  laser.Check();
  CheckSweep(sweep_steps, sweep_start_rad, "LMS2xx");
  CheckPace(pace, "LMS2xx");
  faults.Check();
}

void TmclEmulatorOptions::Check() const {
  CheckBaud(baud, "TMCL");
  if (!(settle_s >= 0 && settle_s < 10)) throw OptionError("TMCL emulator: settle_s must be in [0, 10) s");
  CheckPace(pace, "TMCL");
  faults.Check();
}

void PtuEmulatorOptions::Check() const {
  CheckBaud(baud, "PTU");
  if (!(positions_per_s > 0 && positions_per_s <= 1e6)) throw OptionError("PTU emulator: positions_per_s must be in (0, 1e6]");
  CheckPace(pace, "PTU");
  faults.Check();
}

void ColaEmulatorOptions::Check() const {
  laser.Check();
  CheckSweep(sweep_steps, sweep_start_rad, "CoLa");
  faults.Check();
}

void SimulatedCameraOptions::Check() const {
  camera.Check();
  if (!world_from_robot.matrix().allFinite()) throw OptionError("simulated camera: the robot's pose must be finite");
}

FaultInjector::FaultInjector(const EmulatorFaults& f) : f_(f), rng_(Mix(f.seed ^ 0xFA017ull)) { f_.Check(); }

size_t FaultInjector::BurstBytes(int baud) const {
  // 10 bits a byte on an 8N1 line; a socket as 100 Mbit/s Ethernet.
  const double bytes_per_s = baud > 0 ? baud / 10.0 : 12.5e6;
  return static_cast<size_t>(std::max(1.0, std::round(f_.burst_s * bytes_per_s)));
}

std::vector<uint8_t> FaultInjector::Apply(std::vector<uint8_t> reply, int baud) {
  if (reply.empty() || (f_.corrupt_probability <= 0 && f_.drop_probability <= 0)) return reply;
  std::uniform_real_distribution<double> u(0, 1);
  const size_t burst = std::min(BurstBytes(baud), reply.size());
  // Where a burst starts: anywhere it still covers a byte of the reply (it
  // may begin before the reply's first byte or outlast its last).
  auto span = [&] {
    const long first = static_cast<long>(rng_() % (reply.size() + burst - 1)) - static_cast<long>(burst - 1);
    return std::pair<size_t, size_t>(static_cast<size_t>(std::max(0L, first)),
                                     std::min(reply.size(), static_cast<size_t>(first + static_cast<long>(burst))));
  };
  if (f_.corrupt_probability > 0 && u(rng_) < f_.corrupt_probability) {
    const auto [a, b] = span();
    for (size_t i = a; i < b; ++i) reply[i] = static_cast<uint8_t>(reply[i] ^ (1 + rng_() % 255));
    corrupted += static_cast<long>(b - a);
  }
  if (f_.drop_probability > 0 && u(rng_) < f_.drop_probability) {
    const auto [a, b] = span();
    reply.erase(reply.begin() + static_cast<long>(a), reply.begin() + static_cast<long>(b));
    dropped += static_cast<long>(b - a);
  }
  return reply;
}

bool FaultInjector::Stall() {
  if (f_.stall_probability <= 0) return false;
  const bool s = std::uniform_real_distribution<double>(0, 1)(rng_) < f_.stall_probability;
  stalls += s;
  return s;
}

PluggableLine::PluggableLine(std::filesystem::path link) : link_(std::move(link)) {
  if (link_.empty()) throw OptionError("a pluggable line needs the path of its link");
  Plug();
}

PluggableLine::~PluggableLine() {
  std::error_code ec;
  std::filesystem::remove(link_, ec);
}

void PluggableLine::Plug() {
  pty_ = std::make_unique<PtyPair>();
  // The link replaced in one step: the driver never sees a half-made name.
  std::filesystem::path tmp = link_;
  tmp += ".new";
  std::error_code ec;
  std::filesystem::remove(tmp, ec);
  std::filesystem::create_symlink(pty_->slave_path(), tmp);
  std::filesystem::rename(tmp, link_);
}

void PluggableLine::Unplug(double seconds) { unplug_s_ = std::max(0.0, seconds); }

int PluggableLine::Fd() {
  if (const double s = unplug_s_.exchange(-1); s >= 0 && pty_) {
    std::error_code ec;
    std::filesystem::remove(link_, ec);
    pty_.reset();  // the driver's port hangs up
    back_at_ = Clock::now() + std::chrono::microseconds(static_cast<long long>(s * 1e6));
  }
  if (!pty_) {
    if (Clock::now() < back_at_) return -1;
    Plug();
    ++replugs_;
  }
  return pty_->master();
}

void TiltState::MoveTo(int32_t target, double speed) {
  std::lock_guard<std::mutex> l(m_);
  const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
  const double dist = std::abs(double(to_) - from_);
  const double travelled = std::min(dist, elapsed * speed_);
  from_ = static_cast<int32_t>(std::lround(from_ + (to_ >= from_ ? 1 : -1) * travelled));
  to_ = target;
  speed_ = std::max(1.0, speed);
  start_ = Clock::now();
}

int32_t TiltState::Position() const {
  std::lock_guard<std::mutex> l(m_);
  const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
  const double dist = std::abs(double(to_) - from_);
  if (elapsed * speed_ >= dist) return to_;
  return static_cast<int32_t>(std::lround(from_ + (to_ >= from_ ? 1 : -1) * elapsed * speed_));
}

bool TiltState::Reached() const { return Position() == [this] { std::lock_guard<std::mutex> l(m_); return to_; }(); }

void TiltState::Reset(int32_t p) {
  std::lock_guard<std::mutex> l(m_);
  from_ = to_ = p;
  start_ = Clock::now();
}

// ---- SICK LMS2xx ----

void ServeLms2xx(SerialLine& serial, const sim::Scene& scene, const Lms2xxEmulatorOptions& o, TiltState& tilt,
                 std::atomic<bool>& stop, EmulatorStats& stats) {
  o.Check();
  FaultInjector faults(o.faults);
  sim::LaserOptions laser = o.laser;
  const sim::RayCaster caster(scene);
  const double phase = sim::SystematicPhase(o.seed);
  auto make_caster = [&] { return std::make_unique<sim::LineCaster>(caster, laser.Scanner(), o.tilt, laser, phase); };
  std::unique_ptr<sim::LineCaster> line = make_caster();
  sim::LineMeasurement m;
  int baud = 9600;  // the LMS2xx powers up at 9600 baud, sending on request only
  bool continuous = false, reset_done = false;
  Clock::time_point silent_until{}, next_scan = Clock::now();
  bool was_silent = false;
  Lms2xxStream in;
  uint8_t buf[2048];
  int fd = serial.Fd();
  auto send = [&](std::vector<uint8_t> bytes) {
    // A line set to another speed than the device's reads garbage.
    if (LineBaud(fd) != 0 && LineBaud(fd) != baud)
      for (auto& b : bytes) b = static_cast<uint8_t>(b * 37 + 11);
    return Send(fd, faults.Apply(std::move(bytes), baud), baud, o.pace, stop);
  };
  auto reply = [&](std::vector<uint8_t> payload) {
    payload.push_back(0x10);  // status: no error (the real device's reply in tests/data/sick)
    ++stats.replies;
    return send(BuildLms2xxFrame(0x80, payload));
  };
  auto scan = [&]() {
    const double angle = tilt.AngleRad();
    const std::vector<double> tilts(static_cast<size_t>(line->beams()), angle);
    const double step = o.tilt.step_rad, kf = (angle - o.sweep_start_rad) / step;
    const long k = std::lround(kf);
    const bool on_sweep = std::abs(kf - k) < 1e-6 && k >= 0 && k < o.sweep_steps;
    std::mt19937_64 rng(on_sweep ? sim::LineSeed(o.seed, o.station_index, static_cast<size_t>(k))
                                 : Mix(o.seed ^ Mix(static_cast<uint64_t>(stats.scans.load()) + 1)));
    line->Cast(o.world_from_robot, tilts, rng, m);
    ++stats.scans;
    ++stats.replies;
    const bool ok = send(BuildLms2xxMeasuredValues(m.raw, laser.units == RangeUnits::kMillimetre));
    if (!reset_done && o.faults.reset_after >= 0 && stats.scans >= o.faults.reset_after) {
      reset_done = true;
      ++stats.resets;
      silent_until = Clock::now() + std::chrono::microseconds(static_cast<long long>(o.faults.reset_silence_s * 1e6));
    }
    return ok;
  };
  while (!stop) {
    fd = serial.Fd();
    const long n = ReadSome(fd, buf, sizeof buf, 5);
    if (n < 0) return;
    if (Clock::now() < silent_until) {  // resetting: deaf and mute
      was_silent = true;
      continue;
    }
    if (was_silent) {  // back from the reset at power-on settings
      was_silent = false;
      baud = 9600, continuous = false;
      in = Lms2xxStream();
    }
    if (n > 0) {
      if (LineBaud(fd) != 0 && LineBaud(fd) != baud) continue;  // the host talks at another speed: noise to the device
      in.Feed(std::span<const uint8_t>(buf, static_cast<size_t>(n)));
    }
    while (auto e = in.Next()) {
      if (e->kind != Lms2xxEvent::Kind::kTelegram) continue;
      const std::vector<uint8_t>& t = e->telegram;
      ++stats.requests;
      if (faults.Stall()) {
        ++stats.stalls;
        if (o.faults.stall_s <= 0) continue;  // this request is never answered
        // Busy past the host's timeout, then the answer after all: late replies the host must not mistake.
        std::this_thread::sleep_for(std::chrono::duration<double>(o.faults.stall_s));
      }
      const std::vector<uint8_t> data(t.begin() + 5, t.end() - 2);  // after the command, before the CRC
      const uint8_t cmd = t[4];
      bool ok = true;
      if (cmd == 0x20 && !data.empty()) {
        const uint8_t mode = data[0];
        int new_baud = 0;
        if (mode == 0x40) new_baud = 38400;
        else if (mode == 0x41) new_baud = 19200;
        else if (mode == 0x42) new_baud = 9600;
        else if (mode == 0x48) new_baud = 500000;
        else if (mode == 0x24) continuous = true, next_scan = Clock::now();
        else if (mode == 0x25) continuous = false;
        else if (mode != 0x00) { ++stats.bad_requests; send({kNak}); continue; }
        send({kAck});  // at once (within 60 ms, the telegram listing), the reply when it is ready
        ok = reply({0xA0, 0x00});
        if (new_baud) baud = new_baud;  // after the reply, at the old speed
      } else if (cmd == 0x30 && data.size() == 1 && data[0] == 0x01) {
        send({kAck});
        ok = scan();
      } else if (cmd == 0x31) {
        send({kAck});
        std::vector<uint8_t> p = {0xB1};
        const std::string version = "envrecon LMS2xx emulator";
        p.insert(p.end(), version.begin(), version.end());
        ok = reply(p);
      } else if (cmd == 0x3B && data.size() == 4) {
        const int fov = data[0] | (data[1] << 8), res = data[2] | (data[3] << 8);
        const bool valid = (fov == 180 && (res == 50 || res == 100)) || (fov == 100 && (res == 25 || res == 50 || res == 100));
        send({kAck});
        if (valid) {
          laser.fov_rad = fov * std::numbers::pi / 180.0;
          laser.resolution_rad = res / 100.0 * std::numbers::pi / 180.0;
          line = make_caster();
        }
        ok = reply({0xBB, static_cast<uint8_t>(valid ? 1 : 0), data[0], data[1], data[2], data[3]});
      } else if (cmd == 0x74) {
        send({kAck});
        std::vector<uint8_t> p = {0xF4};
        std::vector<uint8_t> block(32, 0);
        block[6] = 0x00;                                                  // measuring mode: 8 m, fields A, B, dazzle
        block[7] = laser.units == RangeUnits::kMillimetre ? 0x01 : 0x00;  // units
        p.insert(p.end(), block.begin(), block.end());
        ok = reply(p);
      } else if (cmd == 0x77 && !data.empty()) {
        send({kAck});
        std::vector<uint8_t> p = {0xF7, 0x01};
        p.insert(p.end(), data.begin(), data.end());
        ok = reply(p);
      } else {
        ++stats.bad_requests;
        ok = send({kNak});
      }
      if (!ok) return;
    }
    if (continuous && Clock::now() >= next_scan) {
      next_scan += std::chrono::microseconds(static_cast<long long>(laser.Scanner().LineDuration() * 1e6));
      if (!scan()) return;
    }
  }
}

// ---- Trinamic TMCL ----

void ServeTmcl(SerialLine& serial, const TmclEmulatorOptions& o, TiltState& tilt, std::atomic<bool>& stop, EmulatorStats& stats) {
  o.Check();
  FaultInjector faults(o.faults);
  std::vector<uint8_t> rx;
  Clock::time_point last_byte = Clock::now();
  int32_t max_speed = 2000, max_accel = 1000;  // microsteps/s, microsteps/s^2
  Clock::time_point reached_at = Clock::now();
  bool was_moving = false, referencing = false;
  uint8_t buf[256];
  while (!stop) {
    const int fd = serial.Fd();
    const long n = ReadSome(fd, buf, sizeof buf, 5);
    if (n < 0) return;
    // A gap between bytes ends a partial command (how the modules resynchronise).
    if (n > 0 && !rx.empty() && Clock::now() - last_byte > std::chrono::milliseconds(20)) rx.clear();
    if (n > 0) last_byte = Clock::now();
    if (LineBaud(fd) != 0 && LineBaud(fd) != o.baud) rx.clear();
    else rx.insert(rx.end(), buf, buf + n);
    const bool moving = !tilt.Reached();
    if (was_moving && !moving) reached_at = Clock::now();
    was_moving = moving;
    if (referencing && !moving) referencing = false;
    while (rx.size() >= 9) {
      std::array<uint8_t, 9> f;
      std::copy(rx.begin(), rx.begin() + 9, f.begin());
      rx.erase(rx.begin(), rx.begin() + 9);
      ++stats.requests;
      if (f[0] != o.address) continue;  // for another module on the bus
      if (faults.Stall()) {
        ++stats.stalls;
        continue;
      }
      TmclReply r{2, o.address, 100, f[1], 0};
      if (TmclChecksum(f) != f[8]) {
        r.status = 1;
      } else {
        const TmclRequest q = DecodeTmclRequest(f);
        const auto param = static_cast<TmclAxisParameter>(q.type);
        switch (q.command) {
          case TmclCommand::kMoveToPosition:
            if (q.type == 0) tilt.MoveTo(q.value, max_speed);
            else if (q.type == 1) tilt.MoveTo(tilt.Position() + q.value, max_speed);
            else r.status = 3;
            r.value = q.value;
            break;
          case TmclCommand::kGetAxisParameter:
            if (param == TmclAxisParameter::kActualPosition) r.value = tilt.Position();
            else if (param == TmclAxisParameter::kPositionReached)
              r.value = tilt.Reached() && Clock::now() - reached_at > std::chrono::microseconds(static_cast<long long>(o.settle_s * 1e6));
            else if (param == TmclAxisParameter::kMaxPositioningSpeed) r.value = max_speed;
            else if (param == TmclAxisParameter::kMaxAcceleration) r.value = max_accel;
            else r.status = 3;
            break;
          case TmclCommand::kSetAxisParameter:
            if (q.value <= 0) r.status = 4;
            else if (param == TmclAxisParameter::kMaxPositioningSpeed) max_speed = q.value;
            else if (param == TmclAxisParameter::kMaxAcceleration) max_accel = q.value;
            else r.status = 3;
            break;
          case TmclCommand::kReferenceSearch:
            if (q.type == 0) referencing = true, tilt.MoveTo(0, max_speed);
            else if (q.type == 1) referencing = false, tilt.MoveTo(tilt.Position(), max_speed);
            else if (q.type == 2) r.value = referencing ? 1 : 0;
            else r.status = 3;
            break;
          case TmclCommand::kStop: tilt.MoveTo(tilt.Position(), max_speed); break;
          default: r.status = 2;
        }
      }
      ++stats.replies;
      const TmclFrame out = EncodeTmcl(r);
      if (!Send(fd, faults.Apply(std::vector<uint8_t>(out.begin(), out.end()), o.baud), o.baud, o.pace, stop)) return;
    }
  }
}

// ---- pan-tilt unit ----

void ServePtu(SerialLine& serial, const PtuEmulatorOptions& o, PtuState& s, std::atomic<bool>& stop, EmulatorStats& stats) {
  o.Check();
  FaultInjector faults(o.faults);
  bool terse = false, echo = false;
  std::string word;
  Clock::time_point done_at = Clock::now();
  uint8_t buf[256];
  int fd = serial.Fd();
  auto say = [&](const std::string& cmd, const std::string& line) {
    ++stats.replies;
    const std::string text = (echo ? cmd + " " : std::string()) + line + "\r\n";
    return Send(fd, faults.Apply(std::vector<uint8_t>(text.begin(), text.end()), o.baud), o.baud, o.pace, stop);
  };
  auto handle = [&](const std::string& c) -> bool {
    ++stats.requests;
    if (faults.Stall()) {
      ++stats.stalls;
      return true;
    }
    if (c.size() >= 2 && (c[0] == 'P' || c[0] == 'T')) {
      const bool pan = c[0] == 'P';
      const char* axis = pan ? "Pan" : "Tilt";
      std::atomic<long>& pos = pan ? s.pan : s.tilt;
      const long lo = pan ? s.pan_min : s.tilt_min, hi = pan ? s.pan_max : s.tilt_max;
      const std::string arg = c.substr(2);
      if (c[1] == 'P') {
        if (arg.empty()) return say(c, terse ? "* " + std::to_string(pos.load()) : "* Current " + std::string(axis) + " position is " + std::to_string(pos.load()));
        char* end = nullptr;
        const long v = std::strtol(arg.c_str(), &end, 10);
        if (*end != '\0') return say(c, "! Illegal command argument");
        if (v > hi) return say(c, "! Maximum allowable " + std::string(axis) + " position is " + std::to_string(hi));
        if (v < lo) return say(c, "! Minimum allowable " + std::string(axis) + " position is " + std::to_string(lo));
        const double travel_s = std::abs(double(v - pos.load())) / o.positions_per_s;
        done_at = std::max(done_at, Clock::now() + std::chrono::microseconds(static_cast<long long>(travel_s * 1e6)));
        pos = v;
        return say(c, "*");
      }
      if (c[1] == 'R' && arg.empty()) {
        char t[64];
        std::snprintf(t, sizeof t, "%.6f", s.arc_seconds_per_position);
        return say(c, terse ? std::string("* ") + t : std::string("* ") + t + " seconds arc per position");
      }
      if ((c[1] == 'N' || c[1] == 'X') && arg.empty()) {
        const long v = c[1] == 'N' ? lo : hi;
        return say(c, terse ? "* " + std::to_string(v)
                            : std::string("* ") + (c[1] == 'N' ? "Minimum " : "Maximum ") + axis + " position is " + std::to_string(v));
      }
    }
    if (c == "A") {
      std::this_thread::sleep_until(done_at);
      return say(c, "*");
    }
    if (c == "FT" || c == "FV") return terse = c == "FT", say(c, "*");
    if (c == "ED" || c == "EE") return echo = c == "EE", say(c, "*");
    return say(c, "! Illegal command");
  };
  while (!stop) {
    fd = serial.Fd();
    const long n = ReadSome(fd, buf, sizeof buf, 5);
    if (n < 0) return;
    if (LineBaud(fd) != 0 && LineBaud(fd) != o.baud) continue;
    for (long i = 0; i < n; ++i) {
      const char ch = static_cast<char>(buf[i]);
      if (ch == ' ' || ch == '\r' || ch == '\n') {
        if (!word.empty() && !handle(word)) return;
        word.clear();
      } else if (word.size() < 64) {
        word += static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
      }
    }
  }
}

// ---- CoLa over TCP ----

void ServeCola(TcpListener& listener, const sim::Scene& scene, const ColaEmulatorOptions& o, TiltState& tilt,
               std::atomic<bool>& stop, EmulatorStats& stats) {
  o.Check();
  FaultInjector faults(o.faults);
  const sim::RayCaster caster(scene);
  sim::LineCaster line(caster, o.laser.Scanner(), o.tilt, o.laser, sim::SystematicPhase(o.seed));
  sim::LineMeasurement m;
  bool disconnected = false;
  while (!stop) {
    const int fd = listener.Accept(std::chrono::milliseconds(50));
    if (fd < 0) continue;
    ColaStream a(ColaFlavour::kA), b(ColaFlavour::kB);
    uint8_t buf[4096];
    bool open = true;
    while (open && !stop) {
      const long n = ReadSome(fd, buf, sizeof buf, 5);
      if (n < 0) break;
      a.Feed(std::span<const uint8_t>(buf, static_cast<size_t>(n)));
      b.Feed(std::span<const uint8_t>(buf, static_cast<size_t>(n)));
      for (ColaFlavour f : {ColaFlavour::kB, ColaFlavour::kA}) {
        ColaStream& st = f == ColaFlavour::kA ? a : b;
        while (auto t = st.Next()) {
          const std::string cmd(t->payload.begin(), t->payload.end());
          // A CoLa-B frame also looks like a CoLa-A one (STX ...): take the binary one.
          if (f == ColaFlavour::kA && cmd.rfind("\x02\x02\x02", 0) == 0) continue;
          ++stats.requests;
          if (faults.Stall()) {
            ++stats.stalls;
            continue;
          }
          std::vector<uint8_t> out;
          if (cmd.rfind("sRN LMDscandata", 0) == 0) {
            const double angle = tilt.AngleRad();
            const std::vector<double> tilts(static_cast<size_t>(line.beams()), angle);
            const double kf = (angle - o.sweep_start_rad) / o.tilt.step_rad;
            const long k = std::lround(kf);
            const bool on_sweep = std::abs(kf - k) < 1e-6 && k >= 0 && k < o.sweep_steps;
            std::mt19937_64 rng(on_sweep ? sim::LineSeed(o.seed, o.station_index, static_cast<size_t>(k))
                                         : Mix(o.seed ^ Mix(static_cast<uint64_t>(stats.scans.load()) + 7)));
            line.Cast(o.world_from_robot, tilts, rng, m);
            ColaScanSpec spec;
            spec.scan_counter = static_cast<uint16_t>(stats.scans.load());
            spec.telegram_counter = spec.scan_counter;
            spec.start_angle_tenth_mdeg = static_cast<int32_t>(std::lround(-o.laser.fov_rad / 2 * 180 / std::numbers::pi * 1e4));
            spec.step_tenth_mdeg = static_cast<uint16_t>(std::lround(o.laser.resolution_rad * 180 / std::numbers::pi * 1e4));
            spec.ranges_mm.resize(m.raw.size());
            for (size_t j = 0; j < m.raw.size(); ++j) {
              const DecodedRange d = DecodeRange(m.raw[j], o.laser.units);
              spec.ranges_mm[j] = d.valid ? static_cast<uint16_t>(std::lround(std::min(d.range_m * 1000, 65535.0))) : 0;
            }
            ++stats.scans;
            out = f == ColaFlavour::kA ? BuildColaA(BuildColaALmdScanData(spec)) : BuildColaB(BuildColaBLmdScanData(spec));
          } else {
            const std::string err = "sFA 1";  // CoLa error reply: unknown command
            out = f == ColaFlavour::kA ? BuildColaA(err) : BuildColaB(std::vector<uint8_t>(err.begin(), err.end()));
          }
          ++stats.replies;
          if (!Send(fd, faults.Apply(std::move(out), 0), 0, 0, stop)) open = false;
          if (!disconnected && o.faults.disconnect_after >= 0 && stats.scans >= o.faults.disconnect_after) {
            disconnected = true;
            ++stats.resets;
            open = false;
          }
        }
      }
    }
    ::close(fd);
  }
}

// ---- the simulated webcam ----

namespace {

class SimCam : public CameraBackend {
 public:
  SimCam(const sim::Scene& scene, const SimulatedCameraOptions& o, Eigen::Isometry3d* pose, double* gain)
      : o_(o), ptu_(o.camera.PanTilt()), webcam_(scene, o.camera.camera, o.camera.supersample), pose_(pose), gain_(gain) {}
  Image8 Capture(double pan, double tilt, double scanner_tilt) override {
    const sim::CameraOptions& c = o_.camera;
    // The shot of the simulator's grid nearest these angles.
    const int pi = static_cast<int>(std::lround((pan - c.pan_start_rad) / (c.pan_step_rad != 0 ? c.pan_step_rad : 1)));
    const int ti = static_cast<int>(std::lround((tilt - c.tilt_start_rad) / (c.tilt_step_rad != 0 ? c.tilt_step_rad : 1)));
    const bool on_grid = pi >= 0 && pi < c.pans && ti >= 0 && ti < c.tilts;
    const double gain = on_grid ? sim::ShotGain(c, o_.seed, o_.station_index, ti, pi) : c.gain_mean;
    const Eigen::Vector2d pointing = on_grid ? sim::ShotPointingError(c, o_.seed, o_.station_index, ti, pi) : Eigen::Vector2d::Zero();
    const Eigen::Isometry3d world_from_camera = o_.world_from_robot * RobotFromScanner(o_.tilt, scanner_tilt) *
                                                ScannerFromCamera(ptu_, pan + pointing.x(), tilt + pointing.y());
    if (pose_) *pose_ = world_from_camera;
    if (gain_) *gain_ = gain;
    const uint64_t noise = on_grid ? sim::ShotNoiseSeed(o_.seed, o_.station_index, ti, pi) : Mix(o_.seed ^ ++shots_);
    return sim::Expose(webcam_.Render(world_from_camera, gain), c.noise, noise);
  }
  std::string Name() const override { return "simulated webcam"; }

 private:
  SimulatedCameraOptions o_;
  PanTiltInfo ptu_;
  sim::Webcam webcam_;
  Eigen::Isometry3d* pose_;
  double* gain_;
  uint64_t shots_ = 0;
};

}  // namespace

std::unique_ptr<CameraBackend> MakeSimulatedCamera(const sim::Scene& scene, const SimulatedCameraOptions& o,
                                                   Eigen::Isometry3d* last_world_from_camera, double* last_gain) {
  o.Check();
  return std::make_unique<SimCam>(scene, o, last_world_from_camera, last_gain);
}

}  // namespace envrecon::emu
