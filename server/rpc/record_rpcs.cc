// The Record RPC: starts, stops or reports the flight recorder (server/record/flight_recorder.h).
#include <string>

#include "server/record/flight_recorder.h"
#include "server/rpc/arm_planner_service.h"
#include "server/rpc/internal/reactors.h"
#include "server/rpc/request_checks.h"

namespace armplan::rpc {
namespace {

void StatusToProto(const record::RecordingStatus& s, v1::RecordResponse* out) {
  out->set_recording(s.recording);
  out->set_path(s.path);
  out->set_messages(s.messages);
  out->set_bytes(s.bytes);
  out->set_dropped(s.dropped);
  out->set_duration_s(s.duration_s);
  for (const auto& [topic, messages] : s.channels) {
    v1::RecordChannelCount* c = out->add_channels();
    c->set_topic(topic);
    c->set_messages(messages);
  }
}

// A path a client may have the server create: a .mcap file, never one that exists (the
// recorder opens it O_EXCL, which also refuses a symlink planted there).
Status CheckRecordPath(const std::string& path) {
  const std::string suffix = ".mcap";
  if (path.size() <= suffix.size() ||
      path.compare(path.size() - suffix.size(), suffix.size(), suffix) != 0) {
    return FieldError("path", "a file name ending in .mcap", "'" + path + "'");
  }
  return OkStatus();
}

}  // namespace

grpc::ServerUnaryReactor* ArmPlannerService::Record(grpc::CallbackServerContext* ctx,
                                                    const v1::RecordRequest* request,
                                                    v1::RecordResponse* response) {
  return internal::Answer(ctx, [&]() -> Status {
    if (!recorder_) {
      return FailedPreconditionError("record: expected a server with a flight recorder, got none");
    }
    switch (request->action()) {
      case v1::RECORD_ACTION_START: {
        RETURN_IF_ERROR(CheckRecordPath(request->path()));
        ASSIGN_OR_RETURN(const record::RecordingStatus s,
                         recorder_->Start(request->path(), /*overwrite=*/false));
        StatusToProto(s, response);
        return OkStatus();
      }
      case v1::RECORD_ACTION_STOP: {
        ASSIGN_OR_RETURN(const record::RecordingStatus s, recorder_->Stop());
        StatusToProto(s, response);
        return OkStatus();
      }
      case v1::RECORD_ACTION_STATUS:
        StatusToProto(recorder_->Snapshot(), response);
        return OkStatus();
      default:
        return FieldError("action", "RECORD_ACTION_START, _STOP or _STATUS (1-3)",
                          std::to_string(request->action()));
    }
  });
}

}  // namespace armplan::rpc
