// libFuzzer: pcapng captures to TCP streams, and each stream decoded as a scanner capture.
#include <cstddef>
#include <cstdint>
#include <span>

#include "hw/capture.h"
#include "recon/base/error.h"

using namespace envrecon::hw;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    for (const TcpStream& s : ReadPcapngTcpStreams(std::span(data, size), "fuzz.pcapng"))
      DecodeCapture(s.bytes, GuessCaptureProtocol(s.bytes));
  } catch (const envrecon::InputError&) {
  }
  return 0;
}
