// Trinamic TMCL, the binary protocol of Trinamic's stepper modules (TMCM-1110
// and kin) that drive the scanner's tilt (pure functions, no I/O).
//
// TMCL firmware manual (facts): a command is 9 bytes: module address,
// command number, type, motor/bank, a 32-bit big-endian value, and a
// checksum that is the 8-bit sum of the first 8 bytes. A reply is 9 bytes:
// reply (host) address, module address, status, command number, value,
// checksum. Status 100: success; 101: command stored in EEPROM; 1: wrong
// checksum; 2: invalid command; 3: wrong type; 4: invalid value; 5:
// configuration EEPROM locked; 6: command not available.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>

namespace envrecon::hw {

using TmclFrame = std::array<uint8_t, 9>;

enum class TmclCommand : uint8_t {
  kRotateRight = 1, kRotateLeft = 2, kStop = 3, kMoveToPosition = 4,
  kSetAxisParameter = 5, kGetAxisParameter = 6, kReferenceSearch = 13,
};

// Axis parameters (TMCL firmware manual, axis parameter table).
enum class TmclAxisParameter : uint8_t {
  kTargetPosition = 0, kActualPosition = 1, kTargetSpeed = 2, kActualSpeed = 3,
  kMaxPositioningSpeed = 4, kMaxAcceleration = 5, kPositionReached = 8,
};

struct TmclRequest {
  uint8_t address = 1;
  TmclCommand command = TmclCommand::kGetAxisParameter;
  uint8_t type = 0;
  uint8_t motor = 0;
  int32_t value = 0;
};

struct TmclReply {
  uint8_t reply_address = 2;
  uint8_t module_address = 1;
  uint8_t status = 100;
  uint8_t command = 0;
  int32_t value = 0;
  bool ok() const { return status == 100 || status == 101; }
};

uint8_t TmclChecksum(std::span<const uint8_t, 9> frame);  // sum of bytes 0..7
TmclFrame EncodeTmcl(const TmclRequest& request);
TmclFrame EncodeTmcl(const TmclReply& reply);
// InputError (naming the byte) for a wrong checksum.
TmclRequest DecodeTmclRequest(std::span<const uint8_t, 9> frame);
TmclReply DecodeTmclReply(std::span<const uint8_t, 9> frame);
std::string TmclStatusText(uint8_t status);

// The requests the tilt driver sends.
TmclRequest TmclMoveTo(int32_t microsteps, uint8_t address = 1, uint8_t motor = 0);  // MVP ABS
TmclRequest TmclGetActualPosition(uint8_t address = 1, uint8_t motor = 0);           // GAP 1
TmclRequest TmclGetPositionReached(uint8_t address = 1, uint8_t motor = 0);          // GAP 8
TmclRequest TmclSetMaxSpeed(int32_t speed, uint8_t address = 1, uint8_t motor = 0);  // SAP 4
TmclRequest TmclSetMaxAcceleration(int32_t accel, uint8_t address = 1, uint8_t motor = 0);  // SAP 5
// RFS: type 0 starts the reference search, 1 stops it, 2 asks whether it runs (value != 0).
TmclRequest TmclReferenceSearch(uint8_t type, uint8_t address = 1, uint8_t motor = 0);

}  // namespace envrecon::hw
