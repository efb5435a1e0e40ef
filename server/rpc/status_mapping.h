// The one place that turns domain results into gRPC statuses (ARCHITECTURE.md).
#pragma once

#include <grpcpp/support/status.h>

#include "armplan/v1/arm_planner.pb.h"
#include "common/status.h"
#include "planner/kinematics/arm_kinematics.h"

namespace armplan::rpc {

//! Same code, same message: armplan::StatusCode is gRPC's canonical code set.
grpc::Status ToGrpcStatus(const Status& status);

//! An analytic IK verdict as a call status: OK when solved, INVALID_ARGUMENT for a malformed
//! request (NaN, jaw outside its range), OUT_OF_RANGE for a valid target the arm cannot reach.
StatusCode IkStatusToCode(IkStatus status);
//! The same for a ComputeIk answer, refinement's verdicts included: UNREACHABLE and JOINT_LIMITS
//! are OUT_OF_RANGE, TIMEOUT is DEADLINE_EXCEEDED.
StatusCode IkResponseCode(v1::IkStatus status);

}  // namespace armplan::rpc
