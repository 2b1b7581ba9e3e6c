#include "recon/base/memory.h"

// <cstddef> brings in the C library's <features.h>, which defines __GLIBC__:
// tested before any C library header (as this file did until session 17),
// __GLIBC__ is undefined and the function compiled to `return false`, so
// the setting never took effect.
#include <cstddef>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace envrecon {

bool KeepFreedMemoryForReuse() {
#if defined(__GLIBC__)
  // mallopt(3): setting either threshold also turns off glibc's dynamic
  // adjustment of them.
  return mallopt(M_MMAP_THRESHOLD, 256 << 20) == 1 && mallopt(M_TRIM_THRESHOLD, 512 << 20) == 1;
#else
  return false;
#endif
}

}  // namespace envrecon
