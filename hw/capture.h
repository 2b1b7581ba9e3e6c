// Raw device captures: the TCP byte streams of a pcapng file, and the scan
// lines in a capture of any of the scanner protocols (what `envrecon decode`
// prints).
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "hw/device_scan.h"
#include "hw/lms2xx.h"

namespace envrecon::hw {

// One direction of one TCP connection, its payload bytes in sequence order.
struct TcpStream {
  std::string from, to;        // "192.168.0.1:2112"
  std::vector<uint8_t> bytes;
  uint64_t missing_bytes = 0;  // sequence gaps the capture did not hold (the bytes are left out)
  double first_time_s = 0.0;   // capture time of its first segment
};

// pcapng (little- or big-endian sections; Ethernet, raw IP, Linux cooked
// links; IPv4 and IPv6; retransmissions dropped). InputError naming the byte
// where the file breaks. A file that ends inside its last block (a capture
// cut short) gives every stream up to it and says where in `truncated`
// (without it, that too is an InputError).
std::vector<TcpStream> ReadPcapngTcpStreams(std::span<const uint8_t> file, const std::string& where,
                                            std::string* truncated = nullptr);
bool LooksLikePcapng(std::span<const uint8_t> file);
// Classic pcap, what `tcpdump -w` writes (pcap-savefile(5): either byte
// order, microsecond or nanosecond timestamps), likewise.
std::vector<TcpStream> ReadPcapTcpStreams(std::span<const uint8_t> file, const std::string& where,
                                          std::string* truncated = nullptr);
bool LooksLikePcap(std::span<const uint8_t> file);

enum class CaptureProtocol { kLms2xx, kColaA, kColaB };
std::optional<CaptureProtocol> ParseCaptureProtocol(const std::string& name);  // lms2xx, cola-a, cola-b
std::string ToString(CaptureProtocol p);
// Guesses from the first bytes: 02 02 02 02 is CoLa-B, STX and "sRA "/"sSN "/"sAN " CoLa-A, else LMS2xx.
CaptureProtocol GuessCaptureProtocol(std::span<const uint8_t> bytes);

struct CaptureDecodeOptions {
  Lms2xxMeasuringMode measuring_mode = Lms2xxMeasuringMode::k8mFieldsABDazzle;  // LMS2xx only
  Lms2xxVariant variant;                                                          // LMS2xx only
  void Check() const;  // throws OptionError: a measuring mode the LMS2xx has, a field of view of 0 (from the data), 100 or 180
};

struct CaptureReport {
  std::vector<DeviceScan> scans;
  uint64_t telegrams = 0;       // whole telegrams that checked
  uint64_t other_telegrams = 0; // that were not scan data (ACKs, other replies and requests)
  uint64_t bad_frames = 0;      // failed a CRC or checksum, or scan data that did not parse
  uint64_t skipped_bytes = 0;   // bytes outside any telegram
  std::vector<std::string> errors;  // the first few bad frames' messages
};

// Every scan line in a byte stream of `protocol`; bad frames are counted, never fatal.
CaptureReport DecodeCapture(std::span<const uint8_t> bytes, CaptureProtocol protocol, const CaptureDecodeOptions& options = {});

// A capture file's scan lines, as `envrecon decode` reads it: a pcapng's or
// pcap's TCP streams each decoded on its own (a stream with nothing in it
// left out when there are several), anything else as the bytes themselves.
// `protocol` nullopt: guessed per stream. InputError for a broken capture.
struct CaptureSource {
  std::string name;           // the file, and for a pcapng the stream ("file (a -> b)")
  CaptureProtocol protocol = CaptureProtocol::kLms2xx;
  uint64_t missing_bytes = 0; // a pcapng stream's sequence gaps
  CaptureReport report;
};
struct CaptureFile {
  std::string container;  // pcapng, pcap, or raw (the bytes of a port or socket)
  std::string truncated;  // where a capture ended inside its last block ("byte N: ..."), empty when whole
  std::vector<CaptureSource> sources;
};
CaptureFile DecodeCaptureFile(std::span<const uint8_t> bytes, const std::string& file, std::optional<CaptureProtocol> protocol,
                              const CaptureDecodeOptions& options = {});

// The scan lines as CSV, one row each: counter, device time (s), start angle
// and step (deg), the number of ranges, the ranges (m; "nan" where none).
std::string ScanLinesCsv(const std::vector<CaptureSource>& sources);

}  // namespace envrecon::hw
