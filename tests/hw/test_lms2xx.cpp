#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>

#include "hw/lms2xx.h"
#include "recon/base/error.h"
#include "tests/hw/hw_test_data.h"

namespace envrecon::hw {
namespace {

using test::Hex;

constexpr double kDeg = std::numbers::pi / 180.0;

TEST(Lms2xx, RequestsAreTheRealTelegrams) {
  const auto j = nlohmann::json::parse(envrecon::test::ReadFile(test::kSickData + "lms2xx_telegrams.json"));
  auto real = [&](const char* name) { return Hex(j.at(name).get<std::string>()); };
  EXPECT_EQ(Lms2xxRequestStatus(), real("status_31"));
  EXPECT_EQ(Lms2xxSetMode(Lms2xxMode::kContinuous), real("start_cont_2024"));
  EXPECT_EQ(Lms2xxSetMode(Lms2xxMode::kStopContinuous), real("stop_cont_2025"));
  EXPECT_EQ(Lms2xxSetMode(Lms2xxBaudMode(9600)), real("baud9600_2042"));
  EXPECT_EQ(Lms2xxSetMode(Lms2xxBaudMode(19200)), real("baud19200_2041"));
  EXPECT_EQ(Lms2xxSetMode(Lms2xxBaudMode(38400)), real("baud38400_2040"));
  EXPECT_EQ(Lms2xxSetMode(Lms2xxBaudMode(500000)), real("baud500k_2048"));
  EXPECT_EQ(Lms2xxRequestScan(), real("one_scan_3001"));
  EXPECT_EQ(Lms2xxReadConfig(), real("read_config_74"));
  EXPECT_EQ(Lms2xxSetVariant(180, 0.5), real("variant_180_0.5"));
  EXPECT_EQ(Lms2xxSetVariant(180, 1.0), real("variant_180_1"));
  EXPECT_EQ(Lms2xxSetVariant(100, 1.0), real("variant_100_1"));
  EXPECT_EQ(Lms2xxSetVariant(100, 0.25), real("variant_100_0.25"));
  EXPECT_EQ(Lms2xxSetMode(Lms2xxMode::kInstallation, "SICK_LMS"), real("install_mode_SICK_LMS"));
  EXPECT_NE(Lms2xxSetMode(Lms2xxMode::kInstallation, "SICK_LMS"), real("BAD_published_install_mode"));
  // Replies to a mode change, read back.
  const Lms2xxReply a0 = ParseLms2xxReply(real("reply_A0_ok_addr81"));
  EXPECT_EQ(a0.address, 0x81);
  EXPECT_EQ(a0.command, 0xA0);
  ASSERT_EQ(a0.data.size(), 1u);
  EXPECT_EQ(a0.data[0], 0x00);  // mode change accepted
  EXPECT_EQ(a0.status, 0x10);
  EXPECT_THROW(ParseLms2xxReply(real("BAD_published_install_mode")), InputError);
  // Combinations the scanner does not have are refused.
  EXPECT_THROW(Lms2xxSetVariant(180, 0.25), OptionError);
  EXPECT_THROW(Lms2xxBaudMode(115200), OptionError);
  EXPECT_THROW(Lms2xxSetMode(Lms2xxMode::kInstallation, "short"), OptionError);
  const std::vector<uint8_t> block(32, 0x00);
  const std::vector<uint8_t> w = Lms2xxWriteConfig(block);
  EXPECT_TRUE(Lms2xxFrameValid(w));
  EXPECT_EQ(w[4], 0x77);
  EXPECT_EQ(w.size(), 32u + 7u);
}

TEST(Lms2xx, TheRealMeasuredValuesKeepTheirFlagsOutOfTheRange) {
  const std::vector<uint8_t> f = test::RealMeasuredValues();
  const DeviceScan s = DecodeLms2xxMeasuredValues(f, Lms2xxMeasuringMode::k8mFieldsABDazzle);
  ASSERT_EQ(s.ranges_m.size(), 361u);
  EXPECT_NEAR(s.start_angle_rad, -90 * kDeg, 1e-12);
  EXPECT_NEAR(s.step_rad, 0.5 * kDeg, 1e-12);
  EXPECT_EQ(s.status, 0x10);
  int flagged = 0, ranges = 0;
  for (size_t i = 0; i < 361; ++i) {
    const uint16_t w = static_cast<uint16_t>(f[7 + 2 * i] | (f[8 + 2 * i] << 8));
    EXPECT_EQ(s.raw[i], w);
    flagged += (w & 0xE000) != 0;
    if (std::isnan(s.ranges_m[i])) continue;
    ++ranges;
    EXPECT_DOUBLE_EQ(s.ranges_m[i], (w & 0x1FFF) * 0.001);  // mm, flags masked off
    EXPECT_LT(s.ranges_m[i], 8.183);
  }
  EXPECT_EQ(flagged, 89);
  EXPECT_GT(ranges, 300);
  // The README's example word 7A 22: 634 mm with the field-A bit; read in a
  // 16 m mode the same bit is range (8192 + 634 mm): the mode decides.
  size_t k = 0;
  while (k < 361 && s.raw[k] != 0x227A) ++k;
  ASSERT_LT(k, 361u);
  EXPECT_DOUBLE_EQ(s.ranges_m[k], 0.634);
  const DeviceScan s16 = DecodeLms2xxMeasuredValues(f, Lms2xxMeasuringMode::k16mFieldsAB);
  EXPECT_DOUBLE_EQ(s16.ranges_m[k], 8.826);
  EXPECT_EQ(Lms2xxRangeMask(Lms2xxMeasuringMode::k32mImmediate), 0x7FFF);
  EXPECT_EQ(DecodeLms2xxStatus(0x10).severity, 0);
  EXPECT_EQ(DecodeLms2xxStatus(0x83).Describe(), "error, pollution");
}

TEST(Lms2xx, MeasuredValuesRoundTripAndBrokenRepliesNameTheByte) {
  std::vector<uint16_t> words(181);
  for (size_t i = 0; i < words.size(); ++i) words[i] = static_cast<uint16_t>(100 + 7 * i);
  words[5] = 0x1FFF;  // no echo
  const std::vector<uint8_t> t = BuildLms2xxMeasuredValues(words, false, 2);
  const DeviceScan s = DecodeLms2xxMeasuredValues(t, Lms2xxMeasuringMode::k8mFieldsABDazzle);
  ASSERT_EQ(s.raw, words);
  EXPECT_NEAR(s.step_rad, 1.0 * kDeg, 1e-12);                 // 181 values over 180 deg
  EXPECT_NEAR(s.start_angle_rad, (-90 + 0.5) * kDeg, 1e-12);  // partial scan 2 of an interlaced sweep
  EXPECT_DOUBLE_EQ(s.ranges_m[0], 1.00);                        // cm
  EXPECT_TRUE(std::isnan(s.ranges_m[5]));
  // A count word that disagrees with the telegram's length.
  std::vector<uint8_t> p(t.begin() + 4, t.end() - 2);
  p[1] = static_cast<uint8_t>(p[1] + 1);
  envrecon::test::ExpectInputError([&] { DecodeLms2xxMeasuredValues(BuildLms2xxFrame(0x80, p), Lms2xxMeasuringMode::k8mFieldsABDazzle); },
                                   "byte 5");
  // 50 values fit no variant unless the angular range is given.
  const std::vector<uint8_t> odd = BuildLms2xxMeasuredValues(std::vector<uint16_t>(50, 300), true);
  EXPECT_THROW(DecodeLms2xxMeasuredValues(odd, Lms2xxMeasuringMode::k8mFieldsABDazzle), InputError);
  EXPECT_NEAR(DecodeLms2xxMeasuredValues(odd, Lms2xxMeasuringMode::k8mFieldsABDazzle, {100}).step_rad, 100.0 / 49 * kDeg, 1e-12);
  // Not a 0xB0 reply.
  EXPECT_THROW(DecodeLms2xxMeasuredValues(Lms2xxRequestScan(), Lms2xxMeasuringMode::k8mFieldsABDazzle), InputError);
}

// Feeds `bytes` in reads of random size, collecting every event.
std::vector<Lms2xxEvent> Drain(Lms2xxStream& st, const std::vector<uint8_t>& bytes, std::mt19937& rng) {
  std::vector<Lms2xxEvent> out;
  size_t at = 0;
  while (at < bytes.size()) {
    const size_t n = std::min(bytes.size() - at, size_t{1} + rng() % 97);
    st.Feed(std::span(bytes).subspan(at, n));
    at += n;
    while (auto e = st.Next()) out.push_back(std::move(*e));
  }
  return out;
}

TEST(Lms2xxStream, FindsTelegramsAcrossSplitReadsGarbageAndBadCrcs) {
  const std::vector<uint8_t> real = test::RealMeasuredValues();
  std::vector<uint8_t> stream = {0x13, 0x02, 0x02, 0xFF, 0xFF};  // garbage, with false STXs
  stream.push_back(kAck);
  stream.insert(stream.end(), real.begin(), real.end());
  std::vector<uint8_t> broken = real;
  broken[300] ^= 0x40;
  stream.insert(stream.end(), broken.begin(), broken.end());  // fails its CRC
  stream.insert(stream.end(), {0x02, 0x80, 0xC0, 0x02});      // a false header claiming 706 bytes...
  stream.insert(stream.end(), real.begin(), real.end());      // ...swallowing a good telegram, which is still found
  stream.push_back(kNak);
  std::mt19937 rng(7);
  Lms2xxStream st;
  const std::vector<Lms2xxEvent> ev = Drain(st, stream, rng);
  int telegrams = 0;
  for (const auto& e : ev) {
    if (e.kind != Lms2xxEvent::Kind::kTelegram) continue;
    ++telegrams;
    EXPECT_EQ(e.telegram, real);
  }
  EXPECT_EQ(telegrams, 2);
  EXPECT_GE(st.stats().bad_crc, 2u);  // the broken copy and the false header (and any false STX inside them)
  EXPECT_EQ(ev.front().kind, Lms2xxEvent::Kind::kAcknowledge);
  EXPECT_EQ(ev.front().offset, 5u);
  EXPECT_EQ(ev.back().kind, Lms2xxEvent::Kind::kRefusal);
  EXPECT_EQ(st.Pending(), 0u);
}

TEST(Lms2xxStream, OnePercentCorruptedBytesLoseOnlyTheHitTelegrams) {
  std::mt19937 rng(11);
  std::vector<std::vector<uint8_t>> sent;
  std::vector<uint8_t> stream;
  std::vector<bool> hit;
  for (int k = 0; k < 300; ++k) {
    std::vector<uint16_t> words(361);
    for (auto& w : words) w = static_cast<uint16_t>(rng() % 8000);
    sent.push_back(BuildLms2xxMeasuredValues(words, true));
    std::vector<uint8_t> t = sent.back();
    bool h = false;
    for (auto& b : t)
      if (rng() % 100 == 0) b = static_cast<uint8_t>(b ^ (1 + rng() % 255)), h = true;
    hit.push_back(h);
    stream.push_back(kAck);
    stream.insert(stream.end(), t.begin(), t.end());
  }
  Lms2xxStream st;
  const std::vector<Lms2xxEvent> ev = Drain(st, stream, rng);
  std::vector<std::vector<uint8_t>> got;
  for (const auto& e : ev)
    if (e.kind == Lms2xxEvent::Kind::kTelegram) got.push_back(e.telegram);
  // Every telegram that came through untouched is found, in order, and
  // nothing else: no corrupted one passes as a telegram.
  std::vector<std::vector<uint8_t>> want;
  for (size_t k = 0; k < sent.size(); ++k)
    if (!hit[k]) want.push_back(sent[k]);
  EXPECT_GT(sent.size() - want.size(), 200u);  // most 732-byte telegrams take a hit at 1%
  EXPECT_EQ(got, want);
}

}  // namespace
}  // namespace envrecon::hw
