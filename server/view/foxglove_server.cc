// The Foxglove WebSocket server: its checks and the public face of the transport
// (internal/foxglove_transport.cc).
#include "server/view/foxglove_server.h"

#include "server/rpc/server.h"
#include "server/view/foxglove_protocol.h"
#include "server/view/internal/foxglove_transport.h"

namespace armplan::view {

FoxgloveServer::FoxgloveServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
FoxgloveServer::~FoxgloveServer() { Stop(); }

StatusOr<std::unique_ptr<FoxgloveServer>> FoxgloveServer::Start(std::shared_ptr<Hub> hub,
                                                                const FoxgloveServerOptions& options) {
  const bool tls = !options.tls_cert_path.empty();
  if (tls != !options.tls_key_path.empty()) {
    return InvalidArgumentError("--foxglove TLS: expected both a certificate and a key");
  }
  RETURN_IF_ERROR(foxglove::SplitHostPort(options.listen_address).status());
  if (!rpc::IsLoopbackAddress(options.listen_address) && !tls && options.auth_token.empty()) {
    return FailedPreconditionError(
        "--foxglove " + options.listen_address +
        ": expected a loopback address (127.0.0.1, localhost, [::1]), or TLS or a bearer token "
        "for any other interface (docs/SECURITY.md)");
  }
  ASSIGN_OR_RETURN(std::unique_ptr<Impl> impl,
                   internal::StartFoxgloveTransport(std::move(hub), options));
  return std::unique_ptr<FoxgloveServer>(new FoxgloveServer(std::move(impl)));
}

int FoxgloveServer::port() const { return impl_->port(); }
bool FoxgloveServer::tls() const { return impl_->tls(); }
void FoxgloveServer::Stop() {
  if (impl_) impl_->Stop();
}
std::vector<FoxgloveClientStats> FoxgloveServer::Clients() const { return impl_->Clients(); }
std::uint64_t FoxgloveServer::total_dropped() const { return impl_->total_dropped(); }

}  // namespace armplan::view
