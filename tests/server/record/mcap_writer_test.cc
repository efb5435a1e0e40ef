// McapWriter against foxglove/mcap's conformance files and a small independent reader.
#include "server/record/mcap_writer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <optional>
#include <random>
#include <sstream>

#include "common/str_format.h"
#include "tests/server/record/mcap_test_reader.h"

namespace armplan::record {
namespace {

using mcap_test::Cursor;
using mcap_test::Message;
using mcap_test::Read;
using mcap_test::ReadAll;
using mcap_test::ReadFile;
using mcap_test::Record;
using mcap_test::Records;

std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + "/" + name + "_" + std::to_string(::getpid()) + ".mcap";
}

McapWriterOptions Options(uint64_t chunk_bytes, std::string library, bool overwrite) {
  McapWriterOptions o;
  o.chunk_bytes = chunk_bytes;
  o.library = std::move(library);
  o.overwrite = overwrite;
  return o;
}

// What a writer is fed in foxglove/mcap tests/conformance/data/{OneMessage,TenMessages}.
std::unique_ptr<McapWriter> ConformanceWriter(const std::string& path, uint16_t* channel) {
  auto w = McapWriter::Open(path, Options(uint64_t{512} * 1024, "", true));
  EXPECT_TRUE(w.ok()) << w.status().ToString();
  auto schema = (*w)->AddSchema("Example", "c", "\x04\x05\x06");
  auto ch = (*w)->AddChannel(*schema, "example", "a", {{"foo", "bar"}});
  EXPECT_EQ(*schema, 1);
  EXPECT_EQ(*ch, 1);
  *channel = *ch;
  return std::move(*w);
}

struct Footer {
  uint64_t summary_start, summary_offset_start;
  uint32_t summary_crc;
};
Footer ParseFooter(const Record& footer) {
  Cursor c(footer.body);
  Footer f{};
  f.summary_start = c.Get<uint64_t>();
  f.summary_offset_start = c.Get<uint64_t>();
  f.summary_crc = c.Get<uint32_t>();
  return f;
}
uint32_t DataEndCrc(const ReadFile& r) { return Cursor(r.data_end->body).Get<uint32_t>(); }

TEST(Crc32, MatchesTheCheckValueOfCrc32Ieee) {
  EXPECT_EQ(Crc32("123456789"), 0xCBF43926u);
  EXPECT_EQ(Crc32(""), 0u);
  EXPECT_EQ(Crc32("56789", Crc32("1234")), 0xCBF43926u);  // running CRC
}

// OneMessage-ch-chx-mx-rch-rsh-st-sum.json: its sizes, offsets and CRCs (the .mcap is 603 bytes).
TEST(McapWriter, OneMessageIsByteForByteTheConformanceFile) {
  const std::string path = TempPath("one_message");
  uint16_t channel = 0;
  {
    auto w = ConformanceWriter(path, &channel);
    ASSERT_TRUE(w->WriteMessage(channel, 10, 2, 1, "\x01\x02\x03").ok());
    ASSERT_TRUE(w->Close().ok());
    EXPECT_EQ(w->statistics().bytes_written, 603u);
  }
  const std::string file = ReadAll(path);
  ASSERT_EQ(file.size(), 603u);
  const ReadFile r = Read(file);
  ASSERT_TRUE(r.data_end && r.footer);
  EXPECT_EQ(DataEndCrc(r), 1703938896u);
  EXPECT_EQ(r.computed_data_crc, 1703938896u);
  const Footer f = ParseFooter(*r.footer);
  EXPECT_EQ(f.summary_start, 233u);
  EXPECT_EQ(f.summary_offset_start, 462u);
  EXPECT_EQ(f.summary_crc, 3886418329u);
  ASSERT_EQ(r.data_records.size(), 2u);  // the chunk and its message index
  EXPECT_EQ(r.data_records[0].offset, 25u);
  EXPECT_EQ(r.data_records[0].body.size() + 9, 164u);
  EXPECT_EQ(r.data_records[1].offset, 189u);
  EXPECT_EQ(r.data_records[1].body.size() + 9, 31u);
  ASSERT_EQ(r.messages.size(), 1u);
  EXPECT_EQ(r.messages[0].sequence, 10u);
  EXPECT_EQ(r.messages[0].log_time_ns, 2u);
  EXPECT_EQ(r.messages[0].publish_time_ns, 1u);
  EXPECT_EQ(r.messages[0].data, "\x01\x02\x03");
  std::remove(path.c_str());
}

// TenMessages-ch-chx-mx-rch-rsh-st-sum.json: log times out of order (0 2 1 3 3 5 4 7 8 9).
TEST(McapWriter, TenMessagesMatchTheConformanceFile) {
  const std::string path = TempPath("ten_messages");
  uint16_t channel = 0;
  {
    auto w = ConformanceWriter(path, &channel);
    const uint64_t times[] = {0, 2, 1, 3, 3, 5, 4, 7, 8, 9};
    for (uint32_t i = 0; i < 10; ++i) {
      ASSERT_TRUE(w->WriteMessage(channel, i, times[i], times[i], "\x01\x02\x03").ok());
    }
    ASSERT_TRUE(w->Close().ok());
  }
  const std::string file = ReadAll(path);
  ASSERT_EQ(file.size(), 1053u);
  const ReadFile r = Read(file);
  EXPECT_EQ(DataEndCrc(r), 2749581515u);
  const Footer f = ParseFooter(*r.footer);
  EXPECT_EQ(f.summary_start, 683u);
  EXPECT_EQ(f.summary_offset_start, 912u);
  EXPECT_EQ(f.summary_crc, 2261599816u);
  EXPECT_EQ(r.messages.size(), 10u);
  std::remove(path.c_str());
}

// Many channels over many chunks: every message comes back, each index entry points at its
// message, the chunk indexes, statistics and summary offsets agree with the data section.
TEST(McapWriter, RoundTripsMessagesThroughChunksAndIndexes) {
  const std::string path = TempPath("round_trip");
  std::mt19937 rng(18);
  std::vector<Message> sent;
  {
    auto w = McapWriter::Open(path, Options(700, "armplan", true));
    ASSERT_TRUE(w.ok());
    std::vector<uint16_t> channels;
    for (int i = 0; i < 4; ++i) {
      auto schema = (*w)->AddSchema(StrFormat("S%d", i), "jsonschema", R"({"type":"object"})");
      ASSERT_TRUE(schema.ok());
      channels.push_back(*(*w)->AddChannel(*schema, StrFormat("/t%d", i), "json"));
    }
    uint64_t t_ns = 1'700'000'000'000'000'000ull;
    for (uint32_t i = 0; i < 500; ++i) {
      t_ns += rng() % 1000;
      const uint16_t ch = channels[rng() % channels.size()];
      const std::string data = StrFormat("{\"i\":%u}", i);
      ASSERT_TRUE((*w)->WriteMessage(ch, i, t_ns, t_ns - 5, data).ok());
      sent.push_back({ch, i, t_ns, t_ns - 5, data});
    }
    ASSERT_TRUE((*w)->Close().ok());
    EXPECT_GT((*w)->statistics().chunk_count, 10u);
  }
  const std::string file = ReadAll(path);
  const ReadFile r = Read(file);
  ASSERT_EQ(r.messages.size(), sent.size());
  for (std::size_t i = 0; i < sent.size(); ++i) {
    EXPECT_EQ(r.messages[i].channel_id, sent[i].channel_id);
    EXPECT_EQ(r.messages[i].sequence, sent[i].sequence);
    EXPECT_EQ(r.messages[i].log_time_ns, sent[i].log_time_ns);
    EXPECT_EQ(r.messages[i].publish_time_ns, sent[i].publish_time_ns);
    EXPECT_EQ(r.messages[i].data, sent[i].data);
  }
  EXPECT_EQ(DataEndCrc(r), r.computed_data_crc);
  const Footer f = ParseFooter(*r.footer);
  EXPECT_EQ(f.summary_crc, Crc32(std::string_view(file).substr(
                               f.summary_start, file.size() - 8 - 4 - f.summary_start)));

  // Chunk indexes: each points at a chunk whose message indexes point at its messages.
  std::map<uint16_t, uint64_t> indexed_counts;
  std::size_t chunk_indexes = 0;
  for (const Record& rec : r.summary) {
    if (rec.opcode != 0x08) continue;
    ++chunk_indexes;
    Cursor ci(rec.body);
    const uint64_t start = ci.Get<uint64_t>(), end = ci.Get<uint64_t>();
    const uint64_t offset = ci.Get<uint64_t>(), length = ci.Get<uint64_t>();
    ASSERT_EQ(file[offset], '\x06');
    Cursor chunk(std::string_view(file).substr(offset + 9, length - 9));
    EXPECT_EQ(chunk.Get<uint64_t>(), start);
    EXPECT_EQ(chunk.Get<uint64_t>(), end);
    const uint64_t size = chunk.Get<uint64_t>();
    chunk.Get<uint32_t>();
    chunk.String();
    chunk.Get<uint64_t>();
    const std::string_view records = chunk.Bytes(size);
    const uint32_t map_bytes = ci.Get<uint32_t>();
    for (uint32_t k = 0; k < map_bytes / 10; ++k) {
      const uint16_t channel = ci.Get<uint16_t>();
      const uint64_t mi_offset = ci.Get<uint64_t>();
      ASSERT_EQ(file[mi_offset], '\x07');
      Cursor mi(std::string_view(file).substr(mi_offset + 9));
      EXPECT_EQ(mi.Get<uint16_t>(), channel);
      const uint32_t entries = mi.Get<uint32_t>() / 16;
      for (uint32_t e = 0; e < entries; ++e) {
        const uint64_t log_time = mi.Get<uint64_t>(), at = mi.Get<uint64_t>();
        Cursor m(records.substr(at));
        ASSERT_EQ(m.Get<uint8_t>(), 0x05);
        m.Get<uint64_t>();
        EXPECT_EQ(m.Get<uint16_t>(), channel);
        m.Get<uint32_t>();
        EXPECT_EQ(m.Get<uint64_t>(), log_time);
        EXPECT_TRUE(log_time >= start && log_time <= end);
        ++indexed_counts[channel];
      }
    }
  }
  EXPECT_GT(chunk_indexes, 10u);

  ASSERT_TRUE(r.statistics);
  Cursor st(r.statistics->body);
  EXPECT_EQ(st.Get<uint64_t>(), sent.size());
  EXPECT_EQ(st.Get<uint16_t>(), 4u);  // schemas
  EXPECT_EQ(st.Get<uint32_t>(), 4u);  // channels
  st.Get<uint32_t>();
  st.Get<uint32_t>();
  EXPECT_EQ(st.Get<uint32_t>(), chunk_indexes);
  EXPECT_EQ(st.Get<uint64_t>(), sent.front().log_time_ns);
  EXPECT_EQ(st.Get<uint64_t>(), sent.back().log_time_ns);
  std::map<uint16_t, uint64_t> counts;
  const uint32_t map_bytes = st.Get<uint32_t>();
  for (uint32_t k = 0; k < map_bytes / 10; ++k) {
    const uint16_t ch = st.Get<uint16_t>();
    counts[ch] = st.Get<uint64_t>();
  }
  EXPECT_EQ(counts, indexed_counts);

  // Summary offsets: one per opcode group, covering the summary records exactly.
  uint64_t covered = 0;
  for (const Record& rec : r.summary) {
    if (rec.opcode != 0x0E) continue;
    Cursor so(rec.body);
    const uint8_t opcode = so.Get<uint8_t>();
    const uint64_t start = so.Get<uint64_t>(), length = so.Get<uint64_t>();
    for (const Record& in_group : Records(std::string_view(file).substr(start, length), 0, false)) {
      EXPECT_EQ(in_group.opcode, opcode);
    }
    covered += length;
  }
  EXPECT_EQ(covered, f.summary_offset_start - f.summary_start);
  std::remove(path.c_str());
}

// A writer killed mid-recording leaves whole chunks: a tolerant reader gets every message of them.
TEST(McapWriter, ChunksWrittenBeforeACrashStayReadable) {
  const std::string path = TempPath("crash");
  std::size_t flushed_messages = 0;
  {
    auto w = McapWriter::Open(path);
    ASSERT_TRUE(w.ok());
    const uint16_t ch = *(*w)->AddChannel(0, "/x", "json");
    for (uint32_t i = 0; i < 30; ++i) {
      ASSERT_TRUE((*w)->WriteMessage(ch, i, 1000 + i, 1000 + i, "{}").ok());
      if (i % 10 == 9) {
        ASSERT_TRUE((*w)->FlushChunk().ok());
      }
    }
    flushed_messages = 30;
    ASSERT_TRUE((*w)->WriteMessage(ch, 30, 2000, 2000, "{}").ok());  // still in memory
    const std::string on_disk = ReadAll(path);  // what a crash right now would leave
    const ReadFile r = Read(on_disk, /*tolerate_truncation=*/true);
    EXPECT_EQ(r.messages.size(), flushed_messages);
    EXPECT_FALSE(r.footer);
    // Cut inside the last chunk (its 10-entry message index is 175 bytes): the two before read.
    const ReadFile cut = Read(on_disk.substr(0, on_disk.size() - 175 - 40), true);
    EXPECT_EQ(cut.messages.size(), 20u);
  }
  std::remove(path.c_str());
}

TEST(McapWriter, RefusesWhatTheFormatCannotHold) {
  const std::string path = TempPath("refusals");
  auto w = McapWriter::Open(path);
  ASSERT_TRUE(w.ok());
  EXPECT_EQ((*w)->AddChannel(3, "/x", "json").status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ((*w)->WriteMessage(1, 0, 0, 0, "{}").code(), StatusCode::kInvalidArgument);
  auto again = McapWriter::Open(path, Options(uint64_t{512} * 1024, "armplan", false));
  EXPECT_EQ(again.status().code(), StatusCode::kAlreadyExists) << again.status().ToString();
  ASSERT_TRUE((*w)->Close().ok());
  ASSERT_TRUE((*w)->Close().ok());  // idempotent
  EXPECT_EQ((*w)->AddChannel(0, "/x", "json").status().code(), StatusCode::kFailedPrecondition);
  auto missing = McapWriter::Open(::testing::TempDir() + "/no/such/dir/x.mcap");
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("no/such/dir"), std::string::npos);
  std::remove(path.c_str());
}

}  // namespace
}  // namespace armplan::record
