// dxl: a Dynamixel Protocol 1.0 bus tool (the seed appendix's Change_ID, done safely, and more).
//
//   dxl --port /dev/ttyUSB0 scan
//   dxl --port /tmp/dxl read 3 present_position
//   dxl --port /tmp/dxl set-id 1 7
#include <signal.h>

#include <charconv>
#include <chrono>
#include <cstdio>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "drivers/dynamixel/ax18a.h"
#include "drivers/dynamixel/bus.h"
#include "drivers/serial/port.h"

namespace {

using armplan::Status;
using armplan::StatusCode;
using armplan::StatusOr;
using namespace armplan::dynamixel;

volatile sig_atomic_t g_stop = 0;

constexpr char kUsage[] =
    "usage: dxl --port PATH [--baud BPS] [--attempts N] [--latency-ms MS] COMMAND\n"
    "  --latency-ms: allowance added to every reply timeout (default 4)\n"
    "commands:\n"
    "  scan [FIRST LAST] [--all-bauds]   ping every ID (0..253), optionally at every AX baud\n"
    "  ping ID\n"
    "  read ID FIELD|all                 e.g. read 3 present_position\n"
    "  write ID FIELD VALUE              e.g. write 3 goal_position 512, write 3 led on\n"
    "  set-id OLD NEW                    checks NEW is free, writes, verifies by ping\n"
    "  led ID on|off\n"
    "  monitor ID... [--period-ms MS] [--count N]\n"
    "  fields                            list the AX-18A control table\n";

int Usage() {
  std::fputs(kUsage, stderr);
  return 2;
}

bool ParseInt(std::string_view s, int& out) {
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && end == s.data() + s.size();
}

int Fail(const std::string& message) {
  std::fprintf(stderr, "dxl: %s\n", message.c_str());
  return 1;
}

StatusOr<int> ParseId(std::string_view text) {
  int id = 0;
  if (!ParseInt(text, id) || id < 0 || id > kMaxId) {
    return armplan::InvalidArgumentError("expected a servo ID 0..253, got '" + std::string(text) +
                                         "'");
  }
  return id;
}

std::string AlarmNote(uint8_t bits) {
  return bits ? "  [servo reports: " + DescribeErrorBits(bits) + "]" : "";
}

std::string Describe(Bus& bus, int id) {
  StatusOr<ServoReply> head = bus.Read(id, 0, 3);
  if (!head.ok()) return "answers PING; READ failed: " + head.status().message();
  const int model = head->data[0] | (head->data[1] << 8);
  char buf[120];
  std::snprintf(buf, sizeof buf, "%s (model %d, firmware %d)",
                model == ax18a::kModelNumber ? "AX-18A" : "Dynamixel", model, head->data[2]);
  return buf;
}

int Scan(Bus& bus, int first, int last, bool all_bauds) {
  std::vector<int> bauds = {bus.port().baud_bps()};
  if (all_bauds) {
    bauds.clear();
    for (int code : ax18a::kStandardBaudCodes) {
      bauds.push_back(static_cast<int>(ax18a::BaudFromCode(code)));
    }
  }
  StatusOr<std::vector<Bus::FoundServo>> found = bus.ScanBaudRates(bauds, first, last);
  if (!found.ok()) return Fail(found.status().message());
  for (const Bus::FoundServo& f : *found) {
    if (Status s = bus.port().SetBaud(f.baud_bps); !s.ok()) return Fail(s.message());
    std::printf("ID %3d at %7d bps: %s\n", f.id, f.baud_bps, Describe(bus, f.id).c_str());
  }
  const std::size_t total = found->size();
  std::printf("%zu servo%s found (IDs %d..%d)\n", total, total == 1 ? "" : "s", first, last);
  return total > 0 ? 0 : 1;
}

int PrintField(Bus& bus, int id, const ax18a::Field& f) {
  uint8_t alarms = 0;
  StatusOr<int> raw = ax18a::ReadField(bus, id, f, &alarms);
  if (!raw.ok()) return Fail(raw.status().message());
  std::printf("servo %d %-22.*s = %s%s\n", id, static_cast<int>(f.name.size()), f.name.data(),
              ax18a::FormatValue(f, *raw).c_str(), AlarmNote(alarms).c_str());
  return 0;
}

int SetField(Bus& bus, int id, const ax18a::Field& f, int value) {
  StatusOr<ServoReply> r = ax18a::WriteField(bus, id, f, value);
  if (!r.ok()) return Fail(r.status().message());
  std::printf("servo %d %.*s <- %s%s\n", id, static_cast<int>(f.name.size()), f.name.data(),
              ax18a::FormatValue(f, value).c_str(), AlarmNote(r->error_bits).c_str());
  return 0;
}

int SetId(Bus& bus, int old_id, int new_id) {
  if (old_id == new_id) return Fail("set-id: the old and new ID are both " + std::to_string(old_id));
  if (StatusOr<ServoReply> p = bus.Ping(old_id); !p.ok()) {
    return Fail("set-id: servo " + std::to_string(old_id) + " does not answer: " +
                p.status().message());
  }
  StatusOr<ServoReply> taken = bus.Ping(new_id);
  if (taken.ok()) {
    return Fail("set-id: ID " + std::to_string(new_id) + " is already taken by " +
                Describe(bus, new_id) + "; two servos with one ID garble every reply");
  }
  if (taken.status().code() != StatusCode::kDeadlineExceeded) {
    return Fail("set-id: cannot tell whether ID " + std::to_string(new_id) +
                " is free: " + taken.status().message());
  }
  StatusOr<ServoReply> w = bus.Write1(old_id, 3, new_id);
  if (!w.ok() && w.status().code() != StatusCode::kDeadlineExceeded) {
    return Fail("set-id: " + w.status().message());
  }
  // Verify by ping rather than trusting the write's reply (which some firmware omits).
  StatusOr<ServoReply> now = bus.Ping(new_id);
  if (!now.ok()) {
    return Fail("set-id: wrote ID " + std::to_string(new_id) + " to servo " +
                std::to_string(old_id) + " but nothing answers at the new ID: " +
                now.status().message());
  }
  if (bus.Ping(old_id).ok()) {
    return Fail("set-id: servo answers at both " + std::to_string(old_id) + " and " +
                std::to_string(new_id) + "; is there a second servo with the old ID?");
  }
  std::printf("servo %d is now ID %d (verified by ping)\n", old_id, new_id);
  return 0;
}

int Monitor(Bus& bus, const std::vector<int>& ids, int period_ms, int count) {
  signal(SIGINT, [](int) { g_stop = 1; });
  std::printf("%4s %22s %18s %18s %8s %7s\n", "id", "position", "speed", "load", "voltage",
              "temp");
  int failures = 0;
  for (int n = 0; !g_stop && (count <= 0 || n < count); ++n) {
    for (int id : ids) {
      StatusOr<ServoReply> r = bus.Read(id, 36, 8);
      if (!r.ok()) {
        std::printf("%4d %s\n", id, r.status().message().c_str());
        ++failures;
        continue;
      }
      const auto& d = r->data;
      const int position = d[0] | (d[1] << 8);
      const int speed = ax18a::DecodeSigned(d[2] | (d[3] << 8));
      const int load = ax18a::DecodeSigned(d[4] | (d[5] << 8));
      std::printf("%4d %5d ticks %7.1f deg %+8.1f rpm (%+5d) %+6.1f %% (%+5d) %6.1f V %4d degC%s\n",
                  id, position, position * ax18a::kDegPerTick, speed * ax18a::kRpmPerSpeedUnit,
                  speed, load * 0.1, load, d[6] * 0.1, d[7], AlarmNote(r->error_bits).c_str());
    }
    std::fflush(stdout);
    if (count <= 0 || n + 1 < count) std::this_thread::sleep_for(std::chrono::milliseconds(period_ms));
  }
  return failures == 0 ? 0 : 1;
}

int ListFields() {
  std::printf("%-4s %-22s %-4s %-3s %-13s %s\n", "addr", "field", "size", "rw", "range",
              "description");
  for (const ax18a::Field& f : ax18a::ControlTable()) {
    std::printf("%-4d %-22.*s %-4d %-3s %5d..%-6d %.*s (%s)\n", f.address,
                static_cast<int>(f.name.size()), f.name.data(), f.size_bytes,
                f.access == ax18a::Access::kReadOnly ? "r" : "rw", f.min_value, f.max_value,
                static_cast<int>(f.description.size()), f.description.data(),
                ax18a::IsEeprom(f.address) ? "EEPROM" : "RAM");
  }
  return 0;
}

// What the command line asks for: the bus flags, and the command with its arguments.
struct Flags {
  std::string port_path;
  int baud = 1'000'000;
  BusOptions options;
  std::vector<std::string_view> args;  // into argv
};

// A malformed command line; its text is the usage (dxl prints no more than that).
Status UsageError() { return armplan::InvalidArgumentError(kUsage); }

StatusOr<Flags> ParseFlags(int argc, char** argv) {
  Flags f;
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    if (a == "--port" && i + 1 < argc) {
      f.port_path = argv[++i];
    } else if (a == "--baud" && i + 1 < argc) {
      if (!ParseInt(argv[++i], f.baud) || f.baud <= 0) return UsageError();
    } else if (a == "--latency-ms" && i + 1 < argc) {
      int ms = 0;
      if (!ParseInt(argv[++i], ms) || ms < 0) return UsageError();
      f.options.latency_allowance_s = ms * 1e-3;
    } else if (a == "--attempts" && i + 1 < argc) {
      if (!ParseInt(argv[++i], f.options.max_attempts) || f.options.max_attempts < 1) {
        return UsageError();
      }
    } else {
      f.args.push_back(a);
    }
  }
  // Only `fields` needs no bus.
  if (f.args.empty() || (f.args[0] != "fields" && f.port_path.empty())) return UsageError();
  return f;
}

// scan [FIRST LAST] [--all-bauds]
int ScanCommand(Bus& bus, const std::vector<std::string_view>& args) {
  int first = 0, last = kMaxId;
  bool all_bauds = false;
  std::vector<std::string_view> rest;
  for (std::size_t i = 1; i < args.size(); ++i) {
    if (args[i] == "--all-bauds") {
      all_bauds = true;
    } else {
      rest.push_back(args[i]);
    }
  }
  if (rest.size() == 2) {
    StatusOr<int> f = ParseId(rest[0]), l = ParseId(rest[1]);
    if (!f.ok()) return Fail(f.status().message());
    if (!l.ok()) return Fail(l.status().message());
    first = *f;
    last = *l;
  } else if (!rest.empty()) {
    return Usage();
  }
  return Scan(bus, first, last, all_bauds);
}

int PingCommand(Bus& bus, std::string_view id_text) {
  StatusOr<int> id = ParseId(id_text);
  if (!id.ok()) return Fail(id.status().message());
  StatusOr<ServoReply> r = bus.Ping(*id);
  if (!r.ok()) return Fail(r.status().message());
  std::printf("servo %d answers: %s%s\n", *id, Describe(bus, *id).c_str(),
              AlarmNote(r->error_bits).c_str());
  return 0;
}

// read ID FIELD|all, write ID FIELD VALUE
int ReadWriteCommand(Bus& bus, const std::vector<std::string_view>& args) {
  const bool read = args[0] == "read";
  StatusOr<int> id = ParseId(args[1]);
  if (!id.ok()) return Fail(id.status().message());
  if (read && args[2] == "all") {
    int rc = 0;
    for (const ax18a::Field& f : ax18a::ControlTable()) rc |= PrintField(bus, *id, f);
    return rc;
  }
  const ax18a::Field* f = ax18a::FindField(args[2]);
  if (f == nullptr) {
    return Fail("unknown field '" + std::string(args[2]) + "'; `dxl fields` lists them");
  }
  if (read) return PrintField(bus, *id, *f);
  StatusOr<int> value = ax18a::ParseValue(*f, args[3]);
  if (!value.ok()) return Fail(value.status().message());
  return SetField(bus, *id, *f, *value);
}

// monitor ID... [--period-ms MS] [--count N]
int MonitorCommand(Bus& bus, const std::vector<std::string_view>& args) {
  std::vector<int> ids;
  int period_ms = 100, count = 0;
  for (std::size_t i = 1; i < args.size(); ++i) {
    if (args[i] == "--period-ms" && i + 1 < args.size()) {
      if (!ParseInt(args[++i], period_ms) || period_ms < 0) return Usage();
    } else if (args[i] == "--count" && i + 1 < args.size()) {
      if (!ParseInt(args[++i], count) || count < 0) return Usage();
    } else {
      StatusOr<int> id = ParseId(args[i]);
      if (!id.ok()) return Fail(id.status().message());
      ids.push_back(*id);
    }
  }
  if (ids.empty()) return Usage();
  return Monitor(bus, ids, period_ms, count);
}

// The command args[0] on an open bus; the usage for an unknown one or a wrong argument count.
int RunCommand(Bus& bus, const std::vector<std::string_view>& args) {
  const std::string_view cmd = args[0];
  if (cmd == "scan") return ScanCommand(bus, args);
  if (cmd == "ping" && args.size() == 2) return PingCommand(bus, args[1]);
  if ((cmd == "read" && args.size() == 3) || (cmd == "write" && args.size() == 4)) {
    return ReadWriteCommand(bus, args);
  }
  if (cmd == "set-id" && args.size() == 3) {
    StatusOr<int> old_id = ParseId(args[1]), new_id = ParseId(args[2]);
    if (!old_id.ok()) return Fail(old_id.status().message());
    if (!new_id.ok()) return Fail(new_id.status().message());
    return SetId(bus, *old_id, *new_id);
  }
  if (cmd == "led" && args.size() == 3 && (args[2] == "on" || args[2] == "off")) {
    StatusOr<int> id = ParseId(args[1]);
    if (!id.ok()) return Fail(id.status().message());
    return SetField(bus, *id, *ax18a::FindField("led"), args[2] == "on" ? 1 : 0);
  }
  if (cmd == "monitor" && args.size() >= 2) return MonitorCommand(bus, args);
  return Usage();
}

}  // namespace

int main(int argc, char** argv) {
  StatusOr<Flags> parsed = ParseFlags(argc, argv);
  if (!parsed.ok()) {
    std::fputs(parsed.status().message().c_str(), stderr);
    return 2;
  }
  Flags& f = *parsed;
  if (f.args[0] == "fields") return ListFields();

  StatusOr<std::unique_ptr<armplan::serial::Port>> port =
      armplan::serial::Port::Open(f.port_path, f.baud);
  if (!port.ok()) return Fail(port.status().message());
  if (std::string w = (*port)->LatencyWarning(); !w.empty())
    std::fprintf(stderr, "%s\n", w.c_str());
  Bus bus(std::move(*port), f.options);
  return RunCommand(bus, f.args);
}
