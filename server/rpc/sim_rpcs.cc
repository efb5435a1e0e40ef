// Sim-only RPCs: the simulator's ground truth and fault injection (armplan-server --sim), through
// the SimControl interface (server/sim_control.h).
#include <algorithm>
#include <cstdint>
#include <string>

#include "server/rpc/arm_planner_service.h"
#include "server/rpc/conversions.h"
#include "server/rpc/internal/reactors.h"
#include "server/rpc/request_checks.h"
#include "server/rpc/status_mapping.h"

namespace armplan::rpc {
namespace {

StatusOr<SimFaultKind> ReadFaultKind(v1::SimFaultKind kind) {
  switch (kind) {
    case v1::SIM_FAULT_KIND_SERVO_DISCONNECT:
      return SimFaultKind::kServoDisconnect;
    case v1::SIM_FAULT_KIND_SERVO_RECONNECT:
      return SimFaultKind::kServoReconnect;
    case v1::SIM_FAULT_KIND_SERVO_DROP_REPLIES:
      return SimFaultKind::kServoDropReplies;
    case v1::SIM_FAULT_KIND_SERVO_CORRUPT_CHECKSUMS:
      return SimFaultKind::kServoCorruptChecksums;
    case v1::SIM_FAULT_KIND_SERVO_ALARM:
      return SimFaultKind::kServoAlarm;
    case v1::SIM_FAULT_KIND_LIDAR_DISCONNECT:
      return SimFaultKind::kLidarDisconnect;
    case v1::SIM_FAULT_KIND_LIDAR_RECONNECT:
      return SimFaultKind::kLidarReconnect;
    case v1::SIM_FAULT_KIND_LIDAR_GARBLE:
      return SimFaultKind::kLidarGarble;
    default:
      return FieldError("kind", "one of SIM_FAULT_KIND_SERVO_DISCONNECT .. SIM_FAULT_KIND_LIDAR_GARBLE (1-8)",
                        std::to_string(kind));
  }
}

}  // namespace

grpc::ServerUnaryReactor* ArmPlannerService::GetSimTruth(grpc::CallbackServerContext* ctx,
                                                         const v1::GetSimTruthRequest* request,
                                                         v1::SimTruth* response) {
  return internal::Answer(ctx, [&]() -> Status {
    if (!sim_) return NotSimStatus();
    SimTruthToProto(sim_->Truth(request->events_after()), response);
    return OkStatus();
  });
}

grpc::ServerUnaryReactor* ArmPlannerService::InjectSimFault(
    grpc::CallbackServerContext* ctx, const v1::InjectSimFaultRequest* request,
    v1::InjectSimFaultResponse*) {
  return internal::Answer(ctx, [&]() -> Status {
    if (!sim_) return NotSimStatus();
    SimFault f{
        .servo_id = request->servo_id(),
        .count = request->count(),
        .alarm_bits = static_cast<int>(std::min<std::uint32_t>(request->alarm_bits(), 0xFFFF))};
    ASSIGN_OR_RETURN(f.kind, ReadFaultKind(request->kind()));
    return sim_->InjectFault(f);
  });
}

}  // namespace armplan::rpc
