// libFuzzer target for the Protocol 1.0 streaming parser (status packets from the bus).
//
//   clang++ build: cmake -DCMAKE_CXX_COMPILER=clang++ ...; ./dxl_status_fuzz corpus_dir seed_dir
//
// The first input byte picks the read split; the rest is the byte stream. Checks, beyond ASan/
// UBSan's no-crash/no-over-read: every packet it emits is well formed with a correct checksum,
// it never holds more than it was fed, and BytesNeeded() is always >= 1.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <optional>
#include <vector>

#include "drivers/dynamixel/protocol1.h"

using armplan::dynamixel::Checksum;
using armplan::dynamixel::PacketParser;
using armplan::dynamixel::ParseEvent;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::size_t split = 1 + data[0] % 32;
  PacketParser parser;
  std::size_t fed = 0;
  for (std::size_t at = 1; at < size;) {
    const std::size_t n = (split == 32) ? std::min(parser.BytesNeeded(), size - at)
                                        : std::min(split, size - at);
    if (n == 0) std::abort();
    parser.Feed({data + at, n});
    at += n;
    fed += n;
    while (std::optional<ParseEvent> e = parser.Next()) {
      std::vector<uint8_t> body = {e->packet.id, static_cast<uint8_t>(e->packet.params.size() + 2),
                                   e->packet.code};
      body.insert(body.end(), e->packet.params.begin(), e->packet.params.end());
      if (Checksum(body) != e->expected_checksum) std::abort();
      if (e->kind == ParseEvent::Kind::kPacket && e->received_checksum != e->expected_checksum) {
        std::abort();
      }
      if (e->packet.id == 0xFF || e->packet.params.size() > 253) std::abort();
    }
    if (parser.Buffered() > fed || parser.BytesNeeded() == 0) std::abort();
  }
  return 0;
}
