// Codec throughput against the wire: an LMS2xx at 500 kbaud delivers 50 000
// bytes/s (10 bits a byte with start and stop bits); the floor is 100 times that.
#include <benchmark/benchmark.h>

#include <random>

#include "hw/capture.h"
#include "hw/cola.h"
#include "hw/lms2xx.h"

namespace envrecon::hw {
namespace {

// 200 measured-value telegrams of 361 mm values, each after its ACK, with a
// few bytes of noise between every tenth: what a busy serial line carries.
std::vector<uint8_t> Lms2xxTraffic() {
  std::mt19937 rng(3);
  std::vector<uint8_t> s;
  for (int k = 0; k < 200; ++k) {
    std::vector<uint16_t> w(361);
    for (auto& v : w) v = static_cast<uint16_t>(rng() % 8000);
    const std::vector<uint8_t> t = BuildLms2xxMeasuredValues(w, true);
    s.push_back(kAck);
    s.insert(s.end(), t.begin(), t.end());
    if (k % 10 == 0) s.insert(s.end(), {0x13, 0x37, 0x02, 0x00});
  }
  return s;
}

std::vector<uint8_t> ColaTraffic(bool binary) {
  std::vector<uint8_t> s;
  ColaScanSpec spec;
  spec.ranges_mm.resize(811);
  for (int k = 0; k < 100; ++k) {
    for (size_t i = 0; i < spec.ranges_mm.size(); ++i) spec.ranges_mm[i] = static_cast<uint16_t>(500 + (i * 37 + k) % 20000);
    spec.scan_counter = static_cast<uint16_t>(k);
    const std::vector<uint8_t> f = binary ? BuildColaB(BuildColaBLmdScanData(spec)) : BuildColaA(BuildColaALmdScanData(spec));
    s.insert(s.end(), f.begin(), f.end());
  }
  return s;
}

void Decode(benchmark::State& state, const std::vector<uint8_t>& bytes, CaptureProtocol p) {
  size_t scans = 0;
  for (auto _ : state) {
    const CaptureReport r = DecodeCapture(bytes, p);
    scans = r.scans.size();
    benchmark::DoNotOptimize(r.scans.data());
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * bytes.size()));
  state.counters["scans"] = static_cast<double>(scans);
  // How many times faster than a 500 kbaud line delivers the bytes.
  state.counters["x_500kbaud"] = benchmark::Counter(static_cast<double>(bytes.size()) / 50000.0,
                                                    benchmark::Counter::kIsIterationInvariantRate);
}

void BM_DecodeLms2xx(benchmark::State& state) { Decode(state, Lms2xxTraffic(), CaptureProtocol::kLms2xx); }
void BM_DecodeColaA(benchmark::State& state) { Decode(state, ColaTraffic(false), CaptureProtocol::kColaA); }
void BM_DecodeColaB(benchmark::State& state) { Decode(state, ColaTraffic(true), CaptureProtocol::kColaB); }
BENCHMARK(BM_DecodeLms2xx)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DecodeColaA)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DecodeColaB)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace envrecon::hw
