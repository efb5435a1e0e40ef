// A thin POSIX serial port for the Hokuyo's CDC-ACM device (or a pty): raw mode, no baud (CDC-ACM
// ignores it), reads and writes with timeouts. Errors are values; a vanished device is UNAVAILABLE.
//
//   StatusOr<SerialPort> port = SerialPort::Open("/dev/ttyACM0");
//   Status w = port->Write("VV\n", std::chrono::milliseconds(100));
//   StatusOr<std::size_t> n = port->Read(buf, sizeof buf, std::chrono::milliseconds(100));  // 0 =
//   timeout
#pragma once

#include <chrono>
#include <cstddef>
#include <string>
#include <string_view>

#include "common/status.h"

namespace armplan::hokuyo {

class SerialPort {
 public:
  SerialPort() = default;
  ~SerialPort();
  SerialPort(SerialPort&& other) noexcept;
  SerialPort& operator=(SerialPort&& other) noexcept;
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;

  //! Opens path (a device or a symlink to a pty) in raw 8N1 mode. UNAVAILABLE if it cannot.
  static StatusOr<SerialPort> Open(const std::string& path);

  bool is_open() const { return fd_ >= 0; }
  const std::string& path() const { return path_; }
  void Close();

  //! Writes all bytes within timeout; DEADLINE_EXCEEDED if the device does not take them,
  //! UNAVAILABLE if it went away.
  Status Write(std::string_view bytes, std::chrono::milliseconds timeout);
  //! Reads what is available, waiting up to timeout for the first byte: the byte count, 0 on
  //! timeout, UNAVAILABLE on hang-up or I/O error.
  StatusOr<std::size_t> Read(char* buffer, std::size_t capacity, std::chrono::milliseconds timeout);
  //! Drops unread input.
  void FlushInput();

 private:
  int fd_ = -1;
  std::string path_;
};

}  // namespace armplan::hokuyo
