// armplan-server: the arm planner-and-control service.
//
//   armplan-server --config config/crustcrawler_ax18a.yaml [--listen 127.0.0.1:50051]
//                  [--servo-port /dev/ttyUSB0 --lidar-port /dev/ttyACM0]
//   ARMPLAN_AUTH_TOKEN=... armplan-server --config ... --listen 0.0.0.0:50051 --tls-cert c.pem --tls-key k.pem
//   armplan-server --config config/crustcrawler_ax18a.yaml --sim [--scene FILE] [--sim-speed K]
//
// --sim starts the MuJoCo twin in-process and connects the real drivers to its emulators' ptys,
// exactly as --servo-port and --lidar-port would (docs/TWIN.md, docs/GRAB.md).
//
// Prints "armplan-server: listening on HOST:PORT" on stdout once it serves (port 0 picks a free
// port); stops cleanly on SIGINT or SIGTERM.
#include <sys/stat.h>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <memory>
#include <string>
#include <thread>

#include "drivers/twin/sim_world.h"
#include "planner/kinematics/arm_kinematics.h"
#include "planner/model/arm_config.h"
#include "server/rpc/auth.h"
#include "server/rpc/server.h"

namespace {

constexpr const char* kUsage =
    "usage: armplan-server --config FILE [--listen HOST:PORT] [--lidar-port PATH]\n"
    "                      [--servo-port PATH] [--bus-config FILE]\n"
    "                      [--stop-mode hold|disable-torque] [--max-tracking-error-rad R]\n"
    "                      [--max-... N] [--auth-token-file PATH]\n"
    "                      [--tls-cert PEM --tls-key PEM [--tls-client-ca PEM]]\n"
    "                      [--sim [--scene FILE] [--sim-speed K]]\n"
    "  --config FILE       arm config (YAML), e.g. config/crustcrawler_ax18a.yaml\n"
    "  --listen HOST:PORT  address to serve on (default 127.0.0.1:50051; port 0 = any); other\n"
    "                      than loopback only with TLS or a token\n"
    "  --auth-token-file PATH  bearer token every ArmPlanner call but Stop must carry (or the\n"
    "                      environment variable ARMPLAN_AUTH_TOKEN; not both)\n"
    "  --tls-cert PEM --tls-key PEM  serve TLS with this certificate chain and key\n"
    "  --tls-client-ca PEM require client certificates signed by this CA (mutual TLS)\n"
    "  --lidar-port PATH   Hokuyo SCIP 2.0 sensor for DetectTargets without a scan\n"
    "  --servo-port PATH   Dynamixel bus (USB2Dynamixel or an emulator link) for Grab, Home, ...\n"
    "  --bus-config FILE   bus settings, e.g. config/dynamixel_bus.yaml (default: built-in)\n"
    "  --stop-mode MODE    what Stop does without a mode: hold (default) or disable-torque\n"
    "  --max-tracking-error-rad R  a joint this far behind its command aborts the motion (0.25)\n"
    "Limits (docs/API.md; beyond them a call fails with a status naming the limit):\n"
    "  --max-request-bytes N     largest request message (default 16777216)\n"
    "  --max-scene-objects N     cylinders, and boxes, per scene (default 256)\n"
    "  --max-scan-rays N         rays in a request's scan (default 100000)\n"
    "  --max-planning-time S     largest PlanMotion time_budget_s (default 60)\n"
    "  --max-concurrent-plans N  PlanMotion calls at once (default 2); more: RESOURCE_EXHAUSTED\n"
    "  --max-streams N           streaming calls open at once (default 8); more: RESOURCE_EXHAUSTED\n"
    "  --sim               the MuJoCo twin in-process as the servos and the LIDAR (not with\n"
    "                      --servo-port or --lidar-port); GetSimTruth and InjectSimFault work\n"
    "  --scene FILE        the twin's scene (default config/scenes/sim_default.yaml)\n"
    "  --sim-speed K       simulated seconds per wall second (default 1 = real time)\n"
    "                      (sim mode's default --bus-config: config/dynamixel_bus_sim.yaml)\n";

int Fail(const std::string& message, int code = 2) {
  std::cerr << "armplan-server: " << message << "\n";
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  std::string config_path, listen = "127.0.0.1:50051", lidar_port;
  armplan::rpc::ServiceLimits limits;
  armplan::rpc::MotionOptions motion;
  std::string token_file, tls_cert, tls_key, tls_client_ca;
  bool sim = false;
  std::string scene_path;
  double sim_speed = 1.0;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    if (arg == "--config") {
      const char* v = value();
      if (!v) return Fail("--config: expected a file name\n" + std::string(kUsage));
      config_path = v;
    } else if (arg == "--listen") {
      const char* v = value();
      if (!v) return Fail("--listen: expected HOST:PORT\n" + std::string(kUsage));
      listen = v;
    } else if (arg == "--lidar-port") {
      const char* v = value();
      if (!v) return Fail("--lidar-port: expected a device path\n" + std::string(kUsage));
      lidar_port = v;
    } else if (arg == "--max-concurrent-plans" || arg == "--max-streams" ||
               arg == "--max-request-bytes" || arg == "--max-scene-objects" ||
               arg == "--max-scan-rays") {
      const char* v = value();
      char* end = nullptr;
      const long n = v ? std::strtol(v, &end, 10) : 0;
      if (!v || *end != '\0' || n < 1 || n > (1L << 30)) {
        return Fail(arg + ": expected a positive count, got '" + std::string(v ? v : "") + "'");
      }
      (arg == "--max-concurrent-plans" ? limits.max_concurrent_plans
       : arg == "--max-streams"        ? limits.max_streams
       : arg == "--max-request-bytes"  ? limits.max_request_bytes
       : arg == "--max-scene-objects"  ? limits.max_scene_objects
                                       : limits.max_scan_rays) = static_cast<int>(n);
    } else if (arg == "--servo-port" || arg == "--bus-config") {
      const char* v = value();
      if (!v) return Fail(arg + ": expected a path\n" + std::string(kUsage));
      (arg == "--servo-port" ? motion.servo_port : motion.bus_config_path) = v;
    } else if (arg == "--stop-mode") {
      const char* v = value();
      auto mode = armplan::rpc::ParseStopMode(v ? v : "");
      if (!mode.ok()) return Fail("--stop-mode: " + mode.status().message());
      motion.stop_mode = *mode;
    } else if (arg == "--max-tracking-error-rad") {
      const char* v = value();
      char* end = nullptr;
      const double r = v ? std::strtod(v, &end) : 0;
      if (!v || *end != '\0' || !(r > 0 && r <= 3.14)) {
        return Fail("--max-tracking-error-rad: expected (0, 3.14] rad, got '" +
                    std::string(v ? v : "") + "'");
      }
      motion.max_tracking_error_rad = r;
    } else if (arg == "--max-planning-time") {
      const char* v = value();
      char* end = nullptr;
      const double t_s = v ? std::strtod(v, &end) : 0;
      if (!v || *end != '\0') {
        return Fail(arg + ": expected seconds, got '" + std::string(v ? v : "") + "'");
      }
      limits.max_planning_time_s = t_s;
    } else if (arg == "--auth-token-file" || arg == "--tls-cert" || arg == "--tls-key" ||
               arg == "--tls-client-ca") {
      const char* v = value();
      if (!v) return Fail(arg + ": expected a file name\n" + std::string(kUsage));
      (arg == "--auth-token-file" ? token_file
       : arg == "--tls-cert"      ? tls_cert
       : arg == "--tls-key"       ? tls_key
                                  : tls_client_ca) = v;
    } else if (arg == "--sim") {
      sim = true;
    } else if (arg == "--scene") {
      const char* v = value();
      if (!v) return Fail("--scene: expected a scene file\n" + std::string(kUsage));
      scene_path = v;
    } else if (arg == "--sim-speed") {
      const char* v = value();
      char* end = nullptr;
      const double k = v ? std::strtod(v, &end) : 0;
      if (!v || *end != '\0' || !(k > 0 && k <= 100)) {
        return Fail("--sim-speed: expected a factor in (0, 100], got '" +
                    std::string(v ? v : "") + "'");
      }
      sim_speed = k;
    } else if (arg == "--help" || arg == "-h") {
      std::cout << kUsage;
      return 0;
    } else {
      return Fail("unknown argument '" + arg + "'\n" + kUsage);
    }
  }
  if (config_path.empty()) return Fail("--config is required\n" + std::string(kUsage));

  // The token: from a file (preferred: it stays out of the process table and the environment of
  // children) or ARMPLAN_AUTH_TOKEN. Its value is never printed.
  std::string token;
  const char* env_token = std::getenv("ARMPLAN_AUTH_TOKEN");
  if (env_token && *env_token && !token_file.empty()) {
    return Fail("token: expected --auth-token-file or ARMPLAN_AUTH_TOKEN, got both");
  }
  if (!token_file.empty()) {
    armplan::StatusOr<std::string> t = armplan::rpc::ReadTokenFile(token_file);
    if (!t.ok()) return Fail(t.status().ToString());
    token = *t;
    struct stat st {};
    if (stat(token_file.c_str(), &st) == 0 && (st.st_mode & (S_IRWXG | S_IRWXO)) != 0) {
      std::fprintf(stderr, "armplan-server: warning: token file %s is readable by group or others "
                   "(chmod 600 it)\n", token_file.c_str());
    }
  } else if (env_token && *env_token) {
    if (armplan::Status s = armplan::rpc::ValidateToken(env_token, "ARMPLAN_AUTH_TOKEN");
        !s.ok()) {
      return Fail(s.ToString());
    }
    token = env_token;
  }
  if (!sim && (!scene_path.empty() || sim_speed != 1.0)) {
    return Fail("--scene and --sim-speed: expected --sim too");
  }
  if (sim && (!lidar_port.empty() || !motion.servo_port.empty())) {
    return Fail("--sim: expected no --servo-port or --lidar-port (the twin provides both)");
  }

  armplan::StatusOr<armplan::ArmModel> model = armplan::LoadArmModel(config_path);
  if (!model.ok()) return Fail(model.status().ToString());

  // Sim mode: the twin's emulators are ptys; from here on the server takes the same path as
  // with real devices.
  std::shared_ptr<armplan::twin::SimWorld> world;
  if (sim) {
    if (scene_path.empty()) {
      scene_path = "config/scenes/sim_default.yaml";
      struct stat st {};
      if (stat(scene_path.c_str(), &st) != 0) {
        scene_path = std::string(ARMPLAN_SOURCE_DIR) + "/" + scene_path;  // run from elsewhere
      }
    }
    armplan::StatusOr<armplan::hokuyo::SceneFile> scene = armplan::hokuyo::LoadSceneFile(scene_path);
    if (!scene.ok()) return Fail("--scene: " + scene.status().ToString());
    armplan::twin::SimWorldOptions sim_options;
    sim_options.speed_factor = sim_speed;
    auto started = armplan::twin::SimWorld::Start(*model, *scene, sim_options);
    if (!started.ok()) return Fail("--sim: " + started.status().ToString(), 1);
    world = std::move(*started);
    if (motion.bus_config_path.empty()) {
      motion.bus_config_path = std::string(ARMPLAN_SOURCE_DIR) + "/config/dynamixel_bus_sim.yaml";
      struct stat st {};
      if (stat("config/dynamixel_bus_sim.yaml", &st) == 0) {
        motion.bus_config_path = "config/dynamixel_bus_sim.yaml";
      }
    }
    lidar_port = world->lidar_path();
    motion.servo_port = world->servo_path();
    std::fprintf(stderr, "armplan-server: sim mode, scene %s, %.3g x real time (servos %s, LIDAR %s)\n",
                 scene_path.c_str(), sim_speed, motion.servo_port.c_str(), lidar_port.c_str());
  }

  // Handle SIGINT/SIGTERM on a thread of our own: block them before gRPC starts its threads.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  auto server =
      armplan::rpc::StartServer(*model, {.listen_address = listen,
                                         .lidar_port = lidar_port,
                                         .limits = limits,
                                         .motion = motion,
                                         .auth_token = token,
                                         .tls_cert_path = tls_cert,
                                         .tls_key_path = tls_key,
                                         .tls_client_ca_path = tls_client_ca,
                                         .sim = world});
  if (!server.ok()) return Fail(server.status().ToString(), 1);

  const armplan::ArmKinematics kin(*model);
  const auto jaw = model->JawOpeningRange();
  std::fprintf(stderr,
               "armplan-server %s: config %s (arm %s, servo %s, reach %.3f m from the shoulder, "
               "jaw %.3f-%.3f m)\n",
               ARMPLAN_VERSION, config_path.c_str(), model->name.c_str(),
               model->servo.model_name.c_str(),
               kin.MaxReachFromShoulder(model->GripperReachFromJawOpening(jaw[0])), jaw[0], jaw[1]);
  if (!lidar_port.empty()) std::fprintf(stderr, "armplan-server: LIDAR on %s\n", lidar_port.c_str());
  std::fprintf(stderr, "armplan-server: %s, %s\n",
               tls_cert.empty() ? "plaintext" : tls_client_ca.empty() ? "TLS" : "mutual TLS",
               token.empty() ? "no token check" : "bearer token required (all calls but Stop)");
  const std::string host = listen.substr(0, listen.rfind(':'));
  std::printf("armplan-server: listening on %s:%d\n", host.c_str(), (*server)->port());
  std::fflush(stdout);

  int signal_number = 0;
  sigwait(&signals, &signal_number);
  std::fprintf(stderr, "armplan-server: %s received, shutting down\n", strsignal(signal_number));
  (*server)->Shutdown();
  std::fprintf(stderr, "armplan-server: stopped\n");
  return 0;
}
