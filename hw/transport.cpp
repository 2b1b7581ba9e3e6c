#include "hw/transport.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <pty.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <thread>

namespace envrecon::hw {
namespace {

std::string Errno() { return std::strerror(errno); }

}  // namespace

FdLink::~FdLink() { CloseFd(); }

void FdLink::CloseFd() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

void FdLink::Write(std::span<const uint8_t> bytes) {
  if (fd_ < 0) throw TransportError(Name() + ": not open");
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n < 0 && (errno == EINTR || errno == EAGAIN)) {
      pollfd p{fd_, POLLOUT, 0};
      ::poll(&p, 1, 100);
      continue;
    }
    if (n <= 0) throw TransportError(Name() + ": write failed (" + Errno() + ")");
    done += static_cast<size_t>(n);
  }
}

size_t FdLink::Read(std::span<uint8_t> buffer, Millis timeout) {
  if (fd_ < 0) throw TransportError(Name() + ": not open");
  pollfd p{fd_, POLLIN, 0};
  int r;
  do r = ::poll(&p, 1, static_cast<int>(timeout.count()));
  while (r < 0 && errno == EINTR);
  if (r < 0) throw TransportError(Name() + ": poll failed (" + Errno() + ")");
  if (r == 0) return 0;
  const ssize_t n = ::read(fd_, buffer.data(), buffer.size());
  if (n > 0) return static_cast<size_t>(n);
  if (n < 0 && (errno == EAGAIN || errno == EINTR)) return 0;
  throw TransportError(Name() + ": the device hung up" + (n < 0 ? " (" + Errno() + ")" : std::string()));
}

void FdLink::DiscardInput() {
  if (fd_ < 0) return;
  uint8_t buf[4096];
  while (Read(buf, Millis(0)) > 0) {}
}

unsigned BaudConstant(int baud) {
  switch (baud) {
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 500000: return B500000;
    default: throw TransportError("baud rate " + std::to_string(baud) + " is not one this driver sets (9600 ... 500000)");
  }
}

int BaudFromConstant(unsigned speed) {
  for (int b : {9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000})
    if (BaudConstant(b) == speed) return b;
  return 0;
}

SerialPort::SerialPort(std::string path, int baud) : path_(std::move(path)), baud_(baud) {
  BaudConstant(baud);
  Open();
}

void SerialPort::Open() {
  CloseFd();
  fd_ = ::open(path_.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) throw TransportError(path_ + ": cannot open (" + Errno() + ")");
  SetBaud(baud_);
}

void SerialPort::SetBaud(int baud) {
  termios t{};
  if (::tcgetattr(fd_, &t) != 0) throw TransportError(path_ + ": not a serial port (" + Errno() + ")");
  ::cfmakeraw(&t);
  t.c_cflag |= CLOCAL | CREAD;
  t.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | PARENB | CRTSCTS);
  t.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
  t.c_cc[VMIN] = 0;
  t.c_cc[VTIME] = 0;
  const speed_t s = BaudConstant(baud);
  ::cfsetispeed(&t, s);
  ::cfsetospeed(&t, s);
  if (::tcsetattr(fd_, TCSANOW, &t) != 0) throw TransportError(path_ + ": cannot set " + std::to_string(baud) + " baud (" + Errno() + ")");
  baud_ = baud;
}

void SerialPort::Reopen() { Open(); }

TcpLink::TcpLink(std::string host, int port, Millis connect_timeout)
    : host_(std::move(host)), port_(port), connect_timeout_(connect_timeout) {
  Connect();
}

void TcpLink::Connect() {
  CloseFd();
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  if (const int e = ::getaddrinfo(host_.c_str(), std::to_string(port_).c_str(), &hints, &res); e != 0)
    throw TransportError(Name() + ": " + ::gai_strerror(e));
  std::string why = "no address";
  for (addrinfo* a = res; a; a = a->ai_next) {
    const int fd = ::socket(a->ai_family, a->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC, a->ai_protocol);
    if (fd < 0) continue;
    int r = ::connect(fd, a->ai_addr, a->ai_addrlen);
    if (r < 0 && errno == EINPROGRESS) {
      pollfd p{fd, POLLOUT, 0};
      r = ::poll(&p, 1, static_cast<int>(connect_timeout_.count()));
      int err = 0;
      socklen_t len = sizeof err;
      if (r == 1 && ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len) == 0 && err == 0) r = 0;
      else why = r == 0 ? "connection timed out" : std::strerror(err ? err : errno), r = -1;
    } else if (r < 0) {
      why = Errno();
    }
    if (r == 0) {
      const int one = 1;
      ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      fd_ = fd;
      break;
    }
    ::close(fd);
  }
  ::freeaddrinfo(res);
  if (fd_ < 0) throw TransportError(Name() + ": cannot connect (" + why + ")");
}

void TcpLink::Reopen() { Connect(); }

PtyPair::PtyPair() {
  char name[256] = {};
  termios t{};
  ::cfmakeraw(&t);
  if (::openpty(&master_, &slave_, name, &t, nullptr) != 0) throw TransportError(std::string("openpty failed (") + Errno() + ")");
  slave_path_ = name;
  ::fcntl(master_, F_SETFL, ::fcntl(master_, F_GETFL) | O_NONBLOCK);
  ::fcntl(master_, F_SETFD, FD_CLOEXEC);
  ::fcntl(slave_, F_SETFD, FD_CLOEXEC);
  // The slave stays open here too: the master does not see a hang-up while
  // the driver reopens its side.
}

PtyPair::~PtyPair() {
  if (master_ >= 0) ::close(master_);
  if (slave_ >= 0) ::close(slave_);
}

TcpListener::TcpListener(int port) {
  fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw TransportError("socket: " + Errno());
  const int one = 1;
  ::setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<uint16_t>(port));
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::listen(fd_, 4) != 0)
    throw TransportError("127.0.0.1:" + std::to_string(port) + ": cannot listen (" + Errno() + ")");
  socklen_t len = sizeof a;
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
  port_ = ntohs(a.sin_port);
}

TcpListener::~TcpListener() {
  if (fd_ >= 0) ::close(fd_);
}

int TcpListener::Accept(Millis timeout) {
  pollfd p{fd_, POLLIN, 0};
  if (::poll(&p, 1, static_cast<int>(timeout.count())) != 1) return -1;
  const int c = ::accept4(fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
  if (c >= 0) {
    const int one = 1;
    ::setsockopt(c, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  }
  return c;
}

void PaceBytes(size_t bytes, int baud) {
  if (baud <= 0 || bytes == 0) return;
  std::this_thread::sleep_for(std::chrono::microseconds(static_cast<long long>(bytes) * 10'000'000LL / baud));
}

}  // namespace envrecon::hw
