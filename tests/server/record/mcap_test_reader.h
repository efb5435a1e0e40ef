// A small MCAP reader for the recorder's tests, written from the spec's tables and independent of
// the writer's code: records, chunks (CRC checked), messages, the summary.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "server/record/mcap_writer.h"

namespace armplan::record::mcap_test {

inline std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A reader written from the spec's tables, independent of the writer's code paths.
class Cursor {
 public:
  explicit Cursor(std::string_view bytes) : bytes_(bytes) {}
  bool done() const { return pos_ >= bytes_.size(); }
  std::size_t pos() const { return pos_; }
  template <typename T>
  T Get() {
    if (pos_ + sizeof(T) > bytes_.size()) throw std::out_of_range("short read");
    uint64_t v = 0;
    for (std::size_t i = 0; i < sizeof(T); ++i) {
      v |= static_cast<uint64_t>(static_cast<uint8_t>(bytes_[pos_ + i])) << (8 * i);
    }
    pos_ += sizeof(T);
    return static_cast<T>(v);
  }
  std::string_view Bytes(std::size_t n) {
    if (pos_ + n > bytes_.size()) throw std::out_of_range("short read");
    std::string_view out = bytes_.substr(pos_, n);
    pos_ += n;
    return out;
  }
  std::string String() { return std::string(Bytes(Get<uint32_t>())); }

 private:
  std::string_view bytes_;
  std::size_t pos_ = 0;
};

struct Record {
  uint8_t opcode;
  uint64_t offset;  // in its container (file or chunk records)
  std::string_view body;
};

inline std::vector<Record> Records(std::string_view bytes, uint64_t base,
                                   bool tolerate_truncation) {
  std::vector<Record> out;
  Cursor c(bytes);
  while (!c.done()) {
    try {
      const uint64_t at = c.pos();
      const uint8_t op = c.Get<uint8_t>();
      const uint64_t len = c.Get<uint64_t>();
      out.push_back({op, base + at, c.Bytes(len)});
    } catch (const std::out_of_range&) {
      if (!tolerate_truncation) throw;
      break;
    }
  }
  return out;
}

struct Message {
  uint16_t channel_id;
  uint32_t sequence;
  uint64_t log_time_ns, publish_time_ns;
  std::string data;
};

struct ReadFile {
  std::vector<Message> messages;
  std::map<uint16_t, std::string> topics;  // from the data section's Channel records
  std::vector<Record> data_records;        // top level, after the header
  std::optional<Record> data_end, statistics, footer;
  std::vector<Record> summary;  // Schema .. Summary Offset records
  uint32_t computed_data_crc = 0;
};

// Reads a file start to end; without tolerate_truncation every structural rule is asserted.
inline ReadFile Read(const std::string& file, bool tolerate_truncation = false) {
  ReadFile r;
  const std::string magic("\x89MCAP0\r\n", 8);
  EXPECT_EQ(file.substr(0, 8), magic);
  if (!tolerate_truncation) {
    EXPECT_EQ(file.substr(file.size() - 8), magic);
  }
  const std::string_view body =
      std::string_view(file).substr(8, tolerate_truncation ? std::string::npos : file.size() - 16);
  bool in_summary = false;
  for (const Record& rec : Records(body, 8, tolerate_truncation)) {
    if (rec.opcode == 0x0F) {
      r.data_end = rec;
      r.computed_data_crc = Crc32(std::string_view(file).substr(0, rec.offset));
      in_summary = true;
      continue;
    }
    if (rec.opcode == 0x02) {
      r.footer = rec;
      continue;
    }
    if (in_summary) {
      r.summary.push_back(rec);
      if (rec.opcode == 0x0B) r.statistics = rec;
      continue;
    }
    if (rec.opcode == 0x01) continue;  // the Header
    r.data_records.push_back(rec);
    if (rec.opcode != 0x06) continue;
    Cursor chunk(rec.body);
    chunk.Get<uint64_t>();
    chunk.Get<uint64_t>();
    const uint64_t size = chunk.Get<uint64_t>();
    const uint32_t crc = chunk.Get<uint32_t>();
    EXPECT_EQ(chunk.String(), "");
    const std::string_view records = chunk.Bytes(chunk.Get<uint64_t>());
    EXPECT_EQ(records.size(), size);
    EXPECT_EQ(Crc32(records), crc);
    for (const Record& inner : Records(records, 0, false)) {
      Cursor m(inner.body);
      if (inner.opcode == 0x04) {
        const uint16_t id = m.Get<uint16_t>();
        m.Get<uint16_t>();
        r.topics[id] = m.String();
      } else if (inner.opcode == 0x05) {
        Message msg;
        msg.channel_id = m.Get<uint16_t>();
        msg.sequence = m.Get<uint32_t>();
        msg.log_time_ns = m.Get<uint64_t>();
        msg.publish_time_ns = m.Get<uint64_t>();
        msg.data = std::string(inner.body.substr(22));
        EXPECT_TRUE(r.topics.count(msg.channel_id)) << "message before its channel";
        r.messages.push_back(std::move(msg));
      }
    }
  }
  return r;
}

}  // namespace armplan::record::mcap_test
