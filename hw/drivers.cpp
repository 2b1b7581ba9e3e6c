#include "hw/drivers.h"

#include <chrono>
#include <cmath>
#include <thread>

#include "recon/base/error.h"

namespace envrecon::hw {
namespace {

using Clock = std::chrono::steady_clock;

Millis Left(Clock::time_point deadline) {
  return std::max(Millis(0), std::chrono::duration_cast<Millis>(deadline - Clock::now()));
}

// The tries of one request: at least `min_tries`, then more for as long as
// `patience` lasts since the first, with a pause before each that starts at
// 25 ms and doubles to 800 ms (counted in waited_s).
class Tries {
 public:
  Tries(int min_tries, Millis patience, DriverCounters& c)
      : min_(min_tries), deadline_(Clock::now() + patience), c_(c) {}
  // Before try `n` (0: the first): whether to make it, after the pause.
  bool Next(int n) {
    if (n == 0) return true;
    if (n >= min_ && Clock::now() >= deadline_) return false;
    const auto t0 = Clock::now();
    std::this_thread::sleep_for(pause_);
    c_.waited_s += std::chrono::duration<double>(Clock::now() - t0).count();
    pause_ = std::min(pause_ * 2, Millis(800));
    ++c_.retries;
    return true;
  }

 private:
  int min_;
  Clock::time_point deadline_;
  DriverCounters& c_;
  Millis pause_{25};
};

// The link failed: open it again (counted); a failure to reopen is left to the next try.
void TryReopen(ByteLink& link, DriverCounters& c) {
  try {
    link.Reopen();
    ++c.reconnects;
  } catch (const TransportError&) {
  }
}

// Before a retry: what came since is dropped; a link that fails doing so is
// reopened and the try skipped (false, `why` says what failed).
bool DiscardBeforeRetry(ByteLink& link, DriverCounters& c, std::string& why) {
  try {
    link.DiscardInput();
    return true;
  } catch (const TransportError& e) {
    why = e.what();
    TryReopen(link, c);
    return false;
  }
}

}  // namespace

void Lms2xxDriverOptions::Check() const {
  Lms2xxBaudMode(baud);
  Lms2xxSetVariant(fov_deg, resolution_deg);
  if (retries < 0 || retries > 100 || recoveries < 0 || recoveries > 10)
    throw OptionError("LMS2xx driver: retries in [0, 100], recoveries in [0, 10]");
  if (patience.count() < 0 || patience.count() > 600000) throw OptionError("LMS2xx patience must be 0 to 10 min");
  if (gap_timeout.count() < 1 || gap_timeout.count() > 10000) throw OptionError("LMS2xx gap_timeout must be 1 ms to 10 s");
}

// ---- LMS2xx ----

Lms2xxDriver::Lms2xxDriver(ByteLink& link, Lms2xxDriverOptions options, DriverLog log)
    : link_(link), o_(options), log_(std::move(log)), baud_(options.baud) {
  o_.Check();
}

void Lms2xxDriver::SetBaud(int baud) {
  link_.SetBaud(baud);
  baud_ = baud;
}

Millis Lms2xxDriver::Gap() const {
  // Two USB packets of 62 bytes at 10 bits a byte.
  return o_.gap_timeout + Millis(2 * 62 * 10 * 1000 / std::max(baud_, 1) + 1);
}

bool Lms2xxDriver::TryOnce(const std::vector<uint8_t>& request, uint8_t reply_cmd, Millis timeout, Lms2xxReply& out,
                           std::string& why) {
  ++c_.requests;
  link_.Write(request);
  const Clock::time_point ack_deadline = Clock::now() + o_.ack_timeout, deadline = Clock::now() + timeout;
  Clock::time_point last_byte = Clock::now();
  bool acked = false;
  uint8_t buf[1024];
  const uint64_t bad_before = in_.stats().bad_crc;
  for (;;) {
    while (auto e = in_.Next()) {
      if (e->kind == Lms2xxEvent::Kind::kRefusal) {
        why = "NAK";
        return false;
      }
      if (e->kind == Lms2xxEvent::Kind::kAcknowledge) {
        acked = true;
        continue;
      }
      if (e->telegram[1] < 0x80) continue;  // our own request echoed, or another host's
      if (e->telegram[4] != reply_cmd) continue;  // a stale reply (continuous output, an earlier request)
      out = ParseLms2xxReply(e->telegram);
      return true;
    }
    if (const uint64_t bad = in_.stats().bad_crc - bad_before; bad > 0 && acked) {
      // The answer came, hit by line noise: ask again now, not after the timeout.
      c_.bad_frames += static_cast<long>(bad);
      why = "a reply failed its CRC";
      return false;
    }
    if (!acked && Clock::now() > ack_deadline && in_.Pending() == 0) {
      // No ACK: the device did not take the request (garbled, wrong speed, busy).
      why = "no ACK within " + std::to_string(o_.ack_timeout.count()) + " ms";
      ++c_.timeouts;
      return false;
    }
    if (in_.Pending() > 0 && Clock::now() - last_byte > Gap()) {
      // A reply that stopped part way: its lost bytes will not come.
      ++c_.bad_frames;
      why = "a reply cut short (" + std::to_string(in_.Pending()) + " bytes, then nothing for " + std::to_string(Gap().count()) + " ms)";
      in_.GiveUpPartial();
      return false;
    }
    const Millis left = Left(acked ? deadline : std::min(deadline, ack_deadline + Millis(1)));
    if (left.count() == 0) {
      why = acked ? "no reply within " + std::to_string(timeout.count()) + " ms" : "no ACK";
      ++c_.timeouts;
      in_.GiveUpPartial();
      return false;
    }
    const size_t n = link_.Read(buf, std::min(left, in_.Pending() > 0 ? Gap() : Millis(50)));
    if (n > 0) {
      in_.Feed(std::span<const uint8_t>(buf, n));
      last_byte = Clock::now();
    }
  }
}

Lms2xxReply Lms2xxDriver::Transact(const std::vector<uint8_t>& request, uint8_t reply_cmd, Millis timeout, bool recover) {
  std::string why;
  Lms2xxReply r;
  int recoveries = 0;
  bool broken = false;  // the port failed: open it again before the next try
  Tries tries(o_.retries + 1, o_.patience, c_);
  int attempt = 0;
  for (; tries.Next(attempt); ++attempt) {
    try {
      if (broken) {
        link_.Reopen();
        ++c_.reconnects;
        broken = false;
        if (log_) log_(link_.Name() + ": open again");
        if (!Resync()) continue;
      }
      if (TryOnce(request, reply_cmd, timeout, r, why)) return r;
      if (Resync()) continue;  // in step again: ask again
      // Nothing answers at this speed (a reset LMS2xx is back at 9600 baud):
      // find the scanner again and set it up.
      if (recover && recoveries < o_.recoveries) {
        ++recoveries;
        char cmd[8];
        std::snprintf(cmd, sizeof cmd, "%02X", request[4]);
        if (log_) log_(link_.Name() + ": LMS2xx request 0x" + cmd + " failed (" + why + "); finding the scanner again");
        Recover();
      }
    } catch (const TransportError& e) {
      if (!broken && log_) log_(link_.Name() + ": " + e.what() + "; opening it again");
      why = e.what();
      broken = true;
    } catch (const DeviceError& e) {  // the search for the scanner found nothing (yet)
      why = e.what();
    }
  }
  char cmd[8];
  std::snprintf(cmd, sizeof cmd, "%02X", request[4]);
  throw DeviceError(link_.Name() + ": LMS2xx gave no answer to request 0x" + cmd + " after " + std::to_string(attempt) +
                    " tries and " + std::to_string(recoveries) + " recoveries (" + why + ")");
}

bool Lms2xxDriver::Resync() {
  // The reply to a request we gave up on may still be on its way, and would
  // pass for the answer to the next one (0xB0 replies carry no request id).
  // The scanner answers in order: ask for its status and drop everything
  // that comes before that answer. While bytes keep coming the wait goes on
  // (a stale scan still arriving); a line quiet for the ACK's time and a gap
  // means nothing answers at this speed.
  in_ = Lms2xxStream();
  uint8_t buf[1024];
  for (int i = 0; i < 2; ++i) {
    ++c_.requests;
    link_.Write(Lms2xxRequestStatus());
    const Clock::time_point give_up = Clock::now() + std::max(Millis(500), 4 * o_.reply_timeout);
    Clock::time_point quiet_until = Clock::now() + o_.ack_timeout + Gap();
    while (Clock::now() < std::min(give_up, quiet_until)) {
      const size_t n = link_.Read(buf, std::max(Millis(1), std::min(Left(give_up), Left(quiet_until))));
      if (n == 0) continue;
      quiet_until = Clock::now() + Gap();
      in_.Feed(std::span<const uint8_t>(buf, n));
      while (auto e = in_.Next())
        if (e->kind == Lms2xxEvent::Kind::kTelegram && e->telegram[1] >= 0x80 && e->telegram[4] == 0xB1) return true;
    }
  }
  return false;
}

void Lms2xxDriver::Recover() {
  ++c_.recoveries;
  Connect();
}

void Lms2xxDriver::Connect() {
  // The scanner may be at its power-on 9600 baud, at the working speed
  // (already set up), or at another: ask for its status at each. A speed
  // change whose reply was lost may still have taken effect, so after asking
  // for one the next round looks at the working speed first.
  std::string why;
  const Clock::time_point give_up = Clock::now() + o_.find_timeout;
  for (int round = 0; round < 8; ++round) {
    int found_at = 0;
    for (int b : {o_.baud, 9600, 38400, 19200, 500000}) {
      SetBaud(b);
      link_.DiscardInput();
      in_ = Lms2xxStream();
      Lms2xxReply r;
      for (int attempt = 0; attempt <= std::min(o_.retries, 2) && !found_at; ++attempt)
        if (TryOnce(Lms2xxRequestStatus(), 0xB1, o_.reply_timeout, r, why)) found_at = b;
      if (found_at) {
        if (log_) log_(link_.Name() + ": LMS2xx found at " + std::to_string(b) + " baud (" + DecodeLms2xxStatus(r.status).Describe() + ")");
        break;
      }
    }
    if (!found_at) {
      if (Clock::now() > give_up) break;
      --round;  // nothing at any speed yet: keep looking until find_timeout
      continue;
    }
    if (found_at != o_.baud) {
      Lms2xxReply a;
      if (TryOnce(Lms2xxSetMode(Lms2xxBaudMode(o_.baud)), 0xA0, o_.mode_timeout, a, why) && (a.data.empty() || a.data[0] != 0x00))
        throw DeviceError(link_.Name() + ": LMS2xx refused " + std::to_string(o_.baud) + " baud");
      continue;  // look for it at the working speed
    }
    const Lms2xxReply v = Transact(Lms2xxSetVariant(o_.fov_deg, o_.resolution_deg), 0xBB, o_.mode_timeout, false);
    if (v.data.empty() || v.data[0] != 0x01)
      throw DeviceError(link_.Name() + ": LMS2xx refused the variant " + std::to_string(o_.fov_deg) + " deg / " +
                        std::to_string(o_.resolution_deg) + " deg");
    return;
  }
  throw DeviceError(link_.Name() + ": no LMS2xx answers at 9600, 19200, 38400 or 500000 baud (" + why + ")");
}

DeviceScan Lms2xxDriver::RequestScan() {
  const Lms2xxReply r = Transact(Lms2xxRequestScan(), 0xB0, o_.reply_timeout);
  // The device's own state, said once whenever it changes (pollution, errors).
  if (r.status != last_status_ && log_) {
    const Lms2xxStatus st = DecodeLms2xxStatus(r.status);
    if (st.severity >= 2 || st.pollution || st.implausible) log_(link_.Name() + ": LMS2xx reports " + st.Describe());
  }
  last_status_ = r.status;
  // Rebuild the telegram the reply came from to decode it (address 0x80.., status kept).
  std::vector<uint8_t> p = {0xB0};
  p.insert(p.end(), r.data.begin(), r.data.end());
  p.push_back(r.status);
  try {
    return DecodeLms2xxMeasuredValues(BuildLms2xxFrame(r.address, p), o_.measuring_mode, {o_.fov_deg});
  } catch (const InputError& e) {
    throw DeviceError(link_.Name() + ": LMS2xx scan reply does not decode: " + e.what());
  }
}

Lms2xxStatus Lms2xxDriver::Status() { return DecodeLms2xxStatus(Transact(Lms2xxRequestStatus(), 0xB1, o_.reply_timeout).status); }

// ---- TMCL ----

namespace {
// A timeout or an interval a driver can work with: 1 ms to 10 minutes.
void CheckMillis(Millis m, const char* what) {
  if (m.count() < 1 || m.count() > 600000) throw OptionError(std::string(what) + " must be 1 ms to 10 min");
}
}  // namespace

void TmclDriverOptions::Check() const {
  CheckMillis(reply_timeout, "TMCL reply_timeout");
  CheckMillis(move_timeout, "TMCL move_timeout");
  CheckMillis(poll_interval, "TMCL poll_interval");
  CheckMillis(gap_timeout, "TMCL gap_timeout");
  if (retries < 0 || retries > 100) throw OptionError("TMCL retries must be in [0, 100]");
  if (patience.count() < 0 || patience.count() > 600000) throw OptionError("TMCL patience must be 0 to 10 min");
  // TMCL axis parameters 4 and 5 (TMCL firmware manual): speeds and
  // accelerations are 11-bit values times the pulse and ramp divisors.
  if (max_speed < 1 || max_speed > 2047 * 1000) throw OptionError("TMCL max_speed must be in [1, 2047000] microsteps/s");
  if (max_accel < 1 || max_accel > 2047 * 1000) throw OptionError("TMCL max_accel must be in [1, 2047000] microsteps/s^2");
}

TmclDriver::TmclDriver(ByteLink& link, TmclDriverOptions options, DriverLog log)
    : link_(link), o_(options), log_(std::move(log)) {
  o_.Check();
}

TmclReply TmclDriver::Transact(const TmclRequest& q) {
  const TmclFrame f = EncodeTmcl(q);
  std::string why;
  Tries tries(o_.retries + 1, o_.patience, c_);
  int attempt = 0;
  for (; tries.Next(attempt); ++attempt) {
    // The pause let the module's receiver time out a partial command; drop what came.
    if (attempt > 0 && !DiscardBeforeRetry(link_, c_, why)) continue;
    ++c_.requests;
    try {
      link_.Write(f);
      std::vector<uint8_t> got;
      const Clock::time_point deadline = Clock::now() + o_.reply_timeout;
      uint8_t buf[64];
      // The first byte within the reply timeout, each next one within the gap.
      while (got.size() < 9) {
        const Millis wait = got.empty() ? Left(deadline) : o_.gap_timeout;
        if (wait.count() == 0) break;
        const size_t n = link_.Read(buf, wait);
        if (n == 0 && !got.empty()) break;
        got.insert(got.end(), buf, buf + n);
      }
      if (got.empty()) {
        ++c_.timeouts;
        why = "no reply within " + std::to_string(o_.reply_timeout.count()) + " ms";
        continue;
      }
      if (got.size() < 9) {  // bytes lost on the way
        ++c_.bad_frames;
        why = "a reply cut short (" + std::to_string(got.size()) + " of 9 bytes)";
        continue;
      }
      if (got.size() > 9) {  // more than one reply: out of step
        ++c_.bad_frames;
        why = "more bytes than a reply";
        continue;
      }
      const TmclReply r = DecodeTmclReply(std::span<const uint8_t, 9>(got.data(), 9));
      if (r.command != static_cast<uint8_t>(q.command) || r.module_address != q.address) {
        ++c_.bad_frames;
        why = "a reply to another command";
        continue;
      }
      if (r.status == 1) {  // the module saw a wrong checksum: our bytes were hit
        ++c_.bad_frames;
        why = "the module saw a wrong checksum";
        continue;
      }
      if (!r.ok()) throw DeviceError(link_.Name() + ": TMCL module refused command " + std::to_string(f[1]) + ": " + TmclStatusText(r.status));
      return r;
    } catch (const InputError& e) {
      ++c_.bad_frames;
      why = e.what();
    } catch (const TransportError& e) {
      why = e.what();
      TryReopen(link_, c_);
    }
  }
  throw DeviceError(link_.Name() + ": TMCL module gave no answer to command " + std::to_string(f[1]) + " after " +
                    std::to_string(attempt) + " tries (" + why + ")");
}

void TmclDriver::Configure() {
  Transact(TmclSetMaxSpeed(o_.max_speed, o_.address, o_.motor));
  Transact(TmclSetMaxAcceleration(o_.max_accel, o_.address, o_.motor));
}

int32_t TmclDriver::MoveAndWait(int32_t steps) {
  Transact(TmclMoveTo(steps, o_.address, o_.motor));
  const Clock::time_point deadline = Clock::now() + o_.move_timeout;
  // "Reached" and the actual position read back: a late reply to an earlier
  // poll cannot end the wait while the motor is still elsewhere.
  for (;;) {
    if (Transact(TmclGetPositionReached(o_.address, o_.motor)).value != 0) {
      const int32_t at = ActualPosition();
      if (at == steps) return at;
    }
    if (Clock::now() > deadline)
      throw DeviceError(link_.Name() + ": TMCL move to " + std::to_string(steps) + " not reached within " +
                        std::to_string(o_.move_timeout.count()) + " ms");
    std::this_thread::sleep_for(o_.poll_interval);
  }
}

void TmclDriver::ReferenceSearch() {
  Transact(TmclReferenceSearch(0, o_.address, o_.motor));
  const Clock::time_point deadline = Clock::now() + o_.move_timeout;
  while (Transact(TmclReferenceSearch(2, o_.address, o_.motor)).value != 0) {
    if (Clock::now() > deadline) throw DeviceError(link_.Name() + ": TMCL reference search did not end within " +
                                                   std::to_string(o_.move_timeout.count()) + " ms");
    std::this_thread::sleep_for(o_.poll_interval);
  }
}

int32_t TmclDriver::ActualPosition() { return Transact(TmclGetActualPosition(o_.address, o_.motor)).value; }

// ---- PTU ----

void PtuDriverOptions::Check() const {
  CheckMillis(reply_timeout, "PTU reply_timeout");
  CheckMillis(move_timeout, "PTU move_timeout");
  CheckMillis(gap_timeout, "PTU gap_timeout");
  if (retries < 0 || retries > 100) throw OptionError("PTU retries must be in [0, 100]");
  if (patience.count() < 0 || patience.count() > 600000) throw OptionError("PTU patience must be 0 to 10 min");
}

PtuDriver::PtuDriver(ByteLink& link, PtuDriverOptions options, DriverLog log)
    : link_(link), o_(options), log_(std::move(log)) {
  o_.Check();
}

PtuReply PtuDriver::Ask(const std::string& command, Millis timeout) {
  std::string why;
  Tries tries(o_.retries + 1, o_.patience, c_);
  int attempt = 0;
  for (; tries.Next(attempt); ++attempt) {
    if (attempt > 0) {
      lines_ = PtuLines();
      if (!DiscardBeforeRetry(link_, c_, why)) continue;
    }
    ++c_.requests;
    try {
      link_.Write(std::span(reinterpret_cast<const uint8_t*>(command.data()), command.size()));
      const Clock::time_point deadline = Clock::now() + timeout;
      uint8_t buf[256];
      for (;;) {
        if (auto line = lines_.Next()) {
          try {
            return ParsePtuReply(*line);
          } catch (const InputError& e) {
            ++c_.bad_frames;
            why = e.what();
            break;  // a garbled line: ask again
          }
        }
        if (Left(deadline).count() == 0) {
          ++c_.timeouts;
          why = "no reply within " + std::to_string(timeout.count()) + " ms";
          break;
        }
        // A line begun and not ended within the gap lost its end (bytes dropped).
        const bool partial = lines_.Pending() > 0;
        const size_t n = link_.Read(buf, partial ? std::min(Left(deadline), o_.gap_timeout) : Left(deadline));
        if (n == 0 && partial && Left(deadline).count() > 0) {
          ++c_.bad_frames;
          why = "a reply cut short";
          break;
        }
        lines_.Feed(std::string_view(reinterpret_cast<const char*>(buf), n));
      }
    } catch (const TransportError& e) {
      why = e.what();
      TryReopen(link_, c_);
    }
  }
  throw DeviceError(link_.Name() + ": pan-tilt unit gave no answer to \"" + command + "\" after " + std::to_string(attempt) +
                    " tries (" + why + ")");
}

void PtuDriver::Connect() {
  Ask(PtuEchoOff(), o_.reply_timeout);
  Ask(PtuTerse(), o_.reply_timeout);
  auto number = [&](const std::string& cmd) {
    const PtuReply r = Ask(cmd, o_.reply_timeout);
    if (!r.ok || !r.number) throw DeviceError(link_.Name() + ": pan-tilt unit answered \"" + cmd + "\" with \"" + r.text + "\"");
    return *r.number;
  };
  pan_res_ = PtuRadiansPerPosition(number(PtuQueryResolution(PtuAxis::kPan)));
  tilt_res_ = PtuRadiansPerPosition(number(PtuQueryResolution(PtuAxis::kTilt)));
  pan_min_ = std::lround(number(PtuQueryMinimum(PtuAxis::kPan)));
  pan_max_ = std::lround(number(PtuQueryMaximum(PtuAxis::kPan)));
  tilt_min_ = std::lround(number(PtuQueryMinimum(PtuAxis::kTilt)));
  tilt_max_ = std::lround(number(PtuQueryMaximum(PtuAxis::kTilt)));
  if (!(pan_res_ > 0) || !(tilt_res_ > 0)) throw DeviceError(link_.Name() + ": pan-tilt unit reports a zero resolution");
}

void PtuDriver::MoveTo(double pan_rad, double tilt_rad) {
  if (!(pan_res_ > 0)) throw DeviceError(link_.Name() + ": pan-tilt unit not connected");
  const long p = std::lround(pan_rad / pan_res_), t = std::lround(tilt_rad / tilt_res_);
  if (p < pan_min_ || p > pan_max_ || t < tilt_min_ || t > tilt_max_)
    throw DeviceError(link_.Name() + ": pan-tilt pose " + std::to_string(p) + ", " + std::to_string(t) + " is beyond the unit's limits [" +
                      std::to_string(pan_min_) + ", " + std::to_string(pan_max_) + "] x [" + std::to_string(tilt_min_) + ", " +
                      std::to_string(tilt_max_) + "]");
  for (const std::string& cmd : {PtuSetPosition(PtuAxis::kPan, p), PtuSetPosition(PtuAxis::kTilt, t)}) {
    const PtuReply r = Ask(cmd, o_.reply_timeout);
    if (!r.ok) throw DeviceError(link_.Name() + ": pan-tilt unit refused \"" + cmd + "\": " + r.text);
  }
  Ask(PtuAwait(), o_.move_timeout);
}

long PtuDriver::Position(PtuAxis axis) {
  const PtuReply r = Ask(PtuQueryPosition(axis), o_.reply_timeout);
  if (!r.ok || !r.number) throw DeviceError(link_.Name() + ": pan-tilt unit answered the position query with \"" + r.text + "\"");
  return std::lround(*r.number);
}

// ---- CoLa ----

void ColaDriverOptions::Check() const {
  if (flavour != ColaFlavour::kA && flavour != ColaFlavour::kB) throw OptionError("CoLa flavour must be A or B");
  CheckMillis(reply_timeout, "CoLa reply_timeout");
  if (retries < 0 || retries > 100) throw OptionError("CoLa retries must be in [0, 100]");
  if (patience.count() < 0 || patience.count() > 600000) throw OptionError("CoLa patience must be 0 to 10 min");
}

ColaDriver::ColaDriver(ByteLink& link, ColaDriverOptions options, DriverLog log)
    : link_(link), o_(options), log_(std::move(log)), in_(options.flavour) {
  o_.Check();
}

ColaScanData ColaDriver::RequestScan() {
  const std::string cmd = "sRN LMDscandata";
  const std::vector<uint8_t> request = o_.flavour == ColaFlavour::kA
                                           ? BuildColaA(cmd)
                                           : BuildColaB(std::vector<uint8_t>(cmd.begin(), cmd.end()));
  std::string why;
  Tries tries(o_.retries + 1, o_.patience, c_);
  int attempt = 0;
  for (; tries.Next(attempt); ++attempt) {
    ++c_.requests;
    try {
      link_.Write(request);
      const Clock::time_point deadline = Clock::now() + o_.reply_timeout;
      const uint64_t bad_before = in_.stats().bad_checksum;
      uint8_t buf[4096];
      for (;;) {
        bool bad = false;
        while (auto t = in_.Next()) {
          const std::string_view text(reinterpret_cast<const char*>(t->payload.data()), t->payload.size());
          if (text.rfind("sRA LMDscandata ", 0) != 0) continue;  // another telegram (an event, an error)
          try {
            return o_.flavour == ColaFlavour::kA ? ParseColaALmdScanData(text, link_.Name())
                                                 : ParseColaBLmdScanData(t->payload, link_.Name());
          } catch (const InputError& e) {
            ++c_.bad_frames;
            why = e.what();
            bad = true;
          }
        }
        if (bad) break;
        if (in_.stats().bad_checksum != bad_before) {
          c_.bad_frames += static_cast<long>(in_.stats().bad_checksum - bad_before);
          why = "a reply failed its checksum";
          break;
        }
        if (Left(deadline).count() == 0) {
          ++c_.timeouts;
          why = "no reply within " + std::to_string(o_.reply_timeout.count()) + " ms";
          break;
        }
        const size_t n = link_.Read(buf, Left(deadline));
        in_.Feed(std::span<const uint8_t>(buf, n));
      }
      link_.DiscardInput();
      in_ = ColaStream(o_.flavour);
    } catch (const TransportError& e) {
      why = e.what();
      if (log_) log_(why + "; reconnecting");
      in_ = ColaStream(o_.flavour);
      try {
        link_.Reopen();  // a failure is the next try's (the pauses grow meanwhile)
        ++c_.reconnects;
      } catch (const TransportError& again) {
        why = again.what();
      }
    }
  }
  throw DeviceError(link_.Name() + ": CoLa scanner gave no scan after " + std::to_string(attempt) + " tries (" + why + ")");
}

}  // namespace envrecon::hw
