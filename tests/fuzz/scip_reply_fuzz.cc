// libFuzzer target for the SCIP 2.0 reply path: arbitrary bytes in arbitrary chunks through
// ReplyAssembler, ParseReply, DecodeMeasurement and ParseKeyValueReply. Must never crash, and a
// parsed reply must survive an encode/parse round trip unchanged.
//
//   armplan_fuzz_scip_reply tests/fuzz/corpus/scip_reply -max_total_time=60
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "drivers/hokuyo/scip.h"

namespace hk = armplan::hokuyo;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  // The first byte picks the chunk size, as a serial port would split the stream.
  const std::size_t chunk = 1 + data[0] % 97;
  const std::string_view bytes(reinterpret_cast<const char*>(data + 1), size - 1);
  hk::ReplyAssembler rx(4096);
  for (std::size_t i = 0; i < bytes.size(); i += chunk) {
    rx.Append(bytes.substr(i, chunk));
    if (rx.buffered_bytes() > 4096 + chunk) __builtin_trap();  // the bound must hold
    while (auto block = rx.NextBlock()) {
      armplan::StatusOr<hk::ScipReply> reply = hk::ParseReply(*block);
      if (!reply.ok()) continue;
      for (int chars : {2, 3, 4}) {
        auto m = hk::DecodeMeasurement(*reply, chars);
        if (m.ok()) {
          for (std::uint32_t v : m->readings) {
            if (v >= (1u << (6 * chars))) __builtin_trap();
          }
        }
      }
      (void)hk::ParseKeyValueReply(*reply);
      const std::string wire = hk::EncodeReply(reply->echo, reply->status, reply->lines);
      hk::ReplyAssembler again;
      again.Append(wire);
      auto block2 = again.NextBlock();
      if (!block2) __builtin_trap();
      auto reparsed = hk::ParseReply(*block2);
      if (!reparsed.ok() || reparsed->echo != reply->echo || reparsed->status != reply->status ||
          reparsed->lines != reply->lines) {
        __builtin_trap();
      }
    }
  }
  return 0;
}
