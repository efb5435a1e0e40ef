// Protocol 1.0 transactions over a serial::Port.
#include "drivers/dynamixel/bus.h"

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "common/str_format.h"

namespace armplan::dynamixel {
namespace {

Status CheckId(int id, bool broadcast_ok) {
  if ((id >= 0 && id <= kMaxId) || (broadcast_ok && id == kBroadcastId)) return OkStatus();
  return InvalidArgumentError(StrFormat("servo ID: expected 0..253%s, got %d",
                                        broadcast_ok ? " or 254 (broadcast)" : "", id));
}

}  // namespace

std::string DescribeServoError(int id, uint8_t error_bits) {
  return StrFormat("servo %d: %s (error byte 0x%02X)", id, DescribeErrorBits(error_bits).c_str(),
                   error_bits);
}

Bus::Bus(std::unique_ptr<serial::Port> port, BusOptions options)
    : port_(std::move(port)), options_(options) {
  if (options_.max_attempts < 1) options_.max_attempts = 1;
  status_return_level_.fill(2);
}

void Bus::SetStatusReturnLevel(int id, int level) {
  std::lock_guard lock(mutex_);
  status_return_level_[id & 0xFF] = level;
}

int Bus::StatusReturnLevel(int id) const {
  std::lock_guard lock(mutex_);
  return status_return_level_[id & 0xFF];
}

BusStats Bus::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

Status Bus::EnsurePortLocked() {
  if (port_failure_.ok()) return OkStatus();
  const auto now = std::chrono::steady_clock::now();
  if (now < next_reopen_) return port_failure_;
  next_reopen_ = now + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                           std::chrono::duration<double>(options_.reopen_interval_s));
  if (Status s = port_->Reopen(); !s.ok()) {
    return UnavailableError(port_failure_.message() + "; " + s.message());
  }
  port_failure_ = OkStatus();
  ++stats_.reopens;
  return OkStatus();
}

Status Bus::PortErrorLocked(const Status& failure) {
  if (failure.code() != StatusCode::kUnavailable) return failure;
  ++stats_.port_failures;
  port_failure_ =
      UnavailableError("servo bus port " + port_->path() + " failed (" + failure.message() +
                       "); it is reopened on the next call, at most every " +
                       StrFormat("%.1f s", options_.reopen_interval_s));
  next_reopen_ = std::chrono::steady_clock::now();
  return port_failure_;
}

bool Bus::ExpectsReply(int id, uint8_t instruction) const {
  if (id == kBroadcastId || instruction == static_cast<uint8_t>(Instruction::kSyncWrite)) {
    return false;
  }
  if (instruction == static_cast<uint8_t>(Instruction::kPing)) return true;
  const int level = status_return_level_[id & 0xFF];
  if (instruction == static_cast<uint8_t>(Instruction::kRead)) return level >= 1;
  return level >= 2;
}

Bus::Outcome Bus::ReceiveLocked(int id, std::size_t expected_params, double timeout_s,
                                ServoReply& reply, std::string& detail) {
  PacketParser parser;
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::nanoseconds>(
                                             std::chrono::duration<double>(timeout_s));
  uint8_t buf[300];
  for (;;) {
    const auto now = std::chrono::steady_clock::now();
    if (now >= deadline) {
      detail = StrFormat("no reply within %.1f ms", timeout_s * 1e3);
      if (parser.Buffered() > 0 || parser.DiscardedBytes() > 0) {
        detail +=
            StrFormat(" (%zu stray bytes received)", parser.Buffered() + parser.DiscardedBytes());
      }
      return Outcome::kTimeout;
    }
    // Ask for no more than the packet being framed can still need: bytes after it are not ours.
    const std::size_t want = std::min(parser.BytesNeeded(), sizeof buf);
    StatusOr<std::size_t> n = port_->Read(std::span<uint8_t>(buf, want), deadline - now);
    if (!n.ok()) {
      detail = n.status().message();
      return Outcome::kTransport;
    }
    stats_.bytes_read += static_cast<long>(*n);
    parser.Feed(std::span<const uint8_t>(buf, *n));
    while (std::optional<ParseEvent> e = parser.Next()) {
      if (e->kind == ParseEvent::Kind::kBadChecksum) {
        detail = StrFormat("bad checksum: expected 0x%02X, got 0x%02X", e->expected_checksum,
                           e->received_checksum);
        return Outcome::kBadChecksum;
      }
      if (e->packet.id != id) {
        // A late reply to an earlier request, or another servo with a clashing ID: not ours.
        ++stats_.mismatched_replies;
        continue;
      }
      const bool refused = (e->packet.code & kRefusalBits) != 0;
      if (e->packet.params.size() != expected_params && !(refused && e->packet.params.empty())) {
        detail = StrFormat("reply from servo %d: expected %zu parameter bytes, got %zu", id,
                           expected_params, e->packet.params.size());
        return Outcome::kMismatch;
      }
      reply.error_bits = e->packet.code;
      reply.data = std::move(e->packet.params);
      return Outcome::kOk;
    }
  }
}

StatusOr<ServoReply> Bus::TransactLocked(int id, uint8_t instruction,
                                         std::span<const uint8_t> params,
                                         std::size_t expected_reply_params, int max_attempts) {
  if (Status s = EnsurePortLocked(); !s.ok()) return s;
  ++stats_.transactions;
  const std::vector<uint8_t> request =
      EncodeInstruction(static_cast<uint8_t>(id), static_cast<Instruction>(instruction), params);
  const bool expects_reply = ExpectsReply(id, instruction);
  const double allowance =
      options_.latency_allowance_s + port_->latency_timer_ms().value_or(0) * 1e-3;
  const double timeout_s =
      ReplyTimeoutSeconds(request.size(), PacketSize(expected_reply_params),
                          port_->ByteTimeSeconds(), options_.max_return_delay_s, allowance);
  const std::string what = InstructionName(instruction) + StrFormat(" to servo %d", id);
  std::string detail;
  StatusCode code = StatusCode::kDeadlineExceeded;
  for (int attempt = 1; attempt <= max_attempts; ++attempt) {
    if (attempt > 1) ++stats_.retries;
    port_->DiscardInput();  // a late reply to an earlier try must not pass for this one
    if (Status s = port_->Write(request); !s.ok()) {
      return PortErrorLocked(Status(s.code(), what + ": " + s.message()));
    }
    stats_.bytes_written += static_cast<long>(request.size());
    if (!expects_reply) return ServoReply{};
    ServoReply reply;
    switch (ReceiveLocked(id, expected_reply_params, timeout_s, reply, detail)) {
      case Outcome::kOk:
        if (reply.error_bits & error_bit::kChecksum) {
          // The servo saw our packet corrupted on the wire: sending it again is the cure.
          ++stats_.bad_checksums;
          detail = DescribeServoError(id, reply.error_bits) + " (the servo received a corrupted packet)";
          code = StatusCode::kDataLoss;
          continue;
        }
        if (reply.error_bits & kRefusalBits) {
          const bool bad_instruction = reply.error_bits & error_bit::kInstruction;
          return Status(bad_instruction ? StatusCode::kInvalidArgument : StatusCode::kOutOfRange,
                        what + " refused: " + DescribeServoError(id, reply.error_bits));
        }
        return reply;
      case Outcome::kTimeout:
        ++stats_.timeouts;
        code = StatusCode::kDeadlineExceeded;
        break;
      case Outcome::kBadChecksum:
        ++stats_.bad_checksums;
        code = StatusCode::kDataLoss;
        break;
      case Outcome::kMismatch:
        code = StatusCode::kDataLoss;
        break;
      case Outcome::kTransport:
        return PortErrorLocked(UnavailableError(what + ": " + detail));
    }
  }
  return Status(
      code,
      what + StrFormat(" failed after %d attempt%s: ", max_attempts, max_attempts == 1 ? "" : "s") +
          detail);
}

StatusOr<ServoReply> Bus::Transact(int id, uint8_t instruction, std::span<const uint8_t> params,
                                   std::size_t expected_reply_params) {
  if (Status s = CheckId(id, true); !s.ok()) return s;
  if (params.size() > 253) {
    return InvalidArgumentError(
        StrFormat("expected at most 253 parameter bytes, got %zu", params.size()));
  }
  std::lock_guard lock(mutex_);
  return TransactLocked(id, instruction, params, expected_reply_params, options_.max_attempts);
}

StatusOr<ServoReply> Bus::Ping(int id) {
  if (Status s = CheckId(id, false); !s.ok()) return s;
  return Transact(id, static_cast<uint8_t>(Instruction::kPing), {}, 0);
}

StatusOr<std::vector<int>> Bus::Scan(int first_id, int last_id) {
  if (Status s = CheckId(first_id, false); !s.ok()) return s;
  if (Status s = CheckId(last_id, false); !s.ok()) return s;
  std::vector<int> found;
  for (int id = first_id; id <= last_id; ++id) {
    std::lock_guard lock(mutex_);  // per ping: other callers may use the bus between pings
    StatusOr<ServoReply> r =
        TransactLocked(id, static_cast<uint8_t>(Instruction::kPing), {}, 0, 1);
    // DATA_LOSS: something answered, garbled; report it rather than hide it.
    if (r.ok() || r.status().code() == StatusCode::kDataLoss) {
      found.push_back(id);
    } else if (r.status().code() != StatusCode::kDeadlineExceeded) {
      return r.status();  // the port itself failed
    }
  }
  return found;
}

StatusOr<std::vector<Bus::FoundServo>> Bus::ScanBaudRates(std::span<const int> bauds_bps,
                                                          int first_id, int last_id) {
  const int original_bps = port_->baud_bps();
  std::vector<FoundServo> found;
  Status failure;
  for (int baud : bauds_bps) {
    {
      std::lock_guard lock(mutex_);
      failure = port_->SetBaud(baud);
    }
    if (!failure.ok()) break;
    StatusOr<std::vector<int>> ids = Scan(first_id, last_id);
    if (!ids.ok()) {
      failure = ids.status();
      break;
    }
    for (int id : *ids) found.push_back({id, baud});
  }
  std::lock_guard lock(mutex_);
  if (Status s = port_->SetBaud(original_bps); failure.ok() && !s.ok()) failure = s;
  if (!failure.ok()) return failure;
  return found;
}

StatusOr<ServoReply> Bus::Read(int id, int address, int length) {
  if (Status s = CheckId(id, false); !s.ok()) return s;
  if (address < 0 || address > 255 || length < 1 || length > 253) {
    return InvalidArgumentError(StrFormat(
        "READ: expected address 0..255 and length 1..253, got %d and %d", address, length));
  }
  const uint8_t params[2] = {static_cast<uint8_t>(address), static_cast<uint8_t>(length)};
  return Transact(id, static_cast<uint8_t>(Instruction::kRead), params,
                  static_cast<std::size_t>(length));
}

StatusOr<int> Bus::Read1(int id, int address) {
  StatusOr<ServoReply> r = Read(id, address, 1);
  if (!r.ok()) return r.status();
  return r->data[0];
}

StatusOr<int> Bus::Read2(int id, int address) {
  StatusOr<ServoReply> r = Read(id, address, 2);
  if (!r.ok()) return r.status();
  return r->data[0] | (r->data[1] << 8);
}

StatusOr<ServoReply> Bus::Write(int id, int address, std::span<const uint8_t> data) {
  if (Status s = CheckId(id, true); !s.ok()) return s;
  if (address < 0 || address > 255 || data.empty() || data.size() > 252) {
    return InvalidArgumentError(
        StrFormat("WRITE: expected address 0..255 and 1..252 data bytes, got %d and %zu", address,
                  data.size()));
  }
  std::vector<uint8_t> params = {static_cast<uint8_t>(address)};
  params.insert(params.end(), data.begin(), data.end());
  return Transact(id, static_cast<uint8_t>(Instruction::kWrite), params, 0);
}

StatusOr<ServoReply> Bus::Write1(int id, int address, int value) {
  if (value < 0 || value > 255) {
    return InvalidArgumentError(StrFormat("expected a 1-byte value 0..255, got %d", value));
  }
  const uint8_t data[1] = {static_cast<uint8_t>(value)};
  return Write(id, address, data);
}

StatusOr<ServoReply> Bus::Write2(int id, int address, int value) {
  if (value < 0 || value > 65535) {
    return InvalidArgumentError(StrFormat("expected a 2-byte value 0..65535, got %d", value));
  }
  const uint8_t data[2] = {static_cast<uint8_t>(value & 0xFF), static_cast<uint8_t>(value >> 8)};
  return Write(id, address, data);
}

StatusOr<ServoReply> Bus::RegWrite(int id, int address, std::span<const uint8_t> data) {
  if (Status s = CheckId(id, true); !s.ok()) return s;
  if (address < 0 || address > 255 || data.empty() || data.size() > 252) {
    return InvalidArgumentError(
        StrFormat("REG_WRITE: expected address 0..255 and 1..252 data bytes, got %d and %zu",
                  address, data.size()));
  }
  std::vector<uint8_t> params = {static_cast<uint8_t>(address)};
  params.insert(params.end(), data.begin(), data.end());
  return Transact(id, static_cast<uint8_t>(Instruction::kRegWrite), params, 0);
}

Status Bus::Action(int id) {
  StatusOr<ServoReply> r = Transact(id, static_cast<uint8_t>(Instruction::kAction), {}, 0);
  return r.ok() ? OkStatus() : r.status();
}

StatusOr<ServoReply> Bus::FactoryReset(int id) {
  if (Status s = CheckId(id, true); !s.ok()) return s;
  return Transact(id, static_cast<uint8_t>(Instruction::kFactoryReset), {}, 0);
}

Status Bus::SyncWrite(int address, int data_length, std::span<const SyncWriteEntry> entries) {
  if (address < 0 || address > 255 || data_length < 1) {
    return InvalidArgumentError(
        StrFormat("SYNC_WRITE: expected address 0..255 and data length >= 1, got %d and %d",
                  address, data_length));
  }
  if (entries.empty()) return InvalidArgumentError("SYNC_WRITE: expected at least one servo, got none");
  const std::size_t params = 2 + entries.size() * (data_length + 1u);
  if (params > 253) {
    return InvalidArgumentError(StrFormat(
        "SYNC_WRITE: expected at most 253 parameter bytes, got %zu (%zu servos x %d bytes)", params,
        entries.size(), data_length));
  }
  for (const SyncWriteEntry& e : entries) {
    if (Status s = CheckId(e.id, false); !s.ok()) return s;
    if (e.data.size() != static_cast<std::size_t>(data_length)) {
      return InvalidArgumentError(
          StrFormat("SYNC_WRITE entry for servo %d: expected %d bytes, got %zu", e.id, data_length,
                    e.data.size()));
    }
  }
  const std::vector<uint8_t> packet =
      EncodeSyncWrite(static_cast<uint8_t>(address), static_cast<uint8_t>(data_length), entries);
  std::lock_guard lock(mutex_);
  if (Status s = EnsurePortLocked(); !s.ok()) return s;
  ++stats_.transactions;
  if (Status s = port_->Write(packet); !s.ok()) {
    return PortErrorLocked(Status(s.code(), "SYNC_WRITE: " + s.message()));
  }
  stats_.bytes_written += static_cast<long>(packet.size());
  return OkStatus();
}

}  // namespace armplan::dynamixel
