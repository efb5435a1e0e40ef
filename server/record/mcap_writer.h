// An MCAP file writer of our own (https://mcap.dev/spec, major version 0): chunked, indexed, with
// every CRC the format has, byte for byte what foxglove/mcap's conformance files expect.
//
//   ASSIGN_OR_RETURN(std::unique_ptr<McapWriter> w, McapWriter::Open("run.mcap"));
//   ASSIGN_OR_RETURN(uint16_t schema, w->AddSchema("Rpc", "jsonschema", R"({"type":"object"})"));
//   ASSIGN_OR_RETURN(uint16_t channel, w->AddChannel(schema, "/rpc", "json"));
//   RETURN_IF_ERROR(w->WriteMessage(channel, 0, now_ns, now_ns, R"({"method":"Home"})"));
//   RETURN_IF_ERROR(w->Close());  // last chunk, Data End, summary, summary offsets, footer
//
// Layout: magic, Header, then Chunks (uncompressed) each followed by one Message Index per channel
// it holds; Schema and Channel records go into the chunk that is open when they are added. Close()
// writes Data End (with the CRC of every byte before it), the summary (Schemas, Channels,
// Statistics, Chunk Indexes, grouped by opcode), one Summary Offset per group and the Footer (with
// the summary's CRC). Each chunk is written whole with its indexes as soon as it closes, so after
// a crash the chunks already written stay readable by a reader that tolerates a missing summary.
// Not thread-safe: one writer thread (the recorder's) owns it.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"

namespace armplan::record {

//! CRC-32 as zlib and MCAP compute it (reflected 0xEDB88320): Crc32("123456789") = 0xCBF43926.
//! previous: the CRC of the bytes before these, to continue a running CRC.
uint32_t Crc32(std::string_view bytes, uint32_t previous = 0);

struct McapWriterOptions {
  //! A chunk closes once its records reach this size [bytes]: larger chunks index cheaper, smaller
  //! ones lose less to a crash (the recorder also closes one every second).
  uint64_t chunk_bytes = uint64_t{512} * 1024;
  std::string profile;  //!< The Header's profile ("" = none of the well-known ones).
  std::string library = "armplan";  //!< The Header's library: who wrote the file.
  //! false: refuse a path that exists already (O_EXCL, which also refuses a symlink there).
  bool overwrite = true;
};

//! What has been written so far (the Statistics record's fields, and the file size).
struct McapStatistics {
  uint64_t message_count = 0;
  uint64_t message_start_time_ns = 0;  //!< earliest log_time (0 with no message)
  uint64_t message_end_time_ns = 0;    //!< latest log_time
  uint32_t chunk_count = 0;            //!< chunks written to the file
  std::map<uint16_t, uint64_t> channel_message_counts;
  uint64_t bytes_written = 0;  //!< file bytes so far (the whole file after Close)
};

class McapWriter {
 public:
  //! Creates the file and writes magic and Header. NOT_FOUND / PERMISSION_DENIED / ALREADY_EXISTS
  //! with the path and the system's reason when it cannot.
  static StatusOr<std::unique_ptr<McapWriter>> Open(const std::string& path,
                                                    McapWriterOptions options = {});
  ~McapWriter();  // Close(), its status dropped: call Close() to see it
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  //! A schema; its id (1, 2, ...). encoding e.g. "jsonschema", data the schema text.
  StatusOr<uint16_t> AddSchema(std::string_view name, std::string_view encoding,
                               std::string_view data);
  //! A channel on topic; its id (1, 2, ...). schema_id 0 = no schema; message_encoding e.g. "json".
  StatusOr<uint16_t> AddChannel(uint16_t schema_id, std::string_view topic,
                                std::string_view message_encoding,
                                const std::map<std::string, std::string>& metadata = {});
  //! One message [ns since the Unix epoch]. INVALID_ARGUMENT for an unknown channel.
  Status WriteMessage(uint16_t channel_id, uint32_t sequence, uint64_t log_time_ns,
                      uint64_t publish_time_ns, std::string_view data);
  //! Writes the open chunk (if it holds any record) and its message indexes now.
  Status FlushChunk();
  //! Finishes the file (see the file comment). Idempotent; later writes fail FAILED_PRECONDITION.
  Status Close();

  const McapStatistics& statistics() const { return stats_; }
  const std::string& path() const { return path_; }
  bool closed() const { return closed_; }

 private:
  struct ChunkIndex {
    uint64_t start_ns = 0, end_ns = 0, offset = 0, length = 0;
    std::map<uint16_t, uint64_t> message_index_offsets;
    uint64_t message_index_length = 0, size = 0;
  };
  McapWriter(std::string path, int fd, McapWriterOptions options);
  Status Append(std::string_view bytes);  // to the file, with the running data CRC
  Status Usable() const;

  std::string path_;
  int fd_ = -1;
  McapWriterOptions options_;
  Status failed_;  // the first write error: the file is not extended after it
  bool closed_ = false;
  uint64_t offset_ = 0;     // bytes in the file
  uint32_t data_crc_ = 0;   // CRC of every byte in the file so far
  std::vector<std::string> schema_records_;   // record bodies, by id - 1
  std::vector<std::string> channel_records_;  // by id - 1
  // The open chunk: its records, its time span and each channel's (log_time, offset) entries.
  std::string chunk_;
  uint64_t chunk_start_ns_ = 0, chunk_end_ns_ = 0;
  bool chunk_has_messages_ = false;
  std::map<uint16_t, std::vector<std::pair<uint64_t, uint64_t>>> chunk_entries_;
  std::vector<ChunkIndex> chunk_indexes_;
  McapStatistics stats_;
};

}  // namespace armplan::record
