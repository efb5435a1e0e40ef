// The virtual UTM-30LX: pty setup, the SCIP 2.0 command interpreter and scan timing.
#include "drivers/hokuyo/emulator.h"

#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>

#include "drivers/hokuyo/scip.h"

namespace armplan::hokuyo {
namespace {

double SteadyNowS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

bool AllDigits(std::string_view s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

int ToInt(std::string_view s) {
  int v = 0;
  for (char c : s) v = v * 10 + (c - '0');
  return v;
}

using KeyValues = std::vector<std::pair<std::string, std::string>>;

// The VV, PP or II reply's fields; II's TIME is the sensor clock in ms (24 bits, hex).
KeyValues InfoFields(const std::string& cmd, const SensorParameters& s, bool laser_on,
                     bool streaming, double elapsed_s) {
  if (cmd == "VV") {
    return {{"VEND", s.vendor},
            {"PROD", s.product},
            {"FIRM", s.firmware},
            {"PROT", s.protocol},
            {"SERI", s.serial}};
  }
  if (cmd == "PP") {
    return {{"MODL", s.model},
            {"DMIN", std::to_string(s.dmin_mm)},
            {"DMAX", std::to_string(s.dmax_mm)},
            {"ARES", std::to_string(s.ares)},
            {"AMIN", std::to_string(s.amin)},
            {"AMAX", std::to_string(s.amax)},
            {"AFRT", std::to_string(s.afrt)},
            {"SCAN", std::to_string(s.scan_rpm)}};
  }
  const long ms = static_cast<long>(elapsed_s * 1000.0) & 0xFFFFFF;
  char time_hex[16];
  std::snprintf(time_hex, sizeof time_hex, "%06lX", ms);
  return {{"MODL", s.model},
          {"LASR", laser_on ? "ON" : "OFF"},
          {"SCSP", std::to_string(s.scan_rpm)},
          {"MESM", streaming ? "Streaming" : "Idle"},
          {"SBPS", "USB only"},
          {"TIME", time_hex},
          {"STAT", "Sensor works well."}};
}

// The parameters of a GD/GS (SSSSEEEECC) or MD/MS (SSSSEEEECCIKK) command.
struct ScanParams {
  int start = 0, end = 0, cluster = 1;
  int skip = 0, count = 0;  // MD/MS only
};

// Checks params in the order the sensor does; the status code of the first fault, or kOk with
// *out filled.
std::string_view ParseScanParams(std::string_view p, bool multi, const SensorParameters& s,
                                 ScanParams* out) {
  const std::size_t needed = multi ? 13 : 10;
  if (p.size() < needed) return status::kTooFewParameters;
  if (p.size() > needed) return status::kUndefinedCommand;
  if (!AllDigits(p.substr(0, 4))) return status::kStartNotNumeric;
  if (!AllDigits(p.substr(4, 4))) return status::kEndNotNumeric;
  if (!AllDigits(p.substr(8, 2))) return status::kClusterNotNumeric;
  if (multi && !AllDigits(p.substr(10, 1))) return status::kIntervalNotNumeric;
  if (multi && !AllDigits(p.substr(11, 2))) return status::kCountNotNumeric;
  out->start = ToInt(p.substr(0, 4));
  out->end = ToInt(p.substr(4, 4));
  out->cluster = std::max(ToInt(p.substr(8, 2)), 1);
  if (out->end > s.amax || out->start < s.amin) return status::kEndOutOfRange;
  if (out->end < out->start) return status::kEndBeforeStart;
  if (multi) {
    out->skip = ToInt(p.substr(10, 1));
    out->count = ToInt(p.substr(11, 2));
  }
  return status::kOk;
}

}  // namespace

AnalyticSceneSource::AnalyticSceneSource(perception::PlanarScene scene, NoiseModel noise)
    : scene_(std::move(scene)), noise_(noise), rng_(noise.seed) {}

void AnalyticSceneSource::Measure(double /*scan_start_s*/, const SensorParameters& sensor,
                                  std::vector<std::uint32_t>* readings) {
  const int n = sensor.amax - sensor.amin + 1;
  readings->resize(static_cast<std::size_t>(n));
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double step_rad = 2 * std::numbers::pi / sensor.ares;
  for (int k = 0; k < n; ++k) {
    const double angle = (sensor.amin + k - sensor.afrt) * step_rad;
    const double truth_m = scene_.CastRay(angle);
    std::uint32_t value = 1;  // code 1: no object in range
    if (std::isfinite(truth_m) && truth_m <= noise_.max_range_m) {
      const double measured_m = truth_m + noise_.bias_m + noise_.sigma_m * gauss(rng_);
      const double mm = std::round(measured_m * 1000.0);
      if (mm < sensor.dmin_mm) {
        value = 2;  // code 2: too near
      } else {
        value = static_cast<std::uint32_t>(std::min<double>(mm, sensor.dmax_mm));
      }
    }
    (*readings)[static_cast<std::size_t>(k)] = value;
  }
}

Emulator::Emulator(EmulatorOptions options, std::unique_ptr<RangeSource> source)
    : options_(std::move(options)), source_(std::move(source)) {}

StatusOr<std::unique_ptr<Emulator>> Emulator::Start(EmulatorOptions options,
                                                    std::unique_ptr<RangeSource> source) {
  const SensorParameters& s = options.sensor;
  if (!source) return InvalidArgumentError("emulator: expected a range source, got null");
  if (s.amin < 0 || s.amax < s.amin || s.afrt < s.amin || s.afrt > s.amax || s.ares <= 0 ||
      s.scan_rpm <= 0 || s.dmin_mm <= 5 || s.dmax_mm <= s.dmin_mm) {
    return InvalidArgumentError(
        "emulator sensor parameters: expected 0 <= AMIN <= AFRT <= AMAX, "
        "ARES > 0, SCAN > 0, 5 < DMIN < DMAX, got AMIN " +
        std::to_string(s.amin) + " AFRT " + std::to_string(s.afrt) + " AMAX " +
        std::to_string(s.amax));
  }
  std::unique_ptr<Emulator> emu(new Emulator(std::move(options), std::move(source)));
  char name[256] = {};
  termios tio{};
  ::cfmakeraw(&tio);  // no echo on the slave, or the emulator would read its own replies
  if (::openpty(&emu->master_fd_, &emu->slave_fd_, name, &tio, nullptr) != 0) {
    return UnavailableError(std::string("openpty: ") + std::strerror(errno));
  }
  emu->slave_path_ = name;
  ::fcntl(emu->master_fd_, F_SETFL, ::fcntl(emu->master_fd_, F_GETFL) | O_NONBLOCK);
  ::fcntl(emu->master_fd_, F_SETFD, FD_CLOEXEC);
  ::fcntl(emu->slave_fd_, F_SETFD, FD_CLOEXEC);
  if (!emu->options_.link_path.empty()) {
    ::unlink(emu->options_.link_path.c_str());
    if (::symlink(emu->slave_path_.c_str(), emu->options_.link_path.c_str()) != 0) {
      const int err = errno;
      ::close(emu->master_fd_);
      ::close(emu->slave_fd_);
      emu->master_fd_ = emu->slave_fd_ = -1;
      emu->stopped_ = true;
      return UnavailableError("symlink " + emu->options_.link_path + " -> " + emu->slave_path_ +
                              ": " + std::strerror(err));
    }
  }
  emu->t0_s_ = SteadyNowS();
  emu->thread_ = std::thread([e = emu.get()] { e->Serve(); });
  return emu;
}

Emulator::~Emulator() { Stop(); }

void Emulator::Stop() {
  std::lock_guard<std::mutex> lock(stop_mutex_);
  if (stopped_) return;
  stopped_ = true;
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  if (!options_.link_path.empty()) ::unlink(options_.link_path.c_str());
  // The slave first: once the master closes too, a client's read fails with EIO (device gone).
  if (slave_fd_ >= 0) ::close(slave_fd_);
  if (master_fd_ >= 0) ::close(master_fd_);
  slave_fd_ = master_fd_ = -1;
}

void Emulator::SetConnected(bool connected) {
  if (connected && !connected_.load()) power_cycled_.store(true);
  connected_.store(connected);
}

void Emulator::Send(const std::string& reply) {
  if (!connected_.load()) return;
  std::string bytes = reply;
  if (garble_replies_.load() > 0) {
    garble_replies_.fetch_sub(1);
    // The last line's last character (before its sum and the "\n\n") changed, so its checksum
    // fails, behind noise glued to the front of the echo.
    const std::size_t end = bytes.size() >= 3 ? bytes.size() - 3 : 0;  // before "sum\n\n"
    if (end > 0) bytes[end - 1] = bytes[end - 1] == '0' ? '1' : '0';
    bytes = "\x13~garbled\x7f" + bytes;
  }
  std::size_t done = 0;
  const double give_up_s = SteadyNowS() + 0.05;
  while (done < bytes.size()) {
    const ssize_t n = ::write(master_fd_, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
    } else if (n < 0 && errno == EAGAIN && SteadyNowS() < give_up_s) {
      pollfd p{master_fd_, POLLOUT, 0};
      ::poll(&p, 1, 5);
    } else {
      return;  // nobody reads (buffer full) or the pty broke: drop, like a sensor on a dead link
    }
  }
}

void Emulator::MeasureScan(double scan_start_s) {
  source_->Measure(scan_start_s, options_.sensor, &readings_);
  const std::size_t n = static_cast<std::size_t>(options_.sensor.amax - options_.sensor.amin) + 1;
  readings_.resize(n, 1);  // a source that returns too few readings reports "no object"
}

void Emulator::SendMeasurement(const std::string& echo, char kind, int start, int end, int cluster,
                               double scan_start_s) {
  const SensorParameters& s = options_.sensor;
  const int chars = (kind == 'S') ? 2 : 3;
  const std::uint32_t max_value = (chars == 2) ? 4095u : 262143u;
  std::string data;
  const int group = std::max(cluster, 1);
  for (int first = start; first <= end; first += group) {
    const int last = std::min(first + group - 1, end);
    // A cluster reports its minimum valid reading; if all are error codes, the first code.
    std::uint32_t best = 0;
    bool have_valid = false;
    for (int step = first; step <= last; ++step) {
      const std::uint32_t v = readings_[static_cast<std::size_t>(step - s.amin)];
      if (v >= static_cast<std::uint32_t>(s.dmin_mm)) {
        if (!have_valid || v < best) best = v;
        have_valid = true;
      }
    }
    if (!have_valid) best = readings_[static_cast<std::size_t>(first - s.amin)];
    if (best > max_value) best = 1;  // beyond the 2-char range: reported as "no object"
    data += EncodeValue(best, chars);
  }
  const double ms = (scan_start_s - t0_s_) * 1000.0;
  const std::uint32_t stamp = static_cast<std::uint32_t>(static_cast<long long>(ms) & 0xFFFFFF);
  std::vector<std::string> lines{EncodeValue(stamp, 4)};
  for (std::string& l : SplitDataLines(data)) lines.push_back(std::move(l));
  const bool streamed = echo[0] == 'M';
  Send(EncodeReply(echo, streamed ? status::kScanData : status::kOk, lines));
  scans_sent_.fetch_add(1);
}

void Emulator::HandleLine(const std::string& raw, double now_s) {
  if (raw.empty()) return;
  const std::string& echo = raw;
  const std::size_t semi = raw.find(';');
  const std::string body = raw.substr(0, semi);
  const std::string tag = (semi == std::string::npos) ? "" : raw.substr(semi);
  const std::string cmd = body.substr(0, 2);
  const std::string params = body.size() > 2 ? body.substr(2) : "";
  const SensorParameters& s = options_.sensor;
  auto reply = [&](std::string_view code) { Send(EncodeReply(echo, code, {})); };
  const double period_s = s.ScanPeriodS();
  const long current_scan = static_cast<long>(std::floor((now_s - t0_s_) / period_s));

  if (cmd == "VV" || cmd == "PP" || cmd == "II") {
    if (!params.empty()) return reply(status::kUndefinedCommand);
    return Send(EncodeKeyValueReply(echo, status::kOk,
                                    InfoFields(cmd, s, laser_on_, stream_.active, now_s - t0_s_)));
  }
  if (cmd == "BM") {
    if (!params.empty()) return reply(status::kUndefinedCommand);
    if (laser_on_) return reply(status::kLaserAlreadyOn);
    laser_on_ = true;
    return reply(status::kOk);
  }
  if (cmd == "QT" || cmd == "RS") {
    if (!params.empty()) return reply(status::kUndefinedCommand);
    stream_ = Stream{};
    pending_.clear();
    laser_on_ = false;
    return reply(status::kOk);
  }
  const bool single = cmd == "GD" || cmd == "GS";
  const bool multi = cmd == "MD" || cmd == "MS";
  if (!single && !multi) return reply(status::kUndefinedCommand);
  ScanParams scan;
  if (const std::string_view code = ParseScanParams(params, multi, s, &scan); code != status::kOk) {
    return reply(code);
  }
  const char kind = cmd[1];
  if (single) {
    if (!laser_on_) return reply(status::kLaserOff);
    pending_.push_back({echo, kind, scan.start, scan.end, scan.cluster, current_scan});
    return;
  }
  // MD/MS switch the laser on themselves; the first reply only acknowledges.
  laser_on_ = true;
  stream_ = Stream{};
  stream_.active = true;
  stream_.kind = kind;
  stream_.start = scan.start;
  stream_.end = scan.end;
  stream_.cluster = scan.cluster;
  stream_.skip = scan.skip;
  stream_.remaining = scan.count;
  stream_.unlimited = stream_.remaining == 0;
  stream_.command = body.substr(0, 13);
  stream_.tag = tag;
  stream_.next_scan = current_scan + 1;
  reply(status::kOk);
}

void Emulator::Serve() {
  const double period_s = options_.sensor.ScanPeriodS();
  char buf[1024];
  // Reconnected: as after a power cycle. Checked before any command is handled, so that one
  // sent after SetConnected(true) returned finds the sensor already reset.
  auto power_cycle = [this] {
    if (!power_cycled_.exchange(false)) return;
    stream_ = Stream{};
    pending_.clear();
    laser_on_ = false;
    rx_line_.clear();
  };
  while (!stop_.load()) {
    power_cycle();
    const double now_s = SteadyNowS();
    const long completed = static_cast<long>(std::floor((now_s - t0_s_) / period_s)) - 1;
    // Single scans: answered when the scan in progress at the request has finished.
    for (std::size_t i = 0; i < pending_.size();) {
      if (pending_[i].scan <= completed) {
        const PendingSingle p = pending_[i];
        if (measured_scan_ != completed) {
          MeasureScan(t0_s_ + completed * period_s);
          measured_scan_ = completed;
        }
        SendMeasurement(p.echo, p.kind, p.start, p.end, p.cluster, t0_s_ + completed * period_s);
        pending_.erase(pending_.begin() + static_cast<long>(i));
      } else {
        ++i;
      }
    }
    if (stream_.active && stream_.next_scan <= completed) {
      const long scan = completed;  // if the host fell behind, send the newest scan
      if (measured_scan_ != scan) {
        MeasureScan(t0_s_ + scan * period_s);
        measured_scan_ = scan;
      }
      if (!stream_.unlimited) --stream_.remaining;
      char count[16];
      std::snprintf(count, sizeof count, "%02d", stream_.unlimited ? 0 : stream_.remaining);
      SendMeasurement(stream_.command + count + stream_.tag, stream_.kind, stream_.start,
                      stream_.end, stream_.cluster, t0_s_ + scan * period_s);
      stream_.next_scan = scan + 1 + stream_.skip;
      if (!stream_.unlimited && stream_.remaining <= 0) stream_.active = false;
    }
    const double next_boundary_s = t0_s_ + (static_cast<double>(completed) + 2.0) * period_s;
    int wait_ms = static_cast<int>(std::ceil((next_boundary_s - SteadyNowS()) * 1000.0));
    wait_ms = std::clamp(wait_ms, 1, 10);
    pollfd p{master_fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, wait_ms);
    if (r <= 0 || !(p.revents & POLLIN)) continue;
    const ssize_t n = ::read(master_fd_, buf, sizeof buf);
    if (n <= 0 || !connected_.load()) continue;  // a disconnected sensor hears nothing
    power_cycle();
    for (ssize_t i = 0; i < n; ++i) {
      const char c = buf[i];
      if (c == '\n' || c == '\r') {
        HandleLine(rx_line_, SteadyNowS());
        rx_line_.clear();
      } else if (rx_line_.size() < 256) {
        rx_line_ += c;
      }
    }
  }
}

}  // namespace armplan::hokuyo
