// Line-oriented text parsing with exact number round trips and line numbers in errors.
#pragma once

#include <charconv>
#include <cstdint>
#include <string>
#include <string_view>

#include "recon/base/error.h"

namespace envrecon {

// Shortest text that parses back to exactly `v` (std::to_chars).
std::string FormatDouble(double v);
void AppendDouble(std::string& out, double v);
void AppendInt(std::string& out, long long v);

// Text from a file as a message may quote it: at most `max_chars`
// characters ("..." after), bytes that are not printable ASCII as \xNN.
std::string Printable(std::string_view text, size_t max_chars = 40);

// Whether `text` is well-formed UTF-8 (RFC 3629: no overlong forms, no
// surrogates, nothing beyond U+10FFFF): text that JSON can carry.
bool IsValidUtf8(std::string_view text);

// Splits a whole file into lines and the tokens of one line, reporting
// failures as "file:line: ...". Lines starting with '#' are comments.
class TextCursor {
 public:
  // `first_line`: the number of the text's first line in its file (a part of a file).
  TextCursor(std::string_view text, std::string file, long first_line = 1)
      : text_(text), file_(std::move(file)), line_no_(first_line - 1) {}

  // Advances to the next non-empty, non-comment line; false at end of file.
  bool NextLine();
  long line_number() const { return line_no_; }
  const std::string& file() const { return file_; }
  // True when the current line had no trailing newline (a truncated last line).
  bool line_unterminated() const { return unterminated_; }

  bool AtEndOfLine();  // skips spaces
  std::string_view Word(const char* what);
  double Double(const char* what);  // finite values only
  double Number(const char* what);  // any double, "nan" and "inf" too (a cloud's absent points)
  long long Int(const char* what, long long min, long long max);
  void ExpectEndOfLine();

  [[noreturn]] void Fail(const std::string& message) const;

 private:
  void SkipSpaces();
  std::string_view text_;
  std::string file_;
  size_t pos_ = 0;        // start of the next line
  std::string_view line_;
  size_t col_ = 0;
  long line_no_ = 0;
  bool unterminated_ = false;
};

}  // namespace envrecon
