// Process-wide allocator settings for a pipeline of large per-point arrays.
#pragma once

namespace envrecon {

// glibc gives blocks above its mmap threshold straight back to the kernel
// when they are freed, and trims the heap top beyond its trim threshold, so
// the next stage's arrays (normals, labels: megabytes per sweep) page-fault
// again on first touch. In a virtual machine each fault is expensive. This
// keeps freed memory in the process for reuse (the mmap threshold raised to
// 256 MB, the trim threshold to 1 GB), and asks for transparent huge pages
// over the heap's first 960 MB (address space only; a page is touched when
// used), so fresh arrays fault in 2 MB at a time: reading a 350,000-point
// PLY in a new process 88 ms -> 14 ms, the whole `envrecon reconstruct` of
// it 0.35 s -> 0.21 s (docs/benchmarks.md). Call once at start-up, before
// the first large allocation; the envrecon executable and the benchmarks
// do. Returns false where the C library offers no such setting (not glibc,
// or a sanitizer's allocator).
bool KeepFreedMemoryForReuse();

}  // namespace envrecon
