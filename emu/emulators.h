// Device emulators: the real wire protocols served over a pseudo-terminal or
// a TCP socket, paced at the line's baud rate, answering from the simulator.
// The emulated SICK ray-casts the scene (sim::LineCaster, the batch
// simulator's physics) at the angle the emulated stepper has reached. Faults
// can be injected: corrupted and dropped bytes, stalls past the drivers'
// timeouts, a device reset mid-sweep, a disconnect.
#pragma once

#include <Eigen/Geometry>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "hw/device_scan.h"
#include "recon/data/rig.h"
#include "sim/laser.h"
#include "sim/simulate.h"
#include "sim/scene.h"

namespace envrecon::hw {
class TcpListener;
class PtyPair;
class CameraBackend;
}  // namespace envrecon::hw

namespace envrecon::emu {

// Faults where the real ones are (docs/hardware.md, "Fault model"):
// line noise and a USB adapter's lost bytes hit a reply as one burst of a
// length in time, a device misses a request, resets once, or its port is
// unplugged and plugged back (ServeOptions).
struct EmulatorFaults {
  // The probability that a reply is hit by a burst of line noise: the bytes
  // the burst covers arrive corrupted. A burst lasts `burst_s` (an impulse of
  // noise, as a relay or a motor driver switching makes: 1 ms is 1 byte at
  // 9600 baud, 4 at 38400, 50 at 500 kbaud) and starts anywhere in the reply;
  // it ends with the reply, never reaching the next one, which is sent later.
  double corrupt_probability = 0.0;
  double drop_probability = 0.0;   // likewise, the bytes a burst covers are lost (an adapter's overrun)
  double burst_s = 0.001;
  double stall_probability = 0.0;  // a request the device never heard: no answer, or a late one
  double stall_s = 0.0;            // how long a stall lasts before the device answers after all (0: it never does)
  long reset_after = -1;           // the device resets once after this many scans/moves (-1: never)
  double reset_silence_s = 0.3;    // how long it is gone
  long disconnect_after = -1;      // TCP: the device drops the connection once after this many scans
  uint64_t seed = 1;
  void Check() const;
};

// Faults applied to the replies a device sends and the requests it gets.
class FaultInjector {
 public:
  explicit FaultInjector(const EmulatorFaults& f);
  // The reply's bytes as they arrive at the other end of a line at `baud`
  // (0: a socket, taken as 100 Mbit/s Ethernet).
  std::vector<uint8_t> Apply(std::vector<uint8_t> reply, int baud);
  bool Stall();
  const EmulatorFaults& faults() const { return f_; }
  long corrupted = 0, dropped = 0, stalls = 0;  // bytes, bytes, requests

 private:
  // The bytes a burst covers at `baud`: at least one.
  size_t BurstBytes(int baud) const;
  EmulatorFaults f_;
  std::mt19937_64 rng_;
};

// The emulator's end of a serial line: a pty master, or none (-1) while the
// line is unplugged (reads see nothing, what the device sends is lost). Only
// the device's own thread calls Fd().
class SerialLine {
 public:
  virtual ~SerialLine() = default;
  virtual int Fd() = 0;
};

// A line that stays plugged in: a pty master (or a connected socket).
class FixedLine : public SerialLine {
 public:
  explicit FixedLine(int fd) : fd_(fd) {}
  int Fd() override { return fd_; }

 private:
  int fd_;
};

// A pty behind a stable symlink, as udev's /dev/serial/by-id/ names a USB
// serial adapter. Unplug(s) pulls the adapter: the pty is closed (the
// driver's open port hangs up) and the link removed; after s seconds a new
// pty is made and the link points at it, so the driver finds the device again
// by the same name.
class PluggableLine : public SerialLine {
 public:
  explicit PluggableLine(std::filesystem::path link);  // makes the pty and the link (replacing a stale one)
  ~PluggableLine() override;                            // removes the link
  PluggableLine(const PluggableLine&) = delete;
  PluggableLine& operator=(const PluggableLine&) = delete;
  int Fd() override;
  // Asks for an unplug of `seconds`: done at the device thread's next Fd().
  void Unplug(double seconds);
  const std::filesystem::path& link() const { return link_; }
  long replugs() const { return replugs_; }

 private:
  void Plug();
  std::filesystem::path link_;
  std::unique_ptr<hw::PtyPair> pty_;
  std::atomic<double> unplug_s_{-1};
  std::chrono::steady_clock::time_point back_at_{};
  std::atomic<long> replugs_{0};
};

// The tilt as the emulated stepper moves it, read by the emulated SICK.
class TiltState {
 public:
  using Clock = std::chrono::steady_clock;
  explicit TiltState(double rad_per_microstep) : rad_per_microstep_(rad_per_microstep) {}
  // Starts a move to `target` microsteps at `speed` microsteps/s.
  void MoveTo(int32_t target, double speed);
  int32_t Position() const;  // microsteps now
  bool Reached() const;
  double AngleRad() const { return Position() * rad_per_microstep_; }
  double rad_per_microstep() const { return rad_per_microstep_; }
  void Reset(int32_t position);

 private:
  mutable std::mutex m_;
  double rad_per_microstep_;
  int32_t from_ = 0, to_ = 0;
  double speed_ = 1.0;
  Clock::time_point start_ = Clock::now();
};

// What an emulator serves and counts.
struct EmulatorStats {
  std::atomic<long> requests{0}, replies{0}, scans{0}, bad_requests{0}, resets{0}, stalls{0};
};

// Runs until `stop` is set; reads and writes the line's fd (a pty master or a
// connected socket, non-blocking). Baud rates are paced (pace 0: as fast as
// possible). Each Serve* returns when stop is set or the peer is gone.
struct Lms2xxEmulatorOptions {
  sim::LaserOptions laser;          // the scanner: fov, resolution, units, noise ...
  TiltInfo tilt;                    // where the scanner sits on its tilt
  Eigen::Isometry3d world_from_robot = Eigen::Isometry3d::Identity();
  uint64_t seed = 1;                // noise (and the device's systematic error phase)
  // The sweep the host will run: a scan asked for at its line k's tilt draws
  // the batch simulator's noise for station `station_index`, line k (so an
  // acquisition through the emulators equals `envrecon simulate`, retries or
  // not); scans elsewhere draw noise of their own.
  size_t station_index = 0;
  double sweep_start_rad = -45.0 * std::numbers::pi / 180.0;
  int sweep_steps = 1000;
  double pace = 1.0;                // 1: the real line speed; 0: unpaced
  EmulatorFaults faults;
  void Check() const;               // throws OptionError
};
void ServeLms2xx(SerialLine& line, const sim::Scene& scene, const Lms2xxEmulatorOptions& o, TiltState& tilt, std::atomic<bool>& stop,
                 EmulatorStats& stats);

struct TmclEmulatorOptions {
  uint8_t address = 1;
  int baud = 9600;
  double settle_s = 0.02;   // after the motor stops, before "position reached"
  double pace = 1.0;
  EmulatorFaults faults;
  void Check() const;       // throws OptionError
};
void ServeTmcl(SerialLine& line, const TmclEmulatorOptions& o, TiltState& tilt, std::atomic<bool>& stop, EmulatorStats& stats);

// The pan-tilt unit's state, read by the emulated camera.
struct PtuState {
  std::atomic<long> pan{0}, tilt{0};  // positions
  double arc_seconds_per_position = 185.142857;  // PTU-D46 (its manual's default resolution)
  long pan_min = -3090, pan_max = 3090, tilt_min = -907, tilt_max = 604;
};
struct PtuEmulatorOptions {
  int baud = 9600;
  double positions_per_s = 1000;
  double pace = 1.0;
  EmulatorFaults faults;
  void Check() const;       // throws OptionError
};
void ServePtu(SerialLine& line, const PtuEmulatorOptions& o, PtuState& state, std::atomic<bool>& stop, EmulatorStats& stats);

// CoLa over TCP: accepts one client at a time on `listener`, answers
// "sRN LMDscandata" with a scan (CoLa-A or CoLa-B as the client frames it).
struct ColaEmulatorOptions {
  sim::LaserOptions laser;  // fov and resolution of the emulated LMS1xx (units: mm)
  TiltInfo tilt;
  Eigen::Isometry3d world_from_robot = Eigen::Isometry3d::Identity();
  uint64_t seed = 1;
  size_t station_index = 0;  // the simulator's noise for the sweep's lines, as Lms2xxEmulatorOptions
  double sweep_start_rad = -45.0 * std::numbers::pi / 180.0;
  int sweep_steps = 1000;
  EmulatorFaults faults;
  void Check() const;       // throws OptionError
};
void ServeCola(hw::TcpListener& listener, const sim::Scene& scene, const ColaEmulatorOptions& o, TiltState& tilt, std::atomic<bool>& stop,
               EmulatorStats& stats);

// The webcam stand-in: renders the scene where the pan-tilt unit points
// (sim::Webcam), with the batch simulator's gain and noise for the shot.
struct SimulatedCameraOptions {
  sim::CameraOptions camera;
  TiltInfo tilt;
  Eigen::Isometry3d world_from_robot = Eigen::Isometry3d::Identity();
  uint64_t seed = 1;
  size_t station_index = 0;
  void Check() const;       // throws OptionError
};

std::unique_ptr<hw::CameraBackend> MakeSimulatedCamera(const sim::Scene& scene, const SimulatedCameraOptions& options,
                                                         Eigen::Isometry3d* last_world_from_camera = nullptr,
                                                         double* last_gain = nullptr);

}  // namespace envrecon::emu
