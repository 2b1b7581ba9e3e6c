#include "recon/data/range_word.h"

#include <cmath>

namespace envrecon {

std::string ToString(RangeUnits units) { return units == RangeUnits::kMillimetre ? "mm" : "cm"; }

std::optional<RangeUnits> ParseRangeUnits(const std::string& text) {
  if (text == "mm") return RangeUnits::kMillimetre;
  if (text == "cm") return RangeUnits::kCentimetre;
  return std::nullopt;
}

double MetresPerCount(RangeUnits units) { return units == RangeUnits::kMillimetre ? 0.001 : 0.01; }

DecodedRange DecodeRange(uint16_t word, RangeUnits units) {
  DecodedRange out;
  out.code = static_cast<uint16_t>(word & kRangeMask);
  out.field_a = (word & kFlagFieldA) != 0;
  out.field_b = (word & kFlagFieldB) != 0;
  out.dazzle = (word & kFlagDazzle) != 0;
  out.valid = out.code < kFirstErrorCode && out.code > 0;
  if (out.valid) out.range_m = out.code * MetresPerCount(units);
  return out;
}

uint16_t EncodeRangeWord(uint16_t value13, bool field_a, bool field_b, bool dazzle) {
  uint16_t w = static_cast<uint16_t>(value13 & kRangeMask);
  if (field_a) w = static_cast<uint16_t>(w | kFlagFieldA);
  if (field_b) w = static_cast<uint16_t>(w | kFlagFieldB);
  if (dazzle) w = static_cast<uint16_t>(w | kFlagDazzle);
  return w;
}

uint16_t QuantiseRange(double range_m, RangeUnits units) {
  if (!std::isfinite(range_m) || range_m < 0.0) return kCodeNoEcho;
  const double counts = std::round(range_m / MetresPerCount(units));
  if (counts > kMaxRangeCount) return kCodeOverRange;
  return static_cast<uint16_t>(counts);
}

}  // namespace envrecon
