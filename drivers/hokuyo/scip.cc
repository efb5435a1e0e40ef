// SCIP 2.0 codec: encodings, sums, command builders, reply splitting and parsing.
#include "drivers/hokuyo/scip.h"

#include <cstdio>

namespace armplan::hokuyo {
namespace {

std::string Quote(std::string_view s) {
  std::string out = "\"";
  for (char c : s) {
    if (c >= 0x20 && c < 0x7F) {
      out += c;
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02X", static_cast<unsigned char>(c));
      out += buf;
    }
  }
  return out + "\"";
}

std::string Digits(int value, int width) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%0*d", width, value);
  return buf;
}

// Checks the trailing sum of a line; the PP/VV/II form sums the payload without its final ';'.
bool SumMatches(std::string_view payload, char sum) {
  if (ScipSum(payload) == sum) return true;
  return !payload.empty() && payload.back() == ';' &&
         ScipSum(payload.substr(0, payload.size() - 1)) == sum;
}

}  // namespace

char ScipSum(std::string_view payload) {
  unsigned total = 0;
  for (char c : payload) total += static_cast<unsigned char>(c);
  return static_cast<char>((total & 0x3F) + 0x30);
}

std::string EncodeValue(std::uint32_t value, int chars) {
  const std::uint32_t max = (chars >= 5) ? 0xFFFFFFFFu : ((1u << (6 * chars)) - 1);
  if (value > max) value = max;
  std::string out(static_cast<std::size_t>(chars), '0');
  for (int i = chars - 1; i >= 0; --i) {
    out[static_cast<std::size_t>(i)] = static_cast<char>((value & 0x3F) + 0x30);
    value >>= 6;
  }
  return out;
}

StatusOr<std::uint32_t> DecodeValue(std::string_view text) {
  if (text.empty() || text.size() > 4) {
    return InvalidArgumentError("SCIP value: expected 1-4 characters, got " +
                                std::to_string(text.size()));
  }
  std::uint32_t value = 0;
  for (char c : text) {
    const int v = static_cast<unsigned char>(c) - 0x30;
    if (v < 0 || v > 0x3F) {
      return InvalidArgumentError("SCIP value: expected characters 0x30-0x6F, got " + Quote(text));
    }
    value = (value << 6) | static_cast<std::uint32_t>(v);
  }
  return value;
}

int CharsPerReading(ScanRequest::Kind kind) {
  return (kind == ScanRequest::Kind::kGS || kind == ScanRequest::Kind::kMS) ? 2 : 3;
}

StatusOr<std::string> BuildScanCommand(const ScanRequest& r) {
  auto bad = [](const std::string& field, const std::string& expected, int got) {
    return InvalidArgumentError("scan request " + field + ": expected " + expected + ", got " +
                                std::to_string(got));
  };
  if (r.start_step < 0 || r.start_step > 9999) return bad("start_step", "0-9999", r.start_step);
  if (r.end_step < r.start_step || r.end_step > 9999) {
    return bad("end_step", std::to_string(r.start_step) + "-9999", r.end_step);
  }
  if (r.cluster < 0 || r.cluster > 99) return bad("cluster", "0-99", r.cluster);
  if (r.tag.size() > kMaxTagLength) {
    return bad("tag length", "<= 16", static_cast<int>(r.tag.size()));
  }
  static constexpr const char* kNames[] = {"GD", "GS", "MD", "MS"};
  std::string cmd = kNames[static_cast<int>(r.kind)];
  cmd += Digits(r.start_step, 4) + Digits(r.end_step, 4) + Digits(r.cluster, 2);
  if (r.kind == ScanRequest::Kind::kMD || r.kind == ScanRequest::Kind::kMS) {
    if (r.skip_scans < 0 || r.skip_scans > 9) return bad("skip_scans", "0-9", r.skip_scans);
    if (r.num_scans < 0 || r.num_scans > 99) return bad("num_scans", "0-99", r.num_scans);
    cmd += Digits(r.skip_scans, 1) + Digits(r.num_scans, 2);
  }
  if (!r.tag.empty()) cmd += ";" + r.tag;
  return cmd + "\n";
}

std::string BuildSimpleCommand(std::string_view name, std::string_view tag) {
  std::string cmd(name);
  if (!tag.empty()) {
    cmd += ';';
    cmd += tag.substr(0, kMaxTagLength);
  }
  return cmd + "\n";
}

StatusOr<ScipReply> ParseReply(std::string_view block) {
  std::vector<std::string_view> lines;
  std::size_t pos = 0;
  while (pos <= block.size()) {
    std::size_t end = block.find('\n', pos);
    if (end == std::string_view::npos) end = block.size();
    lines.push_back(block.substr(pos, end - pos));
    pos = end + 1;
  }
  if (lines.size() < 2) {
    return InvalidArgumentError("SCIP reply: expected an echo and a status line, got " +
                                Quote(block.substr(0, 80)));
  }
  ScipReply reply;
  const std::string_view echo = lines[0];
  if (echo.size() < 2 || echo[0] < 'A' || echo[0] > 'Z' || echo[1] < 'A' || echo[1] > 'Z') {
    return InvalidArgumentError("SCIP reply: expected an echo starting with two capitals, got " +
                                Quote(echo.substr(0, 40)));
  }
  reply.echo = std::string(echo);
  // Status: 2 chars + sum (SCIP 2.0); a bare 2-char status (SCIP 1.1 style) is accepted too.
  const std::string_view st = lines[1];
  if (st.size() == 3) {
    if (ScipSum(st.substr(0, 2)) != st[2]) {
      return Status(StatusCode::kDataLoss, "SCIP status line: expected sum '" +
                                               std::string(1, ScipSum(st.substr(0, 2))) +
                                               "', got " + Quote(st));
    }
  } else if (st.size() != 2) {
    return InvalidArgumentError("SCIP status line: expected 2 chars and a sum, got " + Quote(st));
  }
  reply.status = std::string(st.substr(0, 2));
  for (std::size_t i = 2; i < lines.size(); ++i) {
    const std::string_view line = lines[i];
    if (line.size() < 2 || line.size() > kMaxLinePayload + 1) {
      return InvalidArgumentError("SCIP data line " + std::to_string(i - 1) +
                                  ": expected 1-64 chars and a sum, got " + Quote(line));
    }
    const std::string_view payload = line.substr(0, line.size() - 1);
    if (!SumMatches(payload, line.back())) {
      return Status(StatusCode::kDataLoss,
                    "SCIP data line " + std::to_string(i - 1) + ": expected sum '" +
                        std::string(1, ScipSum(payload)) + "', got " + Quote(line));
    }
    reply.lines.emplace_back(payload);
  }
  return reply;
}

void ReplyAssembler::Append(std::string_view bytes) {
  for (char c : bytes) {
    if (c == '\r') continue;  // some hosts' line disciplines add CR; SCIP itself uses LF
    buffer_ += c;
  }
  if (buffer_.size() > max_ && buffer_.find("\n\n") == std::string::npos) {
    // No terminator in sight: keep only the tail after the last LF.
    const std::size_t last_lf = buffer_.rfind('\n');
    const std::size_t keep_from = (last_lf == std::string::npos) ? buffer_.size() : last_lf + 1;
    dropped_ += keep_from;
    buffer_.erase(0, keep_from);
    if (buffer_.size() > max_) {
      dropped_ += buffer_.size();
      buffer_.clear();
    }
  }
}

std::optional<std::string> ReplyAssembler::NextBlock() {
  for (;;) {
    // Leading LFs are stray terminators or line noise, never the start of a reply.
    std::size_t first = buffer_.find_first_not_of('\n');
    if (first == std::string::npos) {
      buffer_.clear();
      return std::nullopt;
    }
    if (first > 0) buffer_.erase(0, first);
    const std::size_t end = buffer_.find("\n\n");
    if (end == std::string::npos) return std::nullopt;
    std::string block = buffer_.substr(0, end);
    buffer_.erase(0, end + 2);
    if (!block.empty()) return block;
  }
}

StatusOr<MeasurementData> DecodeMeasurement(const ScipReply& reply, int chars_per_reading) {
  if (reply.status != status::kOk && reply.status != status::kScanData) {
    return FailedPreconditionError("SCIP " + std::string(reply.command()) +
                                   ": expected status 00 or 99, got " +
                                   DescribeStatus(reply.command(), reply.status));
  }
  if (chars_per_reading < 2 || chars_per_reading > 4) {
    return InvalidArgumentError("chars per reading: expected 2-4, got " +
                                std::to_string(chars_per_reading));
  }
  if (reply.lines.empty() || reply.lines[0].size() != 4) {
    return InvalidArgumentError(
        "SCIP measurement: expected a 4-char timestamp line, got " +
        (reply.lines.empty() ? std::string("none") : Quote(reply.lines[0])));
  }
  MeasurementData out;
  StatusOr<std::uint32_t> ts = DecodeValue(reply.lines[0]);
  if (!ts.ok()) return ts.status();
  out.timestamp_ms = *ts;
  std::string joined;  // readings straddle lines: join the payloads before splitting
  for (std::size_t i = 1; i < reply.lines.size(); ++i) joined += reply.lines[i];
  const std::size_t n = static_cast<std::size_t>(chars_per_reading);
  if (joined.size() % n != 0) {
    return InvalidArgumentError("SCIP measurement: expected a multiple of " + std::to_string(n) +
                                " data chars, got " + std::to_string(joined.size()));
  }
  out.readings.reserve(joined.size() / n);
  for (std::size_t i = 0; i < joined.size(); i += n) {
    StatusOr<std::uint32_t> v = DecodeValue(std::string_view(joined).substr(i, n));
    if (!v.ok()) return v.status();
    out.readings.push_back(*v);
  }
  return out;
}

StatusOr<std::map<std::string, std::string>> ParseKeyValueReply(const ScipReply& reply) {
  if (reply.status != status::kOk) {
    return FailedPreconditionError("SCIP " + std::string(reply.command()) +
                                   ": expected status 00, got " +
                                   DescribeStatus(reply.command(), reply.status));
  }
  std::map<std::string, std::string> out;
  for (const std::string& line : reply.lines) {
    const std::size_t colon = line.find(':');
    if (colon == std::string::npos || colon == 0) {
      return InvalidArgumentError("SCIP " + std::string(reply.command()) +
                                  " line: expected KEY:value;, got " + Quote(line));
    }
    std::string value = line.substr(colon + 1);
    if (!value.empty() && value.back() == ';') value.pop_back();
    out[line.substr(0, colon)] = value;
  }
  return out;
}

std::string EncodeReply(std::string_view echo, std::string_view status_code,
                        const std::vector<std::string>& payload_lines) {
  std::string out(echo);
  out += '\n';
  out += status_code;
  out += ScipSum(status_code);
  out += '\n';
  for (const std::string& line : payload_lines) {
    out += line;
    out += ScipSum(line);
    out += '\n';
  }
  out += '\n';
  return out;
}

std::string EncodeKeyValueReply(std::string_view echo, std::string_view status_code,
                                const std::vector<std::pair<std::string, std::string>>& pairs) {
  std::string out(echo);
  out += '\n';
  out += status_code;
  out += ScipSum(status_code);
  out += '\n';
  for (const auto& [key, value] : pairs) {
    const std::string summed = key + ":" + value;
    out += summed + ";";
    out += ScipSum(summed);
    out += '\n';
  }
  out += '\n';
  return out;
}

std::vector<std::string> SplitDataLines(std::string_view data) {
  std::vector<std::string> lines;
  for (std::size_t i = 0; i < data.size(); i += kMaxLinePayload) {
    lines.emplace_back(data.substr(i, kMaxLinePayload));
  }
  return lines;
}

std::string DescribeStatus(std::string_view command, std::string_view code) {
  std::string meaning;
  const bool measure = command == "GD" || command == "GS" || command == "MD" || command == "MS";
  if (code == "00") {
    meaning = "ok";
  } else if (code == "99" && measure) {
    meaning = "scan data";
  } else if (code == "02" && command == "BM") {
    meaning = "laser already on";
  } else if (code == "10" && measure) {
    meaning = "laser off";
  } else if (measure && code.size() == 2 && code[0] == '0' && code[1] >= '1' && code[1] <= '7') {
    static constexpr const char* kMeasureErrors[] = {
        "start step not numeric",     "end step not numeric",       "cluster count not numeric",
        "end step out of range",      "end step before start step", "scan interval not numeric",
        "number of scans not numeric"};
    meaning = kMeasureErrors[code[1] - '1'];
  } else if (code == "0C") {
    meaning = "too few parameters";
  } else if (code == "0D" || code == "0E") {
    meaning = "undefined command";
  } else if (code.size() == 2 && code[0] == '0' && code[1] >= 'A' && code[1] <= 'I') {
    meaning = "malformed command";
  } else {
    meaning = "unknown status";
  }
  return std::string(code) + " (" + meaning + ")";
}

}  // namespace armplan::hokuyo
