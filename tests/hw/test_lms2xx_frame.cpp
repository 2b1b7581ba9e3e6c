#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <sstream>

#include "hw/lms2xx_frame.h"
#include "recon/data/range_word.h"
#include "tests/support/test_support.h"

namespace envrecon::hw {
namespace {

std::vector<uint8_t> Hex(const std::string& text) {
  std::istringstream in(text);
  std::vector<uint8_t> out;
  std::string tok;
  while (in >> tok) out.push_back(static_cast<uint8_t>(std::stoul(tok, nullptr, 16)));
  return out;
}

const std::string kData = ENVRECON_TEST_DATA "/sick/";

TEST(Lms2xxFrame, RealTelegramsCheckAndTheBadOneFails) {
  const auto j = nlohmann::json::parse(test::ReadFile(kData + "lms2xx_telegrams.json"));
  ASSERT_GE(j.size(), 10u);
  for (const auto& [name, hex] : j.items()) {
    const std::vector<uint8_t> frame = Hex(hex.get<std::string>());
    const bool bad = name.rfind("BAD", 0) == 0;
    EXPECT_EQ(Lms2xxFrameValid(frame), !bad) << name;
    if (bad) continue;
    // Rebuilding from address and payload gives the same bytes.
    const std::vector<uint8_t> payload(frame.begin() + 4, frame.end() - 2);
    EXPECT_EQ(BuildLms2xxFrame(frame[1], payload), frame) << name;
  }
}

TEST(Lms2xxFrame, RealMeasuredValuesFrameChecksAndDecodes) {
  const std::vector<uint8_t> f = Hex(test::ReadFile(kData + "lms2xx_b0_361_mm_frame.txt"));
  ASSERT_EQ(f.size(), 732u);
  EXPECT_TRUE(Lms2xxFrameValid(f));
  EXPECT_EQ(f[4], 0xB0);
  const uint16_t count_word = static_cast<uint16_t>(f[5] | (f[6] << 8));
  EXPECT_EQ(count_word & 0x3FF, 361);
  EXPECT_EQ(count_word >> 14, 1);  // mm
  int flagged = 0;
  for (int i = 0; i < 361; ++i) {
    const uint16_t w = static_cast<uint16_t>(f[7 + 2 * i] | (f[8 + 2 * i] << 8));
    const DecodedRange r = DecodeRange(w, RangeUnits::kMillimetre);
    flagged += r.field_a || r.field_b || r.dazzle;
    if (r.valid) {
      EXPECT_LT(r.range_m, 8.191);
    }
  }
  EXPECT_EQ(flagged, 89);  // the README's count of field-flagged values
  std::vector<uint8_t> corrupt = f;
  corrupt[100] ^= 0x01;
  EXPECT_FALSE(Lms2xxFrameValid(corrupt));
}

}  // namespace
}  // namespace envrecon::hw
