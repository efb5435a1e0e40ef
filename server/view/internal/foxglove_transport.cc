// The Foxglove server's transport: websocketpp on Boost.Asio, one network thread, plain or TLS.
// C++17 (internal/foxglove_transport.h says why).
#include "server/view/internal/foxglove_transport.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <mutex>
#include <thread>
#include <websocketpp/config/asio.hpp>
#include <websocketpp/config/asio_no_tls.hpp>
#include <websocketpp/server.hpp>

#include "common/str_format.h"
#include "server/view/foxglove_protocol.h"

namespace armplan::view {
namespace {

using Hdl = websocketpp::connection_hdl;
using SteadyClock = std::chrono::steady_clock;

template <typename Config>
class Transport final : public FoxgloveServer::Impl {
 public:
  using Server = websocketpp::server<Config>;

  Transport(std::shared_ptr<Hub> hub, FoxgloveServerOptions options)
      : hub_(std::move(hub)), options_(std::move(options)) {
    session_id_ = std::to_string(NowNs());
  }
  ~Transport() override { Stop(); }

  Server& server() { return server_; }

  // Binds and starts the network thread.
  Status Listen() {
    ASSIGN_OR_RETURN(const auto host_port, foxglove::SplitHostPort(options_.listen_address));
    server_.clear_access_channels(websocketpp::log::alevel::all);
    server_.clear_error_channels(websocketpp::log::elevel::all);
    websocketpp::lib::error_code ec;
    server_.init_asio(ec);
    if (ec) return InternalError("foxglove: init: " + ec.message());
    server_.set_reuse_addr(true);
    server_.set_validate_handler([this](Hdl h) { return Validate(h); });
    server_.set_open_handler([this](Hdl h) { Open(h); });
    server_.set_close_handler([this](Hdl h) { Closed(h); });
    server_.set_fail_handler([](const Hdl&) {});
    server_.set_message_handler([this](Hdl h, typename Server::message_ptr m) { Received(h, m); });
    boost::asio::ip::tcp::resolver resolver(server_.get_io_service());
    boost::system::error_code rec;
    auto endpoints = resolver.resolve(host_port.first, std::to_string(host_port.second), rec);
    if (rec || endpoints.empty()) {
      return InvalidArgumentError("--foxglove " + options_.listen_address +
                                  ": expected a resolvable host, got " + rec.message());
    }
    server_.listen(endpoints.begin()->endpoint(), ec);
    if (ec) {
      return UnavailableError("--foxglove: cannot listen on " + options_.listen_address + ": " +
                              ec.message() + " (is another server running there?)");
    }
    server_.start_accept(ec);
    if (ec) return UnavailableError("--foxglove: accept: " + ec.message());
    boost::system::error_code lec;
    port_ = server_.get_local_endpoint(lec).port();
    thread_ = std::thread([this] { Run(); });
    return OkStatus();
  }

  int port() const override { return port_; }
  bool tls() const override { return !options_.tls_cert_path.empty(); }

  void Stop() override {
    if (stopped_.exchange(true) || !thread_.joinable()) return;
    boost::asio::post(server_.get_io_service(), [this] {
      websocketpp::lib::error_code ec;
      server_.stop_listening(ec);
      std::lock_guard<std::mutex> lock(mutex_);
      for (auto& [hdl, client] : clients_) {
        client->sub->Close();
        server_.close(hdl, websocketpp::close::status::going_away, "server stopping", ec);
      }
    });
    // Let the close handshakes finish (a second at most), then stop the loop.
    for (int i = 0; i < 100; ++i) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (clients_.empty()) break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    server_.stop();
    thread_.join();
  }

  std::vector<FoxgloveClientStats> Clients() const override {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<FoxgloveClientStats> out;
    for (const auto& [hdl, c] : clients_) {
      FoxgloveClientStats s;
      s.remote = c->remote;
      s.subscriptions = c->channel_of.size();
      s.queue = c->sub->Stats();
      out.push_back(std::move(s));
    }
    return out;
  }

  std::uint64_t total_dropped() const override {
    std::uint64_t n = dropped_by_gone_.load();
    for (const FoxgloveClientStats& c : Clients()) n += c.queue.dropped;
    return n;
  }

 private:
  struct Client {
    Hdl hdl;
    std::string remote;
    std::shared_ptr<Subscription> sub;
    std::map<std::uint32_t, ChannelId> channel_of;       // subscription id -> channel
    std::map<ChannelId, std::uint32_t> subscription_of;  // channel -> subscription id
    std::atomic<bool> wake_pending{false};
    bool retry_scheduled = false;
    std::uint64_t reported_dropped = 0;
    SteadyClock::time_point last_report{};
  };

  void Run() {
    (void)setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), options_.thread_nice);
    for (;;) {
      try {
        server_.run();
        return;
      } catch (const std::exception& e) {
        std::fprintf(stderr, "armplan-server: foxglove: %s\n", e.what());
      }
    }
  }

  bool Validate(Hdl hdl) {
    auto con = server_.get_con_from_hdl(hdl);
    const std::vector<std::string>& protocols = con->get_requested_subprotocols();
    if (std::find(protocols.begin(), protocols.end(), foxglove::kSubprotocol) == protocols.end()) {
      con->set_status(websocketpp::http::status_code::bad_request);
      con->set_body(StrFormat("expected subprotocol %s\n", foxglove::kSubprotocol));
      return false;
    }
    if (!foxglove::UpgradeCarriesToken(
            con->get_resource(), con->get_request_header("Authorization"), options_.auth_token)) {
      con->set_status(websocketpp::http::status_code::unauthorized);
      con->set_body("expected the server's token: Authorization: Bearer <token> or ?token=\n");
      return false;
    }
    std::size_t n;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      n = clients_.size();
    }
    if (n >= static_cast<std::size_t>(options_.max_clients)) {
      con->set_status(websocketpp::http::status_code::service_unavailable);
      con->set_body(StrFormat("expected at most %d clients at once\n", options_.max_clients));
      return false;
    }
    con->select_subprotocol(foxglove::kSubprotocol);
    return true;
  }

  void Open(Hdl hdl) {
    auto con = server_.get_con_from_hdl(hdl);
    auto client = std::make_shared<Client>();
    client->hdl = hdl;
    client->remote = con->get_remote_endpoint();
    SubscriberOptions sub;
    sub.name = "foxglove " + client->remote;
    sub.all_channels = false;  // what the client subscribes to
    sub.max_queued_messages = options_.max_queued_messages;
    sub.max_queued_bytes = options_.max_queued_bytes;
    client->sub = hub_->Subscribe(std::move(sub));
    std::weak_ptr<Client> weak = client;
    client->sub->SetNotify([this, weak] {
      std::shared_ptr<Client> c = weak.lock();
      if (!c || c->wake_pending.exchange(true)) return;  // one wake-up in flight is enough
      boost::asio::post(server_.get_io_service(), [this, weak] {
        if (std::shared_ptr<Client> c = weak.lock()) Drain(*c);
      });
    });
    {
      std::lock_guard<std::mutex> lock(mutex_);
      clients_[hdl] = client;
    }
    SendText(hdl, foxglove::ServerInfo(options_.name, session_id_));
    SendText(hdl, foxglove::Advertise(client->sub->TakeNewChannels()));
    std::fprintf(stderr, "armplan-server: foxglove: client %s connected\n", client->remote.c_str());
  }

  void Closed(Hdl hdl) {
    std::shared_ptr<Client> client;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = clients_.find(hdl);
      if (it == clients_.end()) return;
      client = it->second;
      clients_.erase(it);
    }
    const SubscriberStats s = client->sub->Stats();
    client->sub->Close();
    dropped_by_gone_ += s.dropped;
    std::fprintf(stderr,
                 "armplan-server: foxglove: client %s disconnected: %llu messages sent, %llu "
                 "dropped\n",
                 client->remote.c_str(), static_cast<unsigned long long>(s.delivered),
                 static_cast<unsigned long long>(s.dropped));
  }

  void Received(Hdl hdl, typename Server::message_ptr msg) {
    std::shared_ptr<Client> client;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = clients_.find(hdl);
      if (it == clients_.end()) return;
      client = it->second;
    }
    if (msg->get_opcode() != websocketpp::frame::opcode::text) {
      SendText(hdl, foxglove::StatusMessage(
                        2, "binary client messages: expected none (no clientPublish or services)"));
      return;
    }
    StatusOr<foxglove::ClientOp> op = foxglove::ParseClientText(msg->get_payload());
    if (!op.ok()) {
      SendText(hdl, foxglove::StatusMessage(2, op.status().message()));
      return;
    }
    switch (op->kind) {
      case foxglove::ClientOp::Kind::kSubscribe:
        for (const foxglove::SubscriptionRequest& r : op->subscriptions) Subscribe(*client, r);
        break;
      case foxglove::ClientOp::Kind::kUnsubscribe:
        for (std::uint32_t id : op->subscription_ids) Unsubscribe(*client, id);
        break;
      case foxglove::ClientOp::Kind::kUnsupported:
        SendText(hdl,
                 foxglove::StatusMessage(1, "op " + op->op +
                                                ": expected subscribe or unsubscribe (this server "
                                                "only streams)"));
        break;
    }
  }

  void Subscribe(Client& c, const foxglove::SubscriptionRequest& r) {
    std::string error;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (c.channel_of.count(r.id)) {
        error = StrFormat("subscription id %u: expected a new id, got one in use", r.id);
      } else if (c.subscription_of.count(r.channel_id)) {
        error = StrFormat("channel %u: expected one subscription per channel, got a second (%u)",
                          r.channel_id, r.id);
      } else {
        c.channel_of[r.id] = r.channel_id;
        c.subscription_of[r.channel_id] = r.id;
      }
    }
    if (error.empty()) {
      const Status want = c.sub->Want(r.channel_id, true);
      if (want.ok()) return;
      std::lock_guard<std::mutex> lock(mutex_);
      c.channel_of.erase(r.id);
      c.subscription_of.erase(r.channel_id);
      error = want.message();
    }
    SendText(c.hdl, foxglove::StatusMessage(2, error));
  }

  void Unsubscribe(Client& c, std::uint32_t id) {
    ChannelId channel = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto it = c.channel_of.find(id);
      if (it == c.channel_of.end()) return;  // the spec allows it: nothing to stop
      channel = it->second;
      c.channel_of.erase(it);
      c.subscription_of.erase(channel);
    }
    (void)c.sub->Want(channel, false);
  }

  // On the network thread: new channels, then queued messages while the socket takes them.
  void Drain(Client& c) {
    c.wake_pending = false;
    websocketpp::lib::error_code ec;
    auto con = server_.get_con_from_hdl(c.hdl, ec);
    if (ec || con->get_state() != websocketpp::session::state::open) return;
    std::vector<ChannelInfo> fresh = c.sub->TakeNewChannels();
    if (!fresh.empty()) SendText(c.hdl, foxglove::Advertise(fresh));
    Message m;
    while (con->get_buffered_amount() < options_.max_send_buffer_bytes && c.sub->TryPop(&m)) {
      std::uint32_t id;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        auto it = c.subscription_of.find(m.channel);
        if (it == c.subscription_of.end()) continue;  // unsubscribed since it was queued
        id = it->second;
      }
      const std::string frame = foxglove::MessageData(id, m.timestamp_ns, *m.payload);
      server_.send(c.hdl, frame.data(), frame.size(), websocketpp::frame::opcode::binary, ec);
      if (ec) return;
    }
    ReportDrops(c);
    // The socket is full: look again shortly (meanwhile the hub queue bounds what waits).
    if (c.sub->Stats().queued > 0 && !c.retry_scheduled) {
      c.retry_scheduled = true;
      std::weak_ptr<Client> weak;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        auto it = clients_.find(c.hdl);
        if (it != clients_.end()) weak = it->second;
      }
      server_.set_timer(10, [this, weak](const websocketpp::lib::error_code&) {
        if (std::shared_ptr<Client> c = weak.lock()) {
          c->retry_scheduled = false;
          Drain(*c);
        }
      });
    }
  }

  void ReportDrops(Client& c) {
    const std::uint64_t dropped = c.sub->Stats().dropped;
    const SteadyClock::time_point now = SteadyClock::now();
    if (dropped == c.reported_dropped ||
        now - c.last_report < std::chrono::duration<double>(options_.drop_report_period_s)) {
      return;
    }
    const std::string text = StrFormat(
        "%llu messages dropped for this client so far (%llu since the last report): "
        "it reads slower than the server publishes",
        static_cast<unsigned long long>(dropped),
        static_cast<unsigned long long>(dropped - c.reported_dropped));
    SendText(c.hdl, foxglove::StatusMessage(1, text, "armplan.drops"));
    std::fprintf(stderr, "armplan-server: foxglove: client %s: %s\n", c.remote.c_str(),
                 text.c_str());
    c.reported_dropped = dropped;
    c.last_report = now;
  }

  void SendText(Hdl hdl, const std::string& text) {
    websocketpp::lib::error_code ec;
    server_.send(hdl, text, websocketpp::frame::opcode::text, ec);
  }

  Server server_;
  std::shared_ptr<Hub> hub_;
  const FoxgloveServerOptions options_;
  std::string session_id_;
  int port_ = 0;
  std::atomic<bool> stopped_{false};
  std::thread thread_;
  mutable std::mutex mutex_;  // guards clients_ and each client's subscription maps
  std::map<Hdl, std::shared_ptr<Client>, std::owner_less<Hdl>> clients_;
  std::atomic<std::uint64_t> dropped_by_gone_{0};
};

// Reads the PEM files once, so that a bad file fails at start rather than at each handshake.
StatusOr<std::shared_ptr<boost::asio::ssl::context>> TlsContext(const FoxgloveServerOptions& o) {
  auto ctx = std::make_shared<boost::asio::ssl::context>(boost::asio::ssl::context::tls_server);
  boost::system::error_code ec;
  ctx->set_options(boost::asio::ssl::context::default_workarounds |
                       boost::asio::ssl::context::no_sslv2 | boost::asio::ssl::context::no_sslv3 |
                       boost::asio::ssl::context::no_tlsv1 | boost::asio::ssl::context::no_tlsv1_1,
                   ec);
  ctx->use_certificate_chain_file(o.tls_cert_path, ec);
  if (ec) {
    return InvalidArgumentError("--foxglove TLS certificate " + o.tls_cert_path +
                                ": expected a PEM certificate chain, got " + ec.message());
  }
  ctx->use_private_key_file(o.tls_key_path, boost::asio::ssl::context::pem, ec);
  if (ec) {
    return InvalidArgumentError("--foxglove TLS key " + o.tls_key_path +
                                ": expected a PEM private key matching the certificate, got " +
                                ec.message());
  }
  return ctx;
}

}  // namespace

namespace internal {

StatusOr<std::unique_ptr<FoxgloveServer::Impl>> StartFoxgloveTransport(
    std::shared_ptr<Hub> hub, const FoxgloveServerOptions& options) {
  if (!options.tls_cert_path.empty()) {
    ASSIGN_OR_RETURN(std::shared_ptr<boost::asio::ssl::context> ctx, TlsContext(options));
    auto t = std::make_unique<Transport<websocketpp::config::asio_tls>>(std::move(hub), options);
    t->server().set_tls_init_handler([ctx](const Hdl&) { return ctx; });
    RETURN_IF_ERROR(t->Listen());
    return std::unique_ptr<FoxgloveServer::Impl>(std::move(t));
  }
  auto t = std::make_unique<Transport<websocketpp::config::asio>>(std::move(hub), options);
  RETURN_IF_ERROR(t->Listen());
  return std::unique_ptr<FoxgloveServer::Impl>(std::move(t));
}

}  // namespace internal

}  // namespace armplan::view
