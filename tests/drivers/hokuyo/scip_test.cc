// SCIP 2.0 codec against the spec's worked examples (PROTOCOLS.md), round trips, partial reads,
// lines straddled by readings, bad sums and garbage.
#include "drivers/hokuyo/scip.h"

#include <gtest/gtest.h>

#include <random>

namespace armplan::hokuyo {
namespace {

TEST(ScipSum, SpecExamples) {
  EXPECT_EQ(ScipSum("00"), 'P');
  EXPECT_EQ(ScipSum("99"), 'b');
  EXPECT_EQ(ScipSum("02"), 'R');
  // The worked example's lines: "m2@0?" and "1DhM".
  EXPECT_EQ(ScipSum("m2@0"), '?');
  EXPECT_EQ(ScipSum("1Dh"), 'M');
}

TEST(ScipEncoding, SpecExamples) {
  EXPECT_EQ(EncodeValue(1234, 2), "CB");
  EXPECT_EQ(EncodeValue(5432, 3), "1Dh");
  EXPECT_EQ(EncodeValue(16'000'000, 4), "m2@0");
  EXPECT_EQ(*DecodeValue("CB"), 1234u);
  EXPECT_EQ(*DecodeValue("1Dh"), 5432u);
  EXPECT_EQ(*DecodeValue("m2@0"), 16'000'000u);
}

TEST(ScipEncoding, RoundTripsEveryWidthAndClampsOverflow) {
  std::mt19937 rng(7);
  for (int chars = 2; chars <= 4; ++chars) {
    const std::uint32_t max = (1u << (6 * chars)) - 1;
    std::uniform_int_distribution<std::uint32_t> dist(0, max);
    for (int i = 0; i < 10000; ++i) {
      const std::uint32_t v = dist(rng);
      const std::string e = EncodeValue(v, chars);
      ASSERT_EQ(e.size(), static_cast<std::size_t>(chars));
      ASSERT_EQ(*DecodeValue(e), v);
    }
    EXPECT_EQ(*DecodeValue(EncodeValue(max + 1, chars)), max);
  }
}

TEST(ScipEncoding, RejectsCharactersOutsideTheAlphabet) {
  const auto bad = DecodeValue("1D\x7f");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("expected characters 0x30-0x6F"), std::string::npos);
  EXPECT_FALSE(DecodeValue("").ok());
  EXPECT_FALSE(DecodeValue("/0").ok());  // '/' is 0x2F
}

TEST(ScipCommand, BuildsTheWorkedExampleAndStreams) {
  ScanRequest gd;
  gd.start_step = 540;
  gd.end_step = 540;
  EXPECT_EQ(*BuildScanCommand(gd), "GD0540054001\n");
  ScanRequest md{.kind = ScanRequest::Kind::kMD,
                 .start_step = 0,
                 .end_step = 1080,
                 .cluster = 1,
                 .skip_scans = 2,
                 .num_scans = 5,
                 .tag = "abc"};
  EXPECT_EQ(*BuildScanCommand(md), "MD0000108001205;abc\n");
  md.end_step = -1;
  const auto bad = BuildScanCommand(md);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("end_step: expected 0-9999, got -1"), std::string::npos);
  EXPECT_EQ(BuildSimpleCommand("VV"), "VV\n");
  EXPECT_EQ(BuildSimpleCommand("BM", "t1"), "BM;t1\n");
}

TEST(ScipReply, ParsesTheWorkedExample) {
  const std::string wire = "GD0540054001\n00P\nm2@0?\n1DhM\n\n";
  ReplyAssembler rx;
  rx.Append(wire);
  std::optional<std::string> block = rx.NextBlock();
  ASSERT_TRUE(block.has_value());
  EXPECT_FALSE(rx.NextBlock().has_value());
  StatusOr<ScipReply> reply = ParseReply(*block);
  ASSERT_TRUE(reply.ok()) << reply.status().ToString();
  EXPECT_EQ(reply->echo, "GD0540054001");
  EXPECT_EQ(reply->command(), "GD");
  EXPECT_EQ(reply->status, "00");
  StatusOr<MeasurementData> m = DecodeMeasurement(*reply, 3);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->timestamp_ms, 16'000'000u);
  ASSERT_EQ(m->readings.size(), 1u);
  EXPECT_EQ(m->readings[0], 5432u);
  // And the encoder produces exactly the worked example's bytes.
  EXPECT_EQ(EncodeReply("GD0540054001", "00", {"m2@0", "1Dh"}), wire);
}

// A full 0-1080 MD scan: 3243 chars = 50 lines of 64 + one of 43, readings straddling lines.
TEST(ScipReply, FullScanStraddlesLinesAndRoundTrips) {
  std::mt19937 rng(11);
  std::uniform_int_distribution<std::uint32_t> mm(0, 60000);
  std::vector<std::uint32_t> readings(1081);
  std::string data;
  for (auto& r : readings) {
    r = mm(rng);
    data += EncodeValue(r, 3);
  }
  ASSERT_EQ(data.size(), 3243u);
  const std::vector<std::string> lines = SplitDataLines(data);
  ASSERT_EQ(lines.size(), 51u);
  EXPECT_EQ(lines.back().size(), 43u);
  std::vector<std::string> payload{EncodeValue(123456, 4)};
  payload.insert(payload.end(), lines.begin(), lines.end());
  const std::string wire = EncodeReply("MD0000108001001", "99", payload);

  // Feed it in random chunks, as a serial port would deliver it.
  ReplyAssembler rx;
  std::uniform_int_distribution<std::size_t> chunk(1, 97);
  std::optional<std::string> block;
  for (std::size_t i = 0; i < wire.size();) {
    const std::size_t n = std::min(chunk(rng), wire.size() - i);
    EXPECT_FALSE(block.has_value());
    rx.Append(std::string_view(wire).substr(i, n));
    i += n;
    if (!block) block = rx.NextBlock();
  }
  ASSERT_TRUE(block.has_value());
  StatusOr<ScipReply> reply = ParseReply(*block);
  ASSERT_TRUE(reply.ok()) << reply.status().ToString();
  EXPECT_EQ(reply->status, "99");
  StatusOr<MeasurementData> m = DecodeMeasurement(*reply, 3);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->timestamp_ms, 123456u);
  EXPECT_EQ(m->readings, readings);
}

TEST(ScipReply, BadSumIsDataLoss) {
  StatusOr<ScipReply> r = ParseReply("GD0540054001\n00P\nm2@0?\n1DhN");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(r.status().message().find("expected sum 'M'"), std::string::npos);
  StatusOr<ScipReply> s = ParseReply("GD0540054001\n00Q");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), StatusCode::kDataLoss);
}

TEST(ScipReply, ErrorStatusIsReportedWithItsMeaning) {
  StatusOr<ScipReply> r = ParseReply("GD0000200001\n04T");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  StatusOr<MeasurementData> m = DecodeMeasurement(*r, 3);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("04 (end step out of range)"), std::string::npos);
}

TEST(ScipReply, GarbageBecomesItsOwnRefusedBlock) {
  ReplyAssembler rx;
  rx.Append("\x01\xff junk\n\n\n");
  rx.Append("VV\n00P\n\n");
  std::optional<std::string> junk = rx.NextBlock();
  ASSERT_TRUE(junk.has_value());
  EXPECT_FALSE(ParseReply(*junk).ok());
  std::optional<std::string> vv = rx.NextBlock();
  ASSERT_TRUE(vv.has_value());
  EXPECT_TRUE(ParseReply(*vv).ok());
}

TEST(ScipReply, CarriageReturnsAreIgnored) {
  ReplyAssembler rx;
  rx.Append("BM\r\n00P\r\n\r\n");
  std::optional<std::string> b = rx.NextBlock();
  ASSERT_TRUE(b.has_value());
  StatusOr<ScipReply> r = ParseReply(*b);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->status, "00");
}

TEST(ScipReply, UnterminatedGarbageCannotGrowTheBuffer) {
  ReplyAssembler rx(1024);
  for (int i = 0; i < 100; ++i) rx.Append(std::string(100, 'x'));
  EXPECT_LE(rx.buffered_bytes(), 1024u);
  EXPECT_GT(rx.dropped_bytes(), 0u);
  rx.Append("\nRS\n00P\n\n");
  std::optional<std::string> b = rx.NextBlock();
  ASSERT_TRUE(b.has_value());
  // What survived of the garbage line is glued to the reply; the driver parses from the echo.
  EXPECT_FALSE(ParseReply(*b).ok());
  const std::size_t at = b->find("RS\n");
  ASSERT_NE(at, std::string::npos);
  StatusOr<ScipReply> r = ParseReply(std::string_view(*b).substr(at));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->echo, "RS");
}

TEST(ScipKeyValue, SumExcludesTheSemicolon) {
  const std::string wire = EncodeKeyValueReply("PP", "00", {{"DMIN", "23"}, {"ARES", "1440"}});
  // "DMIN:23": 0x44+0x4D+0x49+0x4E+0x3A+0x32+0x33 = 0x1C7; (0x1C7 & 0x3F) + 0x30 = '7'.
  EXPECT_NE(wire.find("DMIN:23;7\n"), std::string::npos);
  ReplyAssembler rx;
  rx.Append(wire);
  StatusOr<ScipReply> r = ParseReply(*rx.NextBlock());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  auto kv = ParseKeyValueReply(*r);
  ASSERT_TRUE(kv.ok());
  EXPECT_EQ(kv->at("DMIN"), "23");
  EXPECT_EQ(kv->at("ARES"), "1440");
}

TEST(ScipMeasurement, TwoCharReadingsAndLengthChecks) {
  ReplyAssembler rx;
  rx.Append(EncodeReply("GS0540054101", "00",
                        {EncodeValue(5, 4), EncodeValue(1234, 2) + EncodeValue(4095, 2)}));
  StatusOr<ScipReply> r = ParseReply(*rx.NextBlock());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  StatusOr<MeasurementData> m = DecodeMeasurement(*r, 2);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->readings, (std::vector<std::uint32_t>{1234, 4095}));
  StatusOr<MeasurementData> odd = DecodeMeasurement(*r, 3);
  ASSERT_FALSE(odd.ok());
  EXPECT_NE(odd.status().message().find("multiple of 3"), std::string::npos);
}

}  // namespace
}  // namespace armplan::hokuyo
