// The real SICK telegrams and captures of tests/data/sick, read for the hw tests.
#pragma once

#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/test_support.h"

namespace envrecon::hw::test {

inline const std::string kSickData = ENVRECON_TEST_DATA "/sick/";

// Space-separated hex bytes to bytes.
inline std::vector<uint8_t> Hex(const std::string& text) {
  std::istringstream in(text);
  std::vector<uint8_t> out;
  std::string tok;
  while (in >> tok) out.push_back(static_cast<uint8_t>(std::stoul(tok, nullptr, 16)));
  return out;
}

inline std::vector<uint8_t> ReadBytes(const std::string& name) {
  const std::string s = envrecon::test::ReadFile(kSickData + name);
  return std::vector<uint8_t>(s.begin(), s.end());
}

// The real 732-byte 0xB0 reply: 361 values in mm, 89 with field-flag bits.
inline std::vector<uint8_t> RealMeasuredValues() { return Hex(envrecon::test::ReadFile(kSickData + "lms2xx_b0_361_mm_frame.txt")); }

}  // namespace envrecon::hw::test
