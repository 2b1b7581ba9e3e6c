// Device drivers over a ByteLink: timeouts, retries and reconnection with the
// devices' documented timings, and the devices' own status reported.
//
// LMS2xx timings (SICK telegram listing, as the public drivers use them):
// an answer within about 1 s of a request, 3 s for a mode change, 15 s for
// configuration; ACK or NAK first. The drivers' options carry them so tests
// against emulators can shorten them.
#pragma once

#include <functional>
#include <stdexcept>
#include <string>

#include "hw/cola.h"
#include "hw/device_scan.h"
#include "hw/lms2xx.h"
#include "hw/ptu.h"
#include "hw/tmcl.h"
#include "hw/transport.h"

namespace envrecon::hw {

// A device gave no usable answer after every retry and recovery: names the
// device, the request and what came back.
class DeviceError : public std::runtime_error {
 public:
  explicit DeviceError(const std::string& m) : std::runtime_error(m) {}
};

struct DriverCounters {
  long requests = 0, retries = 0, timeouts = 0, bad_frames = 0, recoveries = 0, reconnects = 0;
  double waited_s = 0;  // spent in the pauses between retries
};

// What the drivers say while they recover (a log line each); empty: quiet.
using DriverLog = std::function<void(const std::string&)>;

struct Lms2xxDriverOptions {
  int baud = 500000;             // the working speed (9600, 19200, 38400 or 500000)
  int fov_deg = 180;
  double resolution_deg = 0.5;
  Lms2xxMeasuringMode measuring_mode = Lms2xxMeasuringMode::k8mFieldsABDazzle;
  Millis reply_timeout{1000};    // any answer
  Millis mode_timeout{3000};     // mode changes
  Millis config_timeout{15000};  // configuration
  Millis ack_timeout{100};       // the ACK, sent at once (the telegram listing: within 60 ms)
  Millis find_timeout{30000};    // how long Connect looks for the scanner (a reset LMS2xx is silent while it restarts)
  // A reply that stops coming part way (bytes lost on the line) is given up
  // after this much silence, plus two USB packets' time (62 bytes at the line's
  // speed: a USB serial adapter passes bytes on in packets, or every 16 ms,
  // FTDI's default latency timer), not after the whole reply timeout.
  Millis gap_timeout{25};
  int retries = 3;               // per request, at least; then more while the patience lasts
  int recoveries = 2;            // per request: find the device's speed again and set it up
  // As the TMCL driver's: how long a request is retried (pauses from 25 ms
  // doubling to 800 ms) before the scanner counts as gone.
  Millis patience{10000};
  void Check() const;
};

class Lms2xxDriver {
 public:
  Lms2xxDriver(ByteLink& link, Lms2xxDriverOptions options, DriverLog log = {});
  // Finds the scanner at any of its speeds, switches it to the working one,
  // sets the variant. DeviceError when nothing answers.
  void Connect();
  // One scan (0x30 0x01): the 0xB0 reply decoded.
  DeviceScan RequestScan();
  Lms2xxStatus Status();
  const DriverCounters& counters() const { return c_; }

 private:
  Lms2xxReply Transact(const std::vector<uint8_t>& request, uint8_t reply_cmd, Millis timeout, bool recover = true);
  bool TryOnce(const std::vector<uint8_t>& request, uint8_t reply_cmd, Millis timeout, Lms2xxReply& out, std::string& why);
  void Recover();
  bool Resync();  // false when the scanner did not answer
  void SetBaud(int baud);
  Millis Gap() const;  // the silence that ends a reply cut short
  ByteLink& link_;
  Lms2xxDriverOptions o_;
  DriverLog log_;
  int baud_ = 0;  // the line's speed now
  Lms2xxStream in_;
  DriverCounters c_;
  uint8_t last_status_ = 0x10;  // the status byte of the last reply
};

struct TmclDriverOptions {
  uint8_t address = 1, motor = 0;
  Millis reply_timeout{200};  // the first byte of a reply
  // The rest of a reply that stops part way (bytes lost): a USB adapter
  // passes bytes on at least every 16 ms (FTDI's default latency timer) and
  // the 9 bytes take 9.4 ms at 9600 baud.
  Millis gap_timeout{40};
  int retries = 5;
  // How long a request is retried, with growing pauses between tries
  // (backoff from 25 ms, doubling to 800 ms), before the device counts as
  // gone: seconds, as a person at the robot would wait, long enough for a
  // burst of line noise to pass or a USB adapter to be plugged back in
  // (it re-enumerates within 1-2 s). At least `retries` + 1 tries are made.
  Millis patience{10000};
  int32_t max_speed = 2000;  // microsteps/s
  int32_t max_accel = 1000;
  Millis move_timeout{20000};  // a move that never reports "reached"
  Millis poll_interval{10};
  void Check() const;  // throws OptionError
};

class TmclDriver {
 public:
  TmclDriver(ByteLink& link, TmclDriverOptions options, DriverLog log = {});
  void Configure();  // speed and acceleration
  // Moves to `microsteps` and waits until the module reports the position
  // reached; returns the actual position read back.
  int32_t MoveAndWait(int32_t microsteps);
  int32_t ActualPosition();
  // Runs the module's reference search and waits for it to end (position 0
  // is then the reference switch).
  void ReferenceSearch();
  const DriverCounters& counters() const { return c_; }

 private:
  TmclReply Transact(const TmclRequest& q);
  ByteLink& link_;
  TmclDriverOptions o_;
  DriverLog log_;
  DriverCounters c_;
};

struct PtuDriverOptions {
  Millis reply_timeout{1000};
  // The rest of a reply line that stops part way, as the TMCL's.
  Millis gap_timeout{40};
  Millis move_timeout{15000};  // the await command's answer
  int retries = 3;
  // How long a request is retried, with growing pauses between tries
  // (backoff from 25 ms, doubling to 800 ms), before the device counts as
  // gone: seconds, as a person at the robot would wait, long enough for a
  // burst of line noise to pass or a USB adapter to be plugged back in
  // (it re-enumerates within 1-2 s). At least `retries` + 1 tries are made.
  Millis patience{10000};
  void Check() const;  // throws OptionError
};

class PtuDriver {
 public:
  PtuDriver(ByteLink& link, PtuDriverOptions options, DriverLog log = {});
  // Terse feedback and no echo; reads resolutions and limits.
  void Connect();
  // Moves both axes (radians) and waits for the move to end; DeviceError for
  // angles beyond the limits.
  void MoveTo(double pan_rad, double tilt_rad);
  double pan_rad_per_position() const { return pan_res_; }
  double tilt_rad_per_position() const { return tilt_res_; }
  long Position(PtuAxis axis);
  const DriverCounters& counters() const { return c_; }

 private:
  PtuReply Ask(const std::string& command, Millis timeout);
  ByteLink& link_;
  PtuDriverOptions o_;
  DriverLog log_;
  PtuLines lines_;
  DriverCounters c_;
  double pan_res_ = 0, tilt_res_ = 0;
  long pan_min_ = 0, pan_max_ = 0, tilt_min_ = 0, tilt_max_ = 0;
};

// SICK CoLa scanners (LMS1xx, TiM, LMS5xx) over TCP: one scan a request
// ("sRN LMDscandata"), in CoLa-A or CoLa-B; a dropped connection is
// reconnected and the request asked again.
struct ColaDriverOptions {
  ColaFlavour flavour = ColaFlavour::kB;
  Millis reply_timeout{1000};
  int retries = 3;
  // How long a request is retried, with growing pauses between tries
  // (backoff from 25 ms, doubling to 800 ms), before the device counts as
  // gone: seconds, as a person at the robot would wait, long enough for a
  // burst of line noise to pass or a USB adapter to be plugged back in
  // (it re-enumerates within 1-2 s). At least `retries` + 1 tries are made.
  Millis patience{10000};
  void Check() const;  // throws OptionError
};

class ColaDriver {
 public:
  ColaDriver(ByteLink& link, ColaDriverOptions options, DriverLog log = {});
  ColaScanData RequestScan();
  const DriverCounters& counters() const { return c_; }

 private:
  ByteLink& link_;
  ColaDriverOptions o_;
  DriverLog log_;
  ColaStream in_;
  DriverCounters c_;
};

}  // namespace envrecon::hw
