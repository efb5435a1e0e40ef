// One raw 8N1 serial port for both devices: the Dynamixel bus (USB2Dynamixel, U2D2: FTDI
// /dev/ttyUSBn), the Hokuyo (CDC-ACM /dev/ttyACMn), or a pseudo-terminal standing in for either.
//
//   StatusOr<std::unique_ptr<serial::Port>> port = serial::Port::Open("/dev/ttyUSB0", 1'000'000);
//   (*port)->Write(packet);                                           // std::span<const uint8_t>
//   StatusOr<std::size_t> n = (*port)->Read(buffer, std::chrono::microseconds(2000));  // 0: none
//
// Timeouts are std::chrono durations (integer units convert implicitly; resolution 1 ns, since a
// Dynamixel reply at 1 Mbps takes ~0.2 ms); bytes are std::span<uint8_t> (AsBytes for text).
//
// Hang-up policy, the same for both devices: a read or write that finds the other end gone (end
// of file, EIO, POLLHUP/POLLERR: an unplugged adapter, a closed pty) returns UNAVAILABLE and
// closes the descriptor, so that a replugged adapter is not kept from getting its old name back.
// Every later call returns UNAVAILABLE with that reason until Reopen() works. A write the device
// does not take in time is DEADLINE_EXCEEDED and leaves the port open.
//
// Why a thin POSIX layer and not libserialport or Boost.Asio: the drivers need exactly three
// things, raw 8N1 at any Dynamixel rate (2 Mbps / (v + 1), most of them not in the B* table, so
// termios2 with BOTHER), a read bounded by a microsecond deadline that returns at most N bytes,
// and nothing else. Asio's serial_port only sets B* rates and needs an io_context plus a timer per
// read for a deadline; libserialport is not in the project's Debian package set (scripts/
// bootstrap). termios2 + ppoll is ~200 lines with no threads and no allocations per read.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "common/status.h"

namespace armplan::serial {

class Port {
 public:
  //! How long Write waits by default for a stalled adapter to take the bytes.
  static constexpr std::chrono::milliseconds kDefaultWriteTimeout{100};

  //! Opens path (a device, or a symlink to one) raw 8N1 at baud_bps (any rate: termios2
  //! BOTHER; CDC-ACM and ptys accept and ignore it). Detects an FTDI adapter's USB latency timer
  //! (see LatencyWarning()). UNAVAILABLE "cannot open serial port <path>: <reason>" if it cannot.
  static StatusOr<std::unique_ptr<Port>> Open(const std::string& path, int baud_bps);
  ~Port();
  Port(const Port&) = delete;
  Port& operator=(const Port&) = delete;

  //! Closes the descriptor and opens path() again at the same rate: for an adapter that was
  //! unplugged and is back (its udev symlink, or an emulator's link, points at the new device).
  //! On failure the port stays closed and every call fails UNAVAILABLE until a Reopen works.
  Status Reopen();
  //! False after a hang-up or an I/O error, or a Reopen that failed.
  bool is_open() const { return fd_ >= 0; }
  //! Sets the line rate [bit/s], > 0; INVALID_ARGUMENT otherwise, UNAVAILABLE if the device
  //! refuses it or the port is closed.
  Status SetBaud(int baud_bps);
  int baud_bps() const { return baud_bps_; }
  //! Time of one byte on the wire, 10 bits (start + 8 data + stop) [s].
  double ByteTimeSeconds() const { return 10.0 / baud_bps_; }
  const std::string& path() const { return path_; }

  //! Writes every byte within timeout: DEADLINE_EXCEEDED if the device does not take them,
  //! UNAVAILABLE if it is gone (hang-up policy above).
  Status Write(std::span<const std::uint8_t> bytes,
               std::chrono::nanoseconds timeout = kDefaultWriteTimeout);
  //! Reads at most out.size() bytes, waiting up to timeout for the first: the byte count, 0 on
  //! timeout, UNAVAILABLE if the device is gone (bytes the kernel still holds come first).
  StatusOr<std::size_t> Read(std::span<std::uint8_t> out, std::chrono::nanoseconds timeout);
  //! Drops bytes received but not read (stale or late replies, a stream left running).
  void DiscardInput();

  //! The FTDI latency timer of this adapter [ms], when the port is an FTDI /dev/ttyUSBn.
  std::optional<int> latency_timer_ms() const { return latency_timer_ms_; }
  //! A warning with the udev fix when the latency timer is above 1 ms; empty otherwise.
  std::string LatencyWarning() const;

 private:
  explicit Port(std::string path) : path_(std::move(path)) {}
  //! Opens path_ (fd_ closed) raw at baud_bps; on failure fd_ stays -1.
  Status OpenAt(int baud_bps);
  //! The hang-up policy: closes the descriptor and remembers why; returns UNAVAILABLE(reason).
  Status Fail(const std::string& reason);
  //! UNAVAILABLE naming why the port is closed.
  Status ClosedError() const;

  int fd_ = -1;
  int baud_bps_ = 0;
  std::string path_;
  std::string closed_reason_;
  std::optional<int> latency_timer_ms_;
};

//! Text (a SCIP command line) as the bytes Write takes.
inline std::span<const std::uint8_t> AsBytes(std::string_view text) {
  return {reinterpret_cast<const std::uint8_t*>(text.data()), text.size()};
}

//! Latency timer [ms] of the FTDI adapter behind device_path (a /dev/ttyUSBn or a symlink to it),
//! read from <sysfs_root>/bus/usb-serial/devices/ttyUSBn/latency_timer; nullopt if not FTDI.
std::optional<int> ReadFtdiLatencyTimerMs(const std::string& device_path,
                                          const std::string& sysfs_root = "/sys");
//! The warning and fix for a latency timer of latency_ms on tty_name (e.g. "ttyUSB0").
std::string FtdiLatencyAdvice(const std::string& tty_name, int latency_ms);

}  // namespace armplan::serial
