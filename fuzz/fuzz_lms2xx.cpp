// libFuzzer: the LMS2xx stream decoder and every reply parser on what it finds
// (first byte: the measuring mode and angular range to decode with).
#include <cstddef>
#include <cstdint>
#include <span>

#include "hw/lms2xx.h"
#include "recon/base/error.h"

using namespace envrecon::hw;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  static const uint8_t kModes[4] = {0x00, 0x04, 0x06, 0x3F};
  const auto mode = static_cast<Lms2xxMeasuringMode>(kModes[data[0] & 3]);
  const Lms2xxVariant variant{(data[0] & 4) ? 100 : 0};
  Lms2xxStream st;
  bool refused_other = false;
  // Fed in two reads split where the second byte says, to exercise partial telegrams.
  const std::span<const uint8_t> bytes(data + 1, size - 1);
  const size_t cut = size > 2 ? data[1] % bytes.size() : 0;
  st.Feed(bytes.first(cut));
  auto drain = [&] {
    while (auto e = st.Next()) {
      if (e->kind != Lms2xxEvent::Kind::kTelegram) continue;
      if (!Lms2xxFrameValid(e->telegram)) __builtin_trap();  // the stream hands out only telegrams that check
      try {
        const Lms2xxReply r = ParseLms2xxReply(e->telegram);
        // Only 0xB0 replies hold measured values; any other must be refused. Under
        // ASan every throw costs a system call, so the refusal is checked once an input.
        if (r.command != 0xB0 && refused_other) continue;
        DecodeLms2xxMeasuredValues(e->telegram, mode, variant);
        if (r.command != 0xB0) __builtin_trap();  // measured values decoded from another reply
      } catch (const envrecon::InputError&) {
        refused_other = true;
      }
    }
  };
  drain();
  st.Feed(bytes.subspan(cut));
  drain();
  st.GiveUpPartial();
  drain();
  return 0;
}
