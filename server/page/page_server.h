// The page armplan-server serves (`--http HOST:PORT`, docs/VIEW.md "The page"): one HTML page
// with the arm in 3-D from the URDF, the live telemetry as Server-Sent Events from the hub, and
// Home / Grab nearest / Stop buttons whose POST handlers call the server's own gRPC API.
//
//   StatusOr<std::unique_ptr<PageServer>> page = PageServer::Start({
//       .listen_address = "127.0.0.1:8080", .www_dir = ..., .vendor_dir = ...,
//       .channel = grpc_server->InProcessChannel({}), .hub = &hub});
//
// The buttons go through a gRPC stub on the server's in-process channel: the same token
// interceptor, request checks and handlers as any client (TLS aside, which guards the wire), and
// the token the page sends ("Authorization: Bearer ...") is the call's bearer token.
#pragma once

#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>

#include "common/status.h"

namespace armplan::view {
class Hub;
}

namespace armplan::page {

struct PageServerOptions {
  std::string listen_address = "127.0.0.1:8080";  //!< HOST:PORT; port 0 picks a free one.
  //! The page's own files (index.html, app.js, style.css): server/page/www in the source tree,
  //! share/armplan/www in an install (FindPageFiles).
  std::string www_dir;
  //! The npm packages the page imports: a directory holding three/ and urdf-loader/.
  std::string vendor_dir;
  //! The server's own API (grpc::Server::InProcessChannel).
  std::shared_ptr<grpc::Channel> channel;
  //! Live data; null: the page shows the arm and its buttons without telemetry.
  view::Hub* hub = nullptr;
  bool token_required = false;  //!< The page asks for the token before it calls.
  bool sim = false;             //!< The page shows the twin's objects.
  double ground_z_m = 0;        //!< Where the page draws the ground grid, arm base frame [m].
};

//! Where the page's files are: www_dir and vendor_dir of PageServerOptions.
struct PageFiles {
  std::string www_dir;
  std::string vendor_dir;
};

//! The page's files for a server binary at executable_path: `root` when given (--http-root:
//! ROOT/www and ROOT/vendor), else an install (<exe>/../share/armplan/{www,vendor}), else the
//! source tree the binary was built from (server/page/www, scripts/node/node_modules).
//! NOT_FOUND naming the places tried when none holds index.html and three/.
StatusOr<PageFiles> FindPageFiles(const std::string& executable_path, const std::string& root,
                                  const std::string& source_dir);

class PageServer {
 public:
  //! Binds and serves on a thread of its own. INVALID_ARGUMENT for a bad address or missing
  //! files, UNAVAILABLE when the port is taken.
  static StatusOr<std::unique_ptr<PageServer>> Start(const PageServerOptions& options);
  ~PageServer();  // Stop()
  PageServer(const PageServer&) = delete;
  PageServer& operator=(const PageServer&) = delete;

  int port() const;
  //! Ends the event streams and stops listening; waits for the handlers to return.
  void Stop();

  struct Impl;

 private:
  explicit PageServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace armplan::page
