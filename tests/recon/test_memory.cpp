// recon/base/memory.h: the allocator keeps freed memory for reuse.
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>

#include "recon/base/memory.h"
#include "tests/support/sanitizer.h"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace envrecon {
namespace {

#if defined(ENVRECON_ASAN)
// AddressSanitizer replaces the allocator (its mallopt does nothing), so
// there is no setting to take.
TEST(Memory, KeepFreedMemoryForReuseUnderTheSanitizerSaysItCannot) { EXPECT_FALSE(KeepFreedMemoryForReuse()); }
#elif defined(__GLIBC__)
// Until session 17 the function tested __GLIBC__ before any C library header
// had defined it and compiled to `return false`: every freed block above
// glibc's dynamic thresholds went back to the kernel and page-faulted again.
TEST(Memory, KeepFreedMemoryForReuseKeepsA32MegabyteBlockInTheHeap) {
  ASSERT_TRUE(KeepFreedMemoryForReuse());
  constexpr size_t kBytes = size_t{32} << 20;  // above glibc's default mmap threshold (128 KB, dynamic up to 32 MB)
  const size_t mapped_before = mallinfo2().hblkhd;
  char* p = static_cast<char*>(std::malloc(kBytes));
  ASSERT_NE(p, nullptr);
  std::memset(p, 1, kBytes);
  // From the heap, not a mapping of its own ...
  EXPECT_EQ(mallinfo2().hblkhd, mapped_before);
  const size_t heap = mallinfo2().arena;
  std::free(p);
  // ... and kept there when freed: the heap not trimmed back to the kernel.
  EXPECT_EQ(mallinfo2().arena, heap);
  EXPECT_GE(mallinfo2().fordblks, kBytes);
}
#else
TEST(Memory, KeepFreedMemoryForReuseOutsideGlibcSaysItCannot) { EXPECT_FALSE(KeepFreedMemoryForReuse()); }
#endif

}  // namespace
}  // namespace envrecon
