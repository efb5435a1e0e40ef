// Move RPCs: MoveToJoints, MoveToPoint, ExecuteTrajectory. Each reads its request here, then the
// grab controller claims the arm, checks and runs the motion on a thread of its own (like Grab),
// handing its events over through a queue to the client's stream.
#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <numbers>
#include <optional>
#include <thread>

#include "common/str_format.h"
#include "server/grab/grab_controller.h"
#include "server/rpc/arm_planner_service.h"
#include "server/rpc/conversions.h"
#include "server/rpc/internal/reactors.h"
#include "server/rpc/request_checks.h"
#include "server/rpc/status_mapping.h"

namespace armplan::rpc {

using internal::ThreadedWriter;

namespace {

// At most this many points in one ExecuteTrajectory: a minute at the 20 ms control period, ten
// times over.
constexpr int kMaxTrajectoryPoints = 30000;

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

StatusOr<std::optional<double>> ReadJaw(const ArmModel& model, bool has, double jaw_m) {
  if (!has) return std::optional<double>();
  RETURN_IF_ERROR(CheckJawOpening(model, "jaw_opening_m", jaw_m));
  return std::optional<double>(jaw_m);
}

StatusOr<motion::JointTrajectory> ReadTrajectory(const v1::JointTrajectory& in) {
  if (in.points_size() > kMaxTrajectoryPoints) {
    return FieldError("trajectory.points", StrFormat("at most %d points", kMaxTrajectoryPoints),
                      std::to_string(in.points_size()));
  }
  motion::JointTrajectory t;
  t.duration_s = in.duration_s();
  t.points.reserve(static_cast<std::size_t>(in.points_size()));
  for (int k = 0; k < in.points_size(); ++k) {
    const v1::TrajectoryPoint& p = in.points(k);
    motion::TrajectoryPoint q;
    q.time_from_start_s = p.time_from_start_s();
    const std::string field = StrFormat("trajectory.points[%d]", k);
    ASSIGN_OR_RETURN(q.positions_rad, ReadJoints(p.positions_rad(), field + ".positions_rad"));
    // Velocities may be left out (zero); the checks use the positions' differences too.
    if (p.velocities_rad_per_s_size() != 0) {
      ASSIGN_OR_RETURN(q.velocities_rad_per_s,
                       ReadJoints(p.velocities_rad_per_s(), field + ".velocities_rad_per_s"));
    }
    t.points.push_back(q);
  }
  if (!t.points.empty() && !(t.duration_s >= t.points.back().time_from_start_s)) {
    t.duration_s = t.points.back().time_from_start_s;
  }
  return t;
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
        grab::MoveToJointsRequest r;
        ASSIGN_OR_RETURN(r.joints_rad, ReadJoints(req.joints_rad(), "joints_rad"));
        ASSIGN_OR_RETURN(r.jaw_opening_m,
                         ReadJaw(*model, req.has_jaw_opening_m(), req.jaw_opening_m()));
        ASSIGN_OR_RETURN(r.scene, ReadScene(req.scene(), max_objects));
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
        grab::MoveToPointRequest r;
        if (!req.has_target()) return FieldError("target", "a point", "none");
        ASSIGN_OR_RETURN(r.target_m, ReadPoint(req.target(), "target"));
        if (req.has_max_tilt_rad()) {
          RETURN_IF_ERROR(
              CheckInRange("max_tilt_rad", req.max_tilt_rad(), 0, std::numbers::pi / 2, "rad"));
          r.max_tilt_rad = req.max_tilt_rad();
        }
        ASSIGN_OR_RETURN(r.jaw_opening_m,
                         ReadJaw(*model, req.has_jaw_opening_m(), req.jaw_opening_m()));
        if (req.has_wrist_roll_rad()) {
          RETURN_IF_ERROR(CheckFinite("wrist_roll_rad", req.wrist_roll_rad()));
          r.wrist_roll_rad = req.wrist_roll_rad();
        }
        r.allow_back = req.allow_back();
        ASSIGN_OR_RETURN(r.scene, ReadScene(req.scene(), max_objects));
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
        grab::ExecuteTrajectoryRequest r;
        ASSIGN_OR_RETURN(r.trajectory, ReadTrajectory(req.trajectory()));
        ASSIGN_OR_RETURN(r.jaw_opening_m,
                         ReadJaw(*model, req.has_jaw_opening_m(), req.jaw_opening_m()));
        ASSIGN_OR_RETURN(r.scene, ReadScene(req.scene(), max_objects));
        return MoveCall(
            [&c, r](const grab::MoveSink& sink) { return c.ExecuteTrajectory(r, sink); });
      });
}

}  // namespace armplan::rpc
