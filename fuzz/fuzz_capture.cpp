// libFuzzer: pcapng and classic pcap captures to TCP streams (cut short or
// whole), and each stream decoded as a scanner capture; the capture file as
// `envrecon decode` reads it.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>

#include "hw/capture.h"
#include "recon/base/error.h"

using namespace envrecon::hw;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::span<const uint8_t> bytes(data, size);
  std::string truncated;
  try {
    for (const TcpStream& s : ReadPcapngTcpStreams(bytes, "fuzz.pcapng", &truncated))
      DecodeCapture(s.bytes, GuessCaptureProtocol(s.bytes));
  } catch (const envrecon::InputError&) {
  }
  try {
    ReadPcapTcpStreams(bytes, "fuzz.pcap", &truncated);
  } catch (const envrecon::InputError&) {
  }
  try {
    DecodeCaptureFile(bytes, "fuzz", std::nullopt);
  } catch (const envrecon::InputError&) {
  }
  return 0;
}
