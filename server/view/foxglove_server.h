// A Foxglove WebSocket protocol server (foxglove.websocket.v1) over the telemetry hub, for
// Foxglove and Lichtblick: armplan-server --foxglove HOST:PORT.
//
//   StatusOr<std::unique_ptr<FoxgloveServer>> fox =
//       FoxgloveServer::Start(hub, {.listen_address = "127.0.0.1:8765"});
//   std::cout << (*fox)->port();
//
// Each client gets the serverInfo, an advertise of every hub channel (and of channels added
// later), and Message Data frames for the channels it subscribes to. Each client has a bounded
// queue in the hub and a bounded send buffer: a client that reads slowly loses its oldest
// messages (counted, reported to it as a status message and in the server's log), never slows
// a publisher. One network thread (websocketpp on Boost.Asio) serves every client.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "common/status.h"
#include "server/view/hub.h"

namespace armplan::view {

struct FoxgloveServerOptions {
  //! host:port; port 0 picks a free one. Other than loopback only with TLS or a token (as for
  //! gRPC: anyone who reaches the port sees the robot).
  std::string listen_address = "127.0.0.1:8765";
  //! When set, the WebSocket upgrade must carry it, as "Authorization: Bearer <token>" or as
  //! the query parameter ?token=<token> (browsers cannot set headers); else 401. Never logged.
  std::string auth_token{};
  //! PEM certificate chain and key: serve wss:// (TLS) instead of ws://.
  std::string tls_cert_path{};
  std::string tls_key_path{};
  std::string name = "armplan-server";  //!< serverInfo's name.
  //! A client's queue in the hub (Hub's SubscriberOptions): past it the oldest is dropped.
  std::size_t max_queued_messages = 1024;
  std::size_t max_queued_bytes = std::size_t{16} << 20;
  //! Bytes the WebSocket may hold unsent for a client before the server stops handing it more
  //! (what waits then waits in the hub queue, which drops): 4 MiB is ~100 full scans.
  std::size_t max_send_buffer_bytes = std::size_t{4} << 20;
  int max_clients = 16;  //!< More: the upgrade is refused with 503.
  //! Drops are reported to the client and the log at most this often [s].
  double drop_report_period_s = 2.0;
  //! Niceness of the network thread: it yields the CPU to the control loop.
  int thread_nice = 10;
};

//! One connected client's counters.
struct FoxgloveClientStats {
  std::string remote{};  //!< "127.0.0.1:53122".
  std::size_t subscriptions = 0;
  SubscriberStats queue{};  //!< Its hub queue: delivered, dropped, queued.
};

class FoxgloveServer {
 public:
  //! INVALID_ARGUMENT for a malformed address or TLS files, FAILED_PRECONDITION for a
  //! non-loopback address without TLS or token, UNAVAILABLE when the port is taken.
  static StatusOr<std::unique_ptr<FoxgloveServer>> Start(std::shared_ptr<Hub> hub,
                                                         const FoxgloveServerOptions& options);
  ~FoxgloveServer();  // Stop()
  FoxgloveServer(const FoxgloveServer&) = delete;
  FoxgloveServer& operator=(const FoxgloveServer&) = delete;

  int port() const;
  bool tls() const;
  //! Closes every connection (going away) and stops the network thread.
  void Stop();
  std::vector<FoxgloveClientStats> Clients() const;
  //! Messages dropped for all clients so far, disconnected ones included.
  std::uint64_t total_dropped() const;

  class Impl;  // foxglove_server.cc, one per transport (plain or TLS)

 private:
  explicit FoxgloveServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace armplan::view
