// The page's HTTP server: its files and the npm packages it imports, the URDF, the server's
// facts the page needs, start and stop (buttons: page_actions.cc; telemetry: page_events.cc).
#include "server/page/page_server.h"

#include <sys/socket.h>
#include <sys/stat.h>

#include <chrono>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <vector>

#include "common/str_format.h"
#include "server/page/internal/page_server_impl.h"

namespace armplan::page {
namespace {

bool IsFile(const std::string& path) {
  struct stat st {};
  return stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}
bool IsDir(const std::string& path) {
  struct stat st {};
  return stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

std::string Parent(const std::string& path) {
  const std::size_t slash = path.rfind('/');
  return slash == std::string::npos ? "." : path.substr(0, slash);
}

bool Complete(const PageFiles& f) {
  return IsFile(f.www_dir + "/index.html") && IsDir(f.vendor_dir + "/three") &&
         IsDir(f.vendor_dir + "/urdf-loader");
}

// "HOST:PORT" (a bracketed IPv6 host allowed) into its parts.
StatusOr<std::pair<std::string, int>> SplitAddress(const std::string& address) {
  const std::size_t colon = address.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == address.size()) {
    return InvalidArgumentError("--http: expected HOST:PORT or PORT, got '" + address + "'");
  }
  std::string host = address.substr(0, colon);
  if (host.size() > 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
  }
  char* end = nullptr;
  const long port = std::strtol(address.c_str() + colon + 1, &end, 10);
  if (*end != '\0' || port < 0 || port > 65535) {
    return InvalidArgumentError("--http: expected a port in [0, 65535], got '" +
                                address.substr(colon + 1) + "'");
  }
  return std::make_pair(host, static_cast<int>(port));
}

}  // namespace

StatusOr<PageFiles> FindPageFiles(const std::string& executable_path, const std::string& root,
                                  const std::string& source_dir) {
  std::vector<PageFiles> candidates;
  if (!root.empty()) {
    candidates.push_back({root + "/www", root + "/vendor"});
  } else {
    const std::string prefix = Parent(Parent(executable_path));  // <prefix>/bin/armplan-server
    candidates.push_back({prefix + "/share/armplan/www", prefix + "/share/armplan/vendor"});
    candidates.push_back(
        {source_dir + "/server/page/www", source_dir + "/scripts/node/node_modules"});
  }
  std::string tried;
  for (const PageFiles& f : candidates) {
    if (Complete(f)) return f;
    tried += (tried.empty() ? "" : ", ") + f.www_dir + " with " + f.vendor_dir;
  }
  return NotFoundError(
      "the page's files: expected index.html and the npm packages three and "
      "urdf-loader (scripts/bootstrap installs them), got none in " +
      tried);
}

std::string BearerFrom(const httplib::Request& req) {
  std::string header = req.get_header_value("Authorization");
  if (header.empty() && req.has_param("token") && !req.get_param_value("token").empty()) {
    header = "Bearer " + req.get_param_value("token");
  }
  // gRPC metadata values are printable ASCII; anything else cannot be a token (auth.h).
  for (char c : header) {
    if (c < 0x20 || c > 0x7e) return "";
  }
  return header;
}

void SetGrpcError(const grpc::Status& status, httplib::Response* res) {
  static const char* const kNames[] = {"OK",
                                       "CANCELLED",
                                       "UNKNOWN",
                                       "INVALID_ARGUMENT",
                                       "DEADLINE_EXCEEDED",
                                       "NOT_FOUND",
                                       "ALREADY_EXISTS",
                                       "PERMISSION_DENIED",
                                       "RESOURCE_EXHAUSTED",
                                       "FAILED_PRECONDITION",
                                       "ABORTED",
                                       "OUT_OF_RANGE",
                                       "UNIMPLEMENTED",
                                       "INTERNAL",
                                       "UNAVAILABLE",
                                       "DATA_LOSS",
                                       "UNAUTHENTICATED"};
  const int code = status.error_code();
  int http = 500;
  switch (status.error_code()) {
    case grpc::StatusCode::UNAUTHENTICATED:
      http = 401;
      break;
    case grpc::StatusCode::PERMISSION_DENIED:
      http = 403;
      break;
    case grpc::StatusCode::INVALID_ARGUMENT:
    case grpc::StatusCode::OUT_OF_RANGE:
      http = 400;
      break;
    case grpc::StatusCode::NOT_FOUND:
      http = 404;
      break;
    case grpc::StatusCode::FAILED_PRECONDITION:
    case grpc::StatusCode::ABORTED:
      http = 409;
      break;
    case grpc::StatusCode::RESOURCE_EXHAUSTED:
      http = 429;
      break;
    case grpc::StatusCode::UNAVAILABLE:
      http = 503;
      break;
    case grpc::StatusCode::DEADLINE_EXCEEDED:
      http = 504;
      break;
    default:
      break;
  }
  res->status = http;
  const nlohmann::json body = {{"error", code >= 0 && code <= 16 ? kNames[code] : "UNKNOWN"},
                               {"message", status.error_message()}};
  res->set_content(body.dump(), "application/json");
}

std::shared_ptr<grpc::ClientContext> PageServer::Impl::NewCall(const httplib::Request& req,
                                                               double deadline_s) {
  auto* raw = new grpc::ClientContext;
  raw->set_deadline(std::chrono::system_clock::now() +
                    std::chrono::duration_cast<std::chrono::system_clock::duration>(
                        std::chrono::duration<double>(deadline_s)));
  if (const std::string bearer = BearerFrom(req); !bearer.empty()) {
    raw->AddMetadata("authorization", bearer);
  }
  {
    std::lock_guard<std::mutex> lock(calls_mutex);
    calls.insert(raw);
    if (stopping) raw->TryCancel();
  }
  return std::shared_ptr<grpc::ClientContext>(raw, [this](grpc::ClientContext* c) {
    {
      std::lock_guard<std::mutex> lock(calls_mutex);
      calls.erase(c);
    }
    delete c;
  });
}

PageServer::PageServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
PageServer::~PageServer() { Stop(); }
int PageServer::port() const { return impl_->port; }

StatusOr<std::unique_ptr<PageServer>> PageServer::Start(const PageServerOptions& options) {
  ASSIGN_OR_RETURN(const auto host_port, SplitAddress(options.listen_address));
  if (!Complete({options.www_dir, options.vendor_dir})) {
    return InvalidArgumentError("page files: expected " + options.www_dir + "/index.html and " +
                                options.vendor_dir + "/{three,urdf-loader}");
  }
  if (!options.channel) return InvalidArgumentError("page: expected a channel to the server");
  auto impl = std::make_unique<Impl>();
  Impl* p = impl.get();
  p->options = options;
  p->stub = v1::ArmPlanner::NewStub(options.channel);
  // Event streams and a grab's stream each hold a worker for their whole life.
  p->http.new_task_queue = [] { return new httplib::ThreadPool(32); };
  // Live data goes out as small writes: no Nagle delay on them. SO_REUSEADDR only (httplib's
  // default adds SO_REUSEPORT, which would let a second server share the port unnoticed).
  p->http.set_tcp_nodelay(true);
  p->http.set_socket_options([](socket_t sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  });
  p->http.set_mount_point("/", options.www_dir);
  p->http.set_mount_point("/vendor/three", options.vendor_dir + "/three");
  p->http.set_mount_point("/vendor/urdf-loader", options.vendor_dir + "/urdf-loader");
  p->http.set_file_extension_and_mimetype_mapping("js", "text/javascript");
  p->http.set_file_extension_and_mimetype_mapping("mjs", "text/javascript");

  p->http.Get("/api/info", [p](const httplib::Request&, httplib::Response& res) {
    const nlohmann::json info = {{"token_required", p->options.token_required},
                                 {"sim", p->options.sim},
                                 {"telemetry", p->options.hub != nullptr},
                                 {"ground_z_m", p->options.ground_z_m}};
    res.set_content(info.dump(), "application/json");
  });
  // The URDF through GetRobotDescription: the token's check is the API's.
  p->http.Get("/api/robot_description", [p](const httplib::Request& req, httplib::Response& res) {
    std::shared_ptr<grpc::ClientContext> ctx = p->NewCall(req, 10);
    v1::RobotDescription description;
    const grpc::Status s = p->stub->GetRobotDescription(ctx.get(), {}, &description);
    if (!s.ok()) return SetGrpcError(s, &res);
    nlohmann::json body = {{"urdf", description.urdf()}, {"joint_names", nlohmann::json::array()}};
    for (const std::string& name : description.joint_names()) body["joint_names"].push_back(name);
    res.set_content(body.dump(), "application/json");
  });
  p->RegisterActions();
  p->RegisterEvents();

  const auto& [host, port] = host_port;
  p->port =
      port == 0 ? p->http.bind_to_any_port(host) : (p->http.bind_to_port(host, port) ? port : -1);
  if (p->port <= 0) {
    return UnavailableError("--http " + options.listen_address +
                            ": expected a free host:port (is another server running there?)");
  }
  p->thread = std::thread([p] { p->http.listen_after_bind(); });
  // stop() before the loop runs would be lost (httplib only stops a running server).
  for (int i = 0; i < 5000 && !p->http.is_running(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return std::unique_ptr<PageServer>(new PageServer(std::move(impl)));
}

void PageServer::Stop() {
  if (!impl_ || impl_->stopping.exchange(true)) return;
  {
    std::lock_guard<std::mutex> lock(impl_->calls_mutex);
    for (grpc::ClientContext* c : impl_->calls) c->TryCancel();
  }
  impl_->http.stop();
  if (impl_->thread.joinable()) impl_->thread.join();
}

}  // namespace armplan::page
