// libFuzzer: TMCL replies (9-byte frames) and PTU reply lines.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "hw/ptu.h"
#include "hw/tmcl.h"
#include "recon/error.h"

using namespace envrecon::hw;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  for (size_t at = 0; at + 9 <= size; at += 9) {
    try {
      const std::span<const uint8_t, 9> f(data + at, 9);
      const TmclReply r = DecodeTmclReply(f);
      if (EncodeTmcl(r) != TmclFrame{f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8]}) __builtin_trap();  // round trip
      DecodeTmclRequest(f);
    } catch (const envrecon::InputError&) {
    }
  }
  PtuLines lines(128);
  lines.Feed(std::string_view(reinterpret_cast<const char*>(data), size));
  while (auto l = lines.Next()) {
    try {
      ParsePtuReply(*l);
    } catch (const envrecon::InputError&) {
    }
  }
  return 0;
}
