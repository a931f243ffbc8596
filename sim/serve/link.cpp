// The virtual board's serial line: pty (as sma_posix) or a TCP socket (as QEMU's -serial tcp).
#include "link.hpp"

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <stdlib.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <cstring>
#include <stdexcept>

namespace smatwin {

SerialLink::~SerialLink() {
  if (fd_ >= 0) close(fd_);
  if (listen_ >= 0) close(listen_);
  if (slave_ >= 0) close(slave_);
}

void SerialLink::OpenPty(const std::string& path) {
  int m = posix_openpt(O_RDWR | O_NOCTTY);
  if (m < 0 || grantpt(m) != 0 || unlockpt(m) != 0)
    throw std::runtime_error(std::string("cannot create a pty: ") + std::strerror(errno));
  const char* name = ptsname(m);
  if (name == nullptr) throw std::runtime_error("cannot create a pty: no slave name");
  slave_ = open(name, O_RDWR | O_NOCTTY);
  if (slave_ < 0) throw std::runtime_error(std::string("cannot open ") + name);
  struct termios tio;
  if (tcgetattr(slave_, &tio) == 0) {
    cfmakeraw(&tio);
    tcsetattr(slave_, TCSANOW, &tio);
  }
  fcntl(m, F_SETFL, fcntl(m, F_GETFL) | O_NONBLOCK);
  unlink(path.c_str());
  if (symlink(name, path.c_str()) != 0)
    throw std::runtime_error("--pty " + path + ": cannot create the link: " + std::strerror(errno));
  fd_ = m;
}

void SerialLink::ListenTcp(int port) {
  tcp_ = true;
  listen_ = socket(AF_INET, SOCK_STREAM, 0);
  if (listen_ < 0) throw std::runtime_error(std::string("socket: ") + std::strerror(errno));
  int one = 1;
  setsockopt(listen_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (bind(listen_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || listen(listen_, 4) != 0)
    throw std::runtime_error("--tcp " + std::to_string(port) + ": " + std::strerror(errno));
  fcntl(listen_, F_SETFL, fcntl(listen_, F_GETFL) | O_NONBLOCK);
}

bool SerialLink::Pump(TwinBoard& b) {
  bool moved = false;
  if (tcp_ && fd_ < 0) {
    int c = accept(listen_, nullptr, nullptr);
    if (c >= 0) {
      int one = 1;
      setsockopt(c, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      // A UART holds a few bytes, a loopback socket megabytes: with the kernel's default
      // buffer the unpaced twin queued seconds of telemetry ahead of every reply. A small
      // buffer makes a slow host stall board time instead (time stands still on pending
      // output), as the pty's 4 KB does for sma_posix.
      int sndbuf = 4096;
      setsockopt(c, SOL_SOCKET, SO_SNDBUF, &sndbuf, sizeof sndbuf);
      fcntl(c, F_SETFL, fcntl(c, F_GETFL) | O_NONBLOCK);
      fd_ = c;
    }
  }
  if (fd_ < 0) {  // nothing attached: the board's output goes nowhere
    if (b.TxUsed()) b.TxConsume(b.TxUsed()), moved = true;
    return moved;
  }
  uint8_t buf[4096];
  for (;;) {
    ssize_t n = read(fd_, buf, sizeof buf);
    if (n > 0) {
      b.Receive(buf, static_cast<size_t>(n));
      moved = true;
      continue;
    }
    if (tcp_ && (n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR))) {
      close(fd_);  // the client went away: wait for the next one
      fd_ = -1;
      return true;
    }
    break;
  }
  while (b.TxUsed()) {
    ssize_t n =
        tcp_ ? send(fd_, b.TxData(), b.TxUsed(), MSG_NOSIGNAL) : write(fd_, b.TxData(), b.TxUsed());
    if (n <= 0) break;
    b.TxConsume(static_cast<size_t>(n));
    moved = true;
  }
  return moved;
}

void SerialLink::Wait(int timeout_ms, bool want_write) {
  struct pollfd p {};
  if (fd_ >= 0) {
    p.fd = fd_;
    p.events = static_cast<short>(POLLIN | (want_write ? POLLOUT : 0));
  } else {
    p.fd = listen_;
    p.events = POLLIN;
  }
  poll(&p, 1, timeout_ms);
}

}  // namespace smatwin
