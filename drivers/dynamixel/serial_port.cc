// POSIX serial port: termios2 (BOTHER) for any baud rate, ppoll for microsecond deadlines.
#include "drivers/dynamixel/serial_port.h"

// <asm/termbits.h> defines struct termios2 and clashes with <termios.h> and <sys/ioctl.h>,
// so ioctl is declared by hand and neither header is included in this file.
#include <asm/ioctls.h>
#include <asm/termbits.h>
#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <fstream>

extern "C" int ioctl(int fd, unsigned long request, ...) noexcept;

namespace armplan::dynamixel {
namespace {

std::string Errno(const std::string& what) { return what + ": " + std::strerror(errno); }

timespec ToTimespec(double seconds) {
  if (seconds < 0) seconds = 0;
  timespec ts;
  ts.tv_sec = static_cast<time_t>(seconds);
  ts.tv_nsec = static_cast<long>((seconds - static_cast<double>(ts.tv_sec)) * 1e9);
  return ts;
}

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

StatusOr<std::unique_ptr<SerialPort>> SerialPort::Open(const std::string& path, int baud_bps) {
  std::unique_ptr<SerialPort> port(new SerialPort(path));
  if (Status s = port->OpenAt(baud_bps); !s.ok()) return s;
  return port;
}

Status SerialPort::Reopen() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  return OpenAt(baud_bps_);
}

Status SerialPort::OpenAt(int baud_bps) {
  fd_ = ::open(path_.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) return UnavailableError(Errno("cannot open serial port " + path_));
  if (Status s = SetBaud(baud_bps); !s.ok()) {
    ::close(fd_);
    fd_ = -1;
    return s;
  }
  latency_timer_ms_ = ReadFtdiLatencyTimerMs(path_);
  DiscardInput();
  return OkStatus();
}

SerialPort::~SerialPort() {
  if (fd_ >= 0) ::close(fd_);
}

Status SerialPort::SetBaud(int baud_bps) {
  if (baud_bps <= 0) {
    return InvalidArgumentError("expected a positive baud rate, got " + std::to_string(baud_bps));
  }
  struct termios2 tio;
  if (ioctl(fd_, TCGETS2, &tio) != 0) return UnavailableError(Errno("TCGETS2 on " + path_));
  // Raw 8N1: no echo, no line editing, no CR/LF mapping, no flow control, reads never block.
  tio.c_iflag = 0;
  tio.c_oflag = 0;
  tio.c_lflag = 0;
  tio.c_cflag = CS8 | CREAD | CLOCAL | BOTHER | (BOTHER << IBSHIFT);
  tio.c_ispeed = static_cast<speed_t>(baud_bps);
  tio.c_ospeed = static_cast<speed_t>(baud_bps);
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  if (ioctl(fd_, TCSETS2, &tio) != 0) {
    return UnavailableError(Errno("cannot set " + std::to_string(baud_bps) + " bps on " + path_));
  }
  baud_bps_ = baud_bps;
  return OkStatus();
}

Status SerialPort::Write(std::span<const uint8_t> bytes, double timeout_s) {
  if (fd_ < 0) return UnavailableError(path_ + " is closed: it could not be opened again");
  const double deadline = Now() + timeout_s;
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno != EAGAIN && errno != EINTR) {
      return UnavailableError(Errno("write to " + path_));
    }
    const double left = deadline - Now();
    if (left <= 0) {
      return DeadlineExceededError("write to " + path_ + ": " + std::to_string(done) + " of " +
                                   std::to_string(bytes.size()) + " bytes sent before timeout");
    }
    pollfd p{fd_, POLLOUT, 0};
    const timespec ts = ToTimespec(left);
    ::ppoll(&p, 1, &ts, nullptr);
  }
  return OkStatus();
}

StatusOr<std::size_t> SerialPort::Read(std::span<uint8_t> out, double timeout_s) {
  if (out.empty()) return std::size_t{0};
  if (fd_ < 0) return UnavailableError(path_ + " is closed: it could not be opened again");
  const double deadline = Now() + timeout_s;
  for (;;) {
    const ssize_t n = ::read(fd_, out.data(), out.size());
    if (n > 0) return static_cast<std::size_t>(n);
    if (n < 0 && errno != EAGAIN && errno != EINTR) {
      // A pty whose other end closed reports EIO: the bus is gone.
      return UnavailableError(Errno("read from " + path_));
    }
    const double left = deadline - Now();
    if (left <= 0) return std::size_t{0};
    pollfd p{fd_, POLLIN, 0};
    const timespec ts = ToTimespec(left);
    const int r = ::ppoll(&p, 1, &ts, nullptr);
    if (r > 0 && (p.revents & (POLLHUP | POLLERR))) {
      // Hung up: take what is still buffered, then report the loss instead of spinning.
      const ssize_t last = ::read(fd_, out.data(), out.size());
      if (last > 0) return static_cast<std::size_t>(last);
      return UnavailableError("read from " + path_ + ": the other end hung up");
    }
  }
}

void SerialPort::DiscardInput() {
  if (fd_ >= 0) ioctl(fd_, TCFLSH, TCIFLUSH);
}

std::string SerialPort::LatencyWarning() const {
  if (!latency_timer_ms_ || *latency_timer_ms_ <= 1) return "";
  char resolved[PATH_MAX];
  std::string name = path_;
  if (::realpath(path_.c_str(), resolved) != nullptr) name = resolved;
  return FtdiLatencyAdvice(name.substr(name.rfind('/') + 1), *latency_timer_ms_);
}

std::optional<int> ReadFtdiLatencyTimerMs(const std::string& device_path,
                                          const std::string& sysfs_root) {
  char resolved[PATH_MAX];
  std::string name = device_path;
  if (::realpath(device_path.c_str(), resolved) != nullptr) name = resolved;
  name = name.substr(name.rfind('/') + 1);
  if (name.rfind("ttyUSB", 0) != 0) return std::nullopt;
  std::ifstream in(sysfs_root + "/bus/usb-serial/devices/" + name + "/latency_timer");
  int ms = 0;
  if (!(in >> ms)) return std::nullopt;
  return ms;
}

std::string FtdiLatencyAdvice(const std::string& tty_name, int latency_ms) {
  return "warning: " + tty_name + " is an FTDI adapter with a " + std::to_string(latency_ms) +
         " ms USB latency timer: every request/reply will take at least " +
         std::to_string(latency_ms) + " ms. Fix now: echo 1 | sudo tee /sys/bus/usb-serial/devices/" +
         tty_name +
         "/latency_timer ; fix for good: a udev rule in /etc/udev/rules.d/99-ftdi-latency.rules:\n"
         "  ACTION==\"add\", SUBSYSTEM==\"usb-serial\", DRIVER==\"ftdi_sio\", "
         "ATTR{latency_timer}=\"1\"";
}

}  // namespace armplan::dynamixel
