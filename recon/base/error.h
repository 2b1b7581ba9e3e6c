// Errors for bad input: every message names the file and where in it.
#pragma once

#include <stdexcept>
#include <string>

namespace envrecon {

// Raised for malformed or inconsistent input (files, configs, telegrams).
// what() reads "FILE:LINE: message", "FILE: field: message" or
// "FILE: byte N: message", so the CLI can print it as the one error line.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}

  // "file:line: message" (line is 1-based; 0 omits it).
  static InputError AtLine(const std::string& file, long line, const std::string& message);
  // "file: field: message" for structured files (JSON/YAML paths such as rig.scanner.fov_rad).
  static InputError AtField(const std::string& file, const std::string& field, const std::string& message);
  // "file: byte N: message" for binary streams.
  static InputError AtByte(const std::string& file, long long byte, const std::string& message);
};

// Raised for options that break their documented constraints (Options::Check()).
class OptionError : public std::invalid_argument {
 public:
  explicit OptionError(const std::string& message) : std::invalid_argument(message) {}
};

}  // namespace envrecon
