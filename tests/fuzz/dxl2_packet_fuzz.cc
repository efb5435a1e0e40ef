// libFuzzer target for the Dynamixel Protocol 2.0 packet decoder.
//
// Beyond ASan/UBSan's no-crash/no-over-read: a packet that decodes re-encodes (with byte
// stuffing and CRC) to bytes that decode to the same packet.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>

#include "drivers/dynamixel/protocol2.h"

namespace p2 = armplan::dynamixel::protocol2;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  armplan::StatusOr<p2::Packet> p = p2::DecodePacket(std::span<const uint8_t>(data, size));
  if (!p.ok()) return 0;
  const std::vector<uint8_t> again =
      p->instruction == 0x55 ? p2::EncodeStatus(p->id, p->error, p->params)
                             : p2::EncodeInstruction(p->id, p->instruction, p->params);
  armplan::StatusOr<p2::Packet> q = p2::DecodePacket(again);
  if (!q.ok() || q->id != p->id || q->instruction != p->instruction || q->params != p->params ||
      (p->instruction == 0x55 && q->error != p->error)) {
    std::abort();
  }
  return 0;
}
