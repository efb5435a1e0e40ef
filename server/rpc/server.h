// Builds and starts the armplan gRPC server: ArmPlanner, grpc.health.v1.Health, reflection.
//
//   StatusOr<std::unique_ptr<RunningServer>> s = StartServer(model, {.listen_address = "127.0.0.1:0"});
//   std::cout << (*s)->port();
#pragma once

#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>

#include "common/status.h"
#include "server/rpc/arm_planner_service.h"
#include "server/rpc/grab_rpcs.h"
#include "server/rpc/limits.h"
#include "server/sim_control.h"
#include "server/view/hub.h"
#include "server/view/messages.h"

namespace armplan::rpc {

struct ServerOptions {
  std::string listen_address = "127.0.0.1:50051";  //!< host:port; port 0 picks a free one.
  std::string lidar_port;  //!< SCIP 2.0 sensor (e.g. /dev/ttyACM0 or an emulator link); "" none.
  //! Message size, scene, scan and planning-time bounds; caps on plans and streams in flight.
  ServiceLimits limits;
  MotionOptions motion;  //!< motion.servo_port "" : no servos (motion RPCs are UNAVAILABLE).
  //! Bearer token every ArmPlanner call but Stop must carry ("" = no check). Never logged.
  std::string auth_token;
  //! PEM files: server certificate chain and key serve TLS instead of plaintext ("" = none).
  std::string tls_cert_path;
  std::string tls_key_path;
  //! PEM CA bundle: when set, clients must present a certificate it signed (mutual TLS).
  std::string tls_client_ca_path;
  //! Sim mode: the simulator whose ptys lidar_port and motion.servo_port name (GetSimTruth,
  //! InjectSimFault); null otherwise. The server shares ownership.
  std::shared_ptr<SimControl> sim;
  //! The telemetry hub (server/view/hub.h): StartServer adds the standard channels
  //! (view/channels.h) and the service publishes into them; null: no telemetry.
  std::shared_ptr<view::Hub> hub;
  //! Sim mode: the scene's object shapes, to draw the twin's truth on /truth.
  std::vector<view::SimObjectShape> sim_shapes;
};

class RunningServer {
 public:
  RunningServer(std::unique_ptr<ArmPlannerService> service, std::unique_ptr<grpc::Server> server,
                int port)
      : service_(std::move(service)), server_(std::move(server)), port_(port) {}
  ~RunningServer() { Shutdown(); }

  int port() const { return port_; }
  grpc::Server* server() { return server_.get(); }
  //! Marks the server NOT_SERVING, lets calls in flight finish (up to grace_s), then stops.
  void Shutdown(double grace_s = 2.0);

 private:
  std::unique_ptr<ArmPlannerService> service_;
  std::unique_ptr<grpc::Server> server_;
  int port_;
  bool stopped_ = false;
};

//! True for 127.0.0.0/8, localhost and [::1] addresses (host part of host:port).
bool IsLoopbackAddress(const std::string& listen_address);

//! The bind rule: loopback always; any other address only with TLS or a bearer token.
Status CheckListenPolicy(const ServerOptions& options);

//! Connects the LIDAR when one is given (failing if it does not answer the handshake).
//! Refuses a non-loopback bind without TLS or a token: anyone who reaches the port could command
//! the arm (docs/SECURITY.md).
StatusOr<std::unique_ptr<RunningServer>> StartServer(const ArmModel& model,
                                                      const ServerOptions& options);

}  // namespace armplan::rpc
