// The Foxglove server's transport (websocketpp on Boost.Asio), behind FoxgloveServer::Impl.
// Its own translation unit, compiled as C++17: websocketpp 0.8.2's headers do not compile as
// C++20 (template-ids on constructors and destructors), so they stay out of every other file.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "common/status.h"
#include "server/view/foxglove_server.h"
#include "server/view/hub.h"

namespace armplan::view {

class FoxgloveServer::Impl {
 public:
  virtual ~Impl() = default;
  virtual int port() const = 0;
  virtual bool tls() const = 0;
  virtual void Stop() = 0;
  virtual std::vector<FoxgloveClientStats> Clients() const = 0;
  virtual std::uint64_t total_dropped() const = 0;
};

namespace internal {

//! Binds options.listen_address (plain, or TLS when options name a certificate and key, which
//! must have been checked to come in pairs) and starts the network thread.
StatusOr<std::unique_ptr<FoxgloveServer::Impl>> StartFoxgloveTransport(
    std::shared_ptr<Hub> hub, const FoxgloveServerOptions& options);

}  // namespace internal
}  // namespace armplan::view
