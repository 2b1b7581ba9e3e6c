#include "hw/capture.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <map>
#include <tuple>

#include "hw/cola.h"
#include "recon/base/error.h"
#include "recon/base/text_io.h"

namespace envrecon::hw {
namespace {

// pcapng block types (pcapng specification, draft-ietf-opsawg-pcapng).
constexpr uint32_t kSectionHeader = 0x0A0D0D0A, kInterface = 1, kSimplePacket = 3, kEnhancedPacket = 6;
constexpr uint32_t kByteOrderMagic = 0x1A2B3C4D;
// Link types (tcpdump.org LINKTYPE_*).
constexpr uint16_t kEthernet = 1, kRawIp = 101, kLinuxSll = 113;

struct Reader {
  std::span<const uint8_t> b;
  bool swap = false;
  uint32_t U32(size_t at) const {
    const uint32_t v = uint32_t{b[at]} | (uint32_t{b[at + 1]} << 8) | (uint32_t{b[at + 2]} << 16) | (uint32_t{b[at + 3]} << 24);
    return swap ? __builtin_bswap32(v) : v;
  }
  uint16_t U16(size_t at) const {
    const uint16_t v = static_cast<uint16_t>(b[at] | (b[at + 1] << 8));
    return swap ? static_cast<uint16_t>(__builtin_bswap16(v)) : v;
  }
};

uint16_t Be16(std::span<const uint8_t> p, size_t at) { return static_cast<uint16_t>((p[at] << 8) | p[at + 1]); }
uint32_t Be32(std::span<const uint8_t> p, size_t at) {
  return (uint32_t{p[at]} << 24) | (uint32_t{p[at + 1]} << 16) | (uint32_t{p[at + 2]} << 8) | p[at + 3];
}

std::string Ip(std::span<const uint8_t> a) {
  if (a.size() == 4)
    return std::to_string(a[0]) + "." + std::to_string(a[1]) + "." + std::to_string(a[2]) + "." + std::to_string(a[3]);
  static const char* const kHex = "0123456789abcdef";
  std::string s = "[";
  for (size_t i = 0; i < a.size(); i += 2) {
    if (i) s += ':';
    for (size_t j = i; j < i + 2; ++j) s += kHex[a[j] >> 4], s += kHex[a[j] & 15];
  }
  return s + "]";
}

struct Segment {
  uint32_t seq;
  std::vector<uint8_t> data;
  double t;
};

// The TCP segment of one captured frame, if it holds one with payload.
bool TcpOf(std::span<const uint8_t> frame, uint16_t link, std::string& from, std::string& to, Segment& seg) {
  size_t at = 0;
  uint16_t ethertype = 0;
  if (link == kEthernet) {
    if (frame.size() < 14) return false;
    ethertype = Be16(frame, 12), at = 14;
    while ((ethertype == 0x8100 || ethertype == 0x88A8) && frame.size() >= at + 4) ethertype = Be16(frame, at + 2), at += 4;
  } else if (link == kLinuxSll) {
    if (frame.size() < 16) return false;
    ethertype = Be16(frame, 14), at = 16;
  } else if (link == kRawIp) {
    if (frame.empty()) return false;
    ethertype = (frame[0] >> 4) == 6 ? 0x86DD : 0x0800;
  } else {
    return false;
  }
  std::span<const uint8_t> src, dst;
  size_t tcp = 0, end = 0;
  if (ethertype == 0x0800) {
    if (frame.size() < at + 20 || (frame[at] >> 4) != 4 || frame[at + 9] != 6) return false;
    const size_t ihl = (frame[at] & 15) * 4u, total = Be16(frame, at + 2);
    if (ihl < 20 || total < ihl || frame.size() < at + total) return false;
    src = frame.subspan(at + 12, 4), dst = frame.subspan(at + 16, 4);
    tcp = at + ihl, end = at + total;
  } else if (ethertype == 0x86DD) {
    if (frame.size() < at + 40 || frame[at + 6] != 6) return false;  // TCP right after the fixed header only
    const size_t payload = Be16(frame, at + 4);
    if (frame.size() < at + 40 + payload) return false;
    src = frame.subspan(at + 8, 16), dst = frame.subspan(at + 24, 16);
    tcp = at + 40, end = at + 40 + payload;
  } else {
    return false;
  }
  if (end < tcp + 20) return false;
  const size_t off = (frame[tcp + 12] >> 4) * 4u;
  if (off < 20 || tcp + off > end) return false;
  from = Ip(src) + ":" + std::to_string(Be16(frame, tcp));
  to = Ip(dst) + ":" + std::to_string(Be16(frame, tcp + 2));
  seg.seq = Be32(frame, tcp + 4);
  seg.data.assign(frame.begin() + static_cast<std::ptrdiff_t>(tcp + off), frame.begin() + static_cast<std::ptrdiff_t>(end));
  return !seg.data.empty();
}

}  // namespace

namespace {

using Flows = std::map<std::pair<std::string, std::string>, std::vector<Segment>>;

void AddFrame(Flows& flows, std::span<const uint8_t> frame, uint16_t link, double t) {
  std::string from, to;
  Segment seg;
  if (TcpOf(frame, link, from, to, seg)) {
    seg.t = t;
    flows[{from, to}].push_back(std::move(seg));
  }
}

// Each direction's payload in sequence order; gaps counted, retransmissions dropped.
std::vector<TcpStream> Assemble(Flows& flows) {
  std::vector<TcpStream> out;
  for (auto& [key, segs] : flows) {
    TcpStream s;
    s.from = key.first, s.to = key.second;
    const uint32_t base = segs.front().seq;
    s.first_time_s = segs.front().t;
    // Sequence order relative to the first segment (wraps around 2^32).
    std::stable_sort(segs.begin(), segs.end(),
                     [&](const Segment& a, const Segment& b) { return a.seq - base < b.seq - base; });
    uint64_t next = 0;
    for (const Segment& g : segs) {
      const uint64_t rel = g.seq - base, end = rel + g.data.size();
      if (end <= next) continue;  // a retransmission of what we have
      if (rel > next) s.missing_bytes += rel - next, next = rel;
      s.bytes.insert(s.bytes.end(), g.data.begin() + static_cast<std::ptrdiff_t>(next - rel), g.data.end());
      next = end;
    }
    out.push_back(std::move(s));
  }
  return out;
}

// A file that ends inside its last block or record (a capture cut short:
// the disk filled, tcpdump killed): what came before it stands.
void Truncated(std::string* truncated, const std::string& where, size_t at, const std::string& what) {
  if (!truncated) throw InputError::AtByte(where, static_cast<long long>(at), what);
  *truncated = "byte " + std::to_string(at) + ": " + what;
}

// Classic pcap's magic numbers (tcpdump.org pcap-savefile(5)): microsecond
// and nanosecond timestamps, either byte order.
constexpr uint32_t kPcapMicro = 0xA1B2C3D4, kPcapNano = 0xA1B23C4D;

}  // namespace

bool LooksLikePcapng(std::span<const uint8_t> f) {
  return f.size() >= 12 && f[0] == 0x0A && f[1] == 0x0D && f[2] == 0x0D && f[3] == 0x0A;
}

bool LooksLikePcap(std::span<const uint8_t> f) {
  if (f.size() < 24) return false;
  const uint32_t le = uint32_t{f[0]} | (uint32_t{f[1]} << 8) | (uint32_t{f[2]} << 16) | (uint32_t{f[3]} << 24);
  return le == kPcapMicro || le == kPcapNano || le == __builtin_bswap32(kPcapMicro) || le == __builtin_bswap32(kPcapNano);
}

std::vector<TcpStream> ReadPcapngTcpStreams(std::span<const uint8_t> file, const std::string& where, std::string* truncated) {
  if (!LooksLikePcapng(file)) throw InputError::AtByte(where, 0, "not a pcapng file (no section header block)");
  Reader r{file};
  std::vector<uint16_t> links;
  Flows flows;
  size_t at = 0;
  while (at < file.size()) {
    if (file.size() - at < 12) {
      Truncated(truncated, where, at, "the file ends inside a block header (" + std::to_string(file.size() - at) + " of 12 bytes)");
      break;
    }
    if (r.b[at] == 0x0A && r.b[at + 1] == 0x0D && r.b[at + 2] == 0x0D && r.b[at + 3] == 0x0A) {
      // A new section: its byte-order magic says the endianness of what follows.
      const uint32_t magic = uint32_t{file[at + 8]} | (uint32_t{file[at + 9]} << 8) | (uint32_t{file[at + 10]} << 16) |
                             (uint32_t{file[at + 11]} << 24);
      if (magic == kByteOrderMagic) r.swap = false;
      else if (magic == __builtin_bswap32(kByteOrderMagic)) r.swap = true;
      else throw InputError::AtByte(where, static_cast<long long>(at + 8), "section header's byte-order magic is wrong");
      links.clear();
    }
    const uint32_t type = r.U32(at), len = r.U32(at + 4);
    if (len < 12 || len % 4 != 0)
      throw InputError::AtByte(where, static_cast<long long>(at + 4), "block length " + std::to_string(len) + " is impossible");
    if (len > file.size() - at) {
      Truncated(truncated, where, at, "the file ends inside a block of " + std::to_string(len) + " bytes (" +
                                          std::to_string(file.size() - at) + " there)");
      break;
    }
    if (r.U32(at + len - 4) != len)
      throw InputError::AtByte(where, static_cast<long long>(at + len - 4), "block's trailing length does not match its header");
    const std::span<const uint8_t> body = file.subspan(at + 8, len - 12);
    if (type == kSectionHeader) {
      // handled above
    } else if (type == kInterface) {
      if (body.size() < 8) throw InputError::AtByte(where, static_cast<long long>(at), "interface block too short");
      links.push_back(r.U16(at + 8));
    } else if (type == kEnhancedPacket || type == kSimplePacket) {
      const size_t head = type == kEnhancedPacket ? 20 : 4;
      if (body.size() < head) throw InputError::AtByte(where, static_cast<long long>(at), "packet block too short");
      const uint32_t iface = type == kEnhancedPacket ? r.U32(at + 8) : 0;
      const uint32_t cap = type == kEnhancedPacket ? r.U32(at + 20) : std::min<uint32_t>(r.U32(at + 8), static_cast<uint32_t>(body.size() - 4));
      if (iface >= links.size())
        throw InputError::AtByte(where, static_cast<long long>(at + 8), "packet on interface " + std::to_string(iface) + ", which no block described");
      if (cap > body.size() - head) throw InputError::AtByte(where, static_cast<long long>(at + 20), "captured length beyond its block");
      // Timestamps in microseconds (the default if_tsresol).
      const double t = type == kEnhancedPacket ? ((uint64_t{r.U32(at + 12)} << 32) | r.U32(at + 16)) * 1e-6 : 0.0;
      AddFrame(flows, body.subspan(head, cap), links[iface], t);
    }
    at += len;
  }
  return Assemble(flows);
}

std::vector<TcpStream> ReadPcapTcpStreams(std::span<const uint8_t> file, const std::string& where, std::string* truncated) {
  if (!LooksLikePcap(file)) throw InputError::AtByte(where, 0, "not a pcap file (no pcap magic number)");
  Reader r{file};
  const uint32_t le = r.U32(0);
  r.swap = le == __builtin_bswap32(kPcapMicro) || le == __builtin_bswap32(kPcapNano);
  const double tick = (r.U32(0) == kPcapNano) ? 1e-9 : 1e-6;
  if (r.U16(4) != 2) throw InputError::AtByte(where, 4, "pcap version " + std::to_string(r.U16(4)) + " (2.4 expected)");
  const uint32_t link = r.U32(20) & 0xFFFF;  // the upper bits carry FCS flags (pcap-savefile(5))
  Flows flows;
  size_t at = 24;
  while (at < file.size()) {
    if (file.size() - at < 16) {
      Truncated(truncated, where, at, "the file ends inside a record header (" + std::to_string(file.size() - at) + " of 16 bytes)");
      break;
    }
    const uint32_t incl = r.U32(at + 8);
    if (incl > (1u << 26)) throw InputError::AtByte(where, static_cast<long long>(at + 8), "record length " + std::to_string(incl) + " is impossible");
    if (incl > file.size() - at - 16) {
      Truncated(truncated, where, at, "the file ends inside a record of " + std::to_string(incl) + " bytes");
      break;
    }
    const double t = r.U32(at) + r.U32(at + 4) * tick;
    AddFrame(flows, file.subspan(at + 16, incl), static_cast<uint16_t>(link), t);
    at += 16 + incl;
  }
  return Assemble(flows);
}

std::optional<CaptureProtocol> ParseCaptureProtocol(const std::string& n) {
  if (n == "lms2xx") return CaptureProtocol::kLms2xx;
  if (n == "cola-a") return CaptureProtocol::kColaA;
  if (n == "cola-b") return CaptureProtocol::kColaB;
  return std::nullopt;
}

std::string ToString(CaptureProtocol p) {
  switch (p) {
    case CaptureProtocol::kLms2xx: return "lms2xx";
    case CaptureProtocol::kColaA: return "cola-a";
    case CaptureProtocol::kColaB: return "cola-b";
  }
  return "?";
}

CaptureProtocol GuessCaptureProtocol(std::span<const uint8_t> b) {
  for (size_t i = 0; i + 4 < b.size() && i < 4096; ++i) {
    if (b[i] != 0x02) continue;
    if (b[i + 1] == 0x02 && b[i + 2] == 0x02 && b[i + 3] == 0x02) return CaptureProtocol::kColaB;
    const std::string_view s(reinterpret_cast<const char*>(b.data() + i + 1), std::min<size_t>(4, b.size() - i - 1));
    if (s == "sRA " || s == "sSN " || s == "sAN " || s == "sEA ") return CaptureProtocol::kColaA;
  }
  return CaptureProtocol::kLms2xx;
}

void CaptureDecodeOptions::Check() const {
  if (!ParseLms2xxMeasuringMode(static_cast<uint8_t>(measuring_mode)))
    throw OptionError("decode: " + std::to_string(static_cast<int>(measuring_mode)) + " is not an LMS2xx measuring mode (0-6, 15, 63)");
  if (variant.fov_deg != 0 && variant.fov_deg != 100 && variant.fov_deg != 180)
    throw OptionError("decode: the LMS2xx field of view is 100 or 180 deg (or 0: from the number of values)");
}

CaptureReport DecodeCapture(std::span<const uint8_t> bytes, CaptureProtocol protocol, const CaptureDecodeOptions& o) {
  o.Check();
  CaptureReport rep;
  auto bad = [&](const std::string& msg) {
    ++rep.bad_frames;
    if (rep.errors.size() < 5) rep.errors.push_back(msg);
  };
  if (protocol == CaptureProtocol::kLms2xx) {
    Lms2xxStream st;
    st.Feed(bytes);
    uint32_t n = 0;
    while (auto e = st.Next()) {
      if (e->kind != Lms2xxEvent::Kind::kTelegram) continue;
      if (e->telegram[4] != 0xB0) {
        ++rep.other_telegrams;
        continue;
      }
      try {
        DeviceScan s = DecodeLms2xxMeasuredValues(e->telegram, o.measuring_mode, o.variant);
        s.counter = n++;
        rep.scans.push_back(std::move(s));
      } catch (const InputError& err) {
        bad("byte " + std::to_string(e->offset) + ": " + err.what());
      }
    }
    rep.telegrams = st.stats().telegrams;
    rep.bad_frames += st.stats().bad_crc;
    rep.skipped_bytes = st.stats().skipped_bytes + st.Pending();
    return rep;
  }
  ColaStream st(protocol == CaptureProtocol::kColaA ? ColaFlavour::kA : ColaFlavour::kB);
  st.Feed(bytes);
  while (auto t = st.Next()) {
    const std::string_view text(reinterpret_cast<const char*>(t->payload.data()), t->payload.size());
    const bool scan = text.size() >= 16 && (text.substr(0, 16) == "sRA LMDscandata " || text.substr(0, 16) == "sSN LMDscandata ");
    if (!scan) {
      ++rep.other_telegrams;
      continue;
    }
    try {
      const std::string where = "telegram at byte " + std::to_string(t->offset);
      rep.scans.push_back(protocol == CaptureProtocol::kColaA ? ParseColaALmdScanData(text, where).scan
                                                              : ParseColaBLmdScanData(t->payload, where).scan);
    } catch (const InputError& err) {
      bad(err.what());
    }
  }
  rep.telegrams = st.stats().telegrams;
  rep.bad_frames += st.stats().bad_checksum + st.stats().oversize;
  rep.skipped_bytes = st.stats().skipped_bytes + st.Pending();
  return rep;
}

CaptureFile DecodeCaptureFile(std::span<const uint8_t> bytes, const std::string& file, std::optional<CaptureProtocol> protocol,
                              const CaptureDecodeOptions& options) {
  options.Check();
  struct Stream {
    std::string name;
    std::vector<uint8_t> bytes;
    uint64_t missing = 0;
  };
  CaptureFile out;
  std::vector<Stream> streams;
  const bool pcapng = LooksLikePcapng(bytes), pcap = !pcapng && LooksLikePcap(bytes);
  if (pcapng || pcap) {
    out.container = pcapng ? "pcapng" : "pcap";
    std::vector<TcpStream> tcp = pcapng ? ReadPcapngTcpStreams(bytes, file, &out.truncated) : ReadPcapTcpStreams(bytes, file, &out.truncated);
    for (TcpStream& s : tcp) streams.push_back({file + " (" + s.from + " -> " + s.to + ")", std::move(s.bytes), s.missing_bytes});
  } else {
    out.container = "raw";
    streams.push_back({file, std::vector<uint8_t>(bytes.begin(), bytes.end()), 0});
  }
  for (const Stream& s : streams) {
    const CaptureProtocol p = protocol ? *protocol : GuessCaptureProtocol(s.bytes);
    CaptureReport rep = DecodeCapture(s.bytes, p, options);
    // A capture's other streams (the host's requests, other traffic) stay quiet unless they hold something.
    if (rep.scans.empty() && rep.bad_frames == 0 && streams.size() > 1) continue;
    out.sources.push_back({s.name, p, s.missing, std::move(rep)});
  }
  return out;
}

std::string ScanLinesCsv(const std::vector<CaptureSource>& sources) {
  constexpr double kRadToDeg = 180.0 / std::numbers::pi;
  std::string csv = "counter,time_s,start_angle_deg,step_deg,count,ranges_m...\n";
  for (const CaptureSource& src : sources)
    for (const DeviceScan& s : src.report.scans) {
      AppendInt(csv, s.counter);
      csv += ',';
      if (s.device_time_s) AppendDouble(csv, std::round(*s.device_time_s * 1e6) / 1e6);  // the devices count microseconds
      csv += ',';
      AppendDouble(csv, s.start_angle_rad * kRadToDeg);
      csv += ',';
      AppendDouble(csv, s.step_rad * kRadToDeg);
      csv += ',';
      AppendInt(csv, static_cast<long long>(s.ranges_m.size()));
      for (double r : s.ranges_m) {
        csv += ',';
        if (std::isnan(r)) csv += "nan";
        else AppendDouble(csv, std::round(r * 1e6) / 1e6);  // the devices' resolution is 1 mm at best
      }
      csv += '\n';
    }
  return csv;
}

}  // namespace envrecon::hw
