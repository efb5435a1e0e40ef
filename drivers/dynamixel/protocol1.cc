// Dynamixel Protocol 1.0 codec and streaming parser.
#include "drivers/dynamixel/protocol1.h"

#include <cstdio>

namespace armplan::dynamixel {

std::string InstructionName(uint8_t instruction) {
  switch (static_cast<Instruction>(instruction)) {
    case Instruction::kPing: return "PING";
    case Instruction::kRead: return "READ";
    case Instruction::kWrite: return "WRITE";
    case Instruction::kRegWrite: return "REG_WRITE";
    case Instruction::kAction: return "ACTION";
    case Instruction::kFactoryReset: return "FACTORY_RESET";
    case Instruction::kSyncWrite: return "SYNC_WRITE";
    case Instruction::kBulkRead: return "BULK_READ";
  }
  char buf[8];
  std::snprintf(buf, sizeof buf, "0x%02X", instruction);
  return buf;
}

std::string DescribeErrorBits(uint8_t error) {
  static constexpr struct {
    uint8_t bit;
    const char* name;
  } kNames[] = {
      {error_bit::kInstruction, "instruction error"}, {error_bit::kOverload, "overload"},
      {error_bit::kChecksum, "checksum error"},       {error_bit::kRange, "range error"},
      {error_bit::kOverheating, "overheating"},       {error_bit::kAngleLimit, "angle limit error"},
      {error_bit::kInputVoltage, "input voltage error"},
  };
  std::string out;
  for (const auto& n : kNames) {
    if (error & n.bit) out += (out.empty() ? "" : ", ") + std::string(n.name);
  }
  if (error & 0x80) out += (out.empty() ? "" : ", ") + std::string("bit 7 (never set by a servo)");
  return out.empty() ? "none" : out;
}

uint8_t Checksum(std::span<const uint8_t> id_to_last_param) {
  unsigned sum = 0;
  for (uint8_t b : id_to_last_param) sum += b;
  return static_cast<uint8_t>(~sum & 0xFF);
}

namespace {

std::vector<uint8_t> Frame(uint8_t id, uint8_t code, std::span<const uint8_t> params) {
  std::vector<uint8_t> out;
  out.reserve(PacketSize(params.size()));
  out.push_back(0xFF);
  out.push_back(0xFF);
  out.push_back(id);
  out.push_back(static_cast<uint8_t>(params.size() + 2));
  out.push_back(code);
  out.insert(out.end(), params.begin(), params.end());
  out.push_back(Checksum(std::span<const uint8_t>(out).subspan(2)));
  return out;
}

}  // namespace

std::vector<uint8_t> EncodeInstruction(uint8_t id, Instruction instruction,
                                       std::span<const uint8_t> params) {
  return Frame(id, static_cast<uint8_t>(instruction), params);
}

std::vector<uint8_t> EncodeStatus(uint8_t id, uint8_t error, std::span<const uint8_t> params) {
  return Frame(id, error, params);
}

std::vector<uint8_t> EncodeSyncWrite(uint8_t address, uint8_t data_length,
                                     std::span<const SyncWriteEntry> entries) {
  std::vector<uint8_t> params;
  params.reserve(2 + entries.size() * (data_length + 1u));
  params.push_back(address);
  params.push_back(data_length);
  for (const SyncWriteEntry& e : entries) {
    params.push_back(e.id);
    params.insert(params.end(), e.data.begin(), e.data.end());
  }
  return EncodeInstruction(kBroadcastId, Instruction::kSyncWrite, params);
}

void PacketParser::Feed(std::span<const uint8_t> bytes) {
  Compact();
  buffer_.insert(buffer_.end(), bytes.begin(), bytes.end());
}

void PacketParser::Compact() {
  if (start_ == 0) return;
  buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<std::ptrdiff_t>(start_));
  start_ = 0;
}

void PacketParser::Reset() {
  buffer_.clear();
  start_ = 0;
}

std::optional<ParseEvent> PacketParser::Next() {
  for (;;) {
    // Hunt for FF FF; a lone trailing FF may be the first half of a header.
    while (Buffered() >= 2 && !(buffer_[start_] == 0xFF && buffer_[start_ + 1] == 0xFF)) {
      ++start_;
      ++discarded_;
    }
    if (Buffered() == 1 && buffer_[start_] != 0xFF) {
      ++start_;
      ++discarded_;
    }
    if (Buffered() < 4) return std::nullopt;
    const uint8_t id = buffer_[start_ + 2];
    const uint8_t len = buffer_[start_ + 3];
    if (id == 0xFF || len < 2) {
      // FF FF FF: the header starts one byte later. LEN < 2 cannot frame a packet.
      ++start_;
      ++discarded_;
      continue;
    }
    const std::size_t total = 4u + len;
    if (Buffered() < total) return std::nullopt;
    const std::span<const uint8_t> body(buffer_.data() + start_ + 2, total - 3);
    ParseEvent event;
    event.packet.id = id;
    event.packet.code = buffer_[start_ + 4];
    event.packet.params.assign(buffer_.begin() + static_cast<std::ptrdiff_t>(start_ + 5),
                               buffer_.begin() + static_cast<std::ptrdiff_t>(start_ + total - 1));
    event.received_checksum = buffer_[start_ + total - 1];
    event.expected_checksum = Checksum(body);
    if (event.received_checksum == event.expected_checksum) {
      start_ += total;
    } else {
      // Resync one byte in: the "packet" may have been noise that happened to start with FF FF.
      event.kind = ParseEvent::Kind::kBadChecksum;
      ++start_;
    }
    return event;
  }
}

std::size_t PacketParser::BytesNeeded() const {
  const std::size_t have = Buffered();
  if (have >= 4) {
    const std::size_t total = 4u + buffer_[start_ + 3];
    return total > have ? total - have : 1;
  }
  return PacketSize(0) - have;
}

}  // namespace armplan::dynamixel
