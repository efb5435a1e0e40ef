// Raw 8N1 serial port for a Dynamixel bus (USB2Dynamixel, U2D2, or a pseudo-terminal).
//
//   StatusOr<std::unique_ptr<SerialPort>> port = SerialPort::Open("/dev/ttyUSB0", 1'000'000);
//   (*port)->Write(packet);
//   StatusOr<std::size_t> n = (*port)->Read(buffer, /*timeout_s=*/0.002);
//
// Why a thin POSIX layer and not libserialport or Boost.Asio: the bus needs exactly three things,
// raw 8N1 at any Dynamixel rate (2 Mbps / (v + 1), most of them not in the B* table, so termios2
// with BOTHER), a read bounded by a microsecond deadline that returns at most N bytes, and
// nothing else. Asio's serial_port only sets B* rates and needs an io_context plus a timer per
// read for a deadline; libserialport is not in the project's Debian package set (scripts/
// bootstrap). termios2 + ppoll is ~150 lines with no threads and no allocations per read.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>

#include "common/status.h"

namespace armplan::dynamixel {

class SerialPort {
 public:
  //! Opens path raw 8N1 at baud_bps (any rate: termios2 BOTHER). Detects an FTDI adapter's USB
  //! latency timer (see LatencyWarning()).
  static StatusOr<std::unique_ptr<SerialPort>> Open(const std::string& path, int baud_bps);
  ~SerialPort();
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;

  //! Closes the descriptor and opens path() again at the same rate: for an adapter that was
  //! unplugged and is back (its udev symlink, or an emulator's link, points at the new device).
  //! On failure the port stays closed and every call fails UNAVAILABLE until a Reopen works.
  Status Reopen();
  Status SetBaud(int baud_bps);
  int baud_bps() const { return baud_bps_; }
  //! Time of one byte on the wire, 10 bits (start + 8 data + stop) [s].
  double ByteTimeSeconds() const { return 10.0 / baud_bps_; }
  const std::string& path() const { return path_; }

  //! Writes every byte or fails (timeout_s bounds a stalled adapter).
  Status Write(std::span<const uint8_t> bytes, double timeout_s = 0.1);
  //! Reads at most out.size() bytes, waiting up to timeout_s for the first; 0 means timeout.
  StatusOr<std::size_t> Read(std::span<uint8_t> out, double timeout_s);
  //! Drops bytes received but not read (stale or late replies).
  void DiscardInput();

  //! The FTDI latency timer of this adapter [ms], when the port is an FTDI /dev/ttyUSBn.
  std::optional<int> latency_timer_ms() const { return latency_timer_ms_; }
  //! A warning with the udev fix when the latency timer is above 1 ms; empty otherwise.
  std::string LatencyWarning() const;

 private:
  explicit SerialPort(std::string path) : path_(std::move(path)) {}
  //! Opens path_ (fd_ closed) raw at baud_bps; on failure fd_ stays -1.
  Status OpenAt(int baud_bps);
  int fd_ = -1;
  int baud_bps_ = 0;
  std::string path_;
  std::optional<int> latency_timer_ms_;
};

//! Latency timer [ms] of the FTDI adapter behind device_path (a /dev/ttyUSBn or a symlink to it),
//! read from <sysfs_root>/bus/usb-serial/devices/ttyUSBn/latency_timer; nullopt if not FTDI.
std::optional<int> ReadFtdiLatencyTimerMs(const std::string& device_path,
                                          const std::string& sysfs_root = "/sys");
//! The warning and fix for a latency timer of latency_ms on tty_name (e.g. "ttyUSB0").
std::string FtdiLatencyAdvice(const std::string& tty_name, int latency_ms);

//! How long to wait for a reply: the request and reply bytes on the wire, the servo's return
//! delay, and an allowance for the host's USB/scheduling latency [s].
inline double ReplyTimeoutSeconds(std::size_t request_bytes, std::size_t reply_bytes,
                                  double byte_time_s, double return_delay_s,
                                  double latency_allowance_s) {
  return static_cast<double>(request_bytes + reply_bytes) * byte_time_s + return_delay_s +
         latency_allowance_s;
}

}  // namespace armplan::dynamixel
