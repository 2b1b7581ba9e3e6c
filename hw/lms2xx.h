// SICK LMS2xx serial protocol: requests, the stream decoder that finds
// telegrams in a byte stream, and the replies the drivers read (pure
// functions, no I/O). The framing and CRC are in hw/lms2xx_frame.h.
//
// Sources (facts only): SICK "LMS200/211/221/291 Telegram Listing" as
// summarised by the public drivers sicktoolbox (SickLMS2xx) and Player's
// sicklms200: every request is answered by ACK 0x06 (or NAK 0x15) and then a
// reply whose command byte is the request's + 0x80; the last byte of a reply
// before the CRC is the device status; a telegram is at most 812 bytes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "hw/byte_queue.h"
#include "hw/device_scan.h"
#include "hw/lms2xx_frame.h"

namespace envrecon::hw {

inline constexpr size_t kLms2xxMaxTelegram = 812;  // bytes, STX to CRC
inline constexpr uint8_t kLms2xxHost = 0x00;       // address of requests to the (single) scanner

// ---- requests (each a whole telegram to the scanner) ----

// 0x20 operating modes (telegram listing, "change operating mode").
enum class Lms2xxMode : uint8_t {
  kInstallation = 0x00,      // needs the password (default "SICK_LMS")
  kContinuous = 0x24,        // continuous output of all measured values
  kStopContinuous = 0x25,    // back to output on request only
  kBaud38400 = 0x40,
  kBaud19200 = 0x41,
  kBaud9600 = 0x42,
  kBaud500000 = 0x48,
};
std::vector<uint8_t> Lms2xxSetMode(Lms2xxMode mode, const std::string& password = "SICK_LMS");
// The 0x20 baud-rate mode for a rate the LMS2xx supports; OptionError otherwise.
Lms2xxMode Lms2xxBaudMode(int baud);
std::vector<uint8_t> Lms2xxRequestScan();                  // 0x30 0x01: one scan, all values
std::vector<uint8_t> Lms2xxRequestStatus();                // 0x31
// 0x3B: angular range (100 or 180 deg) and resolution (0.25, 0.5 or 1 deg;
// 0.25 only with 100 deg). OptionError for another pair.
std::vector<uint8_t> Lms2xxSetVariant(int fov_deg, double resolution_deg);
std::vector<uint8_t> Lms2xxReadConfig();                   // 0x74
std::vector<uint8_t> Lms2xxWriteConfig(std::span<const uint8_t> block);  // 0x77 and the configuration block

// ---- the stream decoder ----

// One thing found in the stream: a telegram that checks, or a bare ACK/NAK.
struct Lms2xxEvent {
  enum class Kind { kTelegram, kAcknowledge, kRefusal } kind = Kind::kTelegram;  // ACK 0x06, NAK 0x15
  std::vector<uint8_t> telegram;  // whole, STX to CRC, when kTelegram
  uint64_t offset = 0;            // stream offset of its first byte
};

struct Lms2xxStreamStats {
  uint64_t telegrams = 0, acks = 0, naks = 0;
  uint64_t bad_crc = 0;        // a header that looked like a telegram but whose CRC failed
  uint64_t skipped_bytes = 0;  // bytes that belonged to nothing (garbage, broken telegrams)
};

// Finds telegrams in bytes as they arrive, in reads of any size: bytes between
// telegrams are skipped; an STX whose length is impossible or whose CRC fails
// is skipped and the search resumes at the next byte, so a telegram that
// starts inside garbage (or inside a broken one) is still found.
class Lms2xxStream {
 public:
  void Feed(std::span<const uint8_t> bytes);
  // The next event, or nothing until more bytes come.
  std::optional<Lms2xxEvent> Next();
  // Bytes held that may still start a telegram (at most one telegram's worth).
  size_t Pending() const { return buf_.size(); }
  // The line went quiet with a partial telegram held (a driver's inter-byte
  // timeout): it was not one. Skips its first byte so Next() searches on
  // from the byte after it.
  void GiveUpPartial() {
    if (!buf_.empty()) Drop(1, true);
  }
  const Lms2xxStreamStats& stats() const { return stats_; }

 private:
  void Drop(size_t n, bool skipped);
  ByteQueue buf_;
  uint64_t offset_ = 0;  // stream offset of buf_[0]
  Lms2xxStreamStats stats_;
};

// ---- replies ----

// Parts of a telegram that checks: address, command, data (between the
// command and the status byte) and status. InputError when it does not check.
struct Lms2xxReply {
  uint8_t address = 0;
  uint8_t command = 0;
  std::vector<uint8_t> data;
  uint8_t status = 0;
};
Lms2xxReply ParseLms2xxReply(std::span<const uint8_t> telegram);

// The status byte (telegram listing): bits 0-2 the device's state, bit 6
// implausible measured values, bit 7 pollution.
struct Lms2xxStatus {
  int severity = 0;  // 0 no error, 1 information, 2 warning, 3 error, 4 fatal error
  bool implausible = false;
  bool pollution = false;
  std::string Describe() const;
};
Lms2xxStatus DecodeLms2xxStatus(uint8_t status);

// Measuring modes of the configuration (byte 6 of the 0x77 block; sicktoolbox
// SickLMS2xx::sick_lms_2xx_measuring_mode_t): how many low bits of a measured
// value are range; the bits above are flags (fields, reflector levels), never range.
enum class Lms2xxMeasuringMode : uint8_t {
  k8mFieldsABDazzle = 0x00,
  k8mReflector8Levels = 0x01,
  k8mFieldsABC = 0x02,
  k16mReflector4Levels = 0x03,
  k16mFieldsAB = 0x04,
  k32mReflector2Levels = 0x05,
  k32mFieldA = 0x06,
  k32mImmediate = 0x0F,
  kReflectivity = 0x3F,
};
uint16_t Lms2xxRangeMask(Lms2xxMeasuringMode mode);  // 0x1FFF, 0x3FFF, 0x7FFF or 0xFFFF
std::optional<Lms2xxMeasuringMode> ParseLms2xxMeasuringMode(uint8_t byte);

// The scan's geometry when the scanner is not asked for it: the angular range
// set by 0x3B. 0 infers it from the number of values (181 or 361: 180 deg;
// 101, 201 or 401: 100 deg).
struct Lms2xxVariant {
  int fov_deg = 0;
};

// The 0xB0 measured-values reply: the count word (bits 0-9 number of values,
// bits 11-12 partial-scan index, bits 14-15 units: 00 cm, 01 mm), the values
// (little-endian words) masked by the measuring mode, and the status byte.
// Angles: value 0 at -fov/2 (the scanner's right), counter-clockwise; a
// partial scan k of an interlaced sweep starts k x 0.25 deg later.
// InputError naming the byte for a reply that is not one.
DeviceScan DecodeLms2xxMeasuredValues(std::span<const uint8_t> telegram, Lms2xxMeasuringMode mode,
                                      Lms2xxVariant variant = {});

// Builds the 0xB0 reply the scanner would send (the emulator's side and the
// tests'): words as given, `mm` units or cm, partial-scan index 0..3.
std::vector<uint8_t> BuildLms2xxMeasuredValues(std::span<const uint16_t> words, bool mm, int partial_index = 0,
                                               uint8_t status = 0x10, uint8_t address = 0x80);

}  // namespace envrecon::hw
