// armplan-twin: the MuJoCo twin with its two emulated devices on ptys, for any client.
//
//   armplan-twin --config config/crustcrawler_ax18a.yaml --scene config/scenes/default.yaml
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

#include "drivers/twin/sim_world.h"
#include "planner/model/arm_config.h"

namespace {

using armplan::twin::SimTruth;
using armplan::twin::SimWorld;

int Usage(const char* argv0, int code) {
  std::fprintf(code ? stderr : stdout,
               "usage: %s --config FILE --scene FILE --servo-link PATH --lidar-link PATH\n"
               "          [--realtime | --fast [--speed K]] [--seed N]\n"
               "          [--truth FILE [--truth-period S]] [--duration S]\n"
               "  --realtime      simulated time follows the wall clock (default)\n"
               "  --fast          step as fast as the machine can (or K x real time with --speed)\n"
               "  --seed N        LIDAR noise seed (default: the scene file's)\n"
               "  --truth FILE    JSON lines: object poses and joints every S s (0.1), and events\n"
               "  --duration S    exit after S simulated seconds (default: until SIGINT/SIGTERM)\n",
               argv0);
  return code;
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

}  // namespace

int main(int argc, char** argv) {
  std::string config, scene_path, servo_link, lidar_link, truth_path;
  double speed = 1.0, truth_period_s = 0.1, duration_s = 0;
  bool fast = false, have_seed = false;
  unsigned long long seed = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    const char* v = nullptr;
    if (arg == "--help" || arg == "-h") return Usage(argv[0], 0);
    if (arg == "--realtime") {
      fast = false;
    } else if (arg == "--fast") {
      fast = true;
    } else if ((arg == "--config" || arg == "--scene" || arg == "--servo-link" ||
                arg == "--lidar-link" || arg == "--truth") &&
               (v = value())) {
      (arg == "--config"       ? config
       : arg == "--scene"      ? scene_path
       : arg == "--servo-link" ? servo_link
       : arg == "--lidar-link" ? lidar_link
                               : truth_path) = v;
    } else if ((arg == "--speed" || arg == "--truth-period" || arg == "--duration") &&
               (v = value())) {
      char* end = nullptr;
      const double x = std::strtod(v, &end);
      if (*end || !(x > 0) || !std::isfinite(x)) {
        std::fprintf(stderr, "%s: expected a positive number, got '%s'\n", arg.c_str(), v);
        return 2;
      }
      (arg == "--speed" ? speed : arg == "--truth-period" ? truth_period_s : duration_s) = x;
    } else if (arg == "--seed" && (v = value())) {
      char* end = nullptr;
      seed = std::strtoull(v, &end, 10);
      if (*end || !*v) {
        std::fprintf(stderr, "--seed: expected a non-negative integer, got '%s'\n", v);
        return 2;
      }
      have_seed = true;
    } else {
      std::fprintf(stderr, "unknown or incomplete argument: %s\n", arg.c_str());
      return Usage(argv[0], 2);
    }
  }
  if (config.empty() || scene_path.empty() || servo_link.empty() || lidar_link.empty()) {
    return Usage(argv[0], 2);
  }
  armplan::StatusOr<armplan::ArmModel> model = armplan::LoadArmModel(config);
  if (!model.ok()) {
    std::fprintf(stderr, "%s\n", model.status().ToString().c_str());
    return 1;
  }
  armplan::StatusOr<armplan::hokuyo::SceneFile> scene = armplan::hokuyo::LoadSceneFile(scene_path);
  if (!scene.ok()) {
    std::fprintf(stderr, "%s\n", scene.status().ToString().c_str());
    return 1;
  }
  if (have_seed) scene->noise.seed = seed;
  std::ofstream truth;
  if (!truth_path.empty()) {
    truth.open(truth_path);
    if (!truth) {
      std::fprintf(stderr, "--truth %s: cannot open for writing\n", truth_path.c_str());
      return 1;
    }
  }

  // Block the stop signals in every thread; the main loop collects them.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  const double factor = fast ? (speed != 1.0 ? speed : 0.0) : 1.0;
  // Standalone the arm powers up limp, as the emulator's control table says (docs/TWIN.md).
  auto started = SimWorld::Start(*model, *scene,
                                 {.speed_factor = factor,
                                  .twin = {},
                                  .hold_neutral_at_start = false,
                                  .servo_link = servo_link,
                                  .lidar_link = lidar_link});
  if (!started.ok()) {
    std::fprintf(stderr, "%s\n", started.status().ToString().c_str());
    return 1;
  }
  std::unique_ptr<SimWorld> world = std::move(*started);
  std::printf(
      "armplan-twin: servo bus %s (link %s), LIDAR %s (link %s), %s; SIGINT/SIGTERM stops\n",
      world->servo_path().c_str(), servo_link.c_str(), world->lidar_path().c_str(),
      lidar_link.c_str(),
      factor == 1.0 ? "real time"
      : factor == 0 ? "as fast as possible"
                    : "k x real time");
  std::fflush(stdout);

  double next_truth_s = 0;
  std::uint64_t cursor = 0;  // events already written
  double now_s = 0;
  const timespec poll{0, 10'000'000};  // 10 ms
  while (true) {
    const int sig = sigtimedwait(&stop_signals, nullptr, &poll);
    if (sig == SIGINT || sig == SIGTERM) break;
    const SimTruth t = world->Truth(cursor);
    cursor = t.last_seq;
    now_s = t.time_s;
    if (truth.is_open()) {
      for (const armplan::twin::SimEvent& s : t.events) {
        const armplan::twin::TwinEvent& e = s.event;
        char buf[96];
        std::snprintf(buf, sizeof buf, "{\"t_s\":%.4f,\"type\":\"event\",\"event\":", e.time_s);
        truth << buf << Json(armplan::twin::EventKindName(e.kind))
              << ",\"object\":" << Json(e.object) << ",\"detail\":" << Json(e.detail) << "}\n";
      }
      if (now_s >= next_truth_s) {
        WriteState(truth, t);
        next_truth_s = now_s + truth_period_s;
      }
      truth.flush();
    }
    if (duration_s > 0 && now_s >= duration_s) break;
  }
  world.reset();  // the runner first, then the devices (their links go with them)
  std::printf("armplan-twin: stopped at %.3f s simulated\n", now_s);
  return 0;
}
