// UTM-30LX driver: SCIP 2.0 transactions over serial::Port, LaserScan conversion, reconnection.
#include "drivers/hokuyo/urg_driver.h"

#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <thread>

namespace armplan::hokuyo {
namespace {

using Clock = std::chrono::steady_clock;

//! CDC-ACM (the UTM-30LX's USB) and ptys ignore the line rate; set for a real UART.
constexpr int kLineRateBps = 115200;

double SteadyNowS() {
  return std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
}

perception::RayStatus RayStatusFromCode(std::uint32_t code) {
  switch (code) {
    case 1:
      return perception::RayStatus::kNoObject;
    case 2:
      return perception::RayStatus::kTooNear;
    case 3:
      return perception::RayStatus::kMeasurementError;
    case 4:
      return perception::RayStatus::kOutOfRangeNear;
    default:
      return perception::RayStatus::kOtherError;
  }
}

StatusOr<int> IntParameter(const std::map<std::string, std::string>& pp, const std::string& key) {
  const auto it = pp.find(key);
  if (it == pp.end()) {
    std::string keys;
    for (const auto& [k, v] : pp) keys += (keys.empty() ? "" : ",") + k;
    return Status(StatusCode::kDataLoss, "PP: expected key " + key + ", got keys {" + keys + "}");
  }
  try {
    std::size_t used = 0;
    const int v = std::stoi(it->second, &used);
    if (used == it->second.size()) return v;
  } catch (const std::exception&) {
  }
  return Status(StatusCode::kDataLoss,
                "PP " + key + ": expected an integer, got '" + it->second + "'");
}

}  // namespace

double SensorInfo::StepRad() const { return 2 * std::numbers::pi / ares; }

UrgDriver::UrgDriver(DriverOptions options) : options_(std::move(options)) {}

void UrgDriver::Disconnect() {
  port_.reset();
  rx_.Clear();
  handshake_done_ = false;
}

Status UrgDriver::Connect() {
  Disconnect();
  StatusOr<std::unique_ptr<serial::Port>> port =
      serial::Port::Open(options_.port_path, kLineRateBps);
  if (!port.ok()) return port.status();
  port_ = std::move(*port);
  // A previous client may have left a stream running: stop it, then drop what is in flight.
  if (Status s = port_->Write(serial::AsBytes(BuildSimpleCommand("QT")), options_.reply_timeout);
      !s.ok()) {
    return s;
  }
  std::uint8_t buf[4096];
  const auto settle_until = Clock::now() + std::chrono::milliseconds(60);
  while (Clock::now() < settle_until) {
    StatusOr<std::size_t> n = port_->Read(buf, std::chrono::milliseconds(20));
    if (!n.ok()) return n.status();
  }
  port_->DiscardInput();
  rx_.Clear();
  streaming_ = false;
  clock_offset_s_.reset();
  sensor_wraps_ = 0;
  last_sensor_ms_ = 0;

  SensorInfo info;
  for (const char* cmd : {"VV", "PP", "II"}) {
    StatusOr<ScipReply> reply = Transact(BuildSimpleCommand(cmd));
    if (!reply.ok()) return reply.status();
    StatusOr<std::map<std::string, std::string>> kv = ParseKeyValueReply(*reply);
    if (!kv.ok()) return kv.status();
    (cmd[0] == 'V' ? info.version : cmd[0] == 'P' ? info.parameters : info.state) = std::move(*kv);
  }
  struct Field {
    const char* key;
    int* dst;
  };
  for (Field f : {Field{"DMIN", &info.dmin_mm}, Field{"DMAX", &info.dmax_mm},
                  Field{"ARES", &info.ares}, Field{"AMIN", &info.amin}, Field{"AMAX", &info.amax},
                  Field{"AFRT", &info.afrt}, Field{"SCAN", &info.scan_rpm}}) {
    StatusOr<int> v = IntParameter(info.parameters, f.key);
    if (!v.ok()) return v.status();
    *f.dst = *v;
  }
  if (info.ares <= 0 || info.scan_rpm <= 0 || info.amax < info.amin ||
      info.dmax_mm <= info.dmin_mm) {
    return Status(StatusCode::kDataLoss,
                  "PP: expected ARES > 0, SCAN > 0, AMIN <= AMAX, DMIN < DMAX, got ARES " +
                      std::to_string(info.ares) + ", SCAN " + std::to_string(info.scan_rpm) +
                      ", AMIN " + std::to_string(info.amin) + ", AMAX " +
                      std::to_string(info.amax));
  }
  info_ = std::move(info);
  const int first = first_step(), last = last_step();
  if (first < info_.amin || last > info_.amax || last < first) {
    return InvalidArgumentError("driver steps: expected " + std::to_string(info_.amin) +
                                " <= first <= last <= " + std::to_string(info_.amax) + ", got " +
                                std::to_string(first) + ".." + std::to_string(last));
  }
  if (options_.cluster < 1 || options_.cluster > 99) {
    return InvalidArgumentError("driver cluster: expected 1-99, got " +
                                std::to_string(options_.cluster));
  }
  handshake_done_ = true;
  return OkStatus();
}

Status UrgDriver::Reconnect() {
  Status last = UnavailableError("reconnect: no attempt made");
  for (int attempt = 0; attempt <= options_.reconnect_attempts; ++attempt) {
    if (attempt > 0) std::this_thread::sleep_for(options_.reconnect_delay);
    last = Connect();
    if (last.ok()) {
      ++reconnects_;
      return last;
    }
    if (last.code() != StatusCode::kUnavailable && last.code() != StatusCode::kDeadlineExceeded) {
      return last;
    }
  }
  return last;
}

StatusOr<ScipReply> UrgDriver::ReadReply(std::string_view expected_echo_prefix,
                                         std::chrono::milliseconds timeout, bool* garbled) {
  auto deadline = Clock::now() + timeout;
  std::uint8_t buf[4096];
  for (;;) {
    while (std::optional<std::string> block = rx_.NextBlock()) {
      // Line noise glued to the front of the echo: start at the echo we are waiting for.
      std::string_view text(*block);
      const std::size_t at = text.find(expected_echo_prefix);
      if (at != std::string_view::npos) text.remove_prefix(at);
      StatusOr<ScipReply> reply = ParseReply(text);
      if (!reply.ok()) {
        // Our reply, garbled on the line: a good copy is unlikely to follow (a sensor answers
        // once), so the caller asks again soon.
        if (at != std::string_view::npos && garbled != nullptr && !*garbled) {
          *garbled = true;
          deadline = std::min(deadline, Clock::now() + options_.garbled_reply_grace);
        }
        continue;  // garbage, a corrupted line or a stale reply to an earlier command
      }
      if (reply->echo.starts_with(expected_echo_prefix)) return reply;
    }
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    if (left.count() <= 0) {
      if (garbled != nullptr && *garbled) {
        return DataLossError("SCIP: expected a reply to '" + std::string(expected_echo_prefix) +
                             "' with good checksums, got a garbled one");
      }
      return DeadlineExceededError("SCIP: expected a reply to '" +
                                   std::string(expected_echo_prefix) + "' within " +
                                   std::to_string(timeout.count()) + " ms, got none");
    }
    StatusOr<std::size_t> n = port_->Read(buf, left);
    if (!n.ok()) return n.status();
    rx_.Append(std::string_view(reinterpret_cast<const char*>(buf), *n));
  }
}

StatusOr<ScipReply> UrgDriver::Transact(const std::string& command_line) {
  if (!port_) return UnavailableError("SCIP: port " + options_.port_path + " not open");
  std::string echo = command_line;
  while (!echo.empty() && (echo.back() == '\n' || echo.back() == '\r')) echo.pop_back();
  for (int attempt = 0;; ++attempt) {
    if (Status s = port_->Write(serial::AsBytes(command_line), options_.reply_timeout); !s.ok()) {
      return s;
    }
    bool garbled = false;
    StatusOr<ScipReply> reply = ReadReply(echo, options_.reply_timeout, &garbled);
    if (reply.ok() || !garbled || attempt >= options_.garbled_reply_retries) return reply;
    ++garbled_replies_;
  }
}

Status UrgDriver::LaserOn() {
  StatusOr<ScipReply> r = Transact(BuildSimpleCommand("BM"));
  if (!r.ok()) return r.status();
  if (r->status == status::kOk || r->status == status::kLaserAlreadyOn) return OkStatus();
  return FailedPreconditionError("BM: expected status 00 or 02, got " +
                                 DescribeStatus("BM", r->status));
}

Status UrgDriver::LaserOff() {
  StatusOr<ScipReply> r = Transact(BuildSimpleCommand("QT"));
  if (!r.ok()) return r.status();
  streaming_ = false;
  if (r->status == status::kOk) return OkStatus();
  return FailedPreconditionError("QT: expected status 00, got " + DescribeStatus("QT", r->status));
}

Status UrgDriver::Reset() {
  StatusOr<ScipReply> r = Transact(BuildSimpleCommand("RS"));
  if (!r.ok()) return r.status();
  streaming_ = false;
  if (r->status == status::kOk) return OkStatus();
  return FailedPreconditionError("RS: expected status 00, got " + DescribeStatus("RS", r->status));
}

ScanRequest UrgDriver::MeasureRequest(ScanRequest::Kind kind, int num_scans) const {
  ScanRequest req;
  req.kind = kind;
  req.start_step = first_step();
  req.end_step = last_step();
  req.cluster = options_.cluster;
  req.skip_scans = options_.skip_scans;
  req.num_scans = num_scans;
  return req;
}

StatusOr<perception::LaserScan> UrgDriver::ToLaserScan(const MeasurementData& m,
                                                       bool streamed) const {
  const int first = first_step(), last = last_step(), cluster = options_.cluster;
  const std::size_t expected = static_cast<std::size_t>((last - first + cluster) / cluster);
  if (m.readings.size() != expected) {
    return Status(StatusCode::kDataLoss,
                  "scan: expected " + std::to_string(expected) + " readings for steps " +
                      std::to_string(first) + ".." + std::to_string(last) + " / " +
                      std::to_string(cluster) + ", got " + std::to_string(m.readings.size()));
  }
  perception::LaserScan scan;
  const double step = info_.StepRad();
  scan.angle_increment_rad = cluster * step;
  // A cluster's ray points at the middle of its steps.
  scan.angle_min_rad = (first + 0.5 * (cluster - 1) - info_.afrt) * step;
  scan.angle_max_rad = scan.angle_min_rad + (expected - 1) * scan.angle_increment_rad;
  scan.time_increment_s = cluster * info_.ScanPeriodS() / info_.ares;
  scan.scan_time_s = info_.ScanPeriodS() * (streamed ? options_.skip_scans + 1 : 1);
  scan.range_min_m = info_.dmin_mm / 1000.0;
  scan.range_max_m = info_.dmax_mm / 1000.0;
  scan.ranges_m.resize(expected);
  scan.ray_status.resize(expected);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t i = 0; i < expected; ++i) {
    const std::uint32_t v = m.readings[i];
    if (v < static_cast<std::uint32_t>(info_.dmin_mm)) {
      scan.ranges_m[i] = nan;
      scan.ray_status[i] = RayStatusFromCode(v);
    } else if (v > static_cast<std::uint32_t>(info_.dmax_mm)) {
      scan.ranges_m[i] = nan;
      scan.ray_status[i] = perception::RayStatus::kAboveRangeMax;
    } else {
      scan.ranges_m[i] = v / 1000.0;
      scan.ray_status[i] = perception::RayStatus::kValid;
    }
  }
  scan.sensor_timestamp_ms = m.timestamp_ms;
  return scan;
}

double UrgDriver::HostStampS(std::uint32_t sensor_ms, double received_s) {
  if (sensor_ms < last_sensor_ms_ && last_sensor_ms_ - sensor_ms > (1u << 23)) ++sensor_wraps_;
  last_sensor_ms_ = sensor_ms;
  const double sensor_s = static_cast<double>(sensor_wraps_ * (1ull << 24) + sensor_ms) / 1000.0;
  // The reply cannot leave before the scan has ended: one period after its start.
  const double offset_s = received_s - sensor_s - info_.ScanPeriodS();
  if (!clock_offset_s_ || offset_s < *clock_offset_s_) clock_offset_s_ = offset_s;
  return sensor_s + *clock_offset_s_;
}

StatusOr<perception::LaserScan> UrgDriver::GrabScan() {
  Status last = UnavailableError("GD: no attempt made");
  for (int attempt = 0; attempt <= options_.reconnect_attempts; ++attempt) {
    if (!connected()) {
      if (Status s = Reconnect(); !s.ok()) return s;
    }
    if (streaming_) {
      return FailedPreconditionError("GD: expected no MD stream running, got one (StopStreaming)");
    }
    Status on = LaserOn();
    if (on.ok()) {
      StatusOr<std::string> cmd = BuildScanCommand(MeasureRequest(ScanRequest::Kind::kGD, 0));
      if (!cmd.ok()) return cmd.status();
      StatusOr<ScipReply> reply = Transact(*cmd);
      if (reply.ok()) {
        const double received_s = SteadyNowS();
        StatusOr<MeasurementData> m = DecodeMeasurement(*reply, 3);
        if (!m.ok()) return m.status();
        StatusOr<perception::LaserScan> scan = ToLaserScan(*m, /*streamed=*/false);
        if (!scan.ok()) return scan.status();
        scan->stamp_s = HostStampS(m->timestamp_ms, received_s);
        return scan;
      }
      on = reply.status();
    }
    last = on;
    if (last.code() != StatusCode::kUnavailable) return last;
    Disconnect();  // the device went away: reopen on the next attempt
  }
  return last;
}

Status UrgDriver::StartStreaming(int num_scans) {
  if (!connected()) {
    if (Status s = Reconnect(); !s.ok()) return s;
  }
  StatusOr<std::string> cmd = BuildScanCommand(MeasureRequest(ScanRequest::Kind::kMD, num_scans));
  if (!cmd.ok()) return cmd.status();
  StatusOr<ScipReply> ack = Transact(*cmd);
  if (!ack.ok()) return ack.status();
  if (ack->status != status::kOk) {
    return FailedPreconditionError("MD: expected status 00, got " +
                                   DescribeStatus("MD", ack->status));
  }
  stream_echo_prefix_ = cmd->substr(0, 13);  // "MD" + start, end, cluster, interval
  stream_num_scans_ = num_scans;
  streaming_ = true;
  return OkStatus();
}

StatusOr<perception::LaserScan> UrgDriver::ReadStreamedScan() {
  Status last = UnavailableError("MD: no attempt made");
  for (int attempt = 0; attempt <= options_.reconnect_attempts; ++attempt) {
    if (!connected()) {
      // The device came back: restart an endless stream; a counted one cannot be resumed.
      if (stream_num_scans_ != 0 || stream_echo_prefix_.empty()) {
        return UnavailableError("MD: device went away during a counted stream");
      }
      if (Status s = Reconnect(); !s.ok()) return s;
      if (Status s = StartStreaming(0); !s.ok()) return s;
    }
    if (!streaming_) {
      return FailedPreconditionError("MD: expected a running stream, got none (StartStreaming)");
    }
    // A scan comes every (skip + 1) periods; allow that plus the reply timeout.
    const auto wait = options_.reply_timeout +
                      std::chrono::milliseconds(
                          static_cast<int>(1000 * info_.ScanPeriodS() * (options_.skip_scans + 1)));
    for (;;) {
      StatusOr<ScipReply> reply = ReadReply(stream_echo_prefix_, wait);
      if (!reply.ok()) {
        last = reply.status();
        break;
      }
      if (reply->status == status::kOk) continue;  // the acknowledgement
      const double received_s = SteadyNowS();
      StatusOr<MeasurementData> m = DecodeMeasurement(*reply, 3);
      if (!m.ok()) return m.status();
      if (stream_num_scans_ != 0 && reply->echo.size() >= 15 &&
          reply->echo.compare(13, 2, "00") == 0) {
        streaming_ = false;  // the last scan of a counted stream
      }
      StatusOr<perception::LaserScan> scan = ToLaserScan(*m, /*streamed=*/true);
      if (!scan.ok()) return scan.status();
      scan->stamp_s = HostStampS(m->timestamp_ms, received_s);
      return scan;
    }
    if (last.code() != StatusCode::kUnavailable) return last;
    Disconnect();
  }
  return last;
}

Status UrgDriver::StopStreaming() {
  if (!port_) {
    streaming_ = false;
    return OkStatus();
  }
  Status s = LaserOff();
  streaming_ = false;
  return s;
}

}  // namespace armplan::hokuyo
