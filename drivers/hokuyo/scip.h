// SCIP 2.0 codec (Hokuyo C-42-03320B; facts in shared/design/PROTOCOLS.md): sums, the 2/3/4-char
// encodings, command builders and a reply splitter/parser that survives partial reads and garbage.
//
//   ReplyAssembler rx;
//   rx.Append(bytes_from_port);
//   while (std::optional<std::string> block = rx.NextBlock()) {
//     StatusOr<ScipReply> reply = ParseReply(*block);   // sums checked on every line
//     StatusOr<MeasurementData> m = DecodeMeasurement(*reply, 3);
//   }
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "common/status.h"

namespace armplan::hokuyo {

//! Largest payload of one data line; longer data continues on the next line.
inline constexpr std::size_t kMaxLinePayload = 64;
//! Longest tag a command may carry after ';'.
inline constexpr std::size_t kMaxTagLength = 16;

//! The line sum: ((sum of bytes) & 0x3F) + 0x30.
char ScipSum(std::string_view payload);

//! Encodes value in `chars` 6-bit groups, most significant first, each + 0x30. The value must fit
//! (2 chars <= 4095, 3 <= 262143, 4 <= 16777215); larger values are clamped to the maximum.
std::string EncodeValue(std::uint32_t value, int chars);
//! Decodes 1-4 chars; InvalidArgument for a character outside 0x30..0x6F.
StatusOr<std::uint32_t> DecodeValue(std::string_view text);

//! Status codes the sensor and the emulator use (two ASCII characters on the status line).
namespace status {
inline constexpr std::string_view kOk = "00";
inline constexpr std::string_view kLaserAlreadyOn = "02";  //!< BM when the laser is on.
inline constexpr std::string_view kStartNotNumeric = "01";
inline constexpr std::string_view kEndNotNumeric = "02";
inline constexpr std::string_view kClusterNotNumeric = "03";
inline constexpr std::string_view kEndOutOfRange = "04";
inline constexpr std::string_view kEndBeforeStart = "05";
inline constexpr std::string_view kIntervalNotNumeric = "06";
inline constexpr std::string_view kCountNotNumeric = "07";
inline constexpr std::string_view kTooFewParameters = "0C";
inline constexpr std::string_view kUndefinedCommand = "0E";
inline constexpr std::string_view kLaserOff = "10";
inline constexpr std::string_view kScanData = "99";  //!< Every MD/MS data reply.
}  // namespace status

//! A GD/GS/MD/MS request. Steps count from 0 (the sensor's AMIN..AMAX window).
struct ScanRequest {
  enum class Kind { kGD, kGS, kMD, kMS };
  Kind kind = Kind::kGD;
  int start_step = 0;
  int end_step = 0;
  int cluster = 1;     //!< 0-99; groups of `cluster` steps report their minimum.
  int skip_scans = 0;  //!< MD/MS only, 0-9: scans skipped between two sent.
  int num_scans = 0;   //!< MD/MS only, 0-99; 0 streams until QT.
  std::string tag;     //!< Optional, <= 16 chars, echoed back.
};
//! Characters per reading: 3 for GD/MD, 2 for GS/MS.
int CharsPerReading(ScanRequest::Kind kind);
//! "GD0000108001\n", "MD0000108001000;tag\n", ...; InvalidArgument for fields out of range.
StatusOr<std::string> BuildScanCommand(const ScanRequest& request);
//! A parameterless command: "BM", "QT", "RS", "VV", "PP", "II" (+ optional tag) and LF.
std::string BuildSimpleCommand(std::string_view name, std::string_view tag = {});

//! One reply, with every sum verified and removed.
struct ScipReply {
  std::string echo;                //!< The command as echoed (MD/MS: remaining count).
  std::string status;              //!< Two characters, e.g. "00", "99", "0C".
  std::vector<std::string> lines;  //!< Data line payloads, sums stripped.
  //! The command letters of the echo ("GD", "MD", ...).
  std::string_view command() const { return std::string_view(echo).substr(0, 2); }
};

//! Parses one block as returned by ReplyAssembler::NextBlock (lines joined by LF, without the
//! terminating empty line). DataLoss on a bad sum, InvalidArgument on a malformed line.
StatusOr<ScipReply> ParseReply(std::string_view block);

//! Splits a byte stream into reply blocks at the empty line (LF LF). Tolerates CR before LF,
//! bytes arriving in any chunks and leading garbage (which ends up in a block ParseReply refuses).
//! A stream without a terminator is cut at max_buffer_bytes so the buffer cannot grow without end.
class ReplyAssembler {
 public:
  explicit ReplyAssembler(std::size_t max_buffer_bytes = 1 << 16) : max_(max_buffer_bytes) {}
  void Append(std::string_view bytes);
  //! The next complete block, or nothing until more bytes arrive.
  std::optional<std::string> NextBlock();
  void Clear() { buffer_.clear(); }
  std::size_t buffered_bytes() const { return buffer_.size(); }
  //! Bytes dropped because no terminator came within max_buffer_bytes.
  std::size_t dropped_bytes() const { return dropped_; }

 private:
  std::string buffer_;
  std::size_t max_;
  std::size_t dropped_ = 0;
};

//! A decoded measurement reply: timestamp and raw readings (mm, or error codes below DMIN).
struct MeasurementData {
  std::uint32_t timestamp_ms = 0;       //!< Sensor clock, 24 bits, wraps every 4.66 hours.
  std::vector<std::uint32_t> readings;  //!< One per (clustered) step.
};
//! Decodes the timestamp line and the joined data lines (a reading may straddle two lines).
//! Expects status "00" (GD/GS) or "99" (MD/MS data); the status otherwise is an error.
StatusOr<MeasurementData> DecodeMeasurement(const ScipReply& reply, int chars_per_reading);

//! KEY:value pairs of a VV/PP/II reply (each line "KEY:value;" + sum, the sum excluding ';').
StatusOr<std::map<std::string, std::string>> ParseKeyValueReply(const ScipReply& reply);

//! Encodes a complete reply as a sensor would send it (the emulator and the tests use this):
//! echo LF, status + sum LF, each payload line + sum LF, then LF.
std::string EncodeReply(std::string_view echo, std::string_view status_code,
                        const std::vector<std::string>& payload_lines);
//! A VV/PP/II reply: each pair becomes "KEY:value;" + the sum of "KEY:value" (';' excluded).
std::string EncodeKeyValueReply(std::string_view echo, std::string_view status_code,
                                const std::vector<std::pair<std::string, std::string>>& pairs);
//! Splits encoded readings (already concatenated) into <= 64-char data lines.
std::vector<std::string> SplitDataLines(std::string_view data);

//! Human-readable meaning of a status for a command, e.g. "04 (end step out of range)".
std::string DescribeStatus(std::string_view command, std::string_view status_code);

}  // namespace armplan::hokuyo
