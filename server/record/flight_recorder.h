// The flight recorder: every telemetry hub channel, plus the gRPC calls (RpcRecord), into an
// MCAP file (mcap_writer.h) on a thread of its own, so that neither the control loop nor a
// handler ever waits on the disk.
//
//   FlightRecorder recorder(hub);
//   StatusOr<RecordingStatus> s = recorder.Start("run.mcap", /*overwrite=*/false);
//   ...  // hub publishes; the RPC interceptor calls recorder.RecordRpc(...)
//   StatusOr<RecordingStatus> done = recorder.Stop();  // summary and footer written
//
// Channels: each hub channel under its own topic and schema, /rpc (one message per finished
// call: method, request, status, duration) and /rpc/stream (each message a server-streaming call
// other than WatchState sends, e.g. every GrabEvent). log_time is the recorder's clock (wall
// clock, never going back within a file); publish_time is the hub's timestamp.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "common/status.h"
#include "server/record/mcap_writer.h"
#include "server/view/hub.h"

namespace armplan::record {

inline constexpr const char* kRpcTopic = "/rpc";
inline constexpr const char* kRpcStreamTopic = "/rpc/stream";

//! JSON Schemas of the two RPC channels (armplan.RpcCall, armplan.RpcStreamMessage).
std::string RpcCallSchema();
std::string RpcStreamMessageSchema();

struct RecordingStatus {
  bool recording = false;
  std::string path;
  uint64_t messages = 0;  //!< written to the file so far
  uint64_t bytes = 0;     //!< the file's size so far
  uint64_t dropped = 0;   //!< lost to a full queue (the hub's or the RPC queue)
  double duration_s = 0;  //!< since Start
  std::vector<std::pair<std::string, uint64_t>> channels;  //!< topic, messages; in channel order
};

struct RecorderOptions {
  //! A chunk is written at least this often [s], so a crash loses at most about this much.
  double chunk_period_s = 1.0;
  uint64_t chunk_bytes = uint64_t{512} * 1024;  //!< and whenever it reaches this size [bytes]
  //! RPC records waiting for the writer thread; past it new ones are dropped (and counted).
  std::size_t max_queued_rpc_records = 4096;
};

class FlightRecorder {
 public:
  //! hub: the channels to record; null records the RPC channels only.
  explicit FlightRecorder(std::shared_ptr<view::Hub> hub, RecorderOptions options = {});
  ~FlightRecorder();  // Stop()
  FlightRecorder(const FlightRecorder&) = delete;
  FlightRecorder& operator=(const FlightRecorder&) = delete;

  //! Opens path (overwrite false: ALREADY_EXISTS when it is there) and records from now on.
  //! FAILED_PRECONDITION while a recording runs.
  StatusOr<RecordingStatus> Start(const std::string& path, bool overwrite);
  //! Writes what is queued, then the summary and footer, and closes the file. FAILED_PRECONDITION
  //! when nothing is being recorded; the writer's error when the disk refused.
  StatusOr<RecordingStatus> Stop();
  RecordingStatus Snapshot() const;

  //! One atomic load: whether RPC records are taken now (the interceptor skips calls otherwise).
  bool recording() const { return recording_.load(std::memory_order_acquire); }
  //! A call's JSON for /rpc (kRpcTopic) or /rpc/stream; dropped when not recording. Any thread.
  void RecordRpc(const char* topic, std::string json);
  //! The same, with the JSON built on the writer thread (protobuf's JSON printer takes hundreds
  //! of microseconds: too long for a handler's thread). make_json must own what it reads.
  void RecordRpcLater(const char* topic, std::function<std::string()> make_json);

 private:
  struct Session;
  void Run(Session* session);  // the writer thread
  static RecordingStatus StatusOf(const Session& session);

  const std::shared_ptr<view::Hub> hub_;
  const RecorderOptions options_;
  std::atomic<bool> recording_{false};
  std::mutex control_mutex_;          // Start and Stop, one at a time
  mutable std::mutex session_mutex_;  // guards session_ (the pointer; the session locks itself)
  std::shared_ptr<Session> session_;
};

}  // namespace armplan::record
