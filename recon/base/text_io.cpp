#include "recon/base/text_io.h"

#include <cmath>

namespace envrecon {

std::string FormatDouble(double v) {
  std::string s;
  AppendDouble(s, v);
  return s;
}

void AppendDouble(std::string& out, double v) {
  char buf[32];
  auto res = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, res.ptr);
}

void AppendInt(std::string& out, long long v) {
  char buf[24];
  auto res = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, res.ptr);
}

bool TextCursor::NextLine() {
  while (pos_ < text_.size()) {
    size_t end = text_.find('\n', pos_);
    unterminated_ = end == std::string_view::npos;
    if (unterminated_) end = text_.size();
    line_ = text_.substr(pos_, end - pos_);
    if (!line_.empty() && line_.back() == '\r') line_.remove_suffix(1);
    pos_ = end + 1;
    ++line_no_;
    col_ = 0;
    SkipSpaces();
    if (col_ < line_.size() && line_[col_] != '#') return true;
  }
  return false;
}

void TextCursor::SkipSpaces() {
  while (col_ < line_.size() && (line_[col_] == ' ' || line_[col_] == '\t')) ++col_;
}

bool TextCursor::AtEndOfLine() {
  SkipSpaces();
  return col_ >= line_.size();
}

std::string_view TextCursor::Word(const char* what) {
  SkipSpaces();
  if (col_ >= line_.size()) Fail(std::string("expected ") + what + ", found end of line" +
                                 (unterminated_ ? " (file truncated?)" : ""));
  size_t start = col_;
  while (col_ < line_.size() && line_[col_] != ' ' && line_[col_] != '\t') ++col_;
  return line_.substr(start, col_ - start);
}

double TextCursor::Double(const char* what) {
  std::string_view w = Word(what);
  double v = 0;
  auto res = std::from_chars(w.data(), w.data() + w.size(), v);
  if (res.ec != std::errc() || res.ptr != w.data() + w.size() || !std::isfinite(v))
    Fail(std::string("expected ") + what + " (a finite number), found '" + Printable(w) + "'");
  return v;
}

double TextCursor::Number(const char* what) {
  std::string_view w = Word(what);
  double v = 0;
  auto res = std::from_chars(w.data(), w.data() + w.size(), v);
  if (res.ec != std::errc() || res.ptr != w.data() + w.size())
    Fail(std::string("expected ") + what + " (a number), found '" + Printable(w) + "'");
  return v;
}

long long TextCursor::Int(const char* what, long long min, long long max) {
  std::string_view w = Word(what);
  long long v = 0;
  auto res = std::from_chars(w.data(), w.data() + w.size(), v);
  if (res.ec != std::errc() || res.ptr != w.data() + w.size())
    Fail(std::string("expected ") + what + " (an integer), found '" + Printable(w) + "'");
  if (v < min || v > max)
    Fail(std::string(what) + " " + std::to_string(v) + " is outside [" + std::to_string(min) + ", " +
         std::to_string(max) + "]");
  return v;
}

void TextCursor::ExpectEndOfLine() {
  if (!AtEndOfLine()) Fail("unexpected extra text '" + Printable(line_.substr(col_)) + "'");
}

void TextCursor::Fail(const std::string& message) const { throw InputError::AtLine(file_, line_no_, message); }

std::string Printable(std::string_view text, size_t max_chars) {
  static const char* kHex = "0123456789ABCDEF";
  std::string out;
  size_t shown = 0;
  for (const char ch : text) {
    if (shown == max_chars) return out + "...";
    const auto c = static_cast<unsigned char>(ch);
    if (c >= 0x20 && c < 0x7F) out += ch;
    else out += std::string("\\x") + kHex[c >> 4] + kHex[c & 15];
    ++shown;
  }
  return out;
}

bool IsValidUtf8(std::string_view text) {
  size_t i = 0;
  const size_t n = text.size();
  while (i < n) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c < 0x80) {
      ++i;
      continue;
    }
    // The sequence's length and the range of its second byte (RFC 3629, sec. 4).
    int len = 0;
    unsigned char lo = 0x80, hi = 0xBF;
    if (c >= 0xC2 && c <= 0xDF) len = 2;
    else if (c == 0xE0) len = 3, lo = 0xA0;
    else if ((c >= 0xE1 && c <= 0xEC) || c == 0xEE || c == 0xEF) len = 3;
    else if (c == 0xED) len = 3, hi = 0x9F;  // no surrogates
    else if (c == 0xF0) len = 4, lo = 0x90;
    else if (c >= 0xF1 && c <= 0xF3) len = 4;
    else if (c == 0xF4) len = 4, hi = 0x8F;  // nothing beyond U+10FFFF
    else return false;
    if (i + static_cast<size_t>(len) > n) return false;
    const auto c1 = static_cast<unsigned char>(text[i + 1]);
    if (c1 < lo || c1 > hi) return false;
    for (int k = 2; k < len; ++k) {
      const auto ck = static_cast<unsigned char>(text[i + static_cast<size_t>(k)]);
      if (ck < 0x80 || ck > 0xBF) return false;
    }
    i += static_cast<size_t>(len);
  }
  return true;
}

}  // namespace envrecon
