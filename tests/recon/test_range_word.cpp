#include <gtest/gtest.h>
#include <cmath>

#include "recon/data/range_word.h"

namespace envrecon {
namespace {

TEST(RangeWord, DecodesTheRealFieldAFlaggedWord) {
  // 0x227A from the real 0xB0 frame in tests/data/sick: 634 mm with field A.
  const DecodedRange r = DecodeRange(0x227A, RangeUnits::kMillimetre);
  EXPECT_TRUE(r.valid);
  EXPECT_DOUBLE_EQ(r.range_m, 0.634);
  EXPECT_TRUE(r.field_a);
  EXPECT_FALSE(r.field_b);
  EXPECT_FALSE(r.dazzle);
}

TEST(RangeWord, RoundTripsEveryFlagCombinationInBothUnits) {
  for (RangeUnits u : {RangeUnits::kMillimetre, RangeUnits::kCentimetre})
    for (int flags = 0; flags < 8; ++flags)
      for (uint16_t v : {uint16_t{1}, uint16_t{634}, uint16_t{4095}, kMaxRangeCount}) {
        const uint16_t w = EncodeRangeWord(v, flags & 1, flags & 2, flags & 4);
        const DecodedRange r = DecodeRange(w, u);
        EXPECT_TRUE(r.valid);
        EXPECT_EQ(r.code, v);
        EXPECT_DOUBLE_EQ(r.range_m, v * MetresPerCount(u));
        EXPECT_EQ(r.field_a, bool(flags & 1));
        EXPECT_EQ(r.field_b, bool(flags & 2));
        EXPECT_EQ(r.dazzle, bool(flags & 4));
      }
}

TEST(RangeWord, ErrorCodesAreNotRanges) {
  for (uint16_t code : {kCodeOverRange, kCodeLowSignal, kCodeDazzled, kCodeNoEcho, uint16_t{0}}) {
    EXPECT_FALSE(DecodeRange(code, RangeUnits::kMillimetre).valid) << code;
    EXPECT_FALSE(DecodeRange(EncodeRangeWord(code, true, true, false), RangeUnits::kCentimetre).valid) << code;
  }
}

TEST(RangeWord, QuantisesToTheUnitAndCapsAtTheMaximum) {
  EXPECT_EQ(QuantiseRange(1.2344, RangeUnits::kMillimetre), 1234);
  EXPECT_EQ(QuantiseRange(1.2346, RangeUnits::kMillimetre), 1235);
  EXPECT_EQ(QuantiseRange(1.234, RangeUnits::kCentimetre), 123);
  EXPECT_EQ(QuantiseRange(8.182, RangeUnits::kMillimetre), 8182);
  EXPECT_EQ(QuantiseRange(8.1835, RangeUnits::kMillimetre), kCodeOverRange);
  EXPECT_EQ(QuantiseRange(81.82, RangeUnits::kCentimetre), 8182);
  EXPECT_EQ(QuantiseRange(90.0, RangeUnits::kCentimetre), kCodeOverRange);
  EXPECT_EQ(QuantiseRange(-1.0, RangeUnits::kMillimetre), kCodeNoEcho);
  EXPECT_EQ(QuantiseRange(std::nan(""), RangeUnits::kMillimetre), kCodeNoEcho);
}

}  // namespace
}  // namespace envrecon
