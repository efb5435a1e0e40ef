// The page's telemetry: GET /api/events streams the hub's channels the page draws as
// Server-Sent Events, one `data: {"topic", "timestamp_ns", "sent_ns", "message"}` per hub message.
#include <chrono>
#include <map>
#include <nlohmann/json.hpp>

#include "server/page/internal/page_server_impl.h"
#include "server/view/channels.h"
#include "server/view/hub.h"

namespace armplan::page {
namespace {

// What the page draws; /tf and the URDF it computes itself (joint states, GetRobotDescription).
const char* const kPageTopics[] = {view::kJointStatesTopic, view::kScanTopic, view::kTargetsTopic,
                                   view::kPlanTopic,        view::kGrabTopic, view::kTruthTopic};
// A quiet stream still writes this often, so that a closed page is noticed [s].
constexpr double kKeepAliveS = 1.0;

bool PageTopic(const std::string& topic) {
  for (const char* t : kPageTopics) {
    if (topic == t) return true;
  }
  return false;
}

// One page's subscription: the topics of the channels it takes, learnt as they are added.
struct EventStream {
  std::shared_ptr<view::Subscription> sub;
  std::map<view::ChannelId, std::string> topics;

  void Learn() {
    for (const view::ChannelInfo& c : sub->TakeNewChannels()) {
      if (!PageTopic(c.spec.topic)) continue;
      topics[c.id] = c.spec.topic;
      (void)sub->Want(c.id, true);
    }
  }
};

}  // namespace

void PageServer::Impl::RegisterEvents() {
  http.Get("/api/events", [this](const httplib::Request& req, httplib::Response& res) {
    if (options.hub == nullptr) {
      return SetGrpcError(grpc::Status(grpc::StatusCode::UNAVAILABLE,
                                       "telemetry: expected a hub, got a server without one"),
                          &res);
    }
    // The token's check is the API's (as WatchState would): one cheap call with the page's.
    {
      std::shared_ptr<grpc::ClientContext> ctx = NewCall(req, 5);
      v1::ArmModel model;
      const grpc::Status s = stub->GetArmModel(ctx.get(), {}, &model);
      if (!s.ok()) return SetGrpcError(s, &res);
    }
    auto stream = std::make_shared<EventStream>();
    // A page wants the freshest state: a small queue, the oldest dropped (and counted).
    stream->sub = options.hub->Subscribe(
        {.name = "page " + req.remote_addr + ":" + std::to_string(req.remote_port),
         .all_channels = false,
         .max_queued_messages = 512,
         .max_queued_bytes = std::size_t{8} << 20});
    res.set_header("Cache-Control", "no-store");
    res.set_chunked_content_provider(
        "text/event-stream",
        [this, stream](std::size_t, httplib::DataSink& sink) {
          stream->Learn();
          std::string out = "retry: 1000\n\n";
          if (!sink.write(out.data(), out.size())) return false;
          auto last_write = std::chrono::steady_clock::now();
          view::Message m;
          while (!stopping && !stream->sub->closed()) {
            if (!stream->sub->Pop(&m, 0.25)) {
              stream->Learn();
              if (std::chrono::steady_clock::now() - last_write <
                  std::chrono::duration<double>(kKeepAliveS)) {
                continue;
              }
              out = ": keep-alive\n\n";
            } else {
              if (!stream->topics.count(m.channel)) stream->Learn();
              const auto topic = stream->topics.find(m.channel);
              if (topic == stream->topics.end() || !m.payload) continue;
              std::string payload = *m.payload;
              // Valid JSON has newlines only as whitespace; SSE data must be one line.
              for (char& c : payload) {
                if (c == '\n' || c == '\r') c = ' ';
              }
              // sent_ns: when this event was written, so that a page can tell the server's
              // queueing (timestamp_ns to sent_ns) from the network and itself.
              out = "data: {\"topic\":" + nlohmann::json(topic->second).dump() +
                    ",\"timestamp_ns\":" + std::to_string(m.timestamp_ns) +
                    ",\"sent_ns\":" + std::to_string(view::NowNs()) +
                    ",\"message\":" + payload + "}\n\n";
            }
            if (!sink.write(out.data(), out.size())) break;
            last_write = std::chrono::steady_clock::now();
          }
          stream->sub->Close();
          return false;  // the stream ends with the page or the server
        },
        [stream](bool) { stream->sub->Close(); });
  });
}

}  // namespace armplan::page
