// POSIX serial port: termios2 (BOTHER) for any baud rate, ppoll for nanosecond deadlines.
#include "drivers/serial/port.h"

// <asm/termbits.h> defines struct termios2 and clashes with <termios.h> and <sys/ioctl.h>,
// so ioctl is declared by hand and neither header is included in this file.
#include <asm/ioctls.h>
#include <asm/termbits.h>
#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <fstream>

#include "common/str_format.h"

extern "C" int ioctl(int fd, unsigned long request, ...) noexcept;

namespace armplan::serial {
namespace {

using Clock = std::chrono::steady_clock;

//! "what: strerror(errno)"; errno is read before anything else can change it.
std::string Errno(const char* what, const std::string& path) {
  const int err = errno;
  return StrFormat("%s %s: %s", what, path.c_str(), std::strerror(err));
}

timespec ToTimespec(Clock::duration left) {
  const long long ns =
      std::max<long long>(0, std::chrono::duration_cast<std::chrono::nanoseconds>(left).count());
  timespec ts;
  ts.tv_sec = static_cast<time_t>(ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(ns % 1'000'000'000);
  return ts;
}

double Milliseconds(std::chrono::nanoseconds d) {
  return std::chrono::duration<double, std::milli>(d).count();
}

//! The file name a path resolves to ("/dev/serial/by-id/..." -> "ttyUSB0").
std::string DeviceName(const std::string& path) {
  char resolved[PATH_MAX];
  std::string name = path;
  if (::realpath(path.c_str(), resolved) != nullptr) name = resolved;
  return name.substr(name.rfind('/') + 1);
}

constexpr short kHangUpEvents = POLLHUP | POLLERR | POLLNVAL;

}  // namespace

StatusOr<std::unique_ptr<Port>> Port::Open(const std::string& path, int baud_bps) {
  std::unique_ptr<Port> port(new Port(path));
  if (Status s = port->OpenAt(baud_bps); !s.ok()) return s;
  return port;
}

Port::~Port() {
  if (fd_ >= 0) ::close(fd_);
}

Status Port::Reopen() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  return OpenAt(baud_bps_);
}

Status Port::OpenAt(int baud_bps) {
  fd_ = ::open(path_.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) {
    closed_reason_ = Errno("cannot open serial port", path_);
    return UnavailableError(closed_reason_);
  }
  if (Status s = SetBaud(baud_bps); !s.ok()) {
    ::close(fd_);
    fd_ = -1;
    closed_reason_ = s.message();
    return s;
  }
  closed_reason_.clear();
  latency_timer_ms_ = ReadFtdiLatencyTimerMs(path_);
  DiscardInput();
  return OkStatus();
}

Status Port::Fail(const std::string& reason) {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  closed_reason_ = reason;
  return UnavailableError(reason);
}

Status Port::ClosedError() const {
  return UnavailableError(
      StrFormat("serial port %s is closed since: %s", path_.c_str(), closed_reason_.c_str()));
}

Status Port::SetBaud(int baud_bps) {
  if (baud_bps <= 0) {
    return InvalidArgumentError(StrFormat("expected a positive baud rate, got %d", baud_bps));
  }
  if (fd_ < 0) return ClosedError();
  struct termios2 tio;
  if (ioctl(fd_, TCGETS2, &tio) != 0) {
    return UnavailableError(Errno("TCGETS2 (is it a serial port?) on", path_));
  }
  // Raw 8N1: no echo, no line editing, no CR/LF mapping, no flow control. VMIN 1 with O_NONBLOCK:
  // no data is EAGAIN, so a read of 0 bytes means the other end is gone.
  tio.c_iflag = 0;
  tio.c_oflag = 0;
  tio.c_lflag = 0;
  tio.c_cflag = CS8 | CREAD | CLOCAL | BOTHER | (BOTHER << IBSHIFT);
  tio.c_ispeed = static_cast<speed_t>(baud_bps);
  tio.c_ospeed = static_cast<speed_t>(baud_bps);
  tio.c_cc[VMIN] = 1;
  tio.c_cc[VTIME] = 0;
  if (ioctl(fd_, TCSETS2, &tio) != 0) {
    const int err = errno;
    return UnavailableError(
        StrFormat("cannot set %d bps on %s: %s", baud_bps, path_.c_str(), std::strerror(err)));
  }
  baud_bps_ = baud_bps;
  return OkStatus();
}

Status Port::Write(std::span<const std::uint8_t> bytes, std::chrono::nanoseconds timeout) {
  if (fd_ < 0) return ClosedError();
  const Clock::time_point deadline = Clock::now() + timeout;
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno != EAGAIN && errno != EINTR) return Fail(Errno("write to", path_));
    const Clock::duration left = deadline - Clock::now();
    if (left <= Clock::duration::zero()) {
      return DeadlineExceededError(
          StrFormat("write to %s: expected %zu bytes taken within %.1f ms, got %zu", path_.c_str(),
                    bytes.size(), Milliseconds(timeout), done));
    }
    pollfd p{fd_, POLLOUT, 0};
    const timespec ts = ToTimespec(left);
    const int r = ::ppoll(&p, 1, &ts, nullptr);
    if (r < 0 && errno != EINTR) return Fail(Errno("poll on", path_));
    if (r > 0 && (p.revents & kHangUpEvents)) {
      return Fail("write to " + path_ + ": the other end hung up");
    }
  }
  return OkStatus();
}

StatusOr<std::size_t> Port::Read(std::span<std::uint8_t> out, std::chrono::nanoseconds timeout) {
  if (out.empty()) return std::size_t{0};
  if (fd_ < 0) return ClosedError();
  const Clock::time_point deadline = Clock::now() + timeout;
  for (;;) {
    const ssize_t n = ::read(fd_, out.data(), out.size());
    if (n > 0) return static_cast<std::size_t>(n);
    // VMIN is 1, so 0 bytes is end of file: a hung-up tty (unplugged CDC-ACM, a closed pty).
    if (n == 0) return Fail("read from " + path_ + ": the other end hung up");
    if (errno != EAGAIN && errno != EINTR) return Fail(Errno("read from", path_));
    const Clock::duration left = deadline - Clock::now();
    if (left <= Clock::duration::zero()) return std::size_t{0};
    pollfd p{fd_, POLLIN, 0};
    const timespec ts = ToTimespec(left);
    const int r = ::ppoll(&p, 1, &ts, nullptr);
    if (r < 0 && errno != EINTR) return Fail(Errno("poll on", path_));
    // Hung up with nothing left to read: fail now instead of spinning until the deadline. With
    // POLLIN as well, the next read takes what is buffered (or sees the end of file).
    if (r > 0 && !(p.revents & POLLIN) && (p.revents & kHangUpEvents)) {
      return Fail("read from " + path_ + ": the other end hung up");
    }
  }
}

void Port::DiscardInput() {
  if (fd_ < 0) return;
  ioctl(fd_, TCFLSH, TCIFLUSH);
  // Bytes on their way into the line discipline during the flush (a pty's flip buffer) are stale
  // too; a hang-up here is left for the next Read or Write to report.
  std::uint8_t buf[4096];
  while (::read(fd_, buf, sizeof buf) > 0) {
  }
}

std::string Port::LatencyWarning() const {
  if (!latency_timer_ms_ || *latency_timer_ms_ <= 1) return "";
  return FtdiLatencyAdvice(DeviceName(path_), *latency_timer_ms_);
}

std::optional<int> ReadFtdiLatencyTimerMs(const std::string& device_path,
                                          const std::string& sysfs_root) {
  const std::string name = DeviceName(device_path);
  if (name.rfind("ttyUSB", 0) != 0) return std::nullopt;
  std::ifstream in(sysfs_root + "/bus/usb-serial/devices/" + name + "/latency_timer");
  int ms = 0;
  if (!(in >> ms)) return std::nullopt;
  return ms;
}

std::string FtdiLatencyAdvice(const std::string& tty_name, int latency_ms) {
  return StrFormat(
      "warning: %s is an FTDI adapter with a %d ms USB latency timer: every request/reply will "
      "take at least %d ms. Fix now: echo 1 | sudo tee /sys/bus/usb-serial/devices/%s/"
      "latency_timer ; fix for good: a udev rule in /etc/udev/rules.d/99-ftdi-latency.rules:\n"
      "  ACTION==\"add\", SUBSYSTEM==\"usb-serial\", DRIVER==\"ftdi_sio\", "
      "ATTR{latency_timer}=\"1\"",
      tty_name.c_str(), latency_ms, latency_ms, tty_name.c_str());
}

}  // namespace armplan::serial
