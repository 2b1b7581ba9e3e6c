#include "hw/cola.h"

#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numbers>

#include "recon/base/error.h"

namespace envrecon::hw {
namespace {

constexpr uint8_t kStx = 0x02, kEtx = 0x03;
constexpr double kDeg = std::numbers::pi / 180.0;

// CoLa-A fields: space-separated hexadecimal tokens (a leading + or - marks
// a signed decimal), strings length-prefixed.
class TextReader {
 public:
  TextReader(std::string_view s, size_t start, const std::string& where) : s_(s), where_(where), pos_(start) {}
  size_t Offset() const { return pos_; }
  [[noreturn]] void Fail(const std::string& what) const { throw InputError::AtByte(where_, static_cast<long long>(pos_), what); }

  std::string_view Token(const char* field) {
    while (pos_ < s_.size() && s_[pos_] == ' ') ++pos_;
    const size_t b = pos_;
    while (pos_ < s_.size() && s_[pos_] != ' ') ++pos_;
    if (b == pos_) {
      pos_ = b;
      Fail(std::string("ends before ") + field);
    }
    last_ = b;
    return s_.substr(b, pos_ - b);
  }
  uint64_t Unsigned(const char* field, uint64_t max) {
    const std::string_view t = Token(field);
    uint64_t v = 0;
    if (t[0] == '+') {
      if (!Digits(t.substr(1), 10, v)) FailAt(field, t);
    } else if (!Digits(t, 16, v)) {
      FailAt(field, t);
    }
    if (v > max) FailAt(field, t);
    return v;
  }
  uint8_t U8(const char* f) { return static_cast<uint8_t>(Unsigned(f, 0xFF)); }
  uint16_t U16(const char* f) { return static_cast<uint16_t>(Unsigned(f, 0xFFFF)); }
  uint32_t U32(const char* f) { return static_cast<uint32_t>(Unsigned(f, 0xFFFFFFFFu)); }
  int32_t I32(const char* f) {
    const std::string_view t = Token(f);
    uint64_t v = 0;
    if (t[0] == '+' || t[0] == '-') {
      if (!Digits(t.substr(1), 10, v) || v > 0x80000000ull) FailAt(f, t);
      return t[0] == '-' ? static_cast<int32_t>(-static_cast<int64_t>(v)) : static_cast<int32_t>(std::min<uint64_t>(v, 0x7FFFFFFF));
    }
    if (!Digits(t, 16, v) || v > 0xFFFFFFFFu) FailAt(f, t);
    return static_cast<int32_t>(static_cast<uint32_t>(v));
  }
  float F32(const char* f) { return std::bit_cast<float>(U32(f)); }
  std::string Name(const char* f) { return std::string(Token(f)); }
  void EventType() { Token("event type"); }
  // A length-prefixed string: the length token, one space, that many characters.
  std::string String(const char* f) {
    const size_t n = U16(f);
    if (pos_ >= s_.size() || s_[pos_] != ' ' || s_.size() - pos_ - 1 < n) Fail(std::string(f) + ": string shorter than its length");
    std::string out(s_.substr(pos_ + 1, n));
    pos_ += 1 + n;
    return out;
  }
  bool AtEnd() {
    while (pos_ < s_.size() && s_[pos_] == ' ') ++pos_;
    return pos_ == s_.size();
  }

 private:
  static bool Digits(std::string_view t, int base, uint64_t& v) {
    if (t.empty() || t.size() > 16) return false;
    v = 0;
    for (char c : t) {
      int d = -1;
      if (c >= '0' && c <= '9') d = c - '0';
      else if (base == 16 && c >= 'A' && c <= 'F') d = c - 'A' + 10;
      else if (base == 16 && c >= 'a' && c <= 'f') d = c - 'a' + 10;
      if (d < 0) return false;
      v = v * static_cast<uint64_t>(base) + static_cast<uint64_t>(d);
    }
    return true;
  }
  [[noreturn]] void FailAt(const char* field, std::string_view t) {
    pos_ = last_;
    Fail(std::string(field) + ": \"" + std::string(t.substr(0, 24)) + "\" is not a number in range");
  }
  std::string_view s_;
  const std::string& where_;
  size_t pos_ = 0, last_ = 0;
};

// CoLa-B fields: big-endian binary.
class BinaryReader {
 public:
  BinaryReader(std::span<const uint8_t> b, size_t start, const std::string& where) : b_(b), pos_(start), where_(where) {}
  size_t Offset() const { return pos_; }
  [[noreturn]] void Fail(const std::string& what) const { throw InputError::AtByte(where_, static_cast<long long>(pos_), what); }
  uint64_t Be(size_t n, const char* f) {
    if (b_.size() - pos_ < n) Fail(std::string("ends before ") + f);
    uint64_t v = 0;
    for (size_t i = 0; i < n; ++i) v = (v << 8) | b_[pos_ + i];
    pos_ += n;
    return v;
  }
  uint8_t U8(const char* f) { return static_cast<uint8_t>(Be(1, f)); }
  uint16_t U16(const char* f) { return static_cast<uint16_t>(Be(2, f)); }
  uint32_t U32(const char* f) { return static_cast<uint32_t>(Be(4, f)); }
  int32_t I32(const char* f) { return static_cast<int32_t>(static_cast<uint32_t>(Be(4, f))); }
  float F32(const char* f) { return std::bit_cast<float>(U32(f)); }
  std::string Name(const char* f) {
    if (b_.size() - pos_ < 5) Fail(std::string("ends before ") + f);
    std::string out(reinterpret_cast<const char*>(b_.data() + pos_), 5);
    pos_ += 5;
    return out;
  }
  void EventType() { Be(4, "event type"); }
  std::string String(const char* f) {
    const size_t n = U16(f);
    if (b_.size() - pos_ < n) Fail(std::string(f) + ": string shorter than its length");
    std::string out(reinterpret_cast<const char*>(b_.data() + pos_), n);
    pos_ += n;
    return out;
  }
  bool AtEnd() const { return pos_ == b_.size(); }

 private:
  std::span<const uint8_t> b_;
  size_t pos_;
  const std::string& where_;
};

// The LMDscandata fields after the command, in order (cola.h).
template <typename R>
ColaScanData ReadScanData(R& r) {
  ColaScanData d;
  DeviceScan& s = d.scan;
  if (r.U16("version number") != 1) r.Fail("LMDscandata version is not 1");
  r.U16("device number");
  d.serial_number = r.U32("serial number");
  r.U8("device status");
  s.status = r.U8("device status");
  d.telegram_counter = r.U16("telegram counter");
  s.counter = r.U16("scan counter");
  s.device_time_s = r.U32("time since start-up") * 1e-6;
  d.transmission_time_us = r.U32("time of transmission");
  r.U8("digital inputs"), r.U8("digital inputs");
  r.U8("digital outputs"), r.U8("digital outputs");
  r.U16("reserved word");
  s.frequency_hz = r.U32("scan frequency") / 100.0;
  r.U32("measurement frequency");
  const uint16_t encoders = r.U16("number of encoders");
  if (encoders > 3) r.Fail("more than 3 encoders");
  for (int e = 0; e < encoders; ++e) r.U32("encoder position"), r.U16("encoder speed");
  for (int bits : {16, 8}) {
    const uint16_t channels = r.U16(bits == 16 ? "number of 16-bit channels" : "number of 8-bit channels");
    if (channels > 8) r.Fail("more than 8 channels");
    for (int c = 0; c < channels; ++c) {
      std::string name = r.Name("channel name");
      while (!name.empty() && name.back() == '\0') name.pop_back();
      const float scale = r.F32("scale factor"), offset = r.F32("scale offset");
      const int32_t start = r.I32("start angle");
      const uint16_t step = r.U16("angular step");
      const uint16_t n = r.U16("number of values");
      const bool ranges = bits == 16 && d.channels.empty();
      if (ranges && (!std::isfinite(scale) || !std::isfinite(offset) || scale <= 0))
        r.Fail("channel " + name + ": scale factor is not a positive number");
      if (ranges) {
        s.start_angle_rad = start / 10000.0 * kDeg;
        s.step_rad = step / 10000.0 * kDeg;
        s.raw.resize(n);
        s.ranges_m.resize(n);
      }
      for (int i = 0; i < n; ++i) {
        const uint16_t v = bits == 16 ? r.U16("value") : r.U8("value");
        if (!ranges) continue;
        s.raw[i] = v;
        // A zero distance is the device's "no echo"; values are in mm x scale + offset.
        s.ranges_m[i] = v == 0 ? std::numeric_limits<double>::quiet_NaN() : (v * static_cast<double>(scale) + offset) * 1e-3;
      }
      d.channels.push_back(std::move(name));
    }
  }
  if (d.channels.empty() || s.raw.empty()) r.Fail("no 16-bit distance channel");
  if (r.U16("position flag")) {
    for (int i = 0; i < 6; ++i) r.F32("position");
    r.U8("rotation type");
  }
  if (r.U16("device name flag")) d.device_name = r.String("device name");
  if (r.U16("comment flag")) r.String("comment");
  if (r.U16("time flag")) {
    r.U16("year");
    for (int i = 0; i < 5; ++i) r.U8("date and time");
    r.U32("microseconds");
  }
  if (r.U16("event flag")) {
    r.EventType();
    r.U32("event encoder position"), r.U32("event time"), r.I32("event angle");
  }
  if (!r.AtEnd()) r.Fail("bytes after the last field");
  return d;
}

void ExpectCommand(std::string_view text, const std::string& where) {
  if (text.rfind("sRA LMDscandata ", 0) != 0 && text.rfind("sSN LMDscandata ", 0) != 0)
    throw InputError::AtByte(where, 0, "not an LMDscandata reply (expected \"sRA LMDscandata \" or \"sSN LMDscandata \")");
}

constexpr size_t kCommandLength = 16;  // "sRA LMDscandata "

std::string Hex(uint64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "%llX", static_cast<unsigned long long>(v));
  return buf;
}

}  // namespace

std::vector<uint8_t> BuildColaA(const std::string& command) {
  std::vector<uint8_t> f;
  f.reserve(command.size() + 2);
  f.push_back(kStx);
  f.insert(f.end(), command.begin(), command.end());
  f.push_back(kEtx);
  return f;
}

uint8_t ColaBChecksum(std::span<const uint8_t> payload) {
  uint8_t x = 0;
  for (uint8_t b : payload) x ^= b;
  return x;
}

std::vector<uint8_t> BuildColaB(std::span<const uint8_t> payload) {
  std::vector<uint8_t> f = {kStx, kStx, kStx, kStx};
  const uint32_t n = static_cast<uint32_t>(payload.size());
  for (int s = 24; s >= 0; s -= 8) f.push_back(static_cast<uint8_t>(n >> s));
  f.insert(f.end(), payload.begin(), payload.end());
  f.push_back(ColaBChecksum(payload));
  return f;
}

// ---- stream ----

void ColaStream::Feed(std::span<const uint8_t> bytes) { buf_.Append(bytes); }

void ColaStream::Drop(size_t n, bool skipped) {
  buf_.Consume(n);
  offset_ += n;
  if (skipped) stats_.skipped_bytes += n;
}

void ColaStream::GiveUpPartial() {
  if (!buf_.empty()) Drop(1, true);
}

std::optional<ColaStream::Telegram> ColaStream::Next() {
  while (!buf_.empty()) {
    if (buf_[0] != kStx) {
      size_t n = 1;
      while (n < buf_.size() && buf_[n] != kStx) ++n;
      Drop(n, true);
      continue;
    }
    if (flavour_ == ColaFlavour::kA) {
      // Up to ETX; a second STX first means the first frame broke off.
      size_t i = 1;
      for (; i < buf_.size() && buf_[i] != kEtx && buf_[i] != kStx && i <= max_; ++i) {}
      if (i > max_) {
        ++stats_.oversize;
        Drop(1, true);
        continue;
      }
      if (i == buf_.size()) return std::nullopt;
      if (buf_[i] == kStx) {
        Drop(i, true);
        continue;
      }
      const auto body = buf_.first(i).subspan(1);
      Telegram t{std::vector<uint8_t>(body.begin(), body.end()), offset_};
      ++stats_.telegrams;
      Drop(i + 1, false);
      return t;
    }
    if (buf_.size() < 8) return std::nullopt;
    if (buf_[1] != kStx || buf_[2] != kStx || buf_[3] != kStx) {
      Drop(1, true);
      continue;
    }
    const uint64_t n = (uint64_t{buf_[4]} << 24) | (uint64_t{buf_[5]} << 16) | (uint64_t{buf_[6]} << 8) | buf_[7];
    if (n == 0 || n > max_) {
      ++stats_.oversize;
      Drop(1, true);
      continue;
    }
    if (buf_.size() < n + 9) return std::nullopt;
    const auto payload = buf_.first(8 + n).subspan(8);
    if (ColaBChecksum(payload) != buf_[8 + n]) {
      ++stats_.bad_checksum;
      Drop(1, true);
      continue;
    }
    Telegram t{std::vector<uint8_t>(payload.begin(), payload.end()), offset_};
    ++stats_.telegrams;
    Drop(n + 9, false);
    return t;
  }
  return std::nullopt;
}

// ---- LMDscandata ----

ColaScanData ParseColaALmdScanData(std::string_view payload, const std::string& where) {
  ExpectCommand(payload, where);
  TextReader r(payload, kCommandLength, where);
  return ReadScanData(r);
}

ColaScanData ParseColaBLmdScanData(std::span<const uint8_t> payload, const std::string& where) {
  ExpectCommand(std::string_view(reinterpret_cast<const char*>(payload.data()), std::min<size_t>(payload.size(), kCommandLength)),
                where);
  BinaryReader r(payload, kCommandLength, where);
  return ReadScanData(r);
}

std::string BuildColaALmdScanData(const ColaScanSpec& s) {
  std::string t = std::string(s.polled ? "sRA" : "sSN") + " LMDscandata 1 1 " + Hex(s.serial_number) + " 0 0 " + Hex(s.telegram_counter) + " " +
                  Hex(s.scan_counter) + " " + Hex(s.time_since_start_us) + " " + Hex(s.transmission_time_us) +
                  " 0 0 0 0 0 " + Hex(s.frequency_centi_hz) + " A2 0 1 DIST1 3F800000 00000000 " +
                  Hex(static_cast<uint32_t>(s.start_angle_tenth_mdeg)) + " " + Hex(s.step_tenth_mdeg) + " " +
                  Hex(s.ranges_mm.size());
  for (uint16_t v : s.ranges_mm) t += " " + Hex(v);
  t += " 0 0";  // no 8-bit channels, no position
  t += s.device_name.empty() ? " 0" : " 1 " + Hex(s.device_name.size()) + " " + s.device_name;
  t += " 0 0 0";  // no comment, time or event
  return t;
}

std::vector<uint8_t> BuildColaBLmdScanData(const ColaScanSpec& s) {
  std::vector<uint8_t> b;
  const std::string cmd = s.polled ? "sRA LMDscandata " : "sSN LMDscandata ";
  b.insert(b.end(), cmd.begin(), cmd.end());
  auto be = [&](uint64_t v, int n) {
    for (int i = n - 1; i >= 0; --i) b.push_back(static_cast<uint8_t>(v >> (8 * i)));
  };
  be(1, 2), be(1, 2), be(s.serial_number, 4), be(0, 2), be(s.telegram_counter, 2), be(s.scan_counter, 2);
  be(s.time_since_start_us, 4), be(s.transmission_time_us, 4), be(0, 2), be(0, 2), be(0, 2);
  be(s.frequency_centi_hz, 4), be(0xA2, 4), be(0, 2), be(1, 2);
  const std::string name = "DIST1";
  b.insert(b.end(), name.begin(), name.end());
  be(std::bit_cast<uint32_t>(1.0f), 4), be(0, 4), be(static_cast<uint32_t>(s.start_angle_tenth_mdeg), 4);
  be(s.step_tenth_mdeg, 2), be(s.ranges_mm.size(), 2);
  for (uint16_t v : s.ranges_mm) be(v, 2);
  be(0, 2), be(0, 2);
  if (s.device_name.empty()) {
    be(0, 2);
  } else {
    be(1, 2), be(s.device_name.size(), 2);
    b.insert(b.end(), s.device_name.begin(), s.device_name.end());
  }
  be(0, 2), be(0, 2), be(0, 2);
  return b;
}

}  // namespace envrecon::hw
