#include "hw/tmcl.h"

#include "recon/base/error.h"

namespace envrecon::hw {
namespace {

void PutValue(TmclFrame& f, int32_t v) {
  const uint32_t u = static_cast<uint32_t>(v);
  for (int i = 0; i < 4; ++i) f[4 + i] = static_cast<uint8_t>(u >> (24 - 8 * i));
}

int32_t GetValue(std::span<const uint8_t, 9> f) {
  uint32_t u = 0;
  for (int i = 0; i < 4; ++i) u = (u << 8) | f[4 + i];
  return static_cast<int32_t>(u);
}

void Check(std::span<const uint8_t, 9> f, const char* what) {
  const uint8_t sum = TmclChecksum(f);
  if (sum != f[8])
    throw InputError::AtByte(what, 8, "checksum " + std::to_string(f[8]) + ", the bytes sum to " + std::to_string(sum));
}

}  // namespace

uint8_t TmclChecksum(std::span<const uint8_t, 9> f) {
  uint8_t s = 0;
  for (int i = 0; i < 8; ++i) s = static_cast<uint8_t>(s + f[i]);
  return s;
}

TmclFrame EncodeTmcl(const TmclRequest& r) {
  TmclFrame f{r.address, static_cast<uint8_t>(r.command), r.type, r.motor, 0, 0, 0, 0, 0};
  PutValue(f, r.value);
  f[8] = TmclChecksum(f);
  return f;
}

TmclFrame EncodeTmcl(const TmclReply& r) {
  TmclFrame f{r.reply_address, r.module_address, r.status, r.command, 0, 0, 0, 0, 0};
  PutValue(f, r.value);
  f[8] = TmclChecksum(f);
  return f;
}

TmclRequest DecodeTmclRequest(std::span<const uint8_t, 9> f) {
  Check(f, "TMCL command");
  return {f[0], static_cast<TmclCommand>(f[1]), f[2], f[3], GetValue(f)};
}

TmclReply DecodeTmclReply(std::span<const uint8_t, 9> f) {
  Check(f, "TMCL reply");
  return {f[0], f[1], f[2], f[3], GetValue(f)};
}

std::string TmclStatusText(uint8_t s) {
  switch (s) {
    case 100: return "success";
    case 101: return "command loaded into EEPROM";
    case 1: return "wrong checksum";
    case 2: return "invalid command";
    case 3: return "wrong type";
    case 4: return "invalid value";
    case 5: return "configuration EEPROM locked";
    case 6: return "command not available";
    default: return "unknown status " + std::to_string(s);
  }
}

TmclRequest TmclMoveTo(int32_t steps, uint8_t a, uint8_t m) { return {a, TmclCommand::kMoveToPosition, 0, m, steps}; }
TmclRequest TmclGetActualPosition(uint8_t a, uint8_t m) {
  return {a, TmclCommand::kGetAxisParameter, static_cast<uint8_t>(TmclAxisParameter::kActualPosition), m, 0};
}
TmclRequest TmclGetPositionReached(uint8_t a, uint8_t m) {
  return {a, TmclCommand::kGetAxisParameter, static_cast<uint8_t>(TmclAxisParameter::kPositionReached), m, 0};
}
TmclRequest TmclSetMaxSpeed(int32_t v, uint8_t a, uint8_t m) {
  return {a, TmclCommand::kSetAxisParameter, static_cast<uint8_t>(TmclAxisParameter::kMaxPositioningSpeed), m, v};
}
TmclRequest TmclSetMaxAcceleration(int32_t v, uint8_t a, uint8_t m) {
  return {a, TmclCommand::kSetAxisParameter, static_cast<uint8_t>(TmclAxisParameter::kMaxAcceleration), m, v};
}
TmclRequest TmclReferenceSearch(uint8_t type, uint8_t a, uint8_t m) {
  if (type > 2) throw OptionError("TMCL reference search type " + std::to_string(type) + " is not 0 (start), 1 (stop) or 2 (status)");
  return {a, TmclCommand::kReferenceSearch, type, m, 0};
}

}  // namespace envrecon::hw
