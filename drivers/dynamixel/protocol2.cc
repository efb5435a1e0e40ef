// Dynamixel Protocol 2.0 codec.
#include "drivers/dynamixel/protocol2.h"

#include <array>
#include <cstdio>
#include <string>

namespace armplan::dynamixel::protocol2 {
namespace {

constexpr std::array<uint16_t, 256> MakeCrcTable() {
  std::array<uint16_t, 256> table{};
  for (unsigned i = 0; i < 256; ++i) {
    uint16_t c = static_cast<uint16_t>(i << 8);
    for (int b = 0; b < 8; ++b) c = static_cast<uint16_t>((c & 0x8000) ? (c << 1) ^ 0x8005 : c << 1);
    table[i] = c;
  }
  return table;
}
constexpr std::array<uint16_t, 256> kCrcTable = MakeCrcTable();

std::vector<uint8_t> Frame(uint8_t id, std::span<const uint8_t> inst_and_params) {
  const std::vector<uint8_t> stuffed = Stuff(inst_and_params);
  const std::size_t len = stuffed.size() + 2;  // + CRC
  std::vector<uint8_t> out;
  out.reserve(9 + stuffed.size());
  for (uint8_t b : {uint8_t{0xFF}, uint8_t{0xFF}, uint8_t{0xFD}, uint8_t{0x00}, id,
                    static_cast<uint8_t>(len & 0xFF), static_cast<uint8_t>(len >> 8)}) {
    out.push_back(b);
  }
  for (uint8_t b : stuffed) out.push_back(b);
  const uint16_t crc = Crc16(out);
  out.push_back(static_cast<uint8_t>(crc & 0xFF));
  out.push_back(static_cast<uint8_t>(crc >> 8));
  return out;
}

void PutU16(std::vector<uint8_t>& v, uint16_t x) {
  v.push_back(static_cast<uint8_t>(x & 0xFF));
  v.push_back(static_cast<uint8_t>(x >> 8));
}

}  // namespace

uint16_t Crc16(std::span<const uint8_t> bytes, uint16_t crc) {
  for (uint8_t b : bytes) {
    crc = static_cast<uint16_t>((crc << 8) ^ kCrcTable[((crc >> 8) ^ b) & 0xFF]);
  }
  return crc;
}

std::vector<uint8_t> Stuff(std::span<const uint8_t> field) {
  std::vector<uint8_t> out;
  out.reserve(field.size() + field.size() / 3);
  for (std::size_t i = 0; i < field.size(); ++i) {
    out.push_back(field[i]);
    if (i >= 2 && field[i] == 0xFD && field[i - 1] == 0xFF && field[i - 2] == 0xFF) {
      out.push_back(0xFD);
    }
  }
  return out;
}

std::vector<uint8_t> Unstuff(std::span<const uint8_t> field) {
  std::vector<uint8_t> out;
  out.reserve(field.size());
  for (std::size_t i = 0; i < field.size(); ++i) {
    out.push_back(field[i]);
    const std::size_t n = out.size();
    if (n >= 3 && out[n - 1] == 0xFD && out[n - 2] == 0xFF && out[n - 3] == 0xFF &&
        i + 1 < field.size() && field[i + 1] == 0xFD) {
      ++i;  // skip the stuffed FD
    }
  }
  return out;
}

std::vector<uint8_t> EncodeInstruction(uint8_t id, uint8_t instruction,
                                       std::span<const uint8_t> params) {
  std::vector<uint8_t> field;
  field.reserve(1 + params.size());
  field.push_back(instruction);
  for (uint8_t b : params) field.push_back(b);
  return Frame(id, field);
}

std::vector<uint8_t> EncodeStatus(uint8_t id, uint8_t error, std::span<const uint8_t> params) {
  std::vector<uint8_t> field;
  field.reserve(2 + params.size());
  field.push_back(kStatus);
  field.push_back(error);
  for (uint8_t b : params) field.push_back(b);
  return Frame(id, field);
}

std::vector<uint8_t> EncodeRead(uint8_t id, uint16_t address, uint16_t length) {
  std::vector<uint8_t> p;
  PutU16(p, address);
  PutU16(p, length);
  return EncodeInstruction(id, kRead, p);
}

std::vector<uint8_t> EncodeSyncRead(uint16_t address, uint16_t length,
                                    std::span<const uint8_t> ids) {
  std::vector<uint8_t> p;
  PutU16(p, address);
  PutU16(p, length);
  p.insert(p.end(), ids.begin(), ids.end());
  return EncodeInstruction(kBroadcastId, kSyncRead, p);
}

std::vector<uint8_t> EncodeBulkRead(std::span<const BulkReadEntry> entries) {
  std::vector<uint8_t> p;
  for (const BulkReadEntry& e : entries) {
    p.push_back(e.id);
    PutU16(p, e.address);
    PutU16(p, e.length);
  }
  return EncodeInstruction(kBroadcastId, kBulkRead, p);
}

StatusOr<Packet> DecodePacket(std::span<const uint8_t> bytes) {
  char buf[160];
  if (bytes.size() < 10) {
    std::snprintf(buf, sizeof buf, "expected at least 10 bytes for a Protocol 2.0 packet, got %zu",
                  bytes.size());
    return InvalidArgumentError(buf);
  }
  if (bytes[0] != 0xFF || bytes[1] != 0xFF || bytes[2] != 0xFD || bytes[3] != 0x00) {
    std::snprintf(buf, sizeof buf, "expected header FF FF FD 00, got %02X %02X %02X %02X",
                  bytes[0], bytes[1], bytes[2], bytes[3]);
    return InvalidArgumentError(buf);
  }
  const std::size_t len = bytes[5] | (bytes[6] << 8);
  if (len < 3 || 7 + len != bytes.size()) {
    std::snprintf(buf, sizeof buf, "expected LEN %zu for %zu bytes, got LEN %zu",
                  bytes.size() >= 7 ? bytes.size() - 7 : 0, bytes.size(), len);
    return InvalidArgumentError(buf);
  }
  const uint16_t got = static_cast<uint16_t>(bytes[bytes.size() - 2] | (bytes[bytes.size() - 1] << 8));
  const uint16_t want = Crc16(bytes.first(bytes.size() - 2));
  if (got != want) {
    std::snprintf(buf, sizeof buf, "expected CRC %04X, got %04X", want, got);
    return Status(StatusCode::kDataLoss, buf);
  }
  const std::vector<uint8_t> field = Unstuff(bytes.subspan(7, len - 2));
  Packet p;
  p.id = bytes[4];
  p.instruction = field[0];
  std::size_t first_param = 1;
  if (p.instruction == kStatus) {
    if (field.size() < 2) return InvalidArgumentError("expected an error byte in a status packet, got none");
    p.error = field[1];
    first_param = 2;
  }
  p.params.assign(field.begin() + static_cast<std::ptrdiff_t>(first_param), field.end());
  return p;
}

}  // namespace armplan::dynamixel::protocol2
