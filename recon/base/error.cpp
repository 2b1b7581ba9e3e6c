#include "recon/base/error.h"

namespace envrecon {

InputError InputError::AtLine(const std::string& file, long line, const std::string& message) {
  if (line <= 0) return InputError(file + ": " + message);
  return InputError(file + ":" + std::to_string(line) + ": " + message);
}

InputError InputError::AtField(const std::string& file, const std::string& field, const std::string& message) {
  return InputError(file + ": " + field + ": " + message);
}

InputError InputError::AtByte(const std::string& file, long long byte, const std::string& message) {
  return InputError(file + ": byte " + std::to_string(byte) + ": " + message);
}

}  // namespace envrecon
