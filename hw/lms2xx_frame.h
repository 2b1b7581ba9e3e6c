// SICK LMS2xx serial telegram framing (pure functions, no I/O).
//
// Frame: STX(0x02) ADDR LEN_lo LEN_hi CMD DATA... CRC_lo CRC_hi, LEN counting
// CMD and DATA (and the status byte of replies). The CRC is the LMS2xx one
// (SICK LMS2xx telegram listing): a polynomial-0x8005 shift over the frame
// from STX to the end of data that also XORs in each byte with its
// predecessor; not a standard CRC-16.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace envrecon::hw {

inline constexpr uint8_t kStx = 0x02;
inline constexpr uint8_t kAck = 0x06;
inline constexpr uint8_t kNak = 0x15;

uint16_t Lms2xxCrc(std::span<const uint8_t> bytes);

// A complete telegram to `address` carrying `payload` (command byte first).
std::vector<uint8_t> BuildLms2xxFrame(uint8_t address, std::span<const uint8_t> payload);

// True when `frame` is one whole telegram whose length field and CRC agree.
bool Lms2xxFrameValid(std::span<const uint8_t> frame);

}  // namespace envrecon::hw
