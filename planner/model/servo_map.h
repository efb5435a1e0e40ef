// Joint angle <-> servo position ticks (docs/KINEMATICS.md, "Joints and servos"):
//   ticks = center + direction * angle / rad_per_tick + zero_offset_ticks
// The mirrored servo of a pair has the opposite direction; both get their ticks from the same
// joint angle, so a pair never fights unless its zero offsets are wrong.
#pragma once

#include <array>
#include <vector>

#include "common/status.h"
#include "planner/model/arm_model.h"

namespace armplan {

using JointVector = std::array<double, kNumJoints>;  //!< All five joints [rad], Joint order.

struct ServoGoal {
  int id = 0;
  int ticks = 0;
};

//! Exact (unrounded) tick value for a joint angle on one servo.
double JointToTicksExact(const ServoModel& servo, const ServoSpec& spec, double angle_rad);
//! Joint angle that a tick value on one servo stands for [rad].
double TicksToJoint(const ServoModel& servo, const ServoSpec& spec, int ticks);

//! Goal ticks for every servo of every joint, rounded to the nearest tick. Refuses (and sends
//! nothing) if any joint is outside its limits or any tick outside the servo's range.
StatusOr<std::vector<ServoGoal>> JointsToServoGoals(const ArmModel& model, const JointVector& q);
//! The joint angles the servos will actually hold for q: q rounded to whole ticks (first servo
//! of each joint).
JointVector QuantizeJoints(const ArmModel& model, const JointVector& q);

}  // namespace armplan
