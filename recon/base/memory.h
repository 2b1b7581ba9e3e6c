// Process-wide allocator settings for a pipeline of large per-point arrays.
#pragma once

namespace envrecon {

// glibc gives blocks above its mmap threshold straight back to the kernel
// when they are freed, and trims the heap top beyond its trim threshold, so
// the next stage's arrays (normals, labels: megabytes per sweep) page-fault
// again on first touch. In a virtual machine each fault is expensive:
// measured on the CI machine, faults and zero-filling were half the time of
// the normal estimation of one sweep (docs/benchmarks.md). This keeps freed
// memory in the process for reuse (raising both thresholds to 256 MB / 512
// MB). Call once at start-up, before the first large allocation; the
// envrecon executable and the benchmarks do. Returns false where the C
// library offers no such setting (not glibc).
bool KeepFreedMemoryForReuse();

}  // namespace envrecon
