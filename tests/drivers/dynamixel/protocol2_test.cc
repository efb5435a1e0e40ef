// Protocol 2.0 codec against PROTOCOLS.md / e-Manual vectors, plus stuffing round trips.
#include "drivers/dynamixel/protocol2.h"

#include <gtest/gtest.h>

#include <random>
#include <string_view>

namespace armplan::dynamixel::protocol2 {
namespace {

using Bytes = std::vector<uint8_t>;

// CRC-16/BUYPASS (poly 0x8005, init 0, unreflected) has check value 0xFEE8 over "123456789".
TEST(Protocol2, CrcCheckValue) {
  const std::string_view text = "123456789";
  const Bytes bytes(text.begin(), text.end());
  EXPECT_EQ(Crc16(bytes), 0xFEE8);
  // Running CRC over two halves equals the CRC of the whole.
  EXPECT_EQ(Crc16(std::span(bytes).subspan(4), Crc16(std::span(bytes).first(4))), 0xFEE8);
}

// PROTOCOLS.md: ping to ID 1 gives CRC 19 4E.
TEST(Protocol2, PingVector) {
  EXPECT_EQ(EncodeInstruction(1, kPing, {}),
            (Bytes{0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E}));
}

// ROBOTIS e-Manual, Protocol 2.0 examples: ping status from an XM430 (model 1030, firmware 38),
// READ of present position (132, 4 bytes) and WRITE of goal position 512 (116).
TEST(Protocol2, ManualExamples) {
  const Bytes ping_status = {0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07, 0x00,
                             0x55, 0x00, 0x06, 0x04, 0x26, 0x65, 0x5D};
  EXPECT_EQ(EncodeStatus(1, 0, Bytes{0x06, 0x04, 0x26}), ping_status);
  StatusOr<Packet> p = DecodePacket(ping_status);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ(p->instruction, kStatus);
  EXPECT_EQ(p->error, 0);
  EXPECT_EQ(p->params, (Bytes{0x06, 0x04, 0x26}));

  EXPECT_EQ(EncodeRead(1, 132, 4),
            (Bytes{0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07, 0x00, 0x02, 0x84, 0x00, 0x04, 0x00, 0x1D, 0x15}));
  EXPECT_EQ(EncodeInstruction(1, kWrite, Bytes{0x74, 0x00, 0x00, 0x02, 0x00, 0x00}),
            (Bytes{0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x09, 0x00, 0x03, 0x74, 0x00, 0x00, 0x02, 0x00,
                   0x00, 0xCA, 0x89}));
}

TEST(Protocol2, StuffingInsertsFdAfterHeaderPattern) {
  EXPECT_EQ(Stuff(Bytes{0x01, 0xFF, 0xFF, 0xFD, 0x02}), (Bytes{0x01, 0xFF, 0xFF, 0xFD, 0xFD, 0x02}));
  EXPECT_EQ(Unstuff(Bytes{0x01, 0xFF, 0xFF, 0xFD, 0xFD, 0x02}), (Bytes{0x01, 0xFF, 0xFF, 0xFD, 0x02}));
  const Bytes packet = EncodeInstruction(1, kWrite, Bytes{0xFF, 0xFF, 0xFD});
  // LEN counts the stuffed byte: INST + 4 stuffed params + CRC = 7.
  EXPECT_EQ(packet[5], 7);
  StatusOr<Packet> p = DecodePacket(packet);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ(p->params, (Bytes{0xFF, 0xFF, 0xFD}));
}

TEST(Protocol2, RandomRoundTrips) {
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> len(0, 40), byte(0, 255), pick(0, 3);
  for (int trial = 0; trial < 20000; ++trial) {
    Bytes params(static_cast<std::size_t>(len(rng)));
    // Bias toward FF and FD so the stuffing pattern is common.
    for (uint8_t& b : params) {
      const int k = pick(rng);
      b = k == 0 ? 0xFF : k == 1 ? 0xFD : static_cast<uint8_t>(byte(rng));
    }
    ASSERT_EQ(Unstuff(Stuff(params)), params);
    const uint8_t id = static_cast<uint8_t>(byte(rng) % 253);
    StatusOr<Packet> p = DecodePacket(EncodeStatus(id, 0x80, params));
    ASSERT_TRUE(p.ok()) << p.status().ToString();
    ASSERT_EQ(p->id, id);
    ASSERT_EQ(p->error, 0x80);
    ASSERT_EQ(p->params, params);
  }
}

TEST(Protocol2, DecodeSaysWhatIsWrong) {
  Bytes ping = EncodeInstruction(1, kPing, {});
  ping.back() ^= 1;
  StatusOr<Packet> bad_crc = DecodePacket(ping);
  ASSERT_FALSE(bad_crc.ok());
  EXPECT_EQ(bad_crc.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(bad_crc.status().message().find("expected CRC 4E19"), std::string::npos)
      << bad_crc.status().message();
  Bytes short_packet = EncodeInstruction(1, kPing, {});
  short_packet.pop_back();
  EXPECT_EQ(DecodePacket(short_packet).status().code(), StatusCode::kInvalidArgument);
  Bytes bad_header = EncodeInstruction(1, kPing, {});
  bad_header[2] = 0xFE;
  EXPECT_NE(DecodePacket(bad_header).status().message().find("expected header"), std::string::npos);
}

TEST(Protocol2, SyncAndBulkReadParameters) {
  const Bytes ids = {1, 2};
  const Bytes sync = EncodeSyncRead(132, 4, ids);
  StatusOr<Packet> s = DecodePacket(sync);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->id, kBroadcastId);
  EXPECT_EQ(s->instruction, kSyncRead);
  EXPECT_EQ(s->params, (Bytes{0x84, 0x00, 0x04, 0x00, 0x01, 0x02}));
  const BulkReadEntry entries[] = {{1, 132, 4}, {2, 126, 2}};
  StatusOr<Packet> b = DecodePacket(EncodeBulkRead(entries));
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->instruction, kBulkRead);
  EXPECT_EQ(b->params, (Bytes{0x01, 0x84, 0x00, 0x04, 0x00, 0x02, 0x7E, 0x00, 0x02, 0x00}));
}

}  // namespace
}  // namespace armplan::dynamixel::protocol2
