// Move RPCs: MoveToJoints, MoveToPoint, ExecuteTrajectory. Each reads its request here, then the
// grab controller claims the arm, checks and runs the motion on a thread of its own (like Grab),
// handing its events over through a queue to the client's stream.
#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include "server/grab/grab_controller.h"
#include "server/rpc/arm_planner_service.h"
#include "server/rpc/conversions.h"
#include "server/rpc/internal/reactors.h"
#include "server/rpc/move_requests.h"
#include "server/rpc/status_mapping.h"

namespace armplan::rpc {

using internal::ThreadedWriter;

namespace {

using MoveCall = std::function<StatusOr<grab::MoveResult>(const grab::MoveSink&)>;

// Runs the move on its own thread; a slow client never holds the arm between two cycles. The
// refusals come back as the call's status before any event.
Status StreamMove(const MoveCall& call, ThreadedWriter<v1::MoveEvent>* writer) {
  struct Handoff {
    std::mutex mutex;
    std::condition_variable cv;
    std::deque<v1::MoveEvent> events;
    bool done = false;
    Status status;
  };
  auto handoff = std::make_shared<Handoff>();
  std::thread runner([call, handoff] {
    StatusOr<grab::MoveResult> result = call([handoff](const grab::MoveEvent& e) {
      v1::MoveEvent out = ToProto(e);
      std::lock_guard<std::mutex> lock(handoff->mutex);
      // MOVING events the client has not taken yet are stale: keep only the newest.
      if (e.phase == grab::MovePhase::kMoving && !handoff->events.empty() &&
          handoff->events.back().state() == v1::MOVE_STATE_MOVING) {
        handoff->events.back() = std::move(out);
      } else {
        handoff->events.push_back(std::move(out));
      }
      handoff->cv.notify_all();
    });
    std::lock_guard<std::mutex> lock(handoff->mutex);
    if (!result.ok()) handoff->status = result.status();
    handoff->done = true;
    handoff->cv.notify_all();
  });
  bool client_gone = false;
  for (;;) {
    std::unique_lock<std::mutex> lock(handoff->mutex);
    handoff->cv.wait(lock, [&] { return handoff->done || !handoff->events.empty(); });
    if (handoff->events.empty()) break;
    v1::MoveEvent e = std::move(handoff->events.front());
    handoff->events.pop_front();
    lock.unlock();
    // A client gone mid-move is handled by OnCancel (Stop); keep draining until the end.
    if (!client_gone && !writer->Write(e)) client_gone = true;
  }
  runner.join();
  return handoff->status;
}

// The three handlers share this: the token's verdict and the stream cap first, the request read
// on the stream's thread, a client gone mid-move stops the arm.
template <typename Request, typename Read>
grpc::ServerWriteReactor<v1::MoveEvent>* StartMove(grpc::CallbackServerContext* ctx,
                                                   ConcurrencyLimit& streams,
                                                   grab::GrabController* controller,
                                                   const Request& request, Read read) {
  Status allowed = CallAuthorized(ctx);
  StatusOr<ConcurrencyLimit::Slot> slot = streams.Acquire();
  if (allowed.ok() && !slot.ok()) allowed = slot.status();
  grab::GrabController* c = allowed.ok() ? controller : nullptr;
  auto held = std::make_shared<std::optional<ConcurrencyLimit::Slot>>();
  if (slot.ok()) held->emplace(std::move(*slot));
  auto on_cancel = [c] {
    if (c) (void)c->Stop(grab::StopMode::kHoldPosition);
  };
  return new ThreadedWriter<v1::MoveEvent>(
      [c, request, read, allowed, held](ThreadedWriter<v1::MoveEvent>* writer) -> grpc::Status {
        if (!allowed.ok()) return ToGrpcStatus(allowed);
        if (!c) return ToGrpcStatus(NoServosStatus());
        StatusOr<MoveCall> call = read(*c, request);
        if (!call.ok()) return ToGrpcStatus(call.status());
        return ToGrpcStatus(StreamMove(*call, writer));
      },
      on_cancel);
}

}  // namespace

grpc::ServerWriteReactor<v1::MoveEvent>* ArmPlannerService::MoveToJoints(
    grpc::CallbackServerContext* ctx, const v1::MoveToJointsRequest* request) {
  const int max_objects = limits_.max_scene_objects;
  const ArmModel* model = &model_;
  return StartMove(
      ctx, stream_limit(), Controller(), *request,
      [model, max_objects](grab::GrabController& c,
                           const v1::MoveToJointsRequest& req) -> StatusOr<MoveCall> {
        ASSIGN_OR_RETURN(grab::MoveToJointsRequest r, ReadMoveToJoints(*model, req, max_objects));
        return MoveCall([&c, r](const grab::MoveSink& sink) { return c.MoveToJoints(r, sink); });
      });
}

grpc::ServerWriteReactor<v1::MoveEvent>* ArmPlannerService::MoveToPoint(
    grpc::CallbackServerContext* ctx, const v1::MoveToPointRequest* request) {
  const int max_objects = limits_.max_scene_objects;
  const ArmModel* model = &model_;
  return StartMove(
      ctx, stream_limit(), Controller(), *request,
      [model, max_objects](grab::GrabController& c,
                           const v1::MoveToPointRequest& req) -> StatusOr<MoveCall> {
        ASSIGN_OR_RETURN(grab::MoveToPointRequest r, ReadMoveToPoint(*model, req, max_objects));
        return MoveCall([&c, r](const grab::MoveSink& sink) { return c.MoveToPoint(r, sink); });
      });
}

grpc::ServerWriteReactor<v1::MoveEvent>* ArmPlannerService::ExecuteTrajectory(
    grpc::CallbackServerContext* ctx, const v1::ExecuteTrajectoryRequest* request) {
  const int max_objects = limits_.max_scene_objects;
  const ArmModel* model = &model_;
  return StartMove(
      ctx, stream_limit(), Controller(), *request,
      [model, max_objects](grab::GrabController& c,
                           const v1::ExecuteTrajectoryRequest& req) -> StatusOr<MoveCall> {
        ASSIGN_OR_RETURN(grab::ExecuteTrajectoryRequest r,
                         ReadExecuteTrajectory(*model, req, max_objects));
        return MoveCall(
            [&c, r](const grab::MoveSink& sink) { return c.ExecuteTrajectory(r, sink); });
      });
}

}  // namespace armplan::rpc
