// armplan-dxl-emulator: a virtual AX-18A bus on a pseudo-terminal, for any Protocol 1.0 client.
//
//   armplan-dxl-emulator --link /tmp/dxl [--ids 1-7] [--baud-timing] [--baud 1000000]
//                        [--gripper-object-ticks 560 [--gripper-id 7] [--gripper-closes-up]]
//   dxl --port /tmp/dxl scan
#include <signal.h>

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "drivers/dynamixel/emulator.h"
#include "drivers/dynamixel/protocol1.h"

namespace {

using armplan::StatusOr;

bool ParseInt(std::string_view s, int& out) {
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && end == s.data() + s.size();
}

// "1-7", "1,2,5" or "1-3,7".
StatusOr<std::vector<int>> ParseIds(std::string_view text) {
  std::vector<int> ids;
  while (!text.empty()) {
    const std::size_t comma = text.find(',');
    const std::string_view part = text.substr(0, comma);
    const std::size_t dash = part.find('-');
    int first = 0, last = 0;
    if (dash == std::string_view::npos ? !ParseInt(part, first)
                                       : !ParseInt(part.substr(0, dash), first) ||
                                             !ParseInt(part.substr(dash + 1), last)) {
      return armplan::InvalidArgumentError("--ids: expected e.g. 1-7 or 1,2,5, got '" +
                                           std::string(part) + "'");
    }
    if (dash == std::string_view::npos) last = first;
    if (first < 0 || last > armplan::dynamixel::kMaxId || first > last) {
      return armplan::InvalidArgumentError("--ids: expected IDs in 0..253 with first <= last, got '" +
                                           std::string(part) + "'");
    }
    for (int id = first; id <= last; ++id) ids.push_back(id);
    text = comma == std::string_view::npos ? std::string_view() : text.substr(comma + 1);
  }
  return ids;
}

constexpr char kUsage[] =
    "usage: armplan-dxl-emulator --link PATH [--ids 1-7] [--baud-timing] "
    "[--baud BPS] [--return-delay CODE]\n"
    "       [--gripper-object-ticks N [--gripper-id ID] [--gripper-closes-up]]\n"
    "  Serves emulated AX-18A servos on a pseudo-terminal; PATH becomes a symlink to "
    "it.\n"
    "  --gripper-object-ticks N: an object between the fingers: closing the gripper "
    "servo\n"
    "    (ID 7 unless --gripper-id) past N ticks meets a spring that stalls it; it "
    "closes\n"
    "    toward lower ticks unless --gripper-closes-up.\n"
    "  Stops on SIGINT or SIGTERM.\n";

// What the command line asks for.
struct Flags {
  armplan::dynamixel::EmulatorOptions options;
  std::string link;
  int object_ticks = -1, gripper_id = 7;  // object_ticks < 0: no object in the gripper
  bool closes_up = false;
};

// A malformed command line; its text (printed as is) is the usage.
armplan::Status UsageError() { return armplan::InvalidArgumentError(kUsage); }

// One flag and its value (argv[*i + 1], consumed).
armplan::Status ParseFlag(int argc, char** argv, int* i, Flags* f) {
  const std::string_view arg = argv[*i];
  const bool has_value = *i + 1 < argc;
  armplan::dynamixel::EmulatorOptions& o = f->options;
  if (arg == "--link" && has_value) {
    f->link = argv[++*i];
  } else if (arg == "--ids" && has_value) {
    StatusOr<std::vector<int>> ids = ParseIds(argv[++*i]);
    if (!ids.ok()) return armplan::InvalidArgumentError(ids.status().message() + "\n");
    o.ids = *ids;
  } else if (arg == "--baud-timing") {
    o.baud_timing = true;
  } else if (arg == "--baud" && has_value) {
    if (!ParseInt(argv[++*i], o.baud_bps) || o.baud_bps <= 0) return UsageError();
  } else if (arg == "--return-delay" && has_value) {
    if (!ParseInt(argv[++*i], o.return_delay_code) || o.return_delay_code < 0 ||
        o.return_delay_code > 254) {
      return UsageError();
    }
  } else if (arg == "--gripper-object-ticks" && has_value) {
    if (!ParseInt(argv[++*i], f->object_ticks) || f->object_ticks < 0 || f->object_ticks > 1023) {
      return UsageError();
    }
  } else if (arg == "--gripper-id" && has_value) {
    if (!ParseInt(argv[++*i], f->gripper_id)) return UsageError();
  } else if (arg == "--gripper-closes-up") {
    f->closes_up = true;
  } else {
    return UsageError();
  }
  return armplan::OkStatus();
}

StatusOr<Flags> ParseFlags(int argc, char** argv) {
  Flags f;
  for (int i = 1; i < argc; ++i) RETURN_IF_ERROR(ParseFlag(argc, argv, &i, &f));
  if (f.link.empty()) return UsageError();
  return f;
}

// An object between the gripper's fingers: a spring the closing servo meets at object_ticks.
armplan::Status AddGripperObject(armplan::dynamixel::Emulator& emulator, const Flags& f) {
  // A stiff object: 5 % of stall torque per tick of squeeze, so the servo stalls ~20 ticks in.
  constexpr double kStiffnessPerTick = 0.05;
  const double contact = f.object_ticks;
  const bool closes_up = f.closes_up;
  const double sign = closes_up ? -1.0 : 1.0;  // the object pushes back toward open
  return emulator.WithPlant(f.gripper_id, [&](armplan::dynamixel::Plant& p) {
    auto* plant = dynamic_cast<armplan::dynamixel::FirstOrderPlant*>(&p);
    if (plant == nullptr) return;
    plant->SetExternalTorque([=](double ticks) {
      const double squeeze = closes_up ? ticks - contact : contact - ticks;
      return squeeze > 0 ? sign * std::min(1.0, kStiffnessPerTick * squeeze) : 0.0;
    });
  });
}

int Fail(const std::string& message) {
  std::fprintf(stderr, "armplan-dxl-emulator: %s\n", message.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  StatusOr<Flags> parsed = ParseFlags(argc, argv);
  if (!parsed.ok()) {
    std::fputs(parsed.status().message().c_str(), stderr);
    return 2;
  }
  const Flags& f = *parsed;

  // Block the stop signals before any thread starts, then wait for one of them.
  sigset_t stop;
  sigemptyset(&stop);
  sigaddset(&stop, SIGINT);
  sigaddset(&stop, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop, nullptr);

  StatusOr<std::unique_ptr<armplan::dynamixel::Emulator>> emulator =
      armplan::dynamixel::Emulator::Start(f.options);
  if (!emulator.ok()) return Fail(emulator.status().message());
  if (f.object_ticks >= 0) {
    if (armplan::Status s = AddGripperObject(**emulator, f); !s.ok()) {
      return Fail("--gripper-id: " + s.message());
    }
  }
  if (armplan::Status s = (*emulator)->Link(f.link); !s.ok()) return Fail(s.message());
  std::printf("armplan-dxl-emulator: %zu AX-18A servos on %s (linked from %s)%s\n",
              f.options.ids.size(), (*emulator)->slave_path().c_str(), f.link.c_str(),
              f.options.baud_timing ? ", byte timing on" : "");
  std::fflush(stdout);
  int signal_number = 0;
  sigwait(&stop, &signal_number);
  std::printf("armplan-dxl-emulator: %s, stopping\n", strsignal(signal_number));
  return 0;
}
