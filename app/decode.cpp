// envrecon decode: what a real scanner sent, as CSV, one row per scan line.
#include <cstdio>
#include <filesystem>

#include "app/commands.h"
#include "hw/capture.h"
#include "recon/base/error.h"
#include "recon/base/json_io.h"

namespace envrecon::app {

int RunDecode(const DecodeArgs& a) {
  // The output checked before any work: a folder cannot take the CSV.
  if (!a.out.empty() && std::filesystem::is_directory(a.out))
    throw OptionError("decode: -o " + a.out.string() + " is a directory; give the CSV file's name");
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

  const hw::CaptureFile capture = hw::DecodeCaptureFile(bytes, file, protocol, o);
  const std::vector<hw::CaptureSource>& sources = capture.sources;
  if (!capture.truncated.empty())
    std::fprintf(stderr, "envrecon: decode: %s: the capture is cut short at %s; every frame before it is decoded\n", file.c_str(),
                 capture.truncated.c_str());
  size_t lines = 0;
  for (const hw::CaptureSource& src : sources) {
    const hw::CaptureReport& rep = src.report;
    lines += rep.scans.size();
    if (src.missing_bytes > 0)
      std::fprintf(stderr, "envrecon: decode: %s: %llu bytes missing from the capture\n", src.name.c_str(),
                   static_cast<unsigned long long>(src.missing_bytes));
    if (!a.quiet || rep.bad_frames > 0)
      std::fprintf(stderr, "envrecon: decode: %s: %s, %zu scan lines, %llu other telegrams, %llu bad frames, %llu bytes skipped\n",
                   src.name.c_str(), hw::ToString(src.protocol).c_str(), rep.scans.size(),
                   static_cast<unsigned long long>(rep.other_telegrams), static_cast<unsigned long long>(rep.bad_frames),
                   static_cast<unsigned long long>(rep.skipped_bytes));
    for (const std::string& e : rep.errors) std::fprintf(stderr, "envrecon: decode:   bad frame: %s\n", e.c_str());
  }
  if (lines == 0) throw InputError(file + ": no scan lines found" + (protocol ? " as " + a.protocol : std::string()) +
                                   " (try --protocol lms2xx, cola-a or cola-b)");
  const std::string csv = hw::ScanLinesCsv(sources);
  if (a.out.empty()) std::fwrite(csv.data(), 1, csv.size(), stdout);
  else WriteFileAtomic(a.out, csv);
  return 0;
}

}  // namespace envrecon::app
