// The move RPCs' requests read and checked at the API edge (move_rpcs.cc, and the RPC fuzzer):
// "field: expected X, got Y" for anything malformed, before the controller sees them.
//
//   ASSIGN_OR_RETURN(grab::ExecuteTrajectoryRequest r, ReadExecuteTrajectory(model, req, 256));
#pragma once

#include "armplan/v1/arm_planner.pb.h"
#include "common/status.h"
#include "planner/model/arm_model.h"
#include "server/grab/arm_moves.h"

namespace armplan::rpc {

//! At most this many points in one ExecuteTrajectory: a minute at the 20 ms control period, ten
//! times over.
inline constexpr int kMaxTrajectoryPoints = 30000;

StatusOr<grab::MoveToJointsRequest> ReadMoveToJoints(const ArmModel& model,
                                                     const v1::MoveToJointsRequest& request,
                                                     int max_scene_objects);
StatusOr<grab::MoveToPointRequest> ReadMoveToPoint(const ArmModel& model,
                                                   const v1::MoveToPointRequest& request,
                                                   int max_scene_objects);
//! Points need 4 positions each and 4 velocities or none (zeros); the times and limits are the
//! controller's checks (motion/trajectory_checks.h).
StatusOr<grab::ExecuteTrajectoryRequest> ReadExecuteTrajectory(
    const ArmModel& model, const v1::ExecuteTrajectoryRequest& request, int max_scene_objects);

}  // namespace armplan::rpc
