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

}  // namespace armplan::rpc
