#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "hw/capture.h"
#include "hw/cola.h"
#include "recon/base/error.h"
#include "tests/hw/hw_test_data.h"

namespace envrecon::hw {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

TEST(Cola, TheRealPcapngCaptureHoldsSixteenColaBScans) {
  const std::vector<uint8_t> file = test::ReadBytes("cola_b_lmdscandata.pcapng");
  const std::vector<TcpStream> streams = ReadPcapngTcpStreams(file, "cola_b_lmdscandata.pcapng");
  const TcpStream* scanner = nullptr;
  for (const auto& s : streams)
    if (s.from == "192.168.0.1:2112") scanner = &s;
  ASSERT_NE(scanner, nullptr);
  EXPECT_EQ(scanner->missing_bytes, 0u);
  EXPECT_EQ(GuessCaptureProtocol(scanner->bytes), CaptureProtocol::kColaB);
  ColaStream st(ColaFlavour::kB);
  st.Feed(scanner->bytes);
  int n = 0;
  uint16_t last_counter = 0;
  while (auto t = st.Next()) {
    const ColaScanData d = ParseColaBLmdScanData(t->payload);
    ASSERT_EQ(d.scan.ranges_m.size(), 811u);
    EXPECT_NEAR(d.scan.start_angle_rad, -45 * kDeg, 1e-12);
    EXPECT_NEAR(d.scan.step_rad, 0.3333 * kDeg, 1e-12);
    EXPECT_DOUBLE_EQ(d.scan.frequency_hz, 15.0);
    EXPECT_EQ(d.serial_number, 0x0119FD06u);
    EXPECT_EQ(d.channels.front(), "DIST1");
    if (n == 0) {
      EXPECT_EQ(d.scan.counter, 0xAFB5u);
      EXPECT_NEAR(*d.scan.device_time_s, 0xB3A805E3 * 1e-6, 1e-9);
    } else {
      EXPECT_EQ(d.scan.counter, last_counter + 1u);  // no scan lost in the capture
    }
    last_counter = static_cast<uint16_t>(d.scan.counter);
    // A TiM's ranges indoors: metres, a few invalid zeros.
    int valid = 0;
    for (double r : d.scan.ranges_m) valid += std::isfinite(r) && r > 0.01 && r < 30.0;
    EXPECT_GT(valid, 400);
    ++n;
  }
  EXPECT_EQ(n, 16);
  EXPECT_EQ(st.stats().skipped_bytes, 0u);
  EXPECT_EQ(st.Pending(), 0u);
  // The same through the capture decoder.
  const CaptureReport rep = DecodeCapture(scanner->bytes, CaptureProtocol::kColaB);
  EXPECT_EQ(rep.scans.size(), 16u);
  EXPECT_EQ(rep.bad_frames, 0u);
}

TEST(Cola, CorruptedColaBFramesAreCountedAndTheRestSurvive) {
  const std::vector<uint8_t> file = test::ReadBytes("cola_b_lmdscandata.pcapng");
  std::vector<uint8_t> bytes;
  for (const auto& s : ReadPcapngTcpStreams(file, "capture"))
    if (s.from == "192.168.0.1:2112") bytes = s.bytes;
  ASSERT_FALSE(bytes.empty());
  bytes[5000] ^= 0x10;  // inside the second frame's values: its XOR fails
  ASSERT_EQ(bytes.size(), 16u * 3374u);  // sixteen frames of 3374 bytes
  bytes.insert(bytes.begin() + 5 * 3374, {0x02, 0x02, 0x02, 0x02, 0x7F, 0xFF, 0xFF, 0xFF});  // between frames: an absurd length
  const CaptureReport rep = DecodeCapture(bytes, CaptureProtocol::kColaB);
  EXPECT_EQ(rep.scans.size(), 15u);
  EXPECT_GE(rep.bad_frames, 2u);
}

TEST(Cola, TheRealTim571ColaAReplyParsesWithItsSpacedDeviceName) {
  // The file is hard-wrapped mid-token in places: its header (the first two
  // lines) and its tail are reliable, the values between are not. Rebuild the
  // reply from those, with values of our own, and parse it.
  const std::string text = envrecon::test::ReadFile(test::kSickData + "cola_a_tim571_lmdscandata.txt");
  const size_t line2 = text.find('\n'), line3 = text.find('\n', line2 + 1);
  std::string header = text.substr(0, line2) + " " + text.substr(line2 + 1, line3 - line2 - 1);
  std::istringstream toks(header);
  std::vector<std::string> t;
  for (std::string s; toks >> s;) t.push_back(s);
  ASSERT_GE(t.size(), 27u);
  ASSERT_EQ(t[25], "32B");  // 811 values: the header ends with the count
  header.clear();
  for (size_t i = 0; i < 26; ++i) header += t[i] + " ";
  std::string joined;
  for (char c : text) joined += c == '\n' ? "" : std::string(1, c);
  const size_t tail_at = joined.rfind(" 0 0 1 B not defined 0 0 0");
  ASSERT_NE(tail_at, std::string::npos);
  std::string payload = header.substr(0, header.size() - 1);
  for (int i = 0; i < 811; ++i) {
    char buf[8];
    std::snprintf(buf, sizeof buf, " %X", 500 + i);
    payload += buf;
  }
  payload += joined.substr(tail_at);
  while (!payload.empty() && (payload.back() == '\r' || payload.back() == ' ')) payload.pop_back();
  const ColaScanData d = ParseColaALmdScanData(payload);
  EXPECT_EQ(d.device_name, "not defined");
  EXPECT_EQ(d.serial_number, 0x10A719Eu);
  EXPECT_EQ(d.telegram_counter, 0x20F9);
  EXPECT_EQ(d.scan.counter, 0x20FBu);
  EXPECT_NEAR(*d.scan.device_time_s, 0x26C0C24A * 1e-6, 1e-9);
  EXPECT_DOUBLE_EQ(d.scan.frequency_hz, 15.0);
  EXPECT_NEAR(d.scan.start_angle_rad, -45 * kDeg, 1e-12);
  EXPECT_NEAR(d.scan.step_rad, 0.3333 * kDeg, 1e-12);
  ASSERT_EQ(d.scan.ranges_m.size(), 811u);
  EXPECT_DOUBLE_EQ(d.scan.ranges_m[0], 0.5);
  EXPECT_DOUBLE_EQ(d.scan.ranges_m[810], 1.31);
  // Framed and found in a stream with the ASCII reply split anywhere.
  ColaStream st(ColaFlavour::kA);
  std::vector<uint8_t> framed = BuildColaA(payload);
  std::vector<uint8_t> stream = {'x', 0x03};
  stream.insert(stream.end(), framed.begin(), framed.end());
  for (size_t i = 0; i < stream.size(); i += 13) st.Feed(std::span(stream).subspan(i, std::min<size_t>(13, stream.size() - i)));
  auto got = st.Next();
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(std::string(got->payload.begin(), got->payload.end()), payload);
  EXPECT_EQ(got->offset, 2u);
  // The file as it stands, its values mangled by the wrapping, is refused
  // with a byte offset rather than read wrong.
  EXPECT_THROW(ParseColaALmdScanData(joined), InputError);
}

TEST(Cola, EmulatorRepliesReadBackInBothFlavours) {
  ColaScanSpec spec;
  spec.scan_counter = 77;
  spec.ranges_mm = {0, 1000, 2500, 65535};
  spec.device_name = "tilt bench";
  for (bool binary : {false, true}) {
    const ColaScanData d = binary ? ParseColaBLmdScanData(BuildColaBLmdScanData(spec)) : ParseColaALmdScanData(BuildColaALmdScanData(spec));
    EXPECT_EQ(d.scan.counter, 77u);
    ASSERT_EQ(d.scan.ranges_m.size(), 4u);
    EXPECT_TRUE(std::isnan(d.scan.ranges_m[0]));  // 0: no echo
    EXPECT_DOUBLE_EQ(d.scan.ranges_m[2], 2.5);
    EXPECT_DOUBLE_EQ(d.scan.ranges_m[3], 65.535);
    EXPECT_EQ(d.device_name, "tilt bench");
  }
  // Truncations anywhere fail with an InputError, never read past the end.
  const std::vector<uint8_t> b = BuildColaBLmdScanData(spec);
  for (size_t n = 0; n < b.size(); ++n) {
    EXPECT_THROW(ParseColaBLmdScanData(std::span(b).first(n)), InputError) << n;
  }
  const std::string a = BuildColaALmdScanData(spec);
  for (size_t n = 0; n + 1 < a.size(); ++n) {
    if (a[n] != ' ') continue;
    EXPECT_THROW(ParseColaALmdScanData(a.substr(0, n)), InputError) << n;
  }
}

// The real capture's scanner stream put into classic pcap records (what
// `tcpdump -w` writes), in segments of at most 1448 bytes: Ethernet, IPv4,
// TCP headers (pcap-savefile(5); RFC 791, 793).
std::vector<uint8_t> ClassicPcap(const std::vector<uint8_t>& stream, bool big_endian, bool nanoseconds) {
  std::vector<uint8_t> out;
  auto u32 = [&](uint32_t v) {
    for (int k = 0; k < 4; ++k) out.push_back(static_cast<uint8_t>(big_endian ? v >> (24 - 8 * k) : v >> (8 * k)));
  };
  auto u16 = [&](uint16_t v) {
    for (int k = 0; k < 2; ++k) out.push_back(static_cast<uint8_t>(big_endian ? v >> (8 - 8 * k) : v >> (8 * k)));
  };
  u32(nanoseconds ? 0xA1B23C4D : 0xA1B2C3D4), u16(2), u16(4), u32(0), u32(0), u32(65535), u32(1);  // LINKTYPE_ETHERNET
  uint32_t seq = 1000;
  for (size_t at = 0; at < stream.size(); at += 1448) {
    const size_t n = std::min<size_t>(1448, stream.size() - at);
    std::vector<uint8_t> f(14 + 20 + 20 + n, 0);
    f[12] = 0x08, f[13] = 0x00;                                                           // IPv4
    f[14] = 0x45, f[16] = static_cast<uint8_t>((40 + n) >> 8), f[17] = static_cast<uint8_t>(40 + n), f[23] = 6;  // TCP
    const uint8_t src[4] = {192, 168, 0, 1}, dst[4] = {192, 168, 0, 2};
    std::copy(src, src + 4, f.begin() + 26), std::copy(dst, dst + 4, f.begin() + 30);
    f[34] = 2112 >> 8, f[35] = 2112 & 0xFF, f[36] = 0xC3, f[37] = 0x50;                   // ports 2112 -> 50000
    for (int k = 0; k < 4; ++k) f[38 + k] = static_cast<uint8_t>(seq >> (24 - 8 * k));
    f[46] = 5 << 4;                                                                       // data offset: 20 bytes
    std::copy(stream.begin() + static_cast<std::ptrdiff_t>(at), stream.begin() + static_cast<std::ptrdiff_t>(at + n), f.begin() + 54);
    u32(static_cast<uint32_t>(1700000000 + at / 1448)), u32(nanoseconds ? 500000000 : 500000);
    u32(static_cast<uint32_t>(f.size())), u32(static_cast<uint32_t>(f.size()));
    out.insert(out.end(), f.begin(), f.end());
    seq += static_cast<uint32_t>(n);
  }
  return out;
}

TEST(Capture, ClassicPcapInEitherByteOrderGivesTheSameStream) {
  const std::vector<uint8_t> file = test::ReadBytes("cola_b_lmdscandata.pcapng");
  std::vector<uint8_t> scanner;
  for (const auto& s : ReadPcapngTcpStreams(file, "capture"))
    if (s.from == "192.168.0.1:2112") scanner = s.bytes;
  ASSERT_FALSE(scanner.empty());
  for (const bool big : {false, true})
    for (const bool nano : {false, true}) {
      const std::vector<uint8_t> pcap = ClassicPcap(scanner, big, nano);
      ASSERT_TRUE(LooksLikePcap(pcap));
      EXPECT_FALSE(LooksLikePcapng(pcap));
      const std::vector<TcpStream> streams = ReadPcapTcpStreams(pcap, "capture.pcap");
      ASSERT_EQ(streams.size(), 1u);
      EXPECT_EQ(streams[0].from, "192.168.0.1:2112");
      EXPECT_EQ(streams[0].bytes, scanner);
      EXPECT_EQ(streams[0].missing_bytes, 0u);
      EXPECT_NEAR(streams[0].first_time_s, 1700000000.5, 1e-6);
      // As `envrecon decode` reads it: the sixteen scans.
      const CaptureFile decoded = DecodeCaptureFile(pcap, "capture.pcap", std::nullopt);
      EXPECT_EQ(decoded.container, "pcap");
      ASSERT_EQ(decoded.sources.size(), 1u);
      EXPECT_EQ(decoded.sources[0].report.scans.size(), 16u);
    }
}

TEST(Capture, ACaptureCutShortKeepsEveryFrameBeforeTheCut) {
  // The real pcapng without its last 10 bytes (the last block cut): the
  // frames before it decode, and the cut is reported, not fatal.
  std::vector<uint8_t> file = test::ReadBytes("cola_b_lmdscandata.pcapng");
  const size_t whole = DecodeCaptureFile(file, "c.pcapng", std::nullopt).sources.at(0).report.scans.size();
  file.resize(file.size() - 10);
  envrecon::test::ExpectInputError([&] { ReadPcapngTcpStreams(file, "c.pcapng"); }, "c.pcapng: byte");
  const CaptureFile cut = DecodeCaptureFile(file, "c.pcapng", std::nullopt);
  EXPECT_NE(cut.truncated.find("the file ends inside a block"), std::string::npos) << cut.truncated;
  size_t scans = 0;
  for (const auto& s : cut.sources) scans += s.report.scans.size();
  EXPECT_GE(scans, whole - 1);
  EXPECT_GT(scans, 0u);
  // A classic pcap cut inside its last record, likewise.
  std::vector<uint8_t> scanner;
  for (const auto& s : ReadPcapngTcpStreams(test::ReadBytes("cola_b_lmdscandata.pcapng"), "capture"))
    if (s.from == "192.168.0.1:2112") scanner = s.bytes;
  std::vector<uint8_t> pcap = ClassicPcap(scanner, false, false);
  pcap.resize(pcap.size() - 100);
  const CaptureFile cut_pcap = DecodeCaptureFile(pcap, "c.pcap", std::nullopt);
  EXPECT_NE(cut_pcap.truncated.find("the file ends inside a record"), std::string::npos) << cut_pcap.truncated;
  EXPECT_EQ(cut_pcap.sources.at(0).report.scans.size(), 15u);
}

}  // namespace
}  // namespace envrecon::hw
