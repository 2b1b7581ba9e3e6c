#include "hw/ptu.h"

#include <cctype>
#include <charconv>
#include <numbers>

#include "recon/base/error.h"

namespace envrecon::hw {
namespace {

char Letter(PtuAxis a) { return a == PtuAxis::kPan ? 'P' : 'T'; }

std::string Trim(std::string_view s) {
  size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return std::string(s.substr(b, e - b));
}

}  // namespace

std::string PtuSetPosition(PtuAxis a, long p) { return std::string(1, Letter(a)) + "P" + std::to_string(p) + " "; }
std::string PtuQueryPosition(PtuAxis a) { return std::string(1, Letter(a)) + "P "; }
std::string PtuQueryResolution(PtuAxis a) { return std::string(1, Letter(a)) + "R "; }
std::string PtuQueryMinimum(PtuAxis a) { return std::string(1, Letter(a)) + "N "; }
std::string PtuQueryMaximum(PtuAxis a) { return std::string(1, Letter(a)) + "X "; }
std::string PtuAwait() { return "A "; }
std::string PtuTerse() { return "FT "; }
std::string PtuEchoOff() { return "ED "; }

PtuReply ParsePtuReply(std::string_view line) {
  const size_t mark = line.find_first_of("*!");
  if (mark == std::string_view::npos)
    throw InputError::AtByte("PTU reply", static_cast<long long>(line.size()), "no '*' or '!' in \"" + Trim(line.substr(0, 64)) + "\"");
  PtuReply r;
  r.ok = line[mark] == '*';
  r.text = Trim(line.substr(mark + 1));
  // The one number of the text: "Current Pan position is -300", "185.142857 seconds arc per position".
  int found = 0;
  double value = 0;
  const char* p = r.text.data();
  const char* end = p + r.text.size();
  while (p < end) {
    const bool starts = std::isdigit(static_cast<unsigned char>(*p)) ||
                        ((*p == '-' || *p == '+') && p + 1 < end && std::isdigit(static_cast<unsigned char>(p[1])));
    const bool at_word = p == r.text.data() || std::isspace(static_cast<unsigned char>(p[-1]));
    if (starts && at_word) {
      double v = 0;
      const char* q = *p == '+' ? p + 1 : p;
      const auto res = std::from_chars(q, end, v);
      if (res.ec == std::errc() && (res.ptr == end || std::isspace(static_cast<unsigned char>(*res.ptr)))) {
        ++found, value = v;
        p = res.ptr;
        continue;
      }
    }
    ++p;
  }
  if (found == 1) r.number = value;
  return r;
}

std::optional<std::string> PtuLines::Next() {
  for (;;) {
    const size_t lf = buf_.find('\n');
    if (lf == std::string::npos) {
      if (buf_.size() > max_) {  // a runaway line: drop what came, skip to its end
        buf_.clear();
        if (!skipping_) ++dropped_;
        skipping_ = true;
      }
      return std::nullopt;
    }
    std::string line = buf_.substr(0, lf);
    buf_.erase(0, lf + 1);
    if (skipping_ || line.size() > max_) {
      if (!skipping_) ++dropped_;
      skipping_ = false;
      continue;
    }
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return line;
  }
}

double PtuRadiansPerPosition(double arc_seconds) { return arc_seconds / 3600.0 * std::numbers::pi / 180.0; }

}  // namespace envrecon::hw
