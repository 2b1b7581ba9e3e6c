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
class CameraBackend;
}  // namespace envrecon::hw

namespace envrecon::emu {

struct EmulatorFaults {
  // Corrupted bytes as a fraction of all bytes sent, arriving in bursts of
  // `burst_bytes` (line noise hits runs of bytes; at 1% of single bytes an
  // LMS2xx's 732-byte scan would almost never arrive whole).
  double corrupt_fraction = 0.0;
  int burst_bytes = 32;
  double drop_fraction = 0.0;      // bytes lost, likewise in bursts
  double stall_probability = 0.0;  // a request stalls the device: no answer, or a late one
  double stall_s = 0.0;            // how long a stall lasts before the device answers after all (0: it never does)
  long reset_after = -1;           // the device resets once after this many scans/moves (-1: never)
  double reset_silence_s = 0.3;    // how long it is gone
  long disconnect_after = -1;      // TCP: the device drops the connection once after this many scans
  uint64_t seed = 1;
  void Check() const;
};

// Faults applied to the bytes a device sends.
class FaultInjector {
 public:
  explicit FaultInjector(const EmulatorFaults& f);
  // The bytes as they arrive at the other end.
  std::vector<uint8_t> Apply(std::vector<uint8_t> bytes);
  bool Stall();
  const EmulatorFaults& faults() const { return f_; }
  long corrupted = 0, dropped = 0, stalls = 0;

 private:
  EmulatorFaults f_;
  std::mt19937_64 rng_;
  int corrupt_left_ = 0, drop_left_ = 0;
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

// Runs until `stop` is set; reads and writes `fd` (a pty master or a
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
void ServeLms2xx(int fd, const sim::Scene& scene, const Lms2xxEmulatorOptions& o, TiltState& tilt, std::atomic<bool>& stop,
                 EmulatorStats& stats);

struct TmclEmulatorOptions {
  uint8_t address = 1;
  int baud = 9600;
  double settle_s = 0.02;   // after the motor stops, before "position reached"
  double pace = 1.0;
  EmulatorFaults faults;
  void Check() const;       // throws OptionError
};
void ServeTmcl(int fd, const TmclEmulatorOptions& o, TiltState& tilt, std::atomic<bool>& stop, EmulatorStats& stats);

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
void ServePtu(int fd, const PtuEmulatorOptions& o, PtuState& state, std::atomic<bool>& stop, EmulatorStats& stats);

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
