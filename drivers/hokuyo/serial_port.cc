// POSIX serial port: open in raw mode, poll-based timeouts.
#include "drivers/hokuyo/serial_port.h"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace armplan::hokuyo {
namespace {

std::string Errno(int err) { return std::strerror(err); }

int RemainingMs(std::chrono::steady_clock::time_point deadline) {
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
      deadline - std::chrono::steady_clock::now());
  return left.count() < 0 ? 0 : static_cast<int>(left.count());
}

}  // namespace

SerialPort::~SerialPort() { Close(); }

SerialPort::SerialPort(SerialPort&& other) noexcept
    : fd_(other.fd_), path_(std::move(other.path_)) {
  other.fd_ = -1;
}

SerialPort& SerialPort::operator=(SerialPort&& other) noexcept {
  if (this != &other) {
    Close();
    fd_ = other.fd_;
    path_ = std::move(other.path_);
    other.fd_ = -1;
  }
  return *this;
}

StatusOr<SerialPort> SerialPort::Open(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return UnavailableError("open " + path + ": " + Errno(errno));
  termios tio{};
  if (::tcgetattr(fd, &tio) == 0) {
    ::cfmakeraw(&tio);  // no echo, no CR/LF translation: SCIP bytes pass untouched
    tio.c_cflag |= CLOCAL | CREAD;
    tio.c_cc[VMIN] = 1;  // with O_NONBLOCK: no data is EAGAIN, so 0 bytes means hang-up
    tio.c_cc[VTIME] = 0;
    ::cfsetispeed(&tio, B115200);  // ignored by CDC-ACM and ptys; set for real UARTs
    ::cfsetospeed(&tio, B115200);
    if (::tcsetattr(fd, TCSANOW, &tio) != 0) {
      const int err = errno;
      ::close(fd);
      return UnavailableError("tcsetattr " + path + ": " + Errno(err));
    }
  }  // not a tty (a plain file or fifo in tests): use it as it is
  SerialPort port;
  port.fd_ = fd;
  port.path_ = path;
  return port;
}

void SerialPort::Close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

void SerialPort::FlushInput() {
  if (fd_ < 0) return;
  ::tcflush(fd_, TCIFLUSH);
  char buf[4096];
  while (::read(fd_, buf, sizeof buf) > 0) {
  }
}

Status SerialPort::Write(std::string_view bytes, std::chrono::milliseconds timeout) {
  if (fd_ < 0) return UnavailableError("write: port " + path_ + " is not open");
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno != EAGAIN && errno != EINTR) {
      return UnavailableError("write " + path_ + ": " + Errno(errno));
    }
    pollfd p{fd_, POLLOUT, 0};
    const int left = RemainingMs(deadline);
    if (left == 0) {
      return DeadlineExceededError("write " + path_ + ": expected " + std::to_string(bytes.size()) +
                                   " bytes taken within " + std::to_string(timeout.count()) +
                                   " ms, got " + std::to_string(done));
    }
    const int r = ::poll(&p, 1, left);
    if (r > 0 && (p.revents & (POLLHUP | POLLERR | POLLNVAL))) {
      return UnavailableError("write " + path_ + ": device hung up");
    }
  }
  return OkStatus();
}

StatusOr<std::size_t> SerialPort::Read(char* buffer, std::size_t capacity,
                                       std::chrono::milliseconds timeout) {
  if (fd_ < 0) return UnavailableError("read: port " + path_ + " is not open");
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    const ssize_t n = ::read(fd_, buffer, capacity);
    if (n > 0) return static_cast<std::size_t>(n);
    if (n == 0) return UnavailableError("read " + path_ + ": end of file (device gone)");
    if (errno != EAGAIN && errno != EINTR) {
      return UnavailableError("read " + path_ + ": " + Errno(errno));
    }
    const int left = RemainingMs(deadline);
    if (left == 0) return std::size_t{0};
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, left);
    if (r < 0 && errno != EINTR) return UnavailableError("poll " + path_ + ": " + Errno(errno));
    if (r > 0 && !(p.revents & POLLIN) && (p.revents & (POLLHUP | POLLERR | POLLNVAL))) {
      return UnavailableError("read " + path_ + ": device hung up");
    }
  }
}

}  // namespace armplan::hokuyo
