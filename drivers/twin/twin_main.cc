// armplan-twin: the MuJoCo twin with its two emulated devices on ptys, for any client.
//
//   armplan-twin --config config/crustcrawler_ax18a.yaml --scene config/scenes/default.yaml
//       (--arm FILE is the same as --config: the twin's "true" arm, its physics and servo maps)
//       --servo-link /tmp/arm --lidar-link /tmp/lidar [--realtime | --fast [--speed K]]
//       [--seed N] [--truth FILE [--truth-period S]] [--duration S]
//
// Ground truth and events go to --truth as JSON lines (docs/TWIN.md).
#include <time.h>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "common/str_format.h"
#include "drivers/twin/sim_world.h"
#include "planner/model/arm_config.h"

namespace {

using armplan::twin::SimTruth;
using armplan::twin::SimWorld;

// The usage text (no final newline: every printer adds one).
std::string UsageText(const char* argv0) {
  return armplan::StrFormat(
      "usage: %s --config|--arm FILE --scene FILE --servo-link PATH --lidar-link PATH\n"
      "          [--realtime | --fast [--speed K]] [--seed N]\n"
      "          [--truth FILE [--truth-period S]] [--duration S]\n"
      "  --arm FILE      the twin's (true) arm config; the same as --config\n"
      "  --realtime      simulated time follows the wall clock (default)\n"
      "  --fast          step as fast as the machine can (or K x real time with --speed)\n"
      "  --seed N        LIDAR noise seed (default: the scene file's)\n"
      "  --truth FILE    JSON lines: object poses and joints every S s (0.1), and events\n"
      "  --duration S    exit after S simulated seconds (default: until SIGINT/SIGTERM)",
      argv0);
}

int Fail(const std::string& text, int code) {
  std::fprintf(stderr, "%s\n", text.c_str());
  return code;
}

// What the command line asks for.
struct Flags {
  std::string config, scene_path, servo_link, lidar_link, truth_path;
  double speed = 1.0, truth_period_s = 0.1, duration_s = 0;
  bool fast = false, have_seed = false;
  unsigned long long seed = 0;
  bool help = false;
};

// A flag error whose text ends with the usage (prefix: the line before it, or "").
armplan::Status UsageError(const char* argv0, const std::string& prefix) {
  return armplan::InvalidArgumentError(prefix + UsageText(argv0));
}

armplan::StatusOr<double> ParsePositive(const std::string& flag, const char* v) {
  char* end = nullptr;
  const double x = std::strtod(v, &end);
  if (*end || !(x > 0) || !std::isfinite(x)) {
    return armplan::InvalidArgumentError(
        armplan::StrFormat("%s: expected a positive number, got '%s'", flag.c_str(), v));
  }
  return x;
}

armplan::StatusOr<unsigned long long> ParseSeed(const char* v) {
  char* end = nullptr;
  const unsigned long long seed = std::strtoull(v, &end, 10);
  if (*end || !*v) {
    return armplan::InvalidArgumentError(
        armplan::StrFormat("--seed: expected a non-negative integer, got '%s'", v));
  }
  return seed;
}

// One flag and its value (argv[*i + 1], consumed); false when arg is no flag of ours or its
// value is missing.
armplan::StatusOr<bool> ParseFlag(const std::string& arg, int argc, char** argv, int* i, Flags* f) {
  auto value = [&]() -> const char* { return *i + 1 < argc ? argv[++*i] : nullptr; };
  const char* v = nullptr;
  if (arg == "--help" || arg == "-h") {
    f->help = true;
  } else if (arg == "--realtime") {
    f->fast = false;
  } else if (arg == "--fast") {
    f->fast = true;
  } else if ((arg == "--config" || arg == "--arm" || arg == "--scene" || arg == "--servo-link" ||
              arg == "--lidar-link" || arg == "--truth") &&
             (v = value())) {
    (arg == "--config" || arg == "--arm" ? f->config
     : arg == "--scene"      ? f->scene_path
     : arg == "--servo-link" ? f->servo_link
     : arg == "--lidar-link" ? f->lidar_link
                             : f->truth_path) = v;
  } else if ((arg == "--speed" || arg == "--truth-period" || arg == "--duration") &&
             (v = value())) {
    ASSIGN_OR_RETURN(const double x, ParsePositive(arg, v));
    (arg == "--speed" ? f->speed : arg == "--truth-period" ? f->truth_period_s : f->duration_s) = x;
  } else if (arg == "--seed" && (v = value())) {
    ASSIGN_OR_RETURN(f->seed, ParseSeed(v));
    f->have_seed = true;
  } else {
    return false;
  }
  return true;
}

// The flags in order; --help ends the parse (the flags after it are not read).
armplan::StatusOr<Flags> ParseFlags(int argc, char** argv) {
  Flags f;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    ASSIGN_OR_RETURN(const bool known, ParseFlag(arg, argc, argv, &i, &f));
    if (!known) return UsageError(argv[0], "unknown or incomplete argument: " + arg + "\n");
    if (f.help) return f;
  }
  if (f.config.empty() || f.scene_path.empty() || f.servo_link.empty() || f.lidar_link.empty()) {
    return UsageError(argv[0], "");
  }
  return f;
}

std::string Json(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

void WriteState(std::ofstream& out, const SimTruth& t) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "{\"t_s\":%.4f,\"type\":\"state\",\"joints_rad\":[", t.time_s);
  out << buf;
  for (std::size_t j = 0; j < t.joints_rad.size(); ++j) {
    std::snprintf(buf, sizeof buf, "%s%.6f", j ? "," : "", t.joints_rad[j]);
    out << buf;
  }
  out << "],\"objects\":[";
  bool first = true;
  for (const armplan::twin::ObjectState& o : t.objects) {
    if (o.is_static) continue;
    std::snprintf(buf, sizeof buf,
                  "%s{\"name\":%s,\"x_m\":%.5f,\"y_m\":%.5f,\"z_m\":%.5f,\"qw\":%.6f,\"qx\":%.6f,"
                  "\"qy\":%.6f,\"qz\":%.6f,\"tilt_rad\":%.5f,\"grasped\":%s,\"tipped\":%s}",
                  first ? "" : ",", Json(o.name).c_str(), o.position_m.x(), o.position_m.y(),
                  o.position_m.z(), o.orientation.w(), o.orientation.x(), o.orientation.y(),
                  o.orientation.z(), o.tilt_rad, o.grasped ? "true" : "false",
                  o.tipped ? "true" : "false");
    out << buf;
    first = false;
  }
  out << "]}\n";
}

// Blocks the stop signals in every thread (call before any starts); the main loop collects them.
sigset_t BlockStopSignals() {
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  return stop_signals;
}

// The world on its links, and a line on stdout that says where its devices are.
armplan::StatusOr<std::unique_ptr<SimWorld>> StartWorld(const armplan::ArmModel& model,
                                                        const armplan::hokuyo::SceneFile& scene,
                                                        const Flags& f) {
  const double factor = f.fast ? (f.speed != 1.0 ? f.speed : 0.0) : 1.0;
  // Standalone the arm powers up limp, as the emulator's control table says (docs/TWIN.md).
  ASSIGN_OR_RETURN(std::unique_ptr<SimWorld> world, SimWorld::Start(model, scene,
                                                                    {.speed_factor = factor,
                                                                     .twin = {},
                                                                     .hold_neutral_at_start = false,
                                                                     .servo_link = f.servo_link,
                                                                     .lidar_link = f.lidar_link}));
  std::printf(
      "armplan-twin: servo bus %s (link %s), LIDAR %s (link %s), %s; SIGINT/SIGTERM stops\n",
      world->servo_path().c_str(), f.servo_link.c_str(), world->lidar_path().c_str(),
      f.lidar_link.c_str(),
      factor == 1.0 ? "real time"
      : factor == 0 ? "as fast as possible"
                    : "k x real time");
  std::fflush(stdout);
  return world;
}

void WriteEvents(std::ofstream& out, const std::vector<armplan::twin::SimEvent>& events) {
  for (const armplan::twin::SimEvent& s : events) {
    const armplan::twin::TwinEvent& e = s.event;
    out << armplan::StrFormat("{\"t_s\":%.4f,\"type\":\"event\",\"event\":", e.time_s)
        << Json(armplan::twin::EventKindName(e.kind)) << ",\"object\":" << Json(e.object)
        << ",\"detail\":" << Json(e.detail) << "}\n";
  }
}

// Polls the world every 10 ms, writing --truth, until a stop signal or --duration; the
// simulated time it stopped at [s].
double Run(SimWorld& world, const sigset_t& stop_signals, const Flags& f, std::ofstream& truth) {
  double next_truth_s = 0;
  std::uint64_t cursor = 0;  // events already written
  double now_s = 0;
  const timespec poll{0, 10'000'000};  // 10 ms
  while (true) {
    const int sig = sigtimedwait(&stop_signals, nullptr, &poll);
    if (sig == SIGINT || sig == SIGTERM) break;
    const SimTruth t = world.Truth(cursor);
    cursor = t.last_seq;
    now_s = t.time_s;
    if (truth.is_open()) {
      WriteEvents(truth, t.events);
      if (now_s >= next_truth_s) {
        WriteState(truth, t);
        next_truth_s = now_s + f.truth_period_s;
      }
      truth.flush();
    }
    if (f.duration_s > 0 && now_s >= f.duration_s) break;
  }
  return now_s;
}

}  // namespace

int main(int argc, char** argv) {
  armplan::StatusOr<Flags> parsed = ParseFlags(argc, argv);
  if (!parsed.ok()) return Fail(parsed.status().message(), 2);
  const Flags& f = *parsed;
  if (f.help) {
    std::printf("%s\n", UsageText(argv[0]).c_str());
    return 0;
  }
  armplan::StatusOr<armplan::ArmModel> model = armplan::LoadArmModel(f.config);
  if (!model.ok()) return Fail(model.status().ToString(), 1);
  armplan::StatusOr<armplan::hokuyo::SceneFile> scene =
      armplan::hokuyo::LoadSceneFile(f.scene_path);
  if (!scene.ok()) return Fail(scene.status().ToString(), 1);
  if (f.have_seed) scene->noise.seed = f.seed;
  std::ofstream truth;
  if (!f.truth_path.empty()) {
    truth.open(f.truth_path);
    if (!truth) return Fail("--truth " + f.truth_path + ": cannot open for writing", 1);
  }

  const sigset_t stop_signals = BlockStopSignals();
  armplan::StatusOr<std::unique_ptr<SimWorld>> world = StartWorld(*model, *scene, f);
  if (!world.ok()) return Fail(world.status().ToString(), 1);
  const double now_s = Run(**world, stop_signals, f, truth);
  world->reset();  // the runner first, then the devices (their links go with them)
  std::printf("armplan-twin: stopped at %.3f s simulated\n", now_s);
  return 0;
}
