// Grip RPCs: Grip (the gripper alone, a stream of load samples and the outcome) and
// SuggestGripThreshold (the threshold from tuning runs). The grip runs on its own thread, like a
// grab: a slow client never holds the gripper between two control cycles.
#include <vector>

#include "server/grab/grab_controller.h"
#include "server/grab/grip_tuning.h"
#include "server/rpc/arm_planner_service.h"
#include "server/rpc/internal/motion_stream.h"
#include "server/rpc/internal/reactors.h"
#include "server/rpc/request_checks.h"

namespace armplan::rpc {
namespace {

v1::GripOutcome ToProto(grab::GripOutcome o) {
  switch (o) {
    case grab::GripOutcome::kHolding:
      return v1::GRIP_OUTCOME_HOLDING;
    case grab::GripOutcome::kClosedOnAir:
      return v1::GRIP_OUTCOME_CLOSED_ON_AIR;
    case grab::GripOutcome::kOpened:
      return v1::GRIP_OUTCOME_OPENED;
    case grab::GripOutcome::kContact:
      return v1::GRIP_OUTCOME_CONTACT;
    case grab::GripOutcome::kStopped:
      return v1::GRIP_OUTCOME_STOPPED;
    case grab::GripOutcome::kFaulted:
      return v1::GRIP_OUTCOME_FAULTED;
  }
  return v1::GRIP_OUTCOME_UNSPECIFIED;
}

void ToProto(const grab::LoadDistribution& d, v1::LoadDistribution* out) {
  out->set_count(d.count);
  out->set_min(d.min);
  out->set_median(d.median);
  out->set_max(d.max);
}

// The request's action, threshold and opening, checked.
StatusOr<grab::GripRequest> ReadGripRequest(const ArmModel& model, const v1::GripRequest& req) {
  grab::GripRequest g;
  switch (req.action()) {
    case v1::GRIP_ACTION_OPEN:
      g.action = grab::GripAction::kOpen;
      break;
    case v1::GRIP_ACTION_CLOSE:
      g.action = grab::GripAction::kClose;
      break;
    case v1::GRIP_ACTION_MEASURE:
      g.action = grab::GripAction::kMeasure;
      break;
    default:
      return FieldError("action", "GRIP_ACTION_OPEN, _CLOSE or _MEASURE",
                        std::to_string(req.action()));
  }
  if (req.has_load_threshold()) {
    if (g.action != grab::GripAction::kClose) {
      return FieldError("load_threshold", "none except with GRIP_ACTION_CLOSE",
                        std::to_string(req.load_threshold()));
    }
    if (req.load_threshold() < 1 || req.load_threshold() > 1023) {
      return FieldError("load_threshold", "1..1023 (0.1 % of stall torque)",
                        std::to_string(req.load_threshold()));
    }
    g.load_threshold = req.load_threshold();
  }
  if (req.has_jaw_opening_m()) {
    if (g.action != grab::GripAction::kOpen) {
      return FieldError("jaw_opening_m", "none except with GRIP_ACTION_OPEN",
                        Got(req.jaw_opening_m()));
    }
    RETURN_IF_ERROR(CheckJawOpening(model, "jaw_opening_m", req.jaw_opening_m()));
    g.open_gripper_rad = model.GripperAngleFromJawOpening(req.jaw_opening_m());
  }
  return g;
}

// One grip: its samples as they come, then its result.
Status RunGrip(grab::GrabController& controller, const ArmModel& model, const grab::GripRequest& g,
               internal::EventQueue<v1::GripEvent>& events) {
  ASSIGN_OR_RETURN(const grab::GripResult r,
                   controller.OperateGripper(g, [&](const grab::GripSample& s) {
                     v1::GripEvent e;
                     v1::GripSample* out = e.mutable_sample();
                     out->set_time_s(s.time_s);
                     out->set_gripper_rad(s.gripper_rad);
                     out->set_jaw_opening_m(model.JawOpeningFromGripperAngle(s.gripper_rad));
                     out->set_load(s.load);
                     out->set_load_toward_goal(s.load_toward_goal);
                     events.Push(std::move(e));
                   }));
  v1::GripEvent e;
  v1::GripResult* out = e.mutable_result();
  out->set_outcome(ToProto(r.outcome));
  out->set_message(r.message);
  out->set_gripper_rad(r.gripper_rad);
  out->set_jaw_opening_m(model.JawOpeningFromGripperAngle(r.gripper_rad));
  out->set_load_toward_goal(r.load_toward_goal);
  out->set_peak_load(r.peak_load);
  out->set_load_threshold(r.load_threshold);
  out->set_hold_rad(r.hold_rad);
  events.Push(std::move(e));
  return OkStatus();
}

}  // namespace

grpc::ServerWriteReactor<v1::GripEvent>* ArmPlannerService::Grip(grpc::CallbackServerContext* ctx,
                                                                 const v1::GripRequest* request) {
  const ArmModel* model = &model_;
  return internal::StreamMotion<v1::GripEvent>(
      ctx, stream_limit(), Controller(),
      [model, req = *request](grab::GrabController& c,
                              internal::EventQueue<v1::GripEvent>& events) -> Status {
        ASSIGN_OR_RETURN(const grab::GripRequest g, ReadGripRequest(*model, req));
        return RunGrip(c, *model, g, events);
      });
}

grpc::ServerUnaryReactor* ArmPlannerService::SuggestGripThreshold(
    grpc::CallbackServerContext* ctx, const v1::SuggestGripThresholdRequest* request,
    v1::SuggestGripThresholdResponse* response) {
  return internal::Answer(ctx, [&]() -> Status {
    const std::vector<int> air(request->air_peak_loads().begin(), request->air_peak_loads().end());
    const std::vector<int> object(request->object_contact_loads().begin(),
                                  request->object_contact_loads().end());
    ASSIGN_OR_RETURN(const grab::GripThresholdSuggestion s,
                     grab::SuggestGripThreshold(air, object));
    response->set_separated(s.separated);
    response->set_load_threshold(s.load_threshold);
    response->set_air_margin(s.air_margin);
    response->set_object_margin(s.object_margin);
    response->set_air_margin_fraction(s.air_margin_fraction);
    response->set_object_margin_fraction(s.object_margin_fraction);
    ToProto(s.air, response->mutable_air());
    ToProto(s.object, response->mutable_object());
    response->set_message(s.message);
    return OkStatus();
  });
}

}  // namespace armplan::rpc
