#include "recon/base/memory.h"

// <cstddef> brings in the C library's <features.h>, which defines __GLIBC__:
// tested before any C library header (as this file did until session 17),
// __GLIBC__ is undefined and the function compiled to `return false`, so
// the setting never took effect.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#if defined(__GLIBC__)
#include <malloc.h>
#include <sys/mman.h>
#endif

namespace envrecon {

namespace {

#if defined(__GLIBC__)
// The heap's top grown once by this much (address space only: nothing is
// touched), in blocks under the mmap threshold so they come from the heap.
constexpr size_t kHugeBlock = size_t{192} << 20;
constexpr int kHugeBlocks = 5;  // 960 MB
constexpr uintptr_t kHugePage = uintptr_t{2} << 20;

// Transparent huge pages over the grown top (madvise(2) MADV_HUGEPAGE: the
// kernel's "madvise" mode, Debian's default, gives them only to regions that
// ask), so the arrays of a sweep fault in 2 MB at a time instead of 4 KB.
// What glibc's own tunable glibc.malloc.hugetlb=1 does, which can only be
// set in the environment before the process starts. Freed again at once:
// under the trim threshold the heap keeps it.
bool AdviseHugePagesOnTheHeap() {
  void* blocks[kHugeBlocks] = {};
  uintptr_t lo = UINTPTR_MAX, hi = 0;
  int got = 0;
  for (; got < kHugeBlocks; ++got) {
    blocks[got] = std::malloc(kHugeBlock);
    if (!blocks[got]) break;
    const auto a = reinterpret_cast<uintptr_t>(blocks[got]);
    lo = std::min(lo, a), hi = std::max(hi, a + kHugeBlock);
  }
  bool ok = false;
  if (got > 0) {
    const uintptr_t a = (lo + kHugePage - 1) & ~(kHugePage - 1), e = hi & ~(kHugePage - 1);
    ok = e > a && madvise(reinterpret_cast<void*>(a), e - a, MADV_HUGEPAGE) == 0;
  }
  for (int k = got - 1; k >= 0; --k) std::free(blocks[k]);
  return ok;
}
#endif

}  // namespace

bool KeepFreedMemoryForReuse() {
#if defined(__GLIBC__)
  // mallopt(3): setting either threshold also turns off glibc's dynamic
  // adjustment of them.
  if (mallopt(M_MMAP_THRESHOLD, 256 << 20) != 1 || mallopt(M_TRIM_THRESHOLD, 1 << 30) != 1) return false;
  AdviseHugePagesOnTheHeap();  // where the kernel has no transparent huge pages, small pages as before
  return true;
#else
  return false;
#endif
}

}  // namespace envrecon
