// The recorder's writer thread: hub channels and RPC records into one McapWriter.
#include "server/record/flight_recorder.h"

#include <chrono>

#include "common/str_format.h"

namespace armplan::record {

namespace {

constexpr const char* kTimeSchema =
    R"({"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}})";

uint64_t WallNs() {
  return static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                   std::chrono::system_clock::now().time_since_epoch())
                                   .count());
}

}  // namespace

std::string RpcCallSchema() {
  return StrFormat(
      R"json({"title":"armplan.RpcCall","description":"One finished gRPC call: what was asked and how it ended","type":"object","properties":{)json"
      R"json("timestamp":%s,"call_id":{"type":"integer"},"method":{"type":"string"},)json"
      R"json("request":{"type":["object","null"],"description":"the request as protobuf JSON; null when over the size limit or refused"},)json"
      R"json("request_bytes":{"type":"integer"},"responses":{"type":"integer"},)json"
      R"json("response":{"type":["object","null"],"description":"the last response message as protobuf JSON, when small"},)json"
      R"json("status_code":{"type":"integer"},"status":{"type":"string"},"status_message":{"type":"string"},)json"
      R"json("duration_s":{"type":"number"}}})json",
      kTimeSchema);
}

std::string RpcStreamMessageSchema() {
  return StrFormat(
      R"json({"title":"armplan.RpcStreamMessage","description":"One message a server-streaming call sent (e.g. a GrabEvent)","type":"object","properties":{)json"
      R"json("timestamp":%s,"call_id":{"type":"integer"},"method":{"type":"string"},)json"
      R"json("index":{"type":"integer"},"message":{"type":"object"}}})json",
      kTimeSchema);
}

struct FlightRecorder::Session {
  std::unique_ptr<McapWriter> writer;
  std::shared_ptr<view::Subscription> subscription;  // null without a hub
  std::chrono::steady_clock::time_point started = std::chrono::steady_clock::now();
  std::thread thread;

  // Shared with producers and Snapshot(); guarded by mutex.
  std::mutex mutex;
  std::condition_variable cv;
  std::deque<std::pair<const char*, std::function<std::string()>>> rpc_queue;
  bool wake = false, quit = false;
  uint64_t rpc_dropped = 0, unknown_channel = 0;
  McapStatistics stats;  // the writer's, after each batch

  std::vector<std::string> topics;  // by MCAP channel id - 1
  Status error;                     // the writer's first failure

  // The writer thread's own.
  std::map<view::ChannelId, uint16_t> hub_channels;  // hub id -> MCAP channel id
  std::map<std::string, uint16_t> schemas;           // encoding '\n' name '\n' text -> id
  std::map<uint16_t, uint32_t> sequences;            // per MCAP channel
  uint16_t rpc_channel = 0, rpc_stream_channel = 0;
  uint64_t last_log_ns = 0;

  StatusOr<uint16_t> Channel(const std::string& topic, const std::string& schema_name,
                             const std::string& schema_encoding, const std::string& schema,
                             const std::string& message_encoding) {
    uint16_t schema_id = 0;
    if (!schema_encoding.empty()) {
      const std::string key = schema_encoding + "\n" + schema_name + "\n" + schema;
      auto it = schemas.find(key);
      if (it == schemas.end()) {
        ASSIGN_OR_RETURN(const uint16_t id,
                         writer->AddSchema(schema_name, schema_encoding, schema));
        it = schemas.emplace(key, id).first;
      }
      schema_id = it->second;
    }
    ASSIGN_OR_RETURN(const uint16_t id, writer->AddChannel(schema_id, topic, message_encoding));
    std::lock_guard<std::mutex> lock(mutex);
    topics.push_back(topic);
    return id;
  }

  Status Write(uint16_t channel, uint64_t publish_ns, std::string_view data) {
    // log_time: the recorder's clock, held from going back so a file's times never decrease.
    last_log_ns = std::max(last_log_ns, WallNs());
    return writer->WriteMessage(channel, sequences[channel]++, last_log_ns,
                                publish_ns ? publish_ns : last_log_ns, data);
  }

  Status TakeHubChannels() {
    for (const view::ChannelInfo& info : subscription->TakeNewChannels()) {
      if (hub_channels.count(info.id)) continue;
      const view::ChannelSpec& spec = info.spec;
      ASSIGN_OR_RETURN(const uint16_t id,
                       Channel(spec.topic, spec.schema_name, spec.schema_encoding, spec.schema,
                               spec.message_encoding));
      hub_channels[info.id] = id;
    }
    return OkStatus();
  }

  Status DrainHub() {
    if (!subscription) return OkStatus();
    RETURN_IF_ERROR(TakeHubChannels());
    view::Message m;
    while (subscription->TryPop(&m)) {
      auto it = hub_channels.find(m.channel);
      if (it == hub_channels.end()) {
        RETURN_IF_ERROR(TakeHubChannels());  // added after the last look
        it = hub_channels.find(m.channel);
      }
      if (it == hub_channels.end() || !m.payload) {
        std::lock_guard<std::mutex> lock(mutex);
        ++unknown_channel;
        continue;
      }
      RETURN_IF_ERROR(Write(it->second, m.timestamp_ns, *m.payload));
    }
    return OkStatus();
  }
};

FlightRecorder::FlightRecorder(std::shared_ptr<view::Hub> hub, RecorderOptions options)
    : hub_(std::move(hub)), options_(options) {}

FlightRecorder::~FlightRecorder() {
  if (recording()) (void)Stop();
}

StatusOr<RecordingStatus> FlightRecorder::Start(const std::string& path, bool overwrite) {
  std::lock_guard<std::mutex> control(control_mutex_);
  {
    std::lock_guard<std::mutex> lock(session_mutex_);
    if (session_) {
      return FailedPreconditionError(
          StrFormat("record: expected no recording running, got one to %s (stop it first)",
                    session_->writer->path().c_str()));
    }
  }
  auto session = std::make_shared<Session>();
  McapWriterOptions file;
  file.chunk_bytes = options_.chunk_bytes;
  file.library = "armplan-server flight recorder";
  file.overwrite = overwrite;
  ASSIGN_OR_RETURN(session->writer, McapWriter::Open(path, file));
  ASSIGN_OR_RETURN(session->rpc_channel, session->Channel(kRpcTopic, "armplan.RpcCall",
                                                          "jsonschema", RpcCallSchema(), "json"));
  ASSIGN_OR_RETURN(session->rpc_stream_channel,
                   session->Channel(kRpcStreamTopic, "armplan.RpcStreamMessage", "jsonschema",
                                    RpcStreamMessageSchema(), "json"));
  if (hub_) {
    view::SubscriberOptions subscriber;  // the hub's queue bounds: 20 s of joint feedback
    subscriber.name = "mcap " + path;
    subscriber.all_channels = true;
    session->subscription = hub_->Subscribe(subscriber);
    std::weak_ptr<Session> weak = session;
    session->subscription->SetNotify([weak] {
      if (auto s = weak.lock()) {
        std::lock_guard<std::mutex> lock(s->mutex);
        s->wake = true;
        s->cv.notify_one();
      }
    });
  }
  Session* raw = session.get();
  session->thread = std::thread([this, raw] { Run(raw); });
  {
    std::lock_guard<std::mutex> lock(session_mutex_);
    session_ = session;
  }
  recording_.store(true, std::memory_order_release);
  std::lock_guard<std::mutex> lock(session->mutex);
  return StatusOf(*session);
}

void FlightRecorder::Run(Session* s) {
  using Clock = std::chrono::steady_clock;
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(options_.chunk_period_s));
  auto next_chunk = Clock::now() + period;
  bool quit = false;
  while (!quit) {
    std::deque<std::pair<const char*, std::function<std::string()>>> rpc;
    {
      std::unique_lock<std::mutex> lock(s->mutex);
      s->cv.wait_until(lock, next_chunk, [s] { return s->wake || s->quit; });
      s->wake = false;
      quit = s->quit;
      rpc.swap(s->rpc_queue);
    }
    Status status = s->DrainHub();
    for (auto& [topic, make_json] : rpc) {
      if (!status.ok()) break;
      const bool call = std::string_view(topic) == kRpcTopic;
      status = s->Write(call ? s->rpc_channel : s->rpc_stream_channel, 0, make_json());
    }
    if (status.ok() && Clock::now() >= next_chunk) {
      status = s->writer->FlushChunk();  // bounds what a crash can lose
      next_chunk = Clock::now() + period;
    }
    std::lock_guard<std::mutex> lock(s->mutex);
    s->stats = s->writer->statistics();
    if (!status.ok() && s->error.ok()) s->error = status;
    if (!s->error.ok()) break;  // the file is not extended after a write error
  }
}

void FlightRecorder::RecordRpc(const char* topic, std::string json) {
  if (!recording()) return;
  RecordRpcLater(topic, [json = std::move(json)] { return json; });
}

void FlightRecorder::RecordRpcLater(const char* topic, std::function<std::string()> make_json) {
  if (!recording()) return;
  std::shared_ptr<Session> s;
  {
    std::lock_guard<std::mutex> lock(session_mutex_);
    s = session_;
  }
  if (!s) return;
  std::lock_guard<std::mutex> lock(s->mutex);
  if (s->quit) return;
  if (s->rpc_queue.size() >= options_.max_queued_rpc_records) {
    ++s->rpc_dropped;
    return;
  }
  s->rpc_queue.emplace_back(topic, std::move(make_json));
  s->wake = true;
  s->cv.notify_one();
}

StatusOr<RecordingStatus> FlightRecorder::Stop() {
  std::lock_guard<std::mutex> control(control_mutex_);
  std::shared_ptr<Session> s;
  {
    std::lock_guard<std::mutex> lock(session_mutex_);
    s = session_;
  }
  if (!s) return FailedPreconditionError("record: expected a recording running, got none");
  recording_.store(false, std::memory_order_release);
  {
    std::lock_guard<std::mutex> lock(s->mutex);
    s->quit = true;
    s->cv.notify_one();
  }
  s->thread.join();  // it writes what was queued before it ends
  if (s->subscription) s->subscription->Close();
  Status closed = s->writer->Close();
  RecordingStatus status;
  {
    std::lock_guard<std::mutex> lock(s->mutex);
    s->stats = s->writer->statistics();
    if (!closed.ok() && s->error.ok()) s->error = closed;
    closed = s->error;
    status = StatusOf(*s);
  }
  {
    std::lock_guard<std::mutex> lock(session_mutex_);
    session_.reset();
  }
  status.recording = false;
  if (!closed.ok()) {
    return Status(closed.code(),
                  StrFormat("record %s: %s", status.path.c_str(), closed.message().c_str()));
  }
  return status;
}

RecordingStatus FlightRecorder::Snapshot() const {
  std::shared_ptr<Session> s;
  {
    std::lock_guard<std::mutex> lock(session_mutex_);
    s = session_;
  }
  if (!s) return {};
  std::lock_guard<std::mutex> lock(s->mutex);
  return StatusOf(*s);
}

// Expects s->mutex held.
RecordingStatus FlightRecorder::StatusOf(const Session& s) {
  RecordingStatus out;
  out.recording = true;
  out.path = s.writer->path();
  out.messages = s.stats.message_count;
  out.bytes = s.stats.bytes_written;
  out.dropped =
      s.rpc_dropped + s.unknown_channel + (s.subscription ? s.subscription->Stats().dropped : 0);
  out.duration_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - s.started).count();
  for (std::size_t i = 0; i < s.topics.size(); ++i) {
    const auto it = s.stats.channel_message_counts.find(static_cast<uint16_t>(i + 1));
    out.channels.emplace_back(s.topics[i],
                              it == s.stats.channel_message_counts.end() ? 0 : it->second);
  }
  return out;
}

}  // namespace armplan::record
