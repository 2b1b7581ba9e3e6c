// The FLIR / Directed Perception pan-tilt unit ASCII protocol (PTU-D46 and
// kin) for the camera (pure functions, no I/O).
//
// PTU command reference (facts): commands are letters and an optional
// argument ending in a delimiter (space or CR); "PP<n>"/"TP<n>" set the
// absolute pan/tilt position in positions, "PP"/"TP" query it, "PR"/"TR" the
// resolution in seconds of arc per position, "PN"/"PX" and "TN"/"TX" the
// limits, "A" waits for the last move to end, "FT"/"FV" terse or verbose
// feedback, "ED"/"EE" echo off or on. Replies are one line ending in CR LF:
// "*" and what was asked (verbose "* Current Pan position is 100", terse
// "* 100"), or "!" and the error ("! Maximum allowable Pan position is 3090").
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace envrecon::hw {

enum class PtuAxis { kPan, kTilt };

std::string PtuSetPosition(PtuAxis axis, long positions);  // "PP-300 "
std::string PtuQueryPosition(PtuAxis axis);                // "PP "
std::string PtuQueryResolution(PtuAxis axis);              // "PR "
std::string PtuQueryMinimum(PtuAxis axis);                 // "PN "
std::string PtuQueryMaximum(PtuAxis axis);                 // "PX "
std::string PtuAwait();                                    // "A "
std::string PtuTerse();                                    // "FT "
std::string PtuEchoOff();                                  // "ED "

struct PtuReply {
  bool ok = false;               // "*" (else "!")
  std::string text;              // after the mark, trimmed
  std::optional<double> number;  // the one number in the text, if there is exactly one
};

// One reply line (without CR LF). An echoed command before the mark is
// skipped. InputError (naming the column) for a line with neither mark.
PtuReply ParsePtuReply(std::string_view line);

// Splits a byte stream into reply lines at LF (a CR before it dropped).
class PtuLines {
 public:
  explicit PtuLines(size_t max_line = 256) : max_(max_line) {}
  void Feed(std::string_view bytes) { buf_ += bytes; }
  // The next whole line; nothing until its LF has come. A line longer than
  // the limit is dropped (counted) up to its LF.
  std::optional<std::string> Next();
  uint64_t dropped() const { return dropped_; }
  size_t Pending() const { return buf_.size(); }  // bytes of a line not yet ended

 private:
  size_t max_;
  std::string buf_;
  bool skipping_ = false;
  uint64_t dropped_ = 0;
};

// Arc seconds per position to radians per position.
double PtuRadiansPerPosition(double arc_seconds);

}  // namespace envrecon::hw
