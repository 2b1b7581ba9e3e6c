// envrecon decode: what a real scanner sent, as CSV, one row per scan line.
#include <cmath>
#include <cstdio>
#include <fstream>

#include "app/commands.h"
#include "hw/capture.h"
#include "recon/error.h"
#include "recon/json_io.h"
#include "recon/text_io.h"

namespace envrecon::app {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

struct Source {
  std::string name;
  std::vector<uint8_t> bytes;
};

void AppendRow(std::string& csv, const hw::DeviceScan& s) {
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

}  // namespace

int RunDecode(const DecodeArgs& a) {
  const std::string file = a.capture.string();
  const std::string text = ReadWholeFile(a.capture);
  const std::vector<uint8_t> bytes(text.begin(), text.end());
  std::optional<hw::CaptureProtocol> protocol;
  if (!a.protocol.empty()) {
    protocol = hw::ParseCaptureProtocol(a.protocol);
    if (!protocol) throw OptionError("decode: --protocol must be lms2xx, cola-a or cola-b, got '" + a.protocol + "'");
  }
  hw::CaptureDecodeOptions o;
  const auto mode = hw::ParseLms2xxMeasuringMode(static_cast<uint8_t>(a.measuring_mode));
  if (a.measuring_mode < 0 || a.measuring_mode > 255 || !mode)
    throw OptionError("decode: --measuring-mode " + std::to_string(a.measuring_mode) + " is not an LMS2xx measuring mode (0-6, 15, 63)");
  o.measuring_mode = *mode;
  if (a.fov_deg != 0 && a.fov_deg != 100 && a.fov_deg != 180) throw OptionError("decode: --fov must be 100 or 180 (or 0: from the data)");
  o.variant.fov_deg = a.fov_deg;

  // A pcapng capture holds TCP streams; anything else is the bytes themselves.
  std::vector<Source> sources;
  if (hw::LooksLikePcapng(bytes)) {
    for (auto& s : hw::ReadPcapngTcpStreams(bytes, file)) {
      if (s.missing_bytes > 0)
        std::fprintf(stderr, "envrecon: decode: %s -> %s: %llu bytes missing from the capture\n", s.from.c_str(), s.to.c_str(),
                     static_cast<unsigned long long>(s.missing_bytes));
      sources.push_back({file + " (" + s.from + " -> " + s.to + ")", std::move(s.bytes)});
    }
  } else {
    sources.push_back({file, bytes});
  }
  std::string csv = "counter,time_s,start_angle_deg,step_deg,count,ranges_m...\n";
  size_t lines = 0;
  for (const Source& src : sources) {
    const hw::CaptureProtocol p = protocol ? *protocol : hw::GuessCaptureProtocol(src.bytes);
    const hw::CaptureReport rep = hw::DecodeCapture(src.bytes, p, o);
    // A pcapng's other streams (the host's requests, other traffic) stay quiet unless they hold something.
    if (rep.scans.empty() && rep.bad_frames == 0 && sources.size() > 1) continue;
    for (const auto& s : rep.scans) AppendRow(csv, s);
    lines += rep.scans.size();
    if (!a.quiet || rep.bad_frames > 0)
      std::fprintf(stderr, "envrecon: decode: %s: %s, %zu scan lines, %llu other telegrams, %llu bad frames, %llu bytes skipped\n",
                   src.name.c_str(), hw::ToString(p).c_str(), rep.scans.size(),
                   static_cast<unsigned long long>(rep.other_telegrams), static_cast<unsigned long long>(rep.bad_frames),
                   static_cast<unsigned long long>(rep.skipped_bytes));
    for (const std::string& e : rep.errors) std::fprintf(stderr, "envrecon: decode:   bad frame: %s\n", e.c_str());
  }
  if (lines == 0) throw InputError(file + ": no scan lines found" + (protocol ? " as " + a.protocol : std::string()) +
                                   " (try --protocol lms2xx, cola-a or cola-b)");
  if (a.out.empty()) {
    std::fwrite(csv.data(), 1, csv.size(), stdout);
  } else {
    const std::filesystem::path tmp = a.out.string() + ".tmp";
    {
      std::ofstream f(tmp, std::ios::binary);
      f << csv;
      if (!f.flush()) throw InputError(a.out.string() + ": cannot write");
    }
    std::filesystem::rename(tmp, a.out);
  }
  return 0;
}

}  // namespace envrecon::app
