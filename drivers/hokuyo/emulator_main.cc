// armplan-lidar-emulator: a virtual UTM-30LX on a pty for any SCIP 2.0 client.
//
//   armplan-lidar-emulator --link /tmp/lidar --scene config/scenes/default.yaml
#include <csignal>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>

#include "drivers/hokuyo/emulator.h"

namespace {

int Usage(const char* argv0) {
  std::fprintf(stderr, "usage: %s --link PATH --scene FILE\n", argv0);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string link, scene_path;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if ((arg == "--link" || arg == "--scene") && i + 1 < argc) {
      (arg == "--link" ? link : scene_path) = argv[++i];
    } else if (arg == "--help" || arg == "-h") {
      Usage(argv[0]);
      return 0;
    } else {
      std::fprintf(stderr, "unknown argument: %s\n", arg.c_str());
      return Usage(argv[0]);
    }
  }
  if (link.empty() || scene_path.empty()) return Usage(argv[0]);

  armplan::StatusOr<armplan::hokuyo::SceneFile> scene = armplan::hokuyo::LoadSceneFile(scene_path);
  if (!scene.ok()) {
    std::fprintf(stderr, "%s\n", scene.status().ToString().c_str());
    return 1;
  }
  // Block the stop signals here so sigwait receives them (the serving thread inherits the mask).
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  auto emulator = armplan::hokuyo::Emulator::Start(
      {.link_path = link, .sensor = {}},
      std::make_unique<armplan::hokuyo::AnalyticSceneSource>(scene->scene, scene->noise));
  if (!emulator.ok()) {
    std::fprintf(stderr, "%s\n", emulator.status().ToString().c_str());
    return 1;
  }
  std::printf("UTM-30LX emulator on %s (link %s), scene %s; SIGINT/SIGTERM stops\n",
              (*emulator)->device_path().c_str(), link.c_str(), scene_path.c_str());
  std::fflush(stdout);
  int sig = 0;
  sigwait(&stop_signals, &sig);
  (*emulator)->Stop();
  std::printf("stopped by signal %d after %llu scans\n", sig,
              static_cast<unsigned long long>((*emulator)->scans_sent()));
  return 0;
}
