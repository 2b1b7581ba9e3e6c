// SICK CoLa over TCP (LMS1xx, TiM, LMS5xx): CoLa-A (ASCII between STX 0x02
// and ETX 0x03) and CoLa-B (02 02 02 02, a 4-byte big-endian length, the
// payload, a 1-byte XOR of the payload), and the LMDscandata reply in both
// (pure functions, no I/O).
//
// Field layout of LMDscandata (facts from SICK's telegram listing for the
// LMS1xx/TiM5xx family, as the public drivers sick_scan_xd and osgar read
// it; checked against the real captures in tests/data/sick): version,
// device number, serial number, device status (2), telegram counter, scan
// counter, time since start-up [us], time of transmission [us], digital
// inputs (2), digital outputs (2), a reserved word, scan frequency
// [1/100 Hz], measurement frequency [100 Hz], encoders (count, then position
// and speed each), 16-bit channels (count, then per channel a 5-character
// name, scale factor and offset as IEEE float32, start angle [1/10000 deg,
// signed], step [1/10000 deg], value count, values), 8-bit channels (the same
// with byte values), position (flag + 7 fields), device name (flag + length-
// prefixed string, which may hold spaces), comment (flag + string), time
// (flag + 7 fields), event info (flag + 4 fields). CoLa-A writes numbers as
// hexadecimal tokens (signed ones may carry a sign), CoLa-B as big-endian
// binary.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "hw/byte_queue.h"
#include "hw/device_scan.h"

namespace envrecon::hw {

enum class ColaFlavour { kA, kB };

// A whole CoLa-A telegram: STX, the ASCII command, ETX.
std::vector<uint8_t> BuildColaA(const std::string& command);
// A whole CoLa-B telegram around a binary payload.
std::vector<uint8_t> BuildColaB(std::span<const uint8_t> payload);
uint8_t ColaBChecksum(std::span<const uint8_t> payload);

struct ColaStreamStats {
  uint64_t telegrams = 0;
  uint64_t bad_checksum = 0;   // CoLa-B frames whose XOR failed
  uint64_t oversize = 0;       // frames longer than the limit, dropped
  uint64_t skipped_bytes = 0;  // bytes between telegrams and in broken ones
};

// Finds CoLa telegrams in a byte stream in reads of any size; yields each
// telegram's payload (CoLa-A: the text between STX and ETX). Broken frames
// are counted and skipped; the search resumes one byte after their start.
class ColaStream {
 public:
  explicit ColaStream(ColaFlavour flavour, size_t max_payload = 1 << 20) : flavour_(flavour), max_(max_payload) {}
  void Feed(std::span<const uint8_t> bytes);
  struct Telegram {
    std::vector<uint8_t> payload;
    uint64_t offset = 0;  // stream offset of the frame's first byte
  };
  std::optional<Telegram> Next();
  size_t Pending() const { return buf_.size(); }
  // The line went quiet inside a frame: it was not one (see Lms2xxStream).
  void GiveUpPartial();
  const ColaStreamStats& stats() const { return stats_; }

 private:
  void Drop(size_t n, bool skipped);
  ColaFlavour flavour_;
  size_t max_;
  ByteQueue buf_;
  uint64_t offset_ = 0;
  ColaStreamStats stats_;
};

// Everything of an LMDscandata reply the drivers use, beside the scan itself.
struct ColaScanData {
  DeviceScan scan;                    // the first 16-bit channel (DIST1), ranges in metres
  uint32_t serial_number = 0;
  uint16_t telegram_counter = 0;
  uint32_t transmission_time_us = 0;
  std::vector<std::string> channels;  // every channel's name, 16-bit then 8-bit ("DIST1", "RSSI1", ...)
  std::string device_name;            // when sent
};

// Parses a CoLa-A LMDscandata reply ("sRA LMDscandata ..." or "sSN
// LMDscandata ...", the payload between STX and ETX). `where` names the
// source in errors; InputError names the token's byte offset.
ColaScanData ParseColaALmdScanData(std::string_view payload, const std::string& where = "CoLa-A LMDscandata");
// The same for a CoLa-B payload ("sRA LMDscandata " or "sSN LMDscandata " and binary fields).
ColaScanData ParseColaBLmdScanData(std::span<const uint8_t> payload, const std::string& where = "CoLa-B LMDscandata");

// What an emulated scanner sends: a LMDscandata payload with one DIST1
// channel of millimetre values (scale 1), as CoLa-A text or CoLa-B binary.
struct ColaScanSpec {
  uint32_t serial_number = 0x0119FD06;
  uint16_t telegram_counter = 0, scan_counter = 0;
  uint32_t time_since_start_us = 0, transmission_time_us = 0;
  uint32_t frequency_centi_hz = 1500;  // 15 Hz
  int32_t start_angle_tenth_mdeg = -450000;  // 1/10000 deg
  uint16_t step_tenth_mdeg = 3333;
  std::vector<uint16_t> ranges_mm;
  std::string device_name;           // empty: not sent
  bool polled = true;                // "sRA" (the answer to sRN LMDscandata) or "sSN" (a subscribed event)
};
std::string BuildColaALmdScanData(const ColaScanSpec& spec);
std::vector<uint8_t> BuildColaBLmdScanData(const ColaScanSpec& spec);

}  // namespace envrecon::hw
