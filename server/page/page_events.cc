// The page's telemetry: GET /api/events, the hub's channels as Server-Sent Events.
#include <nlohmann/json.hpp>

#include "server/page/internal/page_server_impl.h"

namespace armplan::page {

void PageServer::Impl::RegisterEvents() {
  http.Get("/api/events", [this](const httplib::Request&, httplib::Response& res) {
    if (options.hub == nullptr) {
      return SetGrpcError(grpc::Status(grpc::StatusCode::UNAVAILABLE,
                                       "telemetry: expected a hub, got a server without one"),
                          &res);
    }
  });
}

}  // namespace armplan::page
