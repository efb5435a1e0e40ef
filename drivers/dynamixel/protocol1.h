// Dynamixel Protocol 1.0 packets (PROTOCOLS.md): codec, error flags and a streaming parser.
//
//   std::vector<uint8_t> ping = EncodeInstruction(1, Instruction::kPing, {});  // FF FF 01 02 01 FB
//   PacketParser parser;
//   parser.Feed(bytes_from_the_port);
//   while (std::optional<ParseEvent> e = parser.Next()) { ... }
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace armplan::dynamixel {

inline constexpr uint8_t kBroadcastId = 0xFE;
inline constexpr int kMaxId = 253;

enum class Instruction : uint8_t {
  kPing = 0x01,
  kRead = 0x02,
  kWrite = 0x03,
  kRegWrite = 0x04,
  kAction = 0x05,
  kFactoryReset = 0x06,
  kSyncWrite = 0x83,
  kBulkRead = 0x92,  //!< MX series only; an AX answers with the instruction error bit.
};

//! "PING", "READ", ... or "0x42" for an unknown code.
std::string InstructionName(uint8_t instruction);

//! Bits of a status packet's error byte.
namespace error_bit {
inline constexpr uint8_t kInputVoltage = 0x01;
inline constexpr uint8_t kAngleLimit = 0x02;
inline constexpr uint8_t kOverheating = 0x04;
inline constexpr uint8_t kRange = 0x08;
inline constexpr uint8_t kChecksum = 0x10;
inline constexpr uint8_t kOverload = 0x20;
inline constexpr uint8_t kInstruction = 0x40;
}  // namespace error_bit

//! Bits that mean the servo refused the instruction (as opposed to alarms about its condition).
inline constexpr uint8_t kRefusalBits =
    error_bit::kInstruction | error_bit::kChecksum | error_bit::kRange | error_bit::kAngleLimit;
//! Bits that report the servo's condition; the instruction itself was carried out.
inline constexpr uint8_t kAlarmBits =
    error_bit::kOverload | error_bit::kOverheating | error_bit::kInputVoltage;

//! Names of the set bits, e.g. "overload, overheating"; "none" for 0.
std::string DescribeErrorBits(uint8_t error);

//! ~(sum of bytes) & 0xFF over ID..last parameter.
uint8_t Checksum(std::span<const uint8_t> id_to_last_param);

//! FF FF ID LEN INST P1..Pn CHK. The caller keeps params <= 253 bytes.
std::vector<uint8_t> EncodeInstruction(uint8_t id, Instruction instruction,
                                       std::span<const uint8_t> params);
//! FF FF ID LEN ERR P1..Pn CHK (what a servo sends back).
std::vector<uint8_t> EncodeStatus(uint8_t id, uint8_t error, std::span<const uint8_t> params);

//! One servo's share of a SYNC_WRITE: its ID and exactly data_length bytes.
struct SyncWriteEntry {
  uint8_t id = 0;
  std::vector<uint8_t> data;
};
//! SYNC_WRITE to broadcast: address, L, then (id, L bytes) per entry. Every entry must carry
//! data_length bytes (checked by Bus::SyncWrite before it gets here).
std::vector<uint8_t> EncodeSyncWrite(uint8_t address, uint8_t data_length,
                                     std::span<const SyncWriteEntry> entries);

//! Bytes of a complete packet with n parameters: 2 header + ID + LEN + INST/ERR + n + CHK.
inline constexpr std::size_t PacketSize(std::size_t n_params) { return 6 + n_params; }

//! A framed packet. For an instruction packet `code` is the instruction; for a status packet
//! it is the error byte.
struct Packet {
  uint8_t id = 0;
  uint8_t code = 0;
  std::vector<uint8_t> params;
};

//! What the parser found: a good packet, or a well-framed packet whose checksum was wrong.
struct ParseEvent {
  enum class Kind { kPacket, kBadChecksum };
  Kind kind = Kind::kPacket;
  Packet packet;              //!< For kBadChecksum: the bytes as received.
  uint8_t received_checksum = 0;
  uint8_t expected_checksum = 0;
};

//! Streaming framer for either direction. Feed it bytes in any split; Next() pops events.
//! It hunts for FF FF, takes ID (0xFF is treated as more header), LEN >= 2, then LEN bytes.
//! A bad checksum is reported and the search restarts one byte after the header, so a real
//! packet hidden behind noise is still found. It keeps only the bytes not yet part of an event.
class PacketParser {
 public:
  void Feed(std::span<const uint8_t> bytes);
  std::optional<ParseEvent> Next();
  //! Drops everything buffered (the servo does this after a >100 ms gap between bytes).
  void Reset();

  //! Fewest further bytes that could complete the packet being framed (>= 1). A reader that
  //! asks the port for no more than this never takes bytes belonging to a later packet.
  std::size_t BytesNeeded() const;
  //! Bytes buffered but not yet part of an event.
  std::size_t Buffered() const { return buffer_.size() - start_; }
  //! Bytes thrown away while hunting for a header (noise), since construction.
  std::size_t DiscardedBytes() const { return discarded_; }

 private:
  void Compact();
  std::vector<uint8_t> buffer_;
  std::size_t start_ = 0;  //!< First unconsumed byte of buffer_.
  std::size_t discarded_ = 0;
};

}  // namespace armplan::dynamixel
