// The physical floor of a grab's motions (issue 16): the least time each motion of the cycle could
// take along the same path under the config's joint limits (100 % of them, not the grab's
// scalings), and each gripper move at the moving speed it was given. GrabResult::steps holds both,
// the measured time and the floor, per motion; the grab campaign sums them per cycle.
//
//   double floor_s = grab::TrajectoryFloorS(model, trajectory);
//   double close_s = grab::GripperFloorS(model, from_rad, to_rad, speed_units);
#pragma once

#include "planner/model/arm_model.h"
#include "planner/motion/time_parameterization.h"

namespace armplan::grab {

//! The least time to follow the trajectory's path (its points, in order) from rest to rest under
//! the config's velocity and acceleration limits (motion::MinimumPathDuration) [s].
double TrajectoryFloorS(const ArmModel& model, const motion::JointTrajectory& trajectory);

//! The gripper from from_rad to to_rad at moving_speed_units (capped at its configured speed)
//! all the way: the gripper's closing time at its moving speed [s].
double GripperFloorS(const ArmModel& model, double from_rad, double to_rad,
                     int moving_speed_units);

}  // namespace armplan::grab
