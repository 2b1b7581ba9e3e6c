// libFuzzer: TMCL replies (9-byte frames) and PTU reply lines.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "hw/ptu.h"
#include "hw/tmcl.h"
#include "recon/base/error.h"

using namespace envrecon::hw;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // Decoding throws exactly when the checksum is wrong. A wrong frame is decoded
  // (and must throw) once per input: under ASan every throw costs a system call,
  // and a 9-byte protocol's inputs are mostly wrong frames.
  bool threw = false;
  for (size_t at = 0; at + 9 <= size; at += 9) {
    const std::span<const uint8_t, 9> f(data + at, 9);
    const bool sum_ok = TmclChecksum(f) == f[8];
    if (!sum_ok && threw) continue;
    try {
      const TmclReply r = DecodeTmclReply(f);
      if (!sum_ok) __builtin_trap();  // a wrong checksum accepted
      if (EncodeTmcl(r) != TmclFrame{f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8]}) __builtin_trap();  // round trip
      const TmclRequest q = DecodeTmclRequest(f);
      if (EncodeTmcl(q) != TmclFrame{f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8]}) __builtin_trap();
    } catch (const envrecon::InputError&) {
      if (sum_ok) __builtin_trap();  // a right checksum refused
      threw = true;
    }
  }
  PtuLines lines(128);
  lines.Feed(std::string_view(reinterpret_cast<const char*>(data), size));
  // A reply line is refused exactly when it has neither mark (again checked once an input).
  bool refused = false;
  while (auto l = lines.Next()) {
    const bool marked = l->find_first_of("*!") != std::string::npos;
    if (!marked && refused) continue;
    try {
      const PtuReply r = ParsePtuReply(*l);
      if (!marked) __builtin_trap();  // a line without a mark accepted
      if (r.ok != (l->at(l->find_first_of("*!")) == '*')) __builtin_trap();
    } catch (const envrecon::InputError&) {
      if (marked) __builtin_trap();  // a marked line refused
      refused = true;
    }
  }
  return 0;
}
