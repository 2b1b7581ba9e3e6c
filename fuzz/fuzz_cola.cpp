// libFuzzer: the CoLa-A and CoLa-B stream decoders, LMDscandata in both
// flavours, and the payload itself parsed directly.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "hw/cola.h"
#include "recon/base/error.h"

using namespace envrecon::hw;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::span<const uint8_t> bytes(data, size);
  for (ColaFlavour f : {ColaFlavour::kA, ColaFlavour::kB}) {
    ColaStream st(f, 1 << 16);
    st.Feed(bytes);
    while (auto t = st.Next()) {
      try {
        if (f == ColaFlavour::kA)
          ParseColaALmdScanData(std::string_view(reinterpret_cast<const char*>(t->payload.data()), t->payload.size()));
        else
          ParseColaBLmdScanData(t->payload);
      } catch (const envrecon::InputError&) {
      }
    }
  }
  try {
    ParseColaALmdScanData(std::string_view(reinterpret_cast<const char*>(data), size));
  } catch (const envrecon::InputError&) {
  }
  try {
    ParseColaBLmdScanData(bytes);
  } catch (const envrecon::InputError&) {
  }
  return 0;
}
