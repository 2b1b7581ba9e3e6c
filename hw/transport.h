// Byte transports for the drivers: serial ports through termios, TCP, and
// pseudo-terminal pairs for the emulators. Every read takes a timeout; errors
// are TransportError naming the device.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>

namespace envrecon::hw {

using Millis = std::chrono::milliseconds;

// The link failed (could not open, the peer hung up, a write failed): the
// driver may reconnect. Distinct from InputError (bad bytes) and from a
// timeout, which a read reports by returning 0.
class TransportError : public std::runtime_error {
 public:
  explicit TransportError(const std::string& m) : std::runtime_error(m) {}
};

class ByteLink {
 public:
  virtual ~ByteLink() = default;
  // Writes every byte (blocking until the OS took them).
  virtual void Write(std::span<const uint8_t> bytes) = 0;
  // Reads what has come, waiting at most `timeout` for the first byte;
  // returns 0 when nothing came in time.
  virtual size_t Read(std::span<uint8_t> buffer, Millis timeout) = 0;
  // Drops unread input (after a timeout, to resynchronise).
  virtual void DiscardInput() = 0;
  // Closes and opens again (the device was reset or unplugged).
  virtual void Reopen() = 0;
  // Changes the line speed (serial links; others ignore it).
  virtual void SetBaud(int /*baud*/) {}
  virtual std::string Name() const = 0;
};

// A file descriptor with poll()-based reads, shared by the links below.
class FdLink : public ByteLink {
 public:
  ~FdLink() override;
  void Write(std::span<const uint8_t> bytes) override;
  size_t Read(std::span<uint8_t> buffer, Millis timeout) override;
  void DiscardInput() override;
  int fd() const { return fd_; }

 protected:
  void CloseFd();
  int fd_ = -1;
};

// A serial port (or the slave side of a pty) in raw 8N1 mode without flow
// control. Baud rates: the standard ones up to 500000 (B500000).
class SerialPort : public FdLink {
 public:
  SerialPort(std::string path, int baud);
  void Reopen() override;
  void SetBaud(int baud) override;
  std::string Name() const override { return path_; }
  int baud() const { return baud_; }

 private:
  void Open();
  std::string path_;
  int baud_;
};

// A TCP client connection with a connect timeout.
class TcpLink : public FdLink {
 public:
  TcpLink(std::string host, int port, Millis connect_timeout = Millis(3000));
  void Reopen() override;
  std::string Name() const override { return host_ + ":" + std::to_string(port_); }

 private:
  void Connect();
  std::string host_;
  int port_;
  Millis connect_timeout_;
};

// termios speed constant for a baud rate; TransportError for one Linux lacks.
unsigned BaudConstant(int baud);
int BaudFromConstant(unsigned speed);  // 0 when not a known rate

// A pseudo-terminal pair (openpty): the emulator serves the master, the
// driver opens slave_path() as a serial port.
class PtyPair {
 public:
  PtyPair();
  ~PtyPair();
  PtyPair(const PtyPair&) = delete;
  PtyPair& operator=(const PtyPair&) = delete;
  int master() const { return master_; }
  const std::string& slave_path() const { return slave_path_; }

 private:
  int master_ = -1, slave_ = -1;
  std::string slave_path_;
};

// A listening TCP socket on loopback for the emulators (port 0: any free one).
class TcpListener {
 public:
  explicit TcpListener(int port = 0);
  ~TcpListener();
  TcpListener(const TcpListener&) = delete;
  TcpListener& operator=(const TcpListener&) = delete;
  int port() const { return port_; }
  // The next client's fd, or -1 when none came within the timeout.
  int Accept(Millis timeout);

 private:
  int fd_ = -1, port_ = 0;
};

// Sleeps for as long as `bytes` take on a line at `baud` (10 bits a byte).
void PaceBytes(size_t bytes, int baud);

}  // namespace envrecon::hw
