// armplan-server: the arm planner-and-control service.
//
//   armplan-server --config config/crustcrawler_ax18a.yaml [--listen 127.0.0.1:50051]
//                  [--servo-port /dev/ttyUSB0 --lidar-port /dev/ttyACM0]
//   ARMPLAN_AUTH_TOKEN=... armplan-server --config ... --listen 0.0.0.0:50051 --tls-cert c.pem
//   --tls-key k.pem armplan-server --config config/crustcrawler_ax18a.yaml --sim [--scene FILE]
//   [--sim-speed K] armplan-server --config ... --record run.mcap   (flight recorder; docs/VIEW.md)
//   armplan-server --config ... --sim --http 8080        # the page: http://127.0.0.1:8080/
//
// --sim starts the MuJoCo twin in-process and connects the real drivers to its emulators' ptys,
// exactly as --servo-port and --lidar-port would (docs/TWIN.md, docs/GRAB.md).
//
// Prints "armplan-server: listening on HOST:PORT" on stdout once it serves (port 0 picks a free
// port), after "armplan-server: page on http://HOST:PORT/" with --http; stops cleanly on SIGINT
// or SIGTERM (finishing a recording's file first).
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "drivers/hokuyo/emulator.h"
#include "planner/kinematics/arm_kinematics.h"
#include "planner/model/arm_config.h"
#include "server/page/page_server.h"
#include "server/rpc/auth.h"
#include "server/rpc/server.h"
#include "server/view/foxglove_server.h"
#if ARMPLAN_WITH_TWIN
#include "drivers/twin/twin.h"
#include "server/sim/twin_sim_control.h"
#endif

namespace {

constexpr const char* kUsage =
    "usage: armplan-server --config FILE [--listen HOST:PORT] [--lidar-port PATH]\n"
    "                      [--servo-port PATH] [--bus-config FILE]\n"
    "                      [--stop-mode hold|disable-torque] [--max-tracking-error-rad R]\n"
    "                      [--max-... N] [--auth-token-file PATH]\n"
    "                      [--tls-cert PEM --tls-key PEM [--tls-client-ca PEM]]\n"
    "                      [--sim [--scene FILE] [--sim-speed K] [--sim-arm FILE]]\n"
    "                      [--foxglove HOST:PORT]\n"
    "                      [--record FILE.mcap] [--http [HOST:]PORT [--http-root DIR]]\n"
    "  --config FILE       arm config (YAML), e.g. config/crustcrawler_ax18a.yaml\n"
    "  --listen HOST:PORT  address to serve on (default 127.0.0.1:50051; port 0 = any); other\n"
    "                      than loopback only with TLS or a token\n"
    "  --auth-token-file PATH  bearer token every ArmPlanner call but Stop must carry (or the\n"
    "                      environment variable ARMPLAN_AUTH_TOKEN; not both)\n"
    "  --tls-cert PEM --tls-key PEM  serve TLS with this certificate chain and key\n"
    "  --tls-client-ca PEM require client certificates signed by this CA (mutual TLS)\n"
    "  --foxglove HOST:PORT  also serve the Foxglove WebSocket protocol (Foxglove, Lichtblick;\n"
    "                      docs/VIEW.md) here, e.g. 127.0.0.1:8765; the same token and TLS\n"
    "                      certificate as gRPC, the same rule for non-loopback addresses\n"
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
    "  --max-streams N           streaming calls open at once (default 8); more: "
    "RESOURCE_EXHAUSTED\n"
    "  --sim               the MuJoCo twin in-process as the servos and the LIDAR (not with\n"
    "                      --servo-port or --lidar-port); GetSimTruth and InjectSimFault work\n"
    "  --scene FILE        the twin's scene (default config/scenes/sim_default.yaml)\n"
    "  --sim-speed K       simulated seconds per wall second (default 1 = real time)\n"
    "  --sim-arm FILE      the twin's arm config, its physical truth (default: --config); the\n"
    "                      planner still uses --config (test bed for calibration)\n"
    "                      (sim mode's default --bus-config: config/dynamixel_bus_sim.yaml)\n"
    "  --record FILE.mcap  record every telemetry channel and every call to this MCAP file\n"
    "                      (overwritten) until the server stops (docs/VIEW.md)\n"
    "  --http [HOST:]PORT  serve the page (docs/VIEW.md) on HOST:PORT (host default 127.0.0.1;\n"
    "                      other than loopback only with a token)\n"
    "  --http-root DIR     the page's files: DIR/www and DIR/vendor (default: the install's\n"
    "                      share/armplan, else the source tree)\n";

int Fail(const std::string& message, int code = 2) {
  std::cerr << "armplan-server: " << message << "\n";
  return code;
}

// What the command line asks for.
struct Flags {
  std::string config_path, listen = "127.0.0.1:50051", lidar_port;
  armplan::rpc::ServiceLimits limits;
  armplan::rpc::MotionOptions motion;
  std::string token_file, tls_cert, tls_key, tls_client_ca;
  bool sim = false;
  std::string scene_path;
  std::string sim_arm_path;  // the twin's "true" arm; "" = the --config one
  double sim_speed = 1.0;
  std::string record_path;
  std::string http, http_root;  // the page: [HOST:]PORT, and where its files are
  std::string foxglove;         // HOST:PORT; "" = no Foxglove server
  bool help = false;
};

armplan::Status Usage(const std::string& message) {
  return armplan::InvalidArgumentError(message + "\n" + kUsage);
}

// A number flag's value: a whole count in [1, 2^30] or a real in (min, max].
armplan::StatusOr<int> ParseCount(const std::string& flag, const char* v) {
  char* end = nullptr;
  const long n = v ? std::strtol(v, &end, 10) : 0;
  if (!v || *end != '\0' || n < 1 || n > (1L << 30)) {
    return armplan::InvalidArgumentError(flag + ": expected a positive count, got '" +
                                         std::string(v ? v : "") + "'");
  }
  return static_cast<int>(n);
}
armplan::StatusOr<double> ParseReal(const std::string& flag, const char* v, double min, double max,
                                    const std::string& expected) {
  char* end = nullptr;
  const double x = v ? std::strtod(v, &end) : 0;
  if (!v || *end != '\0' || !(x > min && x <= max)) {
    return armplan::InvalidArgumentError(flag + ": expected " + expected + ", got '" +
                                         std::string(v ? v : "") + "'");
  }
  return x;
}

// One flag and its value (argv[*i + 1], consumed); false when arg is no flag of ours.
armplan::StatusOr<bool> ParseFlag(const std::string& arg, int argc, char** argv, int* i, Flags* f) {
  auto value = [&]() -> const char* { return *i + 1 < argc ? argv[++*i] : nullptr; };
  auto path = [&](std::string* out, const char* expected) -> armplan::Status {
    const char* v = value();
    if (!v) return Usage(arg + ": expected " + expected);
    *out = v;
    return armplan::OkStatus();
  };
  if (arg == "--config") {
    RETURN_IF_ERROR(path(&f->config_path, "a file name"));
  } else if (arg == "--listen") {
    RETURN_IF_ERROR(path(&f->listen, "HOST:PORT"));
  } else if (arg == "--lidar-port") {
    RETURN_IF_ERROR(path(&f->lidar_port, "a device path"));
  } else if (arg == "--servo-port") {
    RETURN_IF_ERROR(path(&f->motion.servo_port, "a path"));
  } else if (arg == "--bus-config") {
    RETURN_IF_ERROR(path(&f->motion.bus_config_path, "a path"));
  } else if (arg == "--max-concurrent-plans" || arg == "--max-streams" ||
             arg == "--max-request-bytes" || arg == "--max-scene-objects" ||
             arg == "--max-scan-rays") {
    ASSIGN_OR_RETURN(const int n, ParseCount(arg, value()));
    armplan::rpc::ServiceLimits& l = f->limits;
    (arg == "--max-concurrent-plans" ? l.max_concurrent_plans
     : arg == "--max-streams"        ? l.max_streams
     : arg == "--max-request-bytes"  ? l.max_request_bytes
     : arg == "--max-scene-objects"  ? l.max_scene_objects
                                     : l.max_scan_rays) = n;
  } else if (arg == "--stop-mode") {
    const char* v = value();
    auto mode = armplan::rpc::ParseStopMode(v ? v : "");
    if (!mode.ok()) return armplan::InvalidArgumentError("--stop-mode: " + mode.status().message());
    f->motion.stop_mode = *mode;
  } else if (arg == "--max-tracking-error-rad") {
    ASSIGN_OR_RETURN(f->motion.max_tracking_error_rad,
                     ParseReal(arg, value(), 0, 3.14, "(0, 3.14] rad"));
  } else if (arg == "--max-planning-time") {
    // Any number: ServiceLimits::Validate says what is allowed.
    ASSIGN_OR_RETURN(f->limits.max_planning_time_s,
                     ParseReal(arg, value(), -HUGE_VAL, HUGE_VAL, "seconds"));
  } else if (arg == "--auth-token-file") {
    RETURN_IF_ERROR(path(&f->token_file, "a file name"));
  } else if (arg == "--tls-cert") {
    RETURN_IF_ERROR(path(&f->tls_cert, "a file name"));
  } else if (arg == "--tls-key") {
    RETURN_IF_ERROR(path(&f->tls_key, "a file name"));
  } else if (arg == "--tls-client-ca") {
    RETURN_IF_ERROR(path(&f->tls_client_ca, "a file name"));
  } else if (arg == "--sim") {
    f->sim = true;
  } else if (arg == "--scene") {
    RETURN_IF_ERROR(path(&f->scene_path, "a scene file"));
  } else if (arg == "--sim-arm") {
    RETURN_IF_ERROR(path(&f->sim_arm_path, "an arm config file"));
  } else if (arg == "--sim-speed") {
    ASSIGN_OR_RETURN(f->sim_speed, ParseReal(arg, value(), 0, 100, "a factor in (0, 100]"));
  } else if (arg == "--record") {
    RETURN_IF_ERROR(path(&f->record_path, "an MCAP file name"));
  } else if (arg == "--http") {
    RETURN_IF_ERROR(path(&f->http, "[HOST:]PORT"));
    if (f->http.find(':') == std::string::npos) f->http = "127.0.0.1:" + f->http;
  } else if (arg == "--http-root") {
    RETURN_IF_ERROR(path(&f->http_root, "a directory"));
  } else if (arg == "--foxglove") {
    RETURN_IF_ERROR(path(&f->foxglove, "HOST:PORT"));
  } else if (arg == "--help" || arg == "-h") {
    f->help = true;
  } else {
    return false;
  }
  return true;
}

armplan::StatusOr<Flags> ParseFlags(int argc, char** argv) {
  Flags f;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    ASSIGN_OR_RETURN(const bool known, ParseFlag(arg, argc, argv, &i, &f));
    if (!known) return Usage("unknown argument '" + arg + "'");
    if (f.help) return f;
  }
  if (f.config_path.empty()) return Usage("--config is required");
  if (!f.sim && (!f.scene_path.empty() || f.sim_speed != 1.0 || !f.sim_arm_path.empty())) {
    return armplan::InvalidArgumentError("--scene, --sim-speed and --sim-arm: expected --sim too");
  }
  if (!f.http_root.empty() && f.http.empty()) {
    return armplan::InvalidArgumentError("--http-root: expected --http too");
  }
  if (f.sim && (!f.lidar_port.empty() || !f.motion.servo_port.empty())) {
    return armplan::InvalidArgumentError(
        "--sim: expected no --servo-port or --lidar-port (the twin provides both)");
  }
  return f;
}

// The token: from a file (preferred: it stays out of the process table and the environment of
// children) or ARMPLAN_AUTH_TOKEN; "" for none. Its value is never printed.
armplan::StatusOr<std::string> ResolveToken(const std::string& token_file) {
  const char* env_token = std::getenv("ARMPLAN_AUTH_TOKEN");
  if (env_token && *env_token && !token_file.empty()) {
    return armplan::InvalidArgumentError(
        "token: expected --auth-token-file or ARMPLAN_AUTH_TOKEN, got both");
  }
  if (!token_file.empty()) {
    ASSIGN_OR_RETURN(std::string token, armplan::rpc::ReadTokenFile(token_file));
    struct stat st {};
    if (stat(token_file.c_str(), &st) == 0 && (st.st_mode & (S_IRWXG | S_IRWXO)) != 0) {
      std::fprintf(stderr, "armplan-server: warning: token file %s is readable by group or others "
                   "(chmod 600 it)\n", token_file.c_str());
    }
    return token;
  }
  if (env_token && *env_token) {
    RETURN_IF_ERROR(armplan::rpc::ValidateToken(env_token, "ARMPLAN_AUTH_TOKEN"));
    return std::string(env_token);
  }
  return std::string();
}

// A file of the source tree, relative to the working directory when it is there (running from
// the checkout), else under the source directory this binary was built from.
std::string SourceFile(const std::string& relative) {
  struct stat st {};
  if (stat(relative.c_str(), &st) == 0) return relative;
  return std::string(ARMPLAN_SOURCE_DIR) + "/" + relative;
}

// Sim mode: the twin's emulators are ptys; from then on the server takes the same path as with
// real devices (f's ports name the ptys).
armplan::StatusOr<std::shared_ptr<armplan::rpc::SimControl>> StartSim(
    const armplan::ArmModel& model, Flags* f, std::vector<armplan::view::SimObjectShape>* shapes) {
  if (f->scene_path.empty()) f->scene_path = SourceFile("config/scenes/sim_default.yaml");
  armplan::StatusOr<armplan::hokuyo::SceneFile> scene =
      armplan::hokuyo::LoadSceneFile(f->scene_path);
  if (!scene.ok())
    return armplan::Status(scene.status().code(), "--scene: " + scene.status().ToString());
#if ARMPLAN_WITH_TWIN
  // The twin's physics and servo maps come from the true arm; the planner keeps `model`.
  armplan::ArmModel true_arm = model;
  if (!f->sim_arm_path.empty()) {
    armplan::StatusOr<armplan::ArmModel> loaded = armplan::LoadArmModel(f->sim_arm_path);
    if (!loaded.ok()) {
      return armplan::Status(loaded.status().code(), "--sim-arm: " + loaded.status().ToString());
    }
    true_arm = std::move(*loaded);
  }
  ASSIGN_OR_RETURN(armplan::rpc::StartedSim started,
                   armplan::rpc::StartTwinSim(true_arm, *scene, f->sim_speed));
  *shapes = armplan::view::SceneShapes(*scene, armplan::twin::TwinOptions{}.wall_thickness_m);
  f->lidar_port = started.lidar_path;
  f->motion.servo_port = started.servo_path;
  if (f->motion.bus_config_path.empty()) {
    f->motion.bus_config_path = SourceFile("config/dynamixel_bus_sim.yaml");
  }
  std::fprintf(
      stderr, "armplan-server: sim mode, scene %s, %.3g x real time (servos %s, LIDAR %s)%s%s\n",
      f->scene_path.c_str(), f->sim_speed, f->motion.servo_port.c_str(), f->lidar_port.c_str(),
      f->sim_arm_path.empty() ? "" : ", true arm ", f->sim_arm_path.c_str());
  return started.control;
#else
  (void)model;
  (void)shapes;
  return armplan::FailedPreconditionError(
      "expected a build with the MuJoCo twin, got one without (ARMPLAN_WITH_TWIN=OFF)");
#endif
}

// The page on its own port: its buttons call this server through its in-process channel, so
// they pass the same token check and request checks as any client.
armplan::StatusOr<std::unique_ptr<armplan::page::PageServer>> StartPage(
    const Flags& f, const armplan::ArmModel& model, armplan::rpc::RunningServer* server,
    armplan::view::Hub* hub, bool token) {
  if (!token && !armplan::rpc::IsLoopbackAddress(f.http)) {
    return armplan::FailedPreconditionError(
        "--http " + f.http +
        ": expected a loopback address without a token (anyone who reaches "
        "the page could command the arm)");
  }
  char exe[4096] = {};
  const ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
  ASSIGN_OR_RETURN(const armplan::page::PageFiles files,
                   armplan::page::FindPageFiles(n > 0 ? std::string(exe, n) : "", f.http_root,
                                                ARMPLAN_SOURCE_DIR));
  std::fprintf(stderr, "armplan-server: page files from %s and %s\n", files.www_dir.c_str(),
               files.vendor_dir.c_str());
  if (!armplan::rpc::IsLoopbackAddress(f.http)) {
    std::fprintf(stderr,
                 "armplan-server: warning: the page is plain HTTP: the token crosses %s "
                 "in the clear (serve it behind a TLS proxy)\n",
                 f.http.c_str());
  }
  return armplan::page::PageServer::Start(
      {.listen_address = f.http,
       .www_dir = files.www_dir,
       .vendor_dir = files.vendor_dir,
       .channel = server->server()->InProcessChannel(grpc::ChannelArguments()),
       .hub = hub,
       .token_required = token,
       .sim = f.sim,
       .ground_z_m = model.collision.configured ? model.collision.ground_z_m : 0.0});
}

void PrintBanner(const armplan::ArmModel& model, const Flags& f, bool token) {
  const armplan::kinematics::ArmKinematics kin(model);
  const auto jaw = model.JawOpeningRange();
  std::fprintf(stderr,
               "armplan-server %s: config %s (arm %s, servo %s, reach %.3f m from the shoulder, "
               "jaw %.3f-%.3f m)\n",
               ARMPLAN_VERSION, f.config_path.c_str(), model.name.c_str(),
               model.servo.model_name.c_str(),
               kin.MaxReachFromShoulder(model.GripperReachFromJawOpening(jaw[0])), jaw[0], jaw[1]);
  if (!f.lidar_port.empty()) {
    std::fprintf(stderr, "armplan-server: LIDAR on %s\n", f.lidar_port.c_str());
  }
  std::fprintf(stderr, "armplan-server: %s, %s\n",
               f.tls_cert.empty()        ? "plaintext"
               : f.tls_client_ca.empty() ? "TLS"
                                         : "mutual TLS",
               token ? "bearer token required (all calls but Stop)" : "no token check");
}

}  // namespace

int main(int argc, char** argv) {
  armplan::StatusOr<Flags> parsed = ParseFlags(argc, argv);
  if (!parsed.ok()) return Fail(parsed.status().message());
  Flags f = std::move(*parsed);
  if (f.help) {
    std::cout << kUsage;
    return 0;
  }
  armplan::StatusOr<std::string> token = ResolveToken(f.token_file);
  if (!token.ok()) return Fail(token.status().ToString());
  armplan::StatusOr<armplan::ArmModel> model = armplan::LoadArmModel(f.config_path);
  if (!model.ok()) return Fail(model.status().ToString());
  std::shared_ptr<armplan::rpc::SimControl> sim_control;
  std::vector<armplan::view::SimObjectShape> sim_shapes;
  if (f.sim) {
    auto started = StartSim(*model, &f, &sim_shapes);
    if (!started.ok()) return Fail("--sim: " + started.status().ToString(), 1);
    sim_control = std::move(*started);
  }

  // Handle SIGINT/SIGTERM on a thread of our own: block them before gRPC starts its threads.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  // The telemetry hub: every live view and recorder subscribes here (docs/VIEW.md).
  auto hub = std::make_shared<armplan::view::Hub>();
  auto server = armplan::rpc::StartServer(*model, {.listen_address = f.listen,
                                                   .lidar_port = f.lidar_port,
                                                   .limits = f.limits,
                                                   .motion = f.motion,
                                                   .auth_token = *token,
                                                   .tls_cert_path = f.tls_cert,
                                                   .tls_key_path = f.tls_key,
                                                   .tls_client_ca_path = f.tls_client_ca,
                                                   .sim = sim_control,
                                                   .hub = hub,
                                                   .sim_shapes = sim_shapes,
                                                   .record_path = f.record_path});
  if (!server.ok()) return Fail(server.status().ToString(), 1);

  PrintBanner(*model, f, !token->empty());
  std::unique_ptr<armplan::view::FoxgloveServer> foxglove;
  if (!f.foxglove.empty()) {
    auto started = armplan::view::FoxgloveServer::Start(hub, {.listen_address = f.foxglove,
                                                              .auth_token = *token,
                                                              .tls_cert_path = f.tls_cert,
                                                              .tls_key_path = f.tls_key});
    if (!started.ok()) return Fail(started.status().ToString(), 1);
    foxglove = std::move(*started);
    const std::string fox_host = f.foxglove.substr(0, f.foxglove.rfind(':'));
    std::fprintf(stderr, "armplan-server: foxglove on %s://%s:%d%s\n",
                 foxglove->tls() ? "wss" : "ws", fox_host.c_str(), foxglove->port(),
                 token->empty() ? "" : " (token required)");
  }
  std::unique_ptr<armplan::page::PageServer> page;
  if (!f.http.empty()) {
    auto started = StartPage(f, *model, server->get(), hub.get(), !token->empty());
    if (!started.ok()) return Fail(started.status().ToString(), 1);
    page = std::move(*started);
    const std::string page_host = f.http.substr(0, f.http.rfind(':'));
    std::printf("armplan-server: page on http://%s:%d/\n", page_host.c_str(), page->port());
  }
  const std::string host = f.listen.substr(0, f.listen.rfind(':'));
  std::printf("armplan-server: listening on %s:%d\n", host.c_str(), (*server)->port());
  std::fflush(stdout);

  int signal_number = 0;
  sigwait(&signals, &signal_number);
  std::fprintf(stderr, "armplan-server: %s received, shutting down\n", strsignal(signal_number));
  if (page) page->Stop();  // its calls into the server end first
  (*server)->Shutdown();   // then the producers stop publishing
  if (foxglove) foxglove->Stop();
  // A recording that ran until now is whole on disk (or the disk's refusal is reported).
  const auto& recorded = (*server)->last_recording();
  if (recorded.ok()) {
    std::fprintf(stderr, "armplan-server: recorded %llu messages (%llu bytes) to %s\n",
                 static_cast<unsigned long long>(recorded->messages),
                 static_cast<unsigned long long>(recorded->bytes), recorded->path.c_str());
  } else if (recorded.status().code() != armplan::StatusCode::kFailedPrecondition) {
    std::fprintf(stderr, "armplan-server: %s\n", recorded.status().ToString().c_str());
  }
  std::fprintf(stderr, "armplan-server: stopped\n");
  return 0;
}
