// Sim-only RPCs: the twin's ground truth and fault injection (armplan-server --sim).
#include <algorithm>
#include <cstdint>

#include "drivers/twin/sim_world.h"
#include "server/rpc/arm_planner_service.h"
#include "server/rpc/auth.h"
#include "server/rpc/status_mapping.h"

namespace armplan::rpc {

namespace {
Status NotSim() {
  return FailedPreconditionError(
      "sim RPC: expected armplan-server started with --sim, got a server on real devices");
}
}  // namespace

grpc::ServerUnaryReactor* ArmPlannerService::GetSimTruth(grpc::CallbackServerContext* ctx,
                                                         const v1::GetSimTruthRequest* request,
                                                         v1::SimTruth* response) {
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  if (Status allowed = CallAuthorized(ctx); !allowed.ok()) {
    reactor->Finish(ToGrpcStatus(allowed));
    return reactor;
  }
  if (!sim_) {
    reactor->Finish(ToGrpcStatus(NotSim()));
    return reactor;
  }
  const twin::SimTruth t = sim_->Truth(request->events_after());
  response->set_time_s(t.time_s);
  for (double q : t.joints_rad) response->add_joints_rad(q);
  for (const twin::ObjectState& o : t.objects) {
    v1::SimObject* out = response->add_objects();
    out->set_name(o.name);
    out->set_is_static(o.is_static);
    out->mutable_position()->set_x_m(o.position_m.x());
    out->mutable_position()->set_y_m(o.position_m.y());
    out->mutable_position()->set_z_m(o.position_m.z());
    out->set_qw(o.orientation.w());
    out->set_qx(o.orientation.x());
    out->set_qy(o.orientation.y());
    out->set_qz(o.orientation.z());
    out->set_tilt_rad(o.tilt_rad);
    out->set_speed_m_per_s(o.speed_m_per_s);
    out->set_grasped(o.grasped);
    out->set_tipped(o.tipped);
  }
  for (const twin::SimEvent& e : t.events) {
    v1::SimEvent* out = response->add_events();
    out->set_seq(e.seq);
    out->set_time_s(e.event.time_s);
    out->set_kind(twin::EventKindName(e.event.kind));
    out->set_object(e.event.object);
    out->set_detail(e.event.detail);
  }
  response->set_last_seq(t.last_seq);
  response->set_unsafe_commands(t.unsafe_commands);
  reactor->Finish(grpc::Status::OK);
  return reactor;
}

grpc::ServerUnaryReactor* ArmPlannerService::InjectSimFault(
    grpc::CallbackServerContext* ctx, const v1::InjectSimFaultRequest* request,
    v1::InjectSimFaultResponse*) {
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  Status s = [&]() -> Status {
    if (Status allowed = CallAuthorized(ctx); !allowed.ok()) return allowed;
    if (!sim_) return NotSim();
    twin::SimFault f{.servo_id = request->servo_id(),
                     .count = request->count(),
                     .alarm_bits = static_cast<int>(std::min<std::uint32_t>(request->alarm_bits(), 0xFFFF))};
    switch (request->kind()) {
      case v1::SERVO_DISCONNECT: f.kind = twin::SimFaultKind::kServoDisconnect; break;
      case v1::SERVO_RECONNECT: f.kind = twin::SimFaultKind::kServoReconnect; break;
      case v1::SERVO_DROP_REPLIES: f.kind = twin::SimFaultKind::kServoDropReplies; break;
      case v1::SERVO_CORRUPT_CHECKSUMS: f.kind = twin::SimFaultKind::kServoCorruptChecksums; break;
      case v1::SERVO_ALARM: f.kind = twin::SimFaultKind::kServoAlarm; break;
      case v1::LIDAR_DISCONNECT: f.kind = twin::SimFaultKind::kLidarDisconnect; break;
      case v1::LIDAR_RECONNECT: f.kind = twin::SimFaultKind::kLidarReconnect; break;
      case v1::LIDAR_GARBLE: f.kind = twin::SimFaultKind::kLidarGarble; break;
      default:
        return InvalidArgumentError(
            "kind: expected one of SERVO_DISCONNECT .. LIDAR_GARBLE (1-8), got " +
            std::to_string(request->kind()));
    }
    return sim_->InjectFault(f);
  }();
  reactor->Finish(ToGrpcStatus(s));
  return reactor;
}

}  // namespace armplan::rpc
