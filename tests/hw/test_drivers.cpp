// The real drivers against the emulators, in process, over pseudo-terminal
// pairs: the bytes cross a real tty, at the baud rate the driver sets.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <numbers>
#include <thread>
#include <tuple>

#include "hw/acquire.h"
#include "hw/capture.h"
#include "hw/drivers.h"
#include "emu/emulators.h"
#include "hw/transport.h"
#include "recon/data/range_word.h"
#include "sim/simulate.h"
#include "tests/support/test_support.h"

namespace envrecon::hw {
namespace {
using namespace envrecon::emu;  // the drivers are tested against the emulators

constexpr double kDeg = std::numbers::pi / 180.0;

// A wall 3 m ahead; the scanner on a tilt whose axis is at the robot's origin.
struct Bench {
  sim::Scene scene = envrecon::test::SceneFromYaml(envrecon::test::SceneHeader() + envrecon::test::WallAt(3.0) +
                                                   envrecon::test::OneStation());
  sim::MountOptions mount;
  double rad_per_microstep = 0.09 * kDeg / 16;  // 0.09 deg full steps, 16 microsteps
  TiltState tilt{rad_per_microstep};
  std::atomic<bool> stop{false};
  Lms2xxEmulatorOptions Lms(bool noise) const {
    Lms2xxEmulatorOptions o;
    if (!noise) {
      o.laser.noise_sigma_m = 0, o.laser.systematic_amplitude_m = 0, o.laser.sub_rays = 1;
      o.laser.field_a_m = o.laser.field_b_m = 0;
    }
    o.tilt = mount.Tilt(0.09 * kDeg);
    o.pace = 0;  // unpaced: the tests do not wait for the wire
    return o;
  }
};

// Runs an emulator on a thread until the object dies.
class Running {
 public:
  template <typename F>
  Running(std::atomic<bool>& stop, F serve) : stop_(stop), t_(std::move(serve)) {}
  ~Running() {
    stop_ = true;
    t_.join();
  }

 private:
  std::atomic<bool>& stop_;
  std::thread t_;
};

Lms2xxDriverOptions FastLms() {
  Lms2xxDriverOptions o;
  o.reply_timeout = Millis(300), o.mode_timeout = Millis(300), o.ack_timeout = Millis(60);
  o.find_timeout = Millis(3000);
  return o;
}

TEST(Lms2xxDriver, FindsThePowerOnSpeedSwitchesTo500kAndScansTheWall) {
  Bench b;
  PtyPair pty;
  EmulatorStats stats;
  const Lms2xxEmulatorOptions eo = b.Lms(false);
  Running emu(b.stop, [&] {
    FixedLine line(pty.master());
    ServeLms2xx(line, b.scene, eo, b.tilt, b.stop, stats);
  });
  SerialPort port(pty.slave_path(), 500000);  // the device is at 9600: the driver must find it
  Lms2xxDriver lms(port, FastLms());
  lms.Connect();
  EXPECT_EQ(port.baud(), 500000);
  const DeviceScan s = lms.RequestScan();
  ASSERT_EQ(s.ranges_m.size(), 361u);
  EXPECT_NEAR(s.start_angle_rad, -90 * kDeg, 1e-12);
  // Beam 180 looks straight ahead from the scanner, 0.06 m above the tilt
  // axis at tilt 0: the wall is 3 m away; beam at angle a sees it at 3/cos a.
  for (int j : {120, 180, 240}) {
    const double a = s.start_angle_rad + j * s.step_rad;
    EXPECT_NEAR(s.ranges_m[j], 3.0 / std::cos(a), 0.0015) << j;
  }
  // Tilted 10 deg down (positive about +y), the straight beam meets the wall farther.
  b.tilt.Reset(static_cast<int32_t>(std::lround(10 * kDeg / b.rad_per_microstep)));
  const DeviceScan t = lms.RequestScan();
  EXPECT_GT(t.ranges_m[180], s.ranges_m[180] + 0.02);
  EXPECT_EQ(stats.scans, 2);
  EXPECT_EQ(lms.Status().severity, 0);
}

TEST(Lms2xxDriver, NoScanIsLostOrCorruptedThroughNoiseStallsAndAReset) {
  Bench b;
  PtyPair pty, clean_pty;
  EmulatorStats stats, clean_stats;
  Lms2xxEmulatorOptions eo = b.Lms(false);
  const Lms2xxEmulatorOptions clean_o = eo;
  eo.faults.corrupt_probability = 0.15;  // of the replies, a burst of 1 ms (50 bytes at 500 kbaud)
  eo.faults.drop_probability = 0.08;
  eo.faults.stall_probability = 0.08;
  eo.faults.stall_s = 0.1;            // then answers, after the driver gave up: a late reply
  eo.faults.reset_after = 12;         // the scanner resets after its 12th scan: back to 9600 baud
  eo.faults.reset_silence_s = 0.2;
  eo.faults.seed = 5;
  std::atomic<bool> stop_clean{false};
  Running emu(b.stop, [&] {
    FixedLine line(pty.master());
    ServeLms2xx(line, b.scene, eo, b.tilt, b.stop, stats);
  });
  Running ref_emu(stop_clean, [&] {
    FixedLine line(clean_pty.master());
    ServeLms2xx(line, b.scene, clean_o, b.tilt, stop_clean, clean_stats);
  });
  SerialPort port(pty.slave_path(), 9600), clean_port(clean_pty.slave_path(), 9600);
  Lms2xxDriverOptions o = FastLms();
  o.reply_timeout = Millis(60);  // tight: late replies happen, and must not pass for the next line's
  o.retries = 6;
  o.recoveries = 3;
  Lms2xxDriver lms(port, o), ref(clean_port, FastLms());
  lms.Connect();
  ref.Connect();
  // Noise-free, every tilt gives one scan: a corrupted, lost or stale one would show.
  for (int k = 0; k < 40; ++k) {
    b.tilt.Reset(static_cast<int32_t>(16 * (k - 20)));
    const DeviceScan want = ref.RequestScan();
    const DeviceScan got = lms.RequestScan();
    ASSERT_EQ(got.raw, want.raw) << "scan " << k;
  }
  EXPECT_EQ(stats.resets, 1);
  EXPECT_GE(lms.counters().recoveries, 1);  // it found the reset scanner at 9600 and set it up again
  EXPECT_GT(lms.counters().retries, 0);
  EXPECT_EQ(port.baud(), 500000);
}

TEST(Lms2xxDriver, ASilentDeviceFailsWithItsNameAfterTheRetries) {
  PtyPair pty;  // nothing serves the master
  SerialPort port(pty.slave_path(), 9600);
  Lms2xxDriverOptions o = FastLms();
  o.reply_timeout = o.mode_timeout = Millis(50);
  o.ack_timeout = Millis(20);
  o.find_timeout = Millis(200);
  o.retries = 1;
  Lms2xxDriver lms(port, o);
  try {
    lms.Connect();
    FAIL() << "connected to nothing";
  } catch (const DeviceError& e) {
    EXPECT_NE(std::string(e.what()).find(pty.slave_path()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("no LMS2xx answers"), std::string::npos) << e.what();
  }
}

TEST(TmclDriver, MovesTheTiltAndReadsBackThePositionThroughCorruptedBytes) {
  Bench b;
  PtyPair pty;
  EmulatorStats stats;
  TmclEmulatorOptions eo;
  eo.pace = 0;
  eo.settle_s = 0.005;
  eo.faults.corrupt_probability = 0.1;
  eo.faults.drop_probability = 0.05;
  eo.faults.stall_probability = 0.03;
  Running emu(b.stop, [&] {
    FixedLine line(pty.master());
    ServeTmcl(line, eo, b.tilt, b.stop, stats);
  });
  SerialPort port(pty.slave_path(), 9600);
  TmclDriverOptions o;
  o.reply_timeout = Millis(60);
  o.max_speed = 20000;
  o.retries = 8;
  TmclDriver tmcl(port, o);
  tmcl.Configure();
  for (int32_t target : {160, 320, -480, 0}) {
    EXPECT_EQ(tmcl.MoveAndWait(target), target);
    EXPECT_EQ(b.tilt.Position(), target);
  }
  EXPECT_GT(tmcl.counters().retries, 0);
}

// A module silent for 0.6 s (a noise burst, a cable reseated): the driver
// retries with growing pauses for its patience, not for a fixed few tries
// 25 ms apart; with no patience it gives up after its tries, naming the command.
TEST(TmclDriver, WaitsOutASilenceWithinItsPatienceAndNamesTheCommandBeyondIt) {
  for (const bool patient : {true, false}) {
    Bench b;
    PtyPair pty;
    EmulatorStats stats;
    TmclEmulatorOptions eo;
    eo.pace = 0;
    Running emu(b.stop, [&] {
      std::this_thread::sleep_for(std::chrono::milliseconds(600));
      FixedLine line(pty.master());
      ServeTmcl(line, eo, b.tilt, b.stop, stats);
    });
    SerialPort port(pty.slave_path(), 9600);
    TmclDriverOptions o;
    o.reply_timeout = Millis(50);
    o.retries = 1;  // two tries: 0.1 s without patience
    o.patience = patient ? Millis(3000) : Millis(0);
    TmclDriver tmcl(port, o);
    if (patient) {
      tmcl.Configure();
      EXPECT_EQ(tmcl.MoveAndWait(160), 160);
      EXPECT_GT(tmcl.counters().retries, 1);
      EXPECT_GT(tmcl.counters().waited_s, 0.1);
    } else {
      try {
        tmcl.Configure();
        ADD_FAILURE() << "no error";
      } catch (const DeviceError& e) {
        EXPECT_NE(std::string(e.what()).find("gave no answer to command 5 after 2 tries"), std::string::npos) << e.what();
      }
    }
  }
}

// A USB adapter pulled and plugged back (PluggableLine: the pty closed, its
// link gone for 0.5 s, then a new pty behind the same link): the driver's
// port hangs up, it opens the link again within its patience and goes on.
TEST(TmclDriver, FindsTheModuleAgainByItsLinkAfterARePlug) {
  Bench b;
  envrecon::test::TempDir dir;
  PluggableLine line(dir / "tmcl.tty");
  EmulatorStats stats;
  TmclEmulatorOptions eo;
  eo.pace = 0;
  eo.settle_s = 0.002;
  Running emu(b.stop, [&] { ServeTmcl(line, eo, b.tilt, b.stop, stats); });
  SerialPort port(line.link().string(), 9600);
  TmclDriverOptions o;
  o.reply_timeout = Millis(50);
  o.max_speed = 200000;
  o.patience = Millis(3000);
  TmclDriver tmcl(port, o);
  tmcl.Configure();
  for (int k = 0; k < 12; ++k) {
    if (k == 5) line.Unplug(0.5);
    EXPECT_EQ(tmcl.MoveAndWait(16 * k), 16 * k) << "move " << k;
    EXPECT_EQ(b.tilt.Position(), 16 * k);
  }
  EXPECT_EQ(line.replugs(), 1);
  EXPECT_GE(tmcl.counters().reconnects, 1);
  EXPECT_GT(tmcl.counters().waited_s, 0.4);  // it waited the re-plug out
}

TEST(Lms2xxDriver, ScansGoOnUnchangedAfterARePlug) {
  Bench b;
  envrecon::test::TempDir dir;
  PluggableLine line(dir / "lms.tty");
  PtyPair clean_pty;
  EmulatorStats stats, clean_stats;
  const Lms2xxEmulatorOptions eo = b.Lms(false);
  std::atomic<bool> stop_clean{false};
  Running emu(b.stop, [&] { ServeLms2xx(line, b.scene, eo, b.tilt, b.stop, stats); });
  Running ref_emu(stop_clean, [&] {
    FixedLine clean(clean_pty.master());
    ServeLms2xx(clean, b.scene, eo, b.tilt, stop_clean, clean_stats);
  });
  SerialPort port(line.link().string(), 9600), clean_port(clean_pty.slave_path(), 9600);
  Lms2xxDriverOptions o = FastLms();
  o.patience = Millis(3000);
  Lms2xxDriver lms(port, o), ref(clean_port, FastLms());
  lms.Connect();
  ref.Connect();
  for (int k = 0; k < 16; ++k) {
    if (k == 6) line.Unplug(0.5);
    b.tilt.Reset(static_cast<int32_t>(16 * (k - 8)));
    ASSERT_EQ(lms.RequestScan().raw, ref.RequestScan().raw) << "scan " << k;
  }
  EXPECT_EQ(line.replugs(), 1);
  EXPECT_GE(lms.counters().reconnects, 1);
  EXPECT_EQ(port.baud(), 500000);  // the scanner kept its speed: only the adapter was unplugged
}

// Line noise hits a reply with the configured probability, as one burst of
// 1 ms: 1 byte at 9600 baud, 50 at 500 kbaud, never more, however many
// replies follow each other (a burst ends with its reply).
TEST(Emulators, NoiseHitsAReplyWithItsProbabilityInOneBurstAsLongInTime) {
  EmulatorFaults f;
  f.corrupt_probability = 0.1;
  f.drop_probability = 0.05;
  f.seed = 3;
  FaultInjector inj(f);
  const int n = 20000;
  for (const auto& [baud, size, burst] : {std::tuple{9600, size_t{9}, size_t{1}}, std::tuple{500000, size_t{732}, size_t{50}}}) {
    std::vector<uint8_t> reply(size);  // (a loop, not a lambda: clang 14 captures no structured bindings)
    for (size_t i = 0; i < size; ++i) reply[i] = static_cast<uint8_t>(i * 7 + 1);
    int hit = 0, lost = 0, whole_bursts = 0;
    for (int i = 0; i < n; ++i) {
      const std::vector<uint8_t> got = inj.Apply(reply, baud);
      ASSERT_LE(reply.size() - got.size(), burst);
      if (got.size() < reply.size()) {
        ++lost;
        continue;  // which bytes went is not told apart from which changed
      }
      size_t changed = 0;
      for (size_t j = 0; j < size; ++j) changed += got[j] != reply[j];
      ASSERT_LE(changed, burst);
      hit += changed > 0;
      whole_bursts += changed == burst;
    }
    // Binomial: within 4 standard deviations of n p (corruption counted on the replies that kept their length).
    const double kept = n - lost, p_hit = 0.1, p_lost = 0.05;
    EXPECT_NEAR(hit, kept * p_hit, 4 * std::sqrt(kept * p_hit * (1 - p_hit))) << baud;
    EXPECT_NEAR(lost, n * p_lost, 4 * std::sqrt(n * p_lost * (1 - p_lost))) << baud;
    // Most bursts lie inside the reply; those at its ends are cut by it.
    EXPECT_GT(whole_bursts, hit * (size - burst) / (size + burst) - 4 * std::sqrt(hit)) << baud;
  }
}

TEST(PtuDriver, ReadsResolutionAndLimitsMovesAndRefusesPosesBeyondThem) {
  Bench b;
  PtyPair pty;
  EmulatorStats stats;
  PtuState state;
  PtuEmulatorOptions eo;
  eo.pace = 0;
  eo.positions_per_s = 20000;
  Running emu(b.stop, [&] {
    FixedLine line(pty.master());
    ServePtu(line, eo, state, b.stop, stats);
  });
  SerialPort port(pty.slave_path(), 9600);
  PtuDriver ptu(port, {});
  ptu.Connect();
  EXPECT_NEAR(ptu.pan_rad_per_position(), 185.142857 / 3600 * kDeg, 1e-12);
  ptu.MoveTo(30 * kDeg, -10 * kDeg);
  EXPECT_EQ(state.pan, std::lround(30 * kDeg / ptu.pan_rad_per_position()));
  EXPECT_EQ(state.tilt, std::lround(-10 * kDeg / ptu.tilt_rad_per_position()));
  EXPECT_EQ(ptu.Position(PtuAxis::kPan), state.pan.load());
  EXPECT_THROW(ptu.MoveTo(170 * kDeg, 0), DeviceError);  // beyond +-159 deg
}

TEST(V4l2Camera, AMissingDeviceIsADeviceErrorNamingIt) {
  try {
    OpenV4l2Camera("/dev/video_envrecon_none", 640, 480);
    FAIL() << "opened a device that does not exist";
  } catch (const DeviceError& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/video_envrecon_none"), std::string::npos) << e.what();
  }
}

TEST(ColaDriver, ScansOverTcpThroughCorruptionAndADroppedConnectionInBothFlavours) {
  for (ColaFlavour flavour : {ColaFlavour::kA, ColaFlavour::kB}) {
    Bench b;
    TcpListener listener;
    EmulatorStats stats;
    ColaEmulatorOptions eo;
    eo.laser = b.Lms(false).laser;
    eo.tilt = b.Lms(false).tilt;
    eo.faults.corrupt_probability = 0.1;
    eo.faults.disconnect_after = 6;  // the scanner drops the connection once
    Running emu(b.stop, [&] { ServeCola(listener, b.scene, eo, b.tilt, b.stop, stats); });
    TcpLink link("127.0.0.1", listener.port());
    ColaDriverOptions o;
    o.flavour = flavour;
    o.reply_timeout = Millis(300);
    o.retries = 6;
    ColaDriver cola(link, o);
    const ColaScanData ref = cola.RequestScan();
    ASSERT_EQ(ref.scan.ranges_m.size(), 361u);
    EXPECT_NEAR(ref.scan.ranges_m[180], 3.0, 0.0015);  // the wall ahead, in mm
    for (int k = 0; k < 15; ++k) {
      const ColaScanData s = cola.RequestScan();
      ASSERT_EQ(s.scan.raw, ref.scan.raw) << "scan " << k;
    }
    EXPECT_EQ(stats.resets, 1);
    EXPECT_GE(cola.counters().reconnects, 1);
  }
}

TEST(Drivers, OptionsTheDevicesCannotWorkWithAreRefused) {
  TmclDriverOptions t;
  t.Check();
  t.reply_timeout = Millis(0);
  EXPECT_THROW(t.Check(), OptionError);
  t = {}, t.max_speed = 0;
  EXPECT_THROW(t.Check(), OptionError);
  t = {}, t.retries = -1;
  EXPECT_THROW(t.Check(), OptionError);
  PtuDriverOptions p;
  p.Check();
  p.move_timeout = Millis(3600000);
  EXPECT_THROW(p.Check(), OptionError);
  ColaDriverOptions c;
  c.Check();
  c.reply_timeout = Millis(-5);
  EXPECT_THROW(c.Check(), OptionError);
  // A driver refuses them at construction, before it says a word.
  PtyPair pty;
  SerialPort port(pty.slave_path(), 9600);
  EXPECT_THROW(TmclDriver(port, TmclDriverOptions{.reply_timeout = Millis(0)}), OptionError);
  CaptureDecodeOptions d;
  d.Check();
  d.variant.fov_deg = 90;
  EXPECT_THROW(d.Check(), OptionError);
  EXPECT_THROW(DecodeCapture(std::vector<uint8_t>{0x02}, CaptureProtocol::kLms2xx, d), OptionError);
}

TEST(Emulators, OptionsTheyCannotServeAreRefused) {
  Lms2xxEmulatorOptions l;
  l.Check();
  l.pace = -1;
  EXPECT_THROW(l.Check(), OptionError);
  TmclEmulatorOptions t;
  t.Check();
  t.baud = 1234;
  EXPECT_THROW(t.Check(), OptionError);
  PtuEmulatorOptions p;
  p.Check();
  p.positions_per_s = 0;
  EXPECT_THROW(p.Check(), OptionError);
  ColaEmulatorOptions c;
  c.Check();
  c.sweep_steps = 0;
  EXPECT_THROW(c.Check(), OptionError);
  c = {}, c.faults.corrupt_probability = 0.9;
  EXPECT_THROW(c.Check(), OptionError);
  SimulatedCameraOptions s;
  s.Check();
  s.world_from_robot.translation().x() = std::nan("");
  EXPECT_THROW(s.Check(), OptionError);
}

}  // namespace
}  // namespace envrecon::hw
