#include "hw/lms2xx.h"

#include <cmath>
#include <limits>
#include <numbers>

#include "recon/base/error.h"
#include "recon/data/range_word.h"

namespace envrecon::hw {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

std::vector<uint8_t> Request(std::initializer_list<uint8_t> payload) {
  const std::vector<uint8_t> p(payload);
  return BuildLms2xxFrame(kLms2xxHost, p);
}

uint16_t Le16(std::span<const uint8_t> b, size_t at) { return static_cast<uint16_t>(b[at] | (b[at + 1] << 8)); }

}  // namespace

std::vector<uint8_t> Lms2xxSetMode(Lms2xxMode mode, const std::string& password) {
  std::vector<uint8_t> p = {0x20, static_cast<uint8_t>(mode)};
  if (mode == Lms2xxMode::kInstallation) {
    if (password.size() != 8) throw OptionError("LMS2xx installation mode: the password has 8 characters, got \"" + password + "\"");
    p.insert(p.end(), password.begin(), password.end());
  }
  return BuildLms2xxFrame(kLms2xxHost, p);
}

Lms2xxMode Lms2xxBaudMode(int baud) {
  switch (baud) {
    case 9600: return Lms2xxMode::kBaud9600;
    case 19200: return Lms2xxMode::kBaud19200;
    case 38400: return Lms2xxMode::kBaud38400;
    case 500000: return Lms2xxMode::kBaud500000;
    default: throw OptionError("LMS2xx baud rate " + std::to_string(baud) + " is not one of 9600, 19200, 38400, 500000");
  }
}

std::vector<uint8_t> Lms2xxRequestScan() { return Request({0x30, 0x01}); }
std::vector<uint8_t> Lms2xxRequestStatus() { return Request({0x31}); }
std::vector<uint8_t> Lms2xxReadConfig() { return Request({0x74}); }

std::vector<uint8_t> Lms2xxSetVariant(int fov_deg, double resolution_deg) {
  const int res = static_cast<int>(std::lround(resolution_deg * 100));
  const bool ok = (fov_deg == 180 && (res == 50 || res == 100)) || (fov_deg == 100 && (res == 25 || res == 50 || res == 100));
  if (!ok || std::abs(resolution_deg * 100 - res) > 1e-6)
    throw OptionError("LMS2xx variant " + std::to_string(fov_deg) + " deg at " + std::to_string(resolution_deg) +
                      " deg: the scanner has 180 deg at 0.5 or 1, 100 deg at 0.25, 0.5 or 1");
  return Request({0x3B, static_cast<uint8_t>(fov_deg & 0xFF), static_cast<uint8_t>(fov_deg >> 8),
                  static_cast<uint8_t>(res & 0xFF), static_cast<uint8_t>(res >> 8)});
}

std::vector<uint8_t> Lms2xxWriteConfig(std::span<const uint8_t> block) {
  if (block.empty() || block.size() + 1 > kLms2xxMaxTelegram - 6)
    throw OptionError("LMS2xx configuration block of " + std::to_string(block.size()) + " bytes does not fit a telegram");
  std::vector<uint8_t> p = {0x77};
  p.insert(p.end(), block.begin(), block.end());
  return BuildLms2xxFrame(kLms2xxHost, p);
}

// ---- stream ----

void Lms2xxStream::Feed(std::span<const uint8_t> bytes) { buf_.Append(bytes); }

void Lms2xxStream::Drop(size_t n, bool skipped) {
  buf_.Consume(n);
  offset_ += n;
  if (skipped) stats_.skipped_bytes += n;
}

std::optional<Lms2xxEvent> Lms2xxStream::Next() {
  while (!buf_.empty()) {
    const uint8_t* p = buf_.data();
    const size_t avail = buf_.size();
    const uint8_t b = p[0];
    if (b == kAck || b == kNak) {
      Lms2xxEvent e{b == kAck ? Lms2xxEvent::Kind::kAcknowledge : Lms2xxEvent::Kind::kRefusal, {}, offset_};
      ++(b == kAck ? stats_.acks : stats_.naks);
      Drop(1, false);
      return e;
    }
    if (b != kStx) {  // skip to the next byte that can start something
      size_t n = 1;
      while (n < avail && p[n] != kStx && p[n] != kAck && p[n] != kNak) ++n;
      Drop(n, true);
      continue;
    }
    if (avail < 4) return std::nullopt;
    const size_t len = static_cast<size_t>(p[2]) | (static_cast<size_t>(p[3]) << 8);
    if (len == 0 || len + 6 > kLms2xxMaxTelegram) {  // not a telegram's header: resynchronise
      Drop(1, true);
      continue;
    }
    if (avail < len + 6) return std::nullopt;
    const std::span<const uint8_t> t(p, len + 6);
    if (!Lms2xxFrameValid(t)) {
      ++stats_.bad_crc;
      Drop(1, true);
      continue;
    }
    Lms2xxEvent e{Lms2xxEvent::Kind::kTelegram, std::vector<uint8_t>(t.begin(), t.end()), offset_};
    ++stats_.telegrams;
    Drop(len + 6, false);
    return e;
  }
  return std::nullopt;
}

// ---- replies ----

Lms2xxReply ParseLms2xxReply(std::span<const uint8_t> t) {
  if (t.size() < 8) throw InputError::AtByte("LMS2xx reply", static_cast<long long>(t.size()), "a reply has at least 8 bytes");
  if (!Lms2xxFrameValid(t)) throw InputError::AtByte("LMS2xx reply", 0, "length or CRC does not check");
  Lms2xxReply r;
  r.address = t[1];
  r.command = t[4];
  r.data.assign(t.begin() + 5, t.end() - 3);
  r.status = t[t.size() - 3];
  return r;
}

std::string Lms2xxStatus::Describe() const {
  static const char* const kSeverity[] = {"no error", "information", "warning", "error", "fatal error"};
  std::string s = severity >= 0 && severity <= 4 ? kSeverity[severity] : "undefined state " + std::to_string(severity);
  if (implausible) s += ", implausible measured values";
  if (pollution) s += ", pollution";
  return s;
}

Lms2xxStatus DecodeLms2xxStatus(uint8_t status) {
  return {status & 0x07, (status & 0x40) != 0, (status & 0x80) != 0};
}

uint16_t Lms2xxRangeMask(Lms2xxMeasuringMode mode) {
  switch (mode) {
    case Lms2xxMeasuringMode::k8mFieldsABDazzle:
    case Lms2xxMeasuringMode::k8mReflector8Levels:
    case Lms2xxMeasuringMode::k8mFieldsABC: return 0x1FFF;
    case Lms2xxMeasuringMode::k16mReflector4Levels:
    case Lms2xxMeasuringMode::k16mFieldsAB: return 0x3FFF;
    case Lms2xxMeasuringMode::k32mReflector2Levels:
    case Lms2xxMeasuringMode::k32mFieldA:
    case Lms2xxMeasuringMode::k32mImmediate: return 0x7FFF;
    case Lms2xxMeasuringMode::kReflectivity: return 0xFFFF;
  }
  return 0x1FFF;
}

std::optional<Lms2xxMeasuringMode> ParseLms2xxMeasuringMode(uint8_t b) {
  switch (b) {
    case 0x00: case 0x01: case 0x02: case 0x03: case 0x04: case 0x05: case 0x06: case 0x0F: case 0x3F:
      return static_cast<Lms2xxMeasuringMode>(b);
    default: return std::nullopt;
  }
}

DeviceScan DecodeLms2xxMeasuredValues(std::span<const uint8_t> t, Lms2xxMeasuringMode mode, Lms2xxVariant variant) {
  const std::string what = "LMS2xx 0xB0 reply";
  const Lms2xxReply r = ParseLms2xxReply(t);
  if (r.command != 0xB0) throw InputError::AtByte(what, 4, "command byte is not 0xB0");
  if (r.data.size() < 2) throw InputError::AtByte(what, 5, "no count word");
  const uint16_t count_word = Le16(r.data, 0);
  const size_t n = count_word & 0x3FF;
  const int partial = (count_word >> 11) & 0x3;
  const int units = count_word >> 14;
  if (units > 1) throw InputError::AtByte(what, 6, "count word's units " + std::to_string(units) + " are neither cm (0) nor mm (1)");
  if (r.data.size() != 2 + 2 * n)
    throw InputError::AtByte(what, 5, "count word says " + std::to_string(n) + " values, the telegram holds " +
                                          std::to_string((r.data.size() - 2) / 2));
  int fov = variant.fov_deg;
  if (fov == 0) {
    if (n == 181 || n == 361) fov = 180;
    else if (n == 101 || n == 201 || n == 401) fov = 100;
    else throw InputError::AtByte(what, 5, std::to_string(n) + " values fit no LMS2xx variant: give the angular range");
  }
  if (n < 2) throw InputError::AtByte(what, 5, "fewer than 2 values");
  DeviceScan s;
  s.step_rad = fov * kDeg / static_cast<double>(n - 1);
  s.start_angle_rad = -0.5 * fov * kDeg + partial * 0.25 * kDeg;
  s.status = r.status;
  const uint16_t mask = Lms2xxRangeMask(mode);
  // Error codes sit at the top of the range field, as in the 8 m modes (recon/data/range_word.h).
  const uint32_t first_code = static_cast<uint32_t>(mask) - (kRangeMask - kFirstErrorCode);
  const double per_count = units == 1 ? 0.001 : 0.01;
  s.raw.resize(n);
  s.ranges_m.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const uint16_t w = Le16(r.data, 2 + 2 * i);
    const uint32_t v = w & mask;
    s.raw[i] = w;
    s.ranges_m[i] = v > 0 && v < first_code ? v * per_count : std::numeric_limits<double>::quiet_NaN();
  }
  return s;
}

std::vector<uint8_t> BuildLms2xxMeasuredValues(std::span<const uint16_t> words, bool mm, int partial_index, uint8_t status,
                                               uint8_t address) {
  if (words.size() > 0x3FF || partial_index < 0 || partial_index > 3)
    throw OptionError("0xB0 reply: at most 1023 values and a partial-scan index 0..3");
  const uint16_t count = static_cast<uint16_t>(words.size() | (partial_index << 11) | (mm ? 1u << 14 : 0u));
  std::vector<uint8_t> p = {0xB0, static_cast<uint8_t>(count & 0xFF), static_cast<uint8_t>(count >> 8)};
  for (uint16_t w : words) p.push_back(static_cast<uint8_t>(w & 0xFF)), p.push_back(static_cast<uint8_t>(w >> 8));
  p.push_back(status);
  return BuildLms2xxFrame(address, p);
}

}  // namespace envrecon::hw
