// One Dynamixel Protocol 1.0 bus: transactions with bounded retries, one at a time.
//
//   Bus bus(std::move(port));
//   StatusOr<ServoReply> r = bus.Read(3, 36, 2);   // present position of servo 3
//   bus.SyncWrite(30, 2, entries);                  // goal positions of many servos at once
//
// Every reply is checked against its request (ID, parameter count). Transport failures (no reply,
// bad checksum, a reply that does not fit) are retried up to max_attempts; a servo's refusal
// (instruction, range, angle limit bits) is not, and comes back as an error naming the bits.
// Alarm bits (overload, overheating, input voltage) do not fail a call: they are in the reply.
// Codes: DEADLINE_EXCEEDED no reply, DATA_LOSS bad checksum or malformed reply, OUT_OF_RANGE
// range/angle-limit refusal, INVALID_ARGUMENT instruction refusal or bad arguments, UNAVAILABLE
// the port itself failed.
//
// A port that failed (an unplugged USB adapter reads EIO; a closed pty hangs up) is reopened at
// its path on a later call, at most every reopen_interval_s: when the adapter is back (its udev
// symlink, or an emulator's link, names the new device) the bus works again without a restart.
#pragma once

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <vector>

#include "common/status.h"
#include "drivers/dynamixel/protocol1.h"
#include "drivers/serial/port.h"

namespace armplan::dynamixel {

struct BusOptions {
  int max_attempts = 3;               //!< Tries per transaction, >= 1.
  //! Added to every reply timeout for the host's USB and scheduling latency [s]. An FTDI
  //! adapter's latency timer, when detected, is added on top.
  double latency_allowance_s = 0.004;
  //! The longest return delay a servo may use [s]: 254 * 2 us, the register's maximum.
  double max_return_delay_s = 508e-6;
  //! After the port failed, the shortest time between two attempts to reopen it [s].
  double reopen_interval_s = 0.5;
};

//! A status packet that passed the checks: the servo's error byte and its parameters.
struct ServoReply {
  uint8_t error_bits = 0;      //!< Alarm bits only (refusals become an error Status).
  std::vector<uint8_t> data;
};

//! Counters since construction (for the `dxl` tool and tests).
struct BusStats {
  long transactions = 0;
  long retries = 0;
  long timeouts = 0;
  long bad_checksums = 0;
  long mismatched_replies = 0;
  long bytes_written = 0;
  long bytes_read = 0;
  long port_failures = 0;  //!< Times the port failed (read/write error, hang-up).
  long reopens = 0;        //!< Times it was reopened after a failure.
};

class Bus {
 public:
  explicit Bus(std::unique_ptr<serial::Port> port, BusOptions options = {});

  //! PING; answers even at status return level 0.
  StatusOr<ServoReply> Ping(int id);
  //! IDs in [first_id, last_id] that answer a single PING each.
  StatusOr<std::vector<int>> Scan(int first_id = 0, int last_id = kMaxId);
  struct FoundServo {
    int id = 0;
    int baud_bps = 0;
  };
  //! Scan() at each baud rate in turn; the port is set back to its rate afterwards.
  StatusOr<std::vector<FoundServo>> ScanBaudRates(std::span<const int> bauds_bps, int first_id = 0,
                                                  int last_id = kMaxId);
  //! READ length bytes at address.
  StatusOr<ServoReply> Read(int id, int address, int length);
  StatusOr<int> Read1(int id, int address);
  StatusOr<int> Read2(int id, int address);  //!< Little-endian 16-bit field.
  //! WRITE data at address (a reply is awaited only at status return level 2).
  StatusOr<ServoReply> Write(int id, int address, std::span<const uint8_t> data);
  StatusOr<ServoReply> Write1(int id, int address, int value);
  StatusOr<ServoReply> Write2(int id, int address, int value);
  //! REG_WRITE: held by the servo until ACTION.
  StatusOr<ServoReply> RegWrite(int id, int address, std::span<const uint8_t> data);
  //! ACTION; broadcast (the default) gets no reply.
  Status Action(int id = kBroadcastId);
  //! FACTORY_RESET: every register to its factory value, ID 1 included.
  StatusOr<ServoReply> FactoryReset(int id);
  //! SYNC_WRITE data_length bytes at address to each entry's servo; no reply.
  Status SyncWrite(int address, int data_length, std::span<const SyncWriteEntry> entries);
  //! Any instruction, for instructions the bus has no call for (e.g. BULK_READ probes).
  StatusOr<ServoReply> Transact(int id, uint8_t instruction, std::span<const uint8_t> params,
                                std::size_t expected_reply_params);

  //! Tells the bus a servo's status return level, so it waits only for replies that will come.
  void SetStatusReturnLevel(int id, int level);
  int StatusReturnLevel(int id) const;

  BusStats stats() const;
  serial::Port& port() { return *port_; }
  const BusOptions& options() const { return options_; }

 private:
  bool ExpectsReply(int id, uint8_t instruction) const;
  StatusOr<ServoReply> TransactLocked(int id, uint8_t instruction, std::span<const uint8_t> params,
                                      std::size_t expected_reply_params, int max_attempts);
  enum class Outcome { kOk, kTimeout, kBadChecksum, kMismatch, kTransport };
  //! OK when the port is usable: it never failed, or a reopen after its failure just worked.
  Status EnsurePortLocked();
  //! A port error as the caller gets it: UNAVAILABLE (the port failed) is recorded and comes back
  //! with the reopen promise added; any other code (a stalled write) comes back as it is.
  Status PortErrorLocked(const Status& failure);
  Outcome ReceiveLocked(int id, std::size_t expected_params, double timeout_s, ServoReply& reply,
                        std::string& detail);

  std::unique_ptr<serial::Port> port_;
  BusOptions options_;
  mutable std::mutex mutex_;
  std::array<int, 256> status_return_level_;
  BusStats stats_;
  Status port_failure_;  //!< Why the port failed; OK while it works.
  std::chrono::steady_clock::time_point next_reopen_{};
};

//! How long to wait for a reply: the request and reply bytes on the wire, the servo's return
//! delay, and an allowance for the host's USB/scheduling latency [s].
inline double ReplyTimeoutSeconds(std::size_t request_bytes, std::size_t reply_bytes,
                                  double byte_time_s, double return_delay_s,
                                  double latency_allowance_s) {
  return static_cast<double>(request_bytes + reply_bytes) * byte_time_s + return_delay_s +
         latency_allowance_s;
}

//! "servo 3: range error (error byte 0x08)".
std::string DescribeServoError(int id, uint8_t error_bits);

}  // namespace armplan::dynamixel
