// Server construction: ports, health, reflection, shutdown.
#include "server/rpc/server.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>

#include <chrono>

namespace armplan::rpc {

bool IsLoopbackAddress(const std::string& address) {
  std::string host = address;
  if (host.rfind("ipv4:", 0) == 0) host = host.substr(5);
  if (host.rfind("ipv6:", 0) == 0) host = host.substr(5);
  if (!host.empty() && host.front() == '[') {
    const auto end = host.find(']');
    return end != std::string::npos && host.substr(1, end - 1) == "::1";
  }
  const auto colon = host.rfind(':');
  if (colon != std::string::npos) host = host.substr(0, colon);
  return host == "localhost" || host.rfind("127.", 0) == 0;
}

void RunningServer::Shutdown(double grace_s) {
  if (stopped_ || !server_) return;
  stopped_ = true;
  if (auto* health = server_->GetHealthCheckService()) health->Shutdown();
  server_->Shutdown(std::chrono::system_clock::now() +
                    std::chrono::microseconds(static_cast<long>(grace_s * 1e6)));
  server_->Wait();
}

StatusOr<std::unique_ptr<RunningServer>> StartServer(const ArmModel& model,
                                                      const ServerOptions& options) {
  if (!IsLoopbackAddress(options.listen_address)) {
    return FailedPreconditionError(
        "listen address " + options.listen_address +
        ": expected a loopback address (127.0.0.1, localhost, [::1]); binding other interfaces "
        "needs TLS or a token, which this version does not offer yet (docs/SECURITY.md)");
  }
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();

  if (options.max_concurrent_plans < 1) {
    return InvalidArgumentError("max_concurrent_plans: expected at least 1, got " +
                                std::to_string(options.max_concurrent_plans));
  }
  auto service = std::make_unique<ArmPlannerService>(model, options.max_concurrent_plans);
  if (options.sim) service->AttachSim(options.sim);
  if (!options.lidar_port.empty()) {
    auto lidar = std::make_unique<hokuyo::UrgDriver>(hokuyo::DriverOptions{.port_path = options.lidar_port});
    if (Status s = lidar->Connect(); !s.ok()) {
      return UnavailableError("LIDAR on " + options.lidar_port + ": " + s.message());
    }
    service->AttachLidar(std::move(lidar));
  }
  if (!options.motion.servo_port.empty()) {
    if (Status s = service->AttachServos(options.motion); !s.ok()) return s;
  }
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(options.listen_address, grpc::InsecureServerCredentials(), &port);
  builder.SetMaxReceiveMessageSize(ArmPlannerService::kMaxRequestBytes);
  builder.RegisterService(service.get());
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server || port == 0) {
    return UnavailableError("cannot listen on " + options.listen_address +
                            ": expected a free host:port (is another server running there?)");
  }
  auto* health = server->GetHealthCheckService();
  health->SetServingStatus("", true);
  health->SetServingStatus(v1::ArmPlanner::service_full_name(), true);
  service->MonitorHealth(health);
  return std::make_unique<RunningServer>(std::move(service), std::move(server), port);
}

}  // namespace armplan::rpc
