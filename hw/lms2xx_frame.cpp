#include "hw/lms2xx_frame.h"

namespace envrecon::hw {

uint16_t Lms2xxCrc(std::span<const uint8_t> bytes) {
  uint16_t crc = 0;
  uint8_t prev = 0;
  for (uint8_t b : bytes) {
    const uint16_t pair = static_cast<uint16_t>(b | (prev << 8));
    prev = b;
    if (crc & 0x8000u)
      crc = static_cast<uint16_t>(((crc & 0x7FFFu) << 1) ^ 0x8005u);
    else
      crc = static_cast<uint16_t>(crc << 1);
    crc ^= pair;
  }
  return crc;
}

std::vector<uint8_t> BuildLms2xxFrame(uint8_t address, std::span<const uint8_t> payload) {
  std::vector<uint8_t> f;
  f.reserve(payload.size() + 6);
  f.push_back(kStx);
  f.push_back(address);
  f.push_back(static_cast<uint8_t>(payload.size() & 0xFF));
  f.push_back(static_cast<uint8_t>(payload.size() >> 8));
  f.insert(f.end(), payload.begin(), payload.end());
  const uint16_t crc = Lms2xxCrc(f);
  f.push_back(static_cast<uint8_t>(crc & 0xFF));
  f.push_back(static_cast<uint8_t>(crc >> 8));
  return f;
}

bool Lms2xxFrameValid(std::span<const uint8_t> f) {
  if (f.size() < 7 || f[0] != kStx) return false;
  const size_t len = static_cast<size_t>(f[2]) | (static_cast<size_t>(f[3]) << 8);
  if (f.size() != len + 6) return false;
  const uint16_t crc = Lms2xxCrc(f.first(len + 4));
  return f[len + 4] == (crc & 0xFF) && f[len + 5] == (crc >> 8);
}

}  // namespace envrecon::hw
