// Domain status -> gRPC status.
#include "server/rpc/status_mapping.h"

namespace armplan::rpc {

grpc::Status ToGrpcStatus(const Status& status) {
  if (status.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(status.code()), status.message());
}

StatusCode IkStatusToCode(IkStatus status) {
  switch (status) {
    case IkStatus::kSolved: return StatusCode::kOk;
    case IkStatus::kInvalidInput:
    case IkStatus::kJawOutOfRange: return StatusCode::kInvalidArgument;
    case IkStatus::kTooFar:
    case IkStatus::kTooClose:
    case IkStatus::kOutsideHeightWindow:
    case IkStatus::kJointLimits: return StatusCode::kOutOfRange;
  }
  return StatusCode::kInternal;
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

}  // namespace armplan::rpc
