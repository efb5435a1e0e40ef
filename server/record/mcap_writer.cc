// MCAP records, serialised as the spec's tables say: little-endian integers, uint32-prefixed
// strings, maps and arrays, every record <opcode u8><length u64><body>.
#include "server/record/mcap_writer.h"

#include <fcntl.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <limits>

#include "common/str_format.h"

namespace armplan::record {
namespace {

constexpr std::string_view kMagic("\x89MCAP0\r\n", 8);
enum Opcode : uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

std::array<uint32_t, 256> MakeCrcTable() {
  std::array<uint32_t, 256> table{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    table[i] = c;
  }
  return table;
}

template <typename T>
void Put(std::string* out, T value) {
  for (std::size_t i = 0; i < sizeof(T); ++i) {
    out->push_back(static_cast<char>((static_cast<uint64_t>(value) >> (8 * i)) & 0xFF));
  }
}
void PutString(std::string* out, std::string_view s) {
  Put<uint32_t>(out, static_cast<uint32_t>(s.size()));
  out->append(s);
}
void PutRecord(std::string* out, uint8_t opcode, std::string_view body) {
  Put<uint8_t>(out, opcode);
  Put<uint64_t>(out, body.size());
  out->append(body);
}
// Map<uint16, uint64>: uint32 byte length, then key/value pairs.
void PutIdMap(std::string* out, const std::map<uint16_t, uint64_t>& map) {
  Put<uint32_t>(out, static_cast<uint32_t>(map.size() * (2 + 8)));
  for (const auto& [id, value] : map) {
    Put<uint16_t>(out, id);
    Put<uint64_t>(out, value);
  }
}

Status OsError(const std::string& what, const std::string& path, int err) {
  const std::string message = StrFormat("%s %s: %s", what.c_str(), path.c_str(), std::strerror(err));
  switch (err) {
    case ENOENT:
    case ENOTDIR:
      return NotFoundError(message);
    case EACCES:
    case EPERM:
    case EROFS:
      return Status(StatusCode::kPermissionDenied, message);
    case EEXIST:
      return Status(StatusCode::kAlreadyExists, message);
    case ENOSPC:
    case EDQUOT:
      return Status(StatusCode::kResourceExhausted, message);
    default:
      return Status(StatusCode::kDataLoss, message);
  }
}

}  // namespace

uint32_t Crc32(std::string_view bytes, uint32_t previous) {
  static const std::array<uint32_t, 256> table = MakeCrcTable();
  uint32_t c = previous ^ 0xFFFFFFFFu;
  for (const char ch : bytes) c = table[(c ^ static_cast<uint8_t>(ch)) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

StatusOr<std::unique_ptr<McapWriter>> McapWriter::Open(const std::string& path,
                                                        McapWriterOptions options) {
  if (options.chunk_bytes == 0) {
    return InvalidArgumentError("chunk_bytes: expected > 0, got 0");
  }
  const int flags = O_WRONLY | O_CREAT | O_CLOEXEC | (options.overwrite ? O_TRUNC : O_EXCL);
  const int fd = ::open(path.c_str(), flags, 0644);
  if (fd < 0) return OsError("cannot create", path, errno);
  std::unique_ptr<McapWriter> writer(new McapWriter(path, fd, std::move(options)));
  std::string start(kMagic);
  std::string header;
  PutString(&header, writer->options_.profile);
  PutString(&header, writer->options_.library);
  PutRecord(&start, kHeader, header);
  RETURN_IF_ERROR(writer->Append(start));
  return writer;
}

McapWriter::McapWriter(std::string path, int fd, McapWriterOptions options)
    : path_(std::move(path)), fd_(fd), options_(std::move(options)) {}

McapWriter::~McapWriter() {
  (void)Close();
  if (fd_ >= 0) ::close(fd_);
}

Status McapWriter::Usable() const {
  if (closed_) return FailedPreconditionError(StrFormat("%s: expected an open file, got a closed one", path_.c_str()));
  return failed_;
}

Status McapWriter::Append(std::string_view bytes) {
  RETURN_IF_ERROR(failed_);
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      failed_ = OsError("cannot write", path_, errno);
      return failed_;
    }
    done += static_cast<std::size_t>(n);
  }
  data_crc_ = Crc32(bytes, data_crc_);
  offset_ += bytes.size();
  stats_.bytes_written = offset_;
  return OkStatus();
}

StatusOr<uint16_t> McapWriter::AddSchema(std::string_view name, std::string_view encoding,
                                         std::string_view data) {
  RETURN_IF_ERROR(Usable());
  if (schema_records_.size() >= std::numeric_limits<uint16_t>::max()) {
    return Status(StatusCode::kResourceExhausted, "schemas: expected at most 65535 per file");
  }
  const auto id = static_cast<uint16_t>(schema_records_.size() + 1);
  std::string body;
  Put<uint16_t>(&body, id);
  PutString(&body, name);
  PutString(&body, encoding);
  PutString(&body, data);  // uint32 length-prefixed bytes, as a string is
  PutRecord(&chunk_, kSchema, body);
  schema_records_.push_back(std::move(body));
  return id;
}

StatusOr<uint16_t> McapWriter::AddChannel(uint16_t schema_id, std::string_view topic,
                                          std::string_view message_encoding,
                                          const std::map<std::string, std::string>& metadata) {
  RETURN_IF_ERROR(Usable());
  if (schema_id > schema_records_.size()) {
    return InvalidArgumentError(StrFormat("schema_id: expected 0..%zu, got %u",
                                          schema_records_.size(), schema_id));
  }
  if (channel_records_.size() >= std::numeric_limits<uint16_t>::max()) {
    return Status(StatusCode::kResourceExhausted, "channels: expected at most 65535 per file");
  }
  const auto id = static_cast<uint16_t>(channel_records_.size() + 1);
  std::string body;
  Put<uint16_t>(&body, id);
  Put<uint16_t>(&body, schema_id);
  PutString(&body, topic);
  PutString(&body, message_encoding);
  std::string map;
  for (const auto& [key, value] : metadata) {  // std::map: sorted keys, as the Go writer sorts
    PutString(&map, key);
    PutString(&map, value);
  }
  PutString(&body, map);
  PutRecord(&chunk_, kChannel, body);
  channel_records_.push_back(std::move(body));
  return id;
}

Status McapWriter::WriteMessage(uint16_t channel_id, uint32_t sequence, uint64_t log_time_ns,
                                uint64_t publish_time_ns, std::string_view data) {
  RETURN_IF_ERROR(Usable());
  if (channel_id == 0 || channel_id > channel_records_.size()) {
    return InvalidArgumentError(StrFormat("channel_id: expected 1..%zu, got %u",
                                          channel_records_.size(), channel_id));
  }
  chunk_entries_[channel_id].emplace_back(log_time_ns, chunk_.size());
  Put<uint8_t>(&chunk_, kMessage);
  Put<uint64_t>(&chunk_, 2 + 4 + 8 + 8 + data.size());
  Put<uint16_t>(&chunk_, channel_id);
  Put<uint32_t>(&chunk_, sequence);
  Put<uint64_t>(&chunk_, log_time_ns);
  Put<uint64_t>(&chunk_, publish_time_ns);
  chunk_.append(data);
  if (!chunk_has_messages_ || log_time_ns < chunk_start_ns_) chunk_start_ns_ = log_time_ns;
  if (!chunk_has_messages_ || log_time_ns > chunk_end_ns_) chunk_end_ns_ = log_time_ns;
  if (stats_.message_count == 0 || log_time_ns < stats_.message_start_time_ns) {
    stats_.message_start_time_ns = log_time_ns;
  }
  if (stats_.message_count == 0 || log_time_ns > stats_.message_end_time_ns) {
    stats_.message_end_time_ns = log_time_ns;
  }
  chunk_has_messages_ = true;
  ++stats_.message_count;
  ++stats_.channel_message_counts[channel_id];
  if (chunk_.size() >= options_.chunk_bytes) return FlushChunk();
  return OkStatus();
}

Status McapWriter::FlushChunk() {
  RETURN_IF_ERROR(Usable());
  if (chunk_.empty()) return OkStatus();
  ChunkIndex index;
  index.start_ns = chunk_has_messages_ ? chunk_start_ns_ : 0;
  index.end_ns = chunk_has_messages_ ? chunk_end_ns_ : 0;
  index.offset = offset_;
  index.size = chunk_.size();
  std::string body;
  Put<uint64_t>(&body, index.start_ns);
  Put<uint64_t>(&body, index.end_ns);
  Put<uint64_t>(&body, chunk_.size());  // uncompressed_size
  Put<uint32_t>(&body, Crc32(chunk_));  // uncompressed_crc
  PutString(&body, "");                 // compression: none
  Put<uint64_t>(&body, chunk_.size());  // records, uint64 length-prefixed
  body.append(chunk_);
  std::string out;
  PutRecord(&out, kChunk, body);
  index.length = out.size();
  // One Message Index per channel with messages here, in channel order, entries in write order.
  for (const auto& [channel_id, entries] : chunk_entries_) {
    index.message_index_offsets[channel_id] = offset_ + out.size();
    std::string mi;
    Put<uint16_t>(&mi, channel_id);
    Put<uint32_t>(&mi, static_cast<uint32_t>(entries.size() * 16));
    for (const auto& [log_time_ns, record_offset] : entries) {
      Put<uint64_t>(&mi, log_time_ns);
      Put<uint64_t>(&mi, record_offset);
    }
    PutRecord(&out, kMessageIndex, mi);
  }
  index.message_index_length = out.size() - index.length;
  RETURN_IF_ERROR(Append(out));  // whole chunk and indexes in one write: a crash keeps either
  chunk_indexes_.push_back(std::move(index));
  ++stats_.chunk_count;
  chunk_.clear();
  chunk_entries_.clear();
  chunk_has_messages_ = false;
  return OkStatus();
}

Status McapWriter::Close() {
  if (closed_) return failed_;
  Status flushed = FlushChunk();
  closed_ = true;
  RETURN_IF_ERROR(flushed);
  std::string data_end_body;
  Put<uint32_t>(&data_end_body, data_crc_);  // CRC of every byte before the Data End record
  std::string data_end;
  PutRecord(&data_end, kDataEnd, data_end_body);
  RETURN_IF_ERROR(Append(data_end));

  // The summary, grouped by opcode in the order foxglove/mcap's writers use.
  const uint64_t summary_start = offset_;
  std::string summary;
  std::vector<std::pair<uint8_t, std::pair<uint64_t, uint64_t>>> groups;  // opcode, start, length
  auto group = [&](uint8_t opcode, auto&& write_records) {
    const std::size_t begin = summary.size();
    write_records();
    if (summary.size() > begin) {
      groups.push_back({opcode, {summary_start + begin, summary.size() - begin}});
    }
  };
  group(kSchema, [&] {
    for (const std::string& s : schema_records_) PutRecord(&summary, kSchema, s);
  });
  group(kChannel, [&] {
    for (const std::string& c : channel_records_) PutRecord(&summary, kChannel, c);
  });
  group(kStatistics, [&] {
    std::string st;
    Put<uint64_t>(&st, stats_.message_count);
    Put<uint16_t>(&st, static_cast<uint16_t>(schema_records_.size()));
    Put<uint32_t>(&st, static_cast<uint32_t>(channel_records_.size()));
    Put<uint32_t>(&st, 0);  // attachments
    Put<uint32_t>(&st, 0);  // metadata
    Put<uint32_t>(&st, stats_.chunk_count);
    Put<uint64_t>(&st, stats_.message_start_time_ns);
    Put<uint64_t>(&st, stats_.message_end_time_ns);
    PutIdMap(&st, stats_.channel_message_counts);
    PutRecord(&summary, kStatistics, st);
  });
  group(kChunkIndex, [&] {
    for (const ChunkIndex& c : chunk_indexes_) {
      std::string ci;
      Put<uint64_t>(&ci, c.start_ns);
      Put<uint64_t>(&ci, c.end_ns);
      Put<uint64_t>(&ci, c.offset);
      Put<uint64_t>(&ci, c.length);
      PutIdMap(&ci, c.message_index_offsets);
      Put<uint64_t>(&ci, c.message_index_length);
      PutString(&ci, "");      // compression
      Put<uint64_t>(&ci, c.size);  // compressed_size
      Put<uint64_t>(&ci, c.size);  // uncompressed_size
      PutRecord(&summary, kChunkIndex, ci);
    }
  });
  const uint64_t summary_offset_start = summary_start + summary.size();
  for (const auto& [opcode, span] : groups) {
    std::string so;
    Put<uint8_t>(&so, opcode);
    Put<uint64_t>(&so, span.first);
    Put<uint64_t>(&so, span.second);
    PutRecord(&summary, kSummaryOffset, so);
  }
  // Footer: its summary_crc covers the summary up to and including summary_offset_start.
  Put<uint8_t>(&summary, kFooter);
  Put<uint64_t>(&summary, 8 + 8 + 4);
  Put<uint64_t>(&summary, summary_start);
  Put<uint64_t>(&summary, summary_offset_start);
  Put<uint32_t>(&summary, Crc32(summary));
  summary.append(kMagic);
  RETURN_IF_ERROR(Append(summary));
  if (::fdatasync(fd_) != 0) failed_ = OsError("cannot sync", path_, errno);
  return failed_;
}

}  // namespace armplan::record
