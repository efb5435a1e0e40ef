// Protocol 1.0 codec against the manual's byte vectors, and parser properties under noise and
// arbitrary splits.
#include "drivers/dynamixel/protocol1.h"

#include <gtest/gtest.h>

#include <random>

namespace armplan::dynamixel {
namespace {

using Bytes = std::vector<uint8_t>;

std::vector<ParseEvent> ParseAll(const Bytes& bytes) {
  PacketParser parser;
  parser.Feed(bytes);
  std::vector<ParseEvent> events;
  while (std::optional<ParseEvent> e = parser.Next()) events.push_back(*e);
  return events;
}

// PROTOCOLS.md, instruction table and status section.
TEST(Protocol1Vectors, EncodeMatchesManual) {
  EXPECT_EQ(EncodeInstruction(1, Instruction::kPing, {}), (Bytes{0xFF, 0xFF, 0x01, 0x02, 0x01, 0xFB}));
  EXPECT_EQ(EncodeStatus(1, 0, {}), (Bytes{0xFF, 0xFF, 0x01, 0x02, 0x00, 0xFC}));
  const Bytes read_params = {0x2B, 0x01};
  EXPECT_EQ(EncodeInstruction(1, Instruction::kRead, read_params),
            (Bytes{0xFF, 0xFF, 0x01, 0x04, 0x02, 0x2B, 0x01, 0xCC}));
  const Bytes temperature = {0x20};
  EXPECT_EQ(EncodeStatus(1, 0, temperature), (Bytes{0xFF, 0xFF, 0x01, 0x03, 0x00, 0x20, 0xDB}));
  const Bytes goal_512 = {0x1E, 0x00, 0x02};
  EXPECT_EQ(EncodeInstruction(1, Instruction::kWrite, goal_512),
            (Bytes{0xFF, 0xFF, 0x01, 0x05, 0x03, 0x1E, 0x00, 0x02, 0xD6}));
  EXPECT_EQ(EncodeInstruction(kBroadcastId, Instruction::kAction, {}),
            (Bytes{0xFF, 0xFF, 0xFE, 0x02, 0x05, 0xFA}));
  EXPECT_EQ(EncodeStatus(1, error_bit::kOverload | error_bit::kOverheating, {}),
            (Bytes{0xFF, 0xFF, 0x01, 0x02, 0x24, 0xD8}));
}

TEST(Protocol1Vectors, DecodeMatchesManual) {
  const std::vector<ParseEvent> read = ParseAll({0xFF, 0xFF, 0x01, 0x04, 0x02, 0x2B, 0x01, 0xCC});
  ASSERT_EQ(read.size(), 1u);
  EXPECT_EQ(read[0].kind, ParseEvent::Kind::kPacket);
  EXPECT_EQ(read[0].packet.id, 1);
  EXPECT_EQ(read[0].packet.code, static_cast<uint8_t>(Instruction::kRead));
  EXPECT_EQ(read[0].packet.params, (Bytes{0x2B, 0x01}));

  const std::vector<ParseEvent> status = ParseAll({0xFF, 0xFF, 0x01, 0x03, 0x00, 0x20, 0xDB});
  ASSERT_EQ(status.size(), 1u);
  EXPECT_EQ(status[0].packet.code, 0);
  EXPECT_EQ(status[0].packet.params, (Bytes{0x20}));  // 32 degC

  const std::vector<ParseEvent> alarm = ParseAll({0xFF, 0xFF, 0x01, 0x02, 0x24, 0xD8});
  ASSERT_EQ(alarm.size(), 1u);
  EXPECT_EQ(DescribeErrorBits(alarm[0].packet.code), "overload, overheating");
}

// PROTOCOLS.md: LEN = (L + 1) * N + 4; 7 goal positions take 29 bytes on the wire.
TEST(Protocol1Vectors, SyncWriteOfSevenGoalsIs29Bytes) {
  std::vector<SyncWriteEntry> entries;
  for (uint8_t id = 1; id <= 7; ++id) entries.push_back({id, {0x00, 0x02}});
  const Bytes packet = EncodeSyncWrite(30, 2, entries);
  ASSERT_EQ(packet.size(), 29u);
  EXPECT_EQ(packet[2], kBroadcastId);
  EXPECT_EQ(packet[3], (2 + 1) * 7 + 4);
  EXPECT_EQ(packet[4], static_cast<uint8_t>(Instruction::kSyncWrite));
  EXPECT_EQ(packet[5], 30);
  EXPECT_EQ(packet[6], 2);
  EXPECT_EQ(packet[7], 1);
  const std::vector<ParseEvent> back = ParseAll(packet);
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back[0].kind, ParseEvent::Kind::kPacket);
}

TEST(Protocol1, ErrorBitNames) {
  EXPECT_EQ(DescribeErrorBits(0), "none");
  EXPECT_EQ(DescribeErrorBits(0x7F),
            "instruction error, overload, checksum error, range error, overheating, angle limit "
            "error, input voltage error");
  EXPECT_EQ(kRefusalBits & kAlarmBits, 0);
  EXPECT_EQ(kRefusalBits | kAlarmBits, 0x7F);
}

TEST(Protocol1Parser, BadChecksumIsReportedAndTheNextPacketStillParses) {
  Bytes stream = {0xFF, 0xFF, 0x01, 0x03, 0x00, 0x20, 0xDC};  // CHK should be DB
  const Bytes good = EncodeStatus(2, 0, {});
  stream.insert(stream.end(), good.begin(), good.end());
  const std::vector<ParseEvent> events = ParseAll(stream);
  ASSERT_EQ(events.size(), 2u);
  EXPECT_EQ(events[0].kind, ParseEvent::Kind::kBadChecksum);
  EXPECT_EQ(events[0].expected_checksum, 0xDB);
  EXPECT_EQ(events[0].received_checksum, 0xDC);
  EXPECT_EQ(events[1].kind, ParseEvent::Kind::kPacket);
  EXPECT_EQ(events[1].packet.id, 2);
}

TEST(Protocol1Parser, ExtraHeaderBytesAndShortLengthsAreSkipped) {
  Bytes stream = {0xFF, 0xFF, 0xFF, 0xFF};      // FF FF FF: header starts later
  stream.insert(stream.end(), {0xFF, 0xFF, 0x05, 0x01});  // LEN 1 cannot frame a packet
  const Bytes good = EncodeStatus(9, 0, Bytes{0x11, 0x22});
  stream.insert(stream.end(), good.begin(), good.end());
  const std::vector<ParseEvent> events = ParseAll(stream);
  ASSERT_EQ(events.size(), 1u);
  EXPECT_EQ(events[0].packet.id, 9);
  EXPECT_EQ(events[0].packet.params, (Bytes{0x11, 0x22}));
}

Bytes RandomPacket(std::mt19937& rng, Packet& out) {
  std::uniform_int_distribution<int> id(0, 253), len(0, 30), byte(0, 255);
  out.id = static_cast<uint8_t>(id(rng));
  out.code = static_cast<uint8_t>(byte(rng));
  out.params.resize(static_cast<std::size_t>(len(rng)));
  for (uint8_t& b : out.params) b = static_cast<uint8_t>(byte(rng));
  return EncodeStatus(out.id, out.code, out.params);
}

// Property: noise without 0xFF between packets, fed in random splits, yields exactly the packets.
TEST(Protocol1Parser, RecoversEveryPacketFromNoiseInAnySplit) {
  std::mt19937 rng(20261213);
  std::uniform_int_distribution<int> noise_len(0, 12), noise_byte(0, 254), split(1, 40);
  for (int trial = 0; trial < 2000; ++trial) {
    Bytes stream;
    std::vector<Packet> sent;
    for (int k = 0; k < 8; ++k) {
      for (int n = noise_len(rng); n > 0; --n) stream.push_back(static_cast<uint8_t>(noise_byte(rng)));
      Packet p;
      const Bytes bytes = RandomPacket(rng, p);
      stream.insert(stream.end(), bytes.begin(), bytes.end());
      sent.push_back(p);
    }
    PacketParser parser;
    std::vector<Packet> got;
    for (std::size_t at = 0; at < stream.size();) {
      const std::size_t n = std::min<std::size_t>(static_cast<std::size_t>(split(rng)), stream.size() - at);
      parser.Feed(std::span<const uint8_t>(stream.data() + at, n));
      at += n;
      while (std::optional<ParseEvent> e = parser.Next()) {
        ASSERT_EQ(e->kind, ParseEvent::Kind::kPacket) << "trial " << trial;
        got.push_back(e->packet);
      }
    }
    ASSERT_EQ(got.size(), sent.size()) << "trial " << trial;
    for (std::size_t i = 0; i < sent.size(); ++i) {
      EXPECT_EQ(got[i].id, sent[i].id);
      EXPECT_EQ(got[i].code, sent[i].code);
      EXPECT_EQ(got[i].params, sent[i].params);
    }
  }
}

// Property: with arbitrary noise (0xFF included), every event the parser emits as a packet has
// a correct checksum, and a packet that follows a clean gap is always found.
TEST(Protocol1Parser, ArbitraryNoiseNeverYieldsAPacketWithABadChecksum) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> noise_len(0, 300), byte(0, 255), split(1, 64);
  int recovered = 0;
  const int trials = 3000;
  for (int trial = 0; trial < trials; ++trial) {
    Bytes stream;
    for (int n = noise_len(rng); n > 0; --n) stream.push_back(static_cast<uint8_t>(byte(rng)));
    // A run of zeros longer than any LEN ends whatever false frame the noise started.
    stream.insert(stream.end(), 260, 0x00);
    Packet p;
    const Bytes bytes = RandomPacket(rng, p);
    stream.insert(stream.end(), bytes.begin(), bytes.end());
    PacketParser parser;
    bool found = false;
    for (std::size_t at = 0; at < stream.size();) {
      const std::size_t n = std::min<std::size_t>(static_cast<std::size_t>(split(rng)), stream.size() - at);
      parser.Feed(std::span<const uint8_t>(stream.data() + at, n));
      at += n;
      while (std::optional<ParseEvent> e = parser.Next()) {
        if (e->kind != ParseEvent::Kind::kPacket) continue;
        Bytes body = {e->packet.id, static_cast<uint8_t>(e->packet.params.size() + 2), e->packet.code};
        body.insert(body.end(), e->packet.params.begin(), e->packet.params.end());
        ASSERT_EQ(Checksum(body), e->expected_checksum);
        if (e->packet.id == p.id && e->packet.code == p.code && e->packet.params == p.params) found = true;
      }
    }
    recovered += found;
  }
  EXPECT_EQ(recovered, trials);
}

// Reading no more than BytesNeeded() never takes a byte of the following packet.
TEST(Protocol1Parser, BytesNeededNeverOverReads) {
  std::mt19937 rng(99);
  Bytes stream;
  std::vector<Packet> sent;
  for (int k = 0; k < 500; ++k) {
    Packet p;
    const Bytes bytes = RandomPacket(rng, p);
    stream.insert(stream.end(), bytes.begin(), bytes.end());
    sent.push_back(p);
  }
  PacketParser parser;
  std::size_t at = 0, got = 0;
  while (at < stream.size()) {
    const std::size_t n = std::min(parser.BytesNeeded(), stream.size() - at);
    ASSERT_GE(n, 1u);
    parser.Feed(std::span<const uint8_t>(stream.data() + at, n));
    at += n;
    while (std::optional<ParseEvent> e = parser.Next()) {
      ASSERT_EQ(e->kind, ParseEvent::Kind::kPacket);
      EXPECT_EQ(e->packet.params, sent[got].params);
      ++got;
      EXPECT_EQ(parser.Buffered(), 0u) << "took bytes past packet " << got;
    }
  }
  EXPECT_EQ(got, sent.size());
}

}  // namespace
}  // namespace armplan::dynamixel
