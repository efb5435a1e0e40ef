// The one place that turns domain results into gRPC statuses (ARCHITECTURE.md): a call's status
// is OK when its answer travels in the response (an IK verdict, a plan code, a grab outcome
// event), and one of these otherwise.
#pragma once

#include <grpcpp/support/status.h>

#include <string>

#include "armplan/v1/arm_planner.pb.h"
#include "common/status.h"
#include "planner/kinematics/ik_refinement.h"
#include "planner/motion/motion_planner.h"
#include "server/grab/grab_controller.h"

namespace armplan::rpc {

//! Same code, same message: armplan::StatusCode is gRPC's canonical code set.
grpc::Status ToGrpcStatus(const Status& status);

//! A ComputeIk answer as the call's status: OK when solved, INVALID_ARGUMENT for a malformed
//! request (NaN, jaw outside its range), OUT_OF_RANGE for a valid target the arm cannot reach
//! (UNREACHABLE, JOINT_LIMITS), DEADLINE_EXCEEDED for refinement's TIMEOUT.
StatusCode IkResponseCode(v1::IkStatus status);
//! Refinement that refused its input is INVALID_ARGUMENT; any other answer travels in the
//! response (OK).
Status RefinementCallStatus(const kinematics::IkSolveResult& result);
//! PlanMotion: a malformed request is INVALID_ARGUMENT, a timeout that the client's deadline
//! (not the request's budget) caused is DEADLINE_EXCEEDED; every other code travels in the
//! response (OK).
Status PlanCallStatus(const motion::PlanResult& plan, bool deadline_bound);
//! Home: OK at neutral; ABORTED when stopped or failed on the way.
Status HomeCallStatus(const grab::GrabResult& result);

//! Motion RPCs on a server without servos: UNAVAILABLE.
Status NoServosStatus();
//! Sim RPCs on a server on real devices: FAILED_PRECONDITION.
Status NotSimStatus();
//! DetectTargets without a scan on a server without a LIDAR: FAILED_PRECONDITION.
Status NoLidarStatus();
//! The live LIDAR did not answer: UNAVAILABLE.
Status LidarUnavailableStatus(const Status& cause);

}  // namespace armplan::rpc
