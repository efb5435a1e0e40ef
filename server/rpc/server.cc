// Server construction: ports, health, reflection, shutdown.
#include "server/rpc/server.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>

#include <chrono>
#include <fstream>
#include <sstream>

#include "server/rpc/auth.h"
#include "server/rpc/rpc_recording.h"
#include "server/view/channels.h"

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

namespace {

StatusOr<std::string> ReadPem(const std::string& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFoundError(std::string(what) + " " + path + ": expected a readable PEM file");
  std::ostringstream text;
  text << in.rdbuf();
  if (text.str().find("-----BEGIN ") == std::string::npos) {
    return InvalidArgumentError(std::string(what) + " " + path +
                                ": expected PEM ('-----BEGIN ...'), got none");
  }
  return text.str();
}

// Plaintext, or TLS from the option's PEM files (client certificates required with a CA).
StatusOr<std::shared_ptr<grpc::ServerCredentials>> Credentials(const ServerOptions& o) {
  if (o.tls_cert_path.empty() != o.tls_key_path.empty()) {
    return InvalidArgumentError("TLS: expected both a certificate and a key, got only the " +
                                std::string(o.tls_cert_path.empty() ? "key" : "certificate"));
  }
  if (o.tls_cert_path.empty()) {
    if (!o.tls_client_ca_path.empty()) {
      return InvalidArgumentError("TLS client CA: expected a server certificate and key with it");
    }
    return grpc::InsecureServerCredentials();
  }
  StatusOr<std::string> cert = ReadPem(o.tls_cert_path, "TLS certificate");
  if (!cert.ok()) return cert.status();
  StatusOr<std::string> key = ReadPem(o.tls_key_path, "TLS key");
  if (!key.ok()) return key.status();
  grpc::SslServerCredentialsOptions ssl(GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE);
  ssl.pem_key_cert_pairs.push_back({*key, *cert});
  if (!o.tls_client_ca_path.empty()) {
    StatusOr<std::string> ca = ReadPem(o.tls_client_ca_path, "TLS client CA");
    if (!ca.ok()) return ca.status();
    ssl.pem_root_certs = *ca;
    ssl.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
  }
  return grpc::SslServerCredentials(ssl);
}

}  // namespace

Status CheckListenPolicy(const ServerOptions& options) {
  const bool tls = !options.tls_cert_path.empty();
  if (!IsLoopbackAddress(options.listen_address) && !tls && options.auth_token.empty()) {
    return FailedPreconditionError(
        "listen address " + options.listen_address +
        ": expected a loopback address (127.0.0.1, localhost, [::1]), or TLS or a bearer token "
        "for any other interface (docs/SECURITY.md)");
  }
  return OkStatus();
}

void RunningServer::Shutdown(double grace_s) {
  if (stopped_ || !server_) return;
  stopped_ = true;
  if (auto* health = server_->GetHealthCheckService()) health->Shutdown();
  server_->Shutdown(std::chrono::system_clock::now() +
                    std::chrono::microseconds(static_cast<long>(grace_s * 1e6)));
  server_->Wait();
  // After the calls: their outcomes are in the file.
  if (recorder_ && recorder_->recording()) last_recording_ = recorder_->Stop();
}

StatusOr<std::unique_ptr<RunningServer>> StartServer(const ArmModel& model,
                                                      const ServerOptions& options) {
  if (Status s = CheckListenPolicy(options); !s.ok()) return s;
  if (!options.auth_token.empty()) {
    if (Status s = ValidateToken(options.auth_token, "auth token"); !s.ok()) return s;
  }
  StatusOr<std::shared_ptr<grpc::ServerCredentials>> credentials = Credentials(options);
  if (!credentials.ok()) return credentials.status();
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();

  if (Status s = options.limits.Validate(); !s.ok()) return s;
  auto service = std::make_unique<ArmPlannerService>(model, options.limits);
  if (options.sim) service->AttachSim(options.sim);
  if (options.hub) {
    StatusOr<view::ArmChannels> channels =
        view::AddArmChannels(*options.hub, options.sim != nullptr);
    if (!channels.ok()) return channels.status();
    // The URDF (planner/model/urdf.h), latched on /robot_description.
    if (Status s = view::AddRobotDescriptionChannel(*options.hub, &*channels); !s.ok()) return s;
    service->AttachView(options.hub, *channels, options.sim_shapes);
  }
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
  service->StartView();
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(options.listen_address, *credentials, &port);
  // The recorder sees every call (it records the token check's verdict, not the token).
  auto recorder = std::make_shared<record::FlightRecorder>(options.hub);
  service->AttachRecorder(recorder);
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> interceptors;
  if (!options.auth_token.empty()) interceptors = MakeTokenInterceptors(options.auth_token);
  interceptors.push_back(MakeRpcRecordingInterceptor(recorder));
  builder.experimental().SetInterceptorCreators(std::move(interceptors));
  builder.SetMaxReceiveMessageSize(options.limits.max_request_bytes);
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
  if (!options.record_path.empty()) {
    StatusOr<record::RecordingStatus> started = recorder->Start(options.record_path, true);
    if (!started.ok()) {
      server->Shutdown();
      return Status(started.status().code(), "--record: " + started.status().message());
    }
  }
  return std::make_unique<RunningServer>(std::move(service), std::move(server), port,
                                         std::move(recorder));
}

}  // namespace armplan::rpc
