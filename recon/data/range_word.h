// The SICK LMS2xx measured-value word: a 13-bit range and 3 flag bits.
//
// In the LMS2xx measuring modes with 8 m (mm units) or 80 m (cm units) range,
// bits 0-12 carry the range and bits 13-15 the flags: field A, field B and
// dazzle (SICK LMS2xx telegram listing, "measured value" word; the layout of
// the 0xB0 reply checked against the real frame in tests/data/sick, where
// 0x227A = 634 mm with the field-A bit). Values from 0x1FF7 (8183) up are not
// ranges but the device's error codes.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace envrecon {

enum class RangeUnits { kMillimetre, kCentimetre };

std::string ToString(RangeUnits units);        // "mm" or "cm"
std::optional<RangeUnits> ParseRangeUnits(const std::string& text);

// Metres per count of the 13-bit range value.
double MetresPerCount(RangeUnits units);

inline constexpr uint16_t kRangeMask = 0x1FFF;    // bits 0-12
inline constexpr uint16_t kFlagFieldA = 1u << 13;
inline constexpr uint16_t kFlagFieldB = 1u << 14;
inline constexpr uint16_t kFlagDazzle = 1u << 15;

// Reserved 13-bit values (LMS2xx telegram listing, error codes of the measured
// value in 8 m / 80 m modes). Everything below kFirstErrorCode is a range.
inline constexpr uint16_t kFirstErrorCode = 8183;  // 0x1FF7: measured value > maximum
inline constexpr uint16_t kCodeOverRange = 8183;
inline constexpr uint16_t kCodeLowSignal = 8187;   // signal-to-noise ratio too small
inline constexpr uint16_t kCodeDazzled = 8190;
inline constexpr uint16_t kCodeNoEcho = 8191;      // 0x1FFF: no valid echo

// Largest range (in counts) that is a measurement: 8182.
inline constexpr uint16_t kMaxRangeCount = kFirstErrorCode - 1;

struct DecodedRange {
  bool valid = false;        // a measured range, not an error code
  double range_m = 0.0;      // metres when valid
  uint16_t code = 0;         // the 13-bit value (range count or error code)
  bool field_a = false;
  bool field_b = false;
  bool dazzle = false;
};

DecodedRange DecodeRange(uint16_t word, RangeUnits units);

// Builds a word from a range count (<= kMaxRangeCount) or an error code, and flags.
uint16_t EncodeRangeWord(uint16_t value13, bool field_a, bool field_b, bool dazzle);

// Quantises a range in metres to the device's counts (round to nearest);
// returns kCodeOverRange if it exceeds the measurable maximum.
uint16_t QuantiseRange(double range_m, RangeUnits units);

}  // namespace envrecon
