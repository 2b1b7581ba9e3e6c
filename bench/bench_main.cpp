// The benchmarks' main(): Google Benchmark's, with the allocator settings of
// the envrecon executable (recon/base/memory.h), so they measure what it runs.
#include <benchmark/benchmark.h>

#include "recon/base/memory.h"

int main(int argc, char** argv) {
  envrecon::KeepFreedMemoryForReuse();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
