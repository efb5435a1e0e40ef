// Dynamixel Protocol 2.0 packets (X series; PROTOCOLS.md): CRC-16, byte stuffing, encode/decode.
//
//   std::vector<uint8_t> ping = protocol2::EncodeInstruction(1, protocol2::kPing, {});
//   // FF FF FD 00 01 03 00 01 19 4E
//   StatusOr<protocol2::Packet> p = protocol2::DecodePacket(bytes);
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "common/status.h"

namespace armplan::dynamixel::protocol2 {

inline constexpr uint8_t kBroadcastId = 0xFE;

inline constexpr uint8_t kPing = 0x01;
inline constexpr uint8_t kRead = 0x02;
inline constexpr uint8_t kWrite = 0x03;
inline constexpr uint8_t kRegWrite = 0x04;
inline constexpr uint8_t kAction = 0x05;
inline constexpr uint8_t kFactoryReset = 0x06;
inline constexpr uint8_t kReboot = 0x08;
inline constexpr uint8_t kClear = 0x10;
inline constexpr uint8_t kStatus = 0x55;
inline constexpr uint8_t kSyncRead = 0x82;
inline constexpr uint8_t kSyncWrite = 0x83;
inline constexpr uint8_t kBulkRead = 0x92;
inline constexpr uint8_t kBulkWrite = 0x93;

//! CRC-16, poly 0x8005, not reflected, no final xor; pass the running value to continue.
uint16_t Crc16(std::span<const uint8_t> bytes, uint16_t crc = 0);

//! Inserts FD after every FF FF FD in the instruction/parameter field.
std::vector<uint8_t> Stuff(std::span<const uint8_t> field);
//! Removes the FD inserted after every FF FF FD.
std::vector<uint8_t> Unstuff(std::span<const uint8_t> field);

//! FF FF FD 00 ID LEN_L LEN_H INST params CRC_L CRC_H, params stuffed, LEN = stuffed + 3.
std::vector<uint8_t> EncodeInstruction(uint8_t id, uint8_t instruction,
                                       std::span<const uint8_t> params);
//! A status packet: INST 0x55, then the error byte, then params.
std::vector<uint8_t> EncodeStatus(uint8_t id, uint8_t error, std::span<const uint8_t> params);

//! READ of length bytes at a 16-bit address.
std::vector<uint8_t> EncodeRead(uint8_t id, uint16_t address, uint16_t length);
//! SYNC_READ: the same address and length from each listed ID.
std::vector<uint8_t> EncodeSyncRead(uint16_t address, uint16_t length,
                                    std::span<const uint8_t> ids);
struct BulkReadEntry {
  uint8_t id = 0;
  uint16_t address = 0;
  uint16_t length = 0;
};
//! BULK_READ: a different address and length per ID.
std::vector<uint8_t> EncodeBulkRead(std::span<const BulkReadEntry> entries);

struct Packet {
  uint8_t id = 0;
  uint8_t instruction = 0;
  uint8_t error = 0;            //!< Status packets only.
  std::vector<uint8_t> params;  //!< Unstuffed; for a status packet, after the error byte.
};

//! Decodes exactly one complete packet; says what was wrong (header, length, CRC) otherwise.
StatusOr<Packet> DecodePacket(std::span<const uint8_t> bytes);

}  // namespace armplan::dynamixel::protocol2
