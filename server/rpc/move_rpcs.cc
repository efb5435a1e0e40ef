// Move RPCs: MoveToJoints, MoveToPoint, ExecuteTrajectory. Each reads its request, then the grab
// controller claims the arm, checks and runs the motion on the stream's motion thread
// (internal/motion_stream.h).
#include "server/grab/grab_controller.h"
#include "server/rpc/arm_planner_service.h"
#include "server/rpc/conversions.h"
#include "server/rpc/internal/motion_stream.h"
#include "server/rpc/move_requests.h"

namespace armplan::rpc {

namespace {

using internal::EventQueue;

// The sink a move's events go through: MOVING events the client has not taken yet are stale, so
// only the newest is kept.
grab::MoveSink ToQueue(EventQueue<v1::MoveEvent>& events) {
  return [&events](const grab::MoveEvent& e) {
    if (e.phase == grab::MovePhase::kMoving) {
      events.PushReplacing(ToProto(e), [](const v1::MoveEvent& newest) {
        return newest.state() == v1::MOVE_STATE_MOVING;
      });
    } else {
      events.Push(ToProto(e));
    }
  };
}

// The three handlers: the request read with `read`, the move run with `run`; a refusal comes back
// as the call's status before any event.
template <typename ProtoRequest, typename Request>
grpc::ServerWriteReactor<v1::MoveEvent>* StartMove(
    grpc::CallbackServerContext* ctx, ConcurrencyLimit& streams, grab::GrabController* controller,
    const ArmModel& model, int max_scene_objects, const ProtoRequest& request,
    StatusOr<Request> (*read)(const ArmModel&, const ProtoRequest&, int),
    StatusOr<grab::MoveResult> (grab::GrabController::*run)(const Request&,
                                                            const grab::MoveSink&)) {
  return internal::StreamMotion<v1::MoveEvent>(
      ctx, streams, controller,
      [&model, max_scene_objects, request, read, run](grab::GrabController& c,
                                                      EventQueue<v1::MoveEvent>& events) -> Status {
        ASSIGN_OR_RETURN(const Request r, read(model, request, max_scene_objects));
        return (c.*run)(r, ToQueue(events)).status();
      });
}

}  // namespace

grpc::ServerWriteReactor<v1::MoveEvent>* ArmPlannerService::MoveToJoints(
    grpc::CallbackServerContext* ctx, const v1::MoveToJointsRequest* request) {
  return StartMove(ctx, stream_limit(), Controller(), model_, limits_.max_scene_objects, *request,
                   &ReadMoveToJoints, &grab::GrabController::MoveToJoints);
}

grpc::ServerWriteReactor<v1::MoveEvent>* ArmPlannerService::MoveToPoint(
    grpc::CallbackServerContext* ctx, const v1::MoveToPointRequest* request) {
  return StartMove(ctx, stream_limit(), Controller(), model_, limits_.max_scene_objects, *request,
                   &ReadMoveToPoint, &grab::GrabController::MoveToPoint);
}

grpc::ServerWriteReactor<v1::MoveEvent>* ArmPlannerService::ExecuteTrajectory(
    grpc::CallbackServerContext* ctx, const v1::ExecuteTrajectoryRequest* request) {
  return StartMove(ctx, stream_limit(), Controller(), model_, limits_.max_scene_objects, *request,
                   &ReadExecuteTrajectory, &grab::GrabController::ExecuteTrajectory);
}

}  // namespace armplan::rpc
