// Domain outcome -> gRPC status, every decision of the service in one file.
#include "server/rpc/status_mapping.h"

namespace armplan::rpc {

grpc::Status ToGrpcStatus(const Status& status) {
  if (status.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(status.code()), status.message());
}

StatusCode IkResponseCode(v1::IkStatus status) {
  switch (status) {
    case v1::IK_STATUS_SOLVED: return StatusCode::kOk;
    case v1::IK_STATUS_INVALID_INPUT:
    case v1::IK_STATUS_JAW_OUT_OF_RANGE: return StatusCode::kInvalidArgument;
    case v1::IK_STATUS_TOO_FAR:
    case v1::IK_STATUS_TOO_CLOSE:
    case v1::IK_STATUS_OUTSIDE_HEIGHT_WINDOW:
    case v1::IK_STATUS_JOINT_LIMITS:
    case v1::IK_STATUS_UNREACHABLE: return StatusCode::kOutOfRange;
    case v1::IK_STATUS_TIMEOUT: return StatusCode::kDeadlineExceeded;
    default: return StatusCode::kInternal;
  }
}

Status RefinementCallStatus(const kinematics::IkSolveResult& result) {
  if (!result.ok() && result.failure == kinematics::IkFailure::kInvalidInput) {
    return InvalidArgumentError("refinement: " + result.Message());
  }
  return OkStatus();
}

Status PlanCallStatus(const motion::PlanResult& plan, bool deadline_bound) {
  if (plan.code == motion::PlanCode::kInvalidRequest) return InvalidArgumentError(plan.message);
  if (plan.code == motion::PlanCode::kTimedOut && deadline_bound) {
    return DeadlineExceededError("the call's deadline ended planning: " + plan.message);
  }
  return OkStatus();
}

Status HomeCallStatus(const grab::GrabResult& result) {
  switch (result.outcome) {
    case grab::GrabOutcome::kSucceeded:
      return OkStatus();
    case grab::GrabOutcome::kStopped:
      return Status(StatusCode::kAborted, "home was stopped: " + result.message);
    default:
      return Status(StatusCode::kAborted, "home failed: " + result.message);
  }
}

Status NoServosStatus() {
  return UnavailableError(
      "no servo bus: expected armplan-server started with --servo-port (motion RPCs need it)");
}

Status NotSimStatus() {
  return FailedPreconditionError(
      "sim RPC: expected armplan-server started with --sim, got a server on real devices");
}

Status NoLidarStatus() {
  return FailedPreconditionError(
      "scan: expected a LaserScan in the request; this server has no live LIDAR "
      "(start it with --lidar-port)");
}

Status LidarUnavailableStatus(const Status& cause) {
  return UnavailableError("live LIDAR: " + cause.message());
}

}  // namespace armplan::rpc
