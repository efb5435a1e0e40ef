// Checks a joint trajectory from anyone (a client's ExecuteTrajectory, or our own plan) before a
// single goal leaves for the servos: well-formed, starting where the arm is, inside the joint,
// velocity and acceleration limits, and free of collisions along every segment, checked densely
// at the config's workspace resolution against the scene now in the collision world.
//
//   TrajectoryCheck c = CheckTrajectory(model, &world, measured_rad, trajectory, {});
//   if (!c.ok()) Refuse(c.code, c.message);   // nothing moved
#pragma once

#include <cstdint>
#include <string>

#include "planner/collision/collision_world.h"
#include "planner/model/arm_model.h"
#include "planner/motion/time_parameterization.h"

namespace armplan::motion {

enum class TrajectoryCheckCode : std::uint8_t {
  kOk = 0,
  kMalformed,          //!< No points, NaN, wrong times (not strictly increasing from 0).
  kStartMismatch,      //!< The first point is farther than the tolerance from the measured joints.
  kJointLimit,         //!< A point outside a joint's position limits.
  kVelocityLimit,      //!< A declared or finite-difference speed over the joint's limit.
  kAccelerationLimit,  //!< A change of speed between two points over the joint's limit.
  kCollision,          //!< A state along a segment touches the scene, the vehicle or itself.
};
//! "OK", "MALFORMED", "START_MISMATCH", ...
const char* TrajectoryCheckCodeName(TrajectoryCheckCode code);

struct TrajectoryCheckOptions {
  //! The first point must be within this of the measured joints, per joint [rad]. It equals the
  //! executor's settle tolerance (0.06 rad): an arm that settled at a goal under load starts
  //! there, and anything farther would be a jump at the first cycle.
  double start_tolerance_rad = 0.06;
  //! Velocity and acceleration limits are the config's times (1 + this): a plan that
  //! TimeParameterize made at scaling 1 passes (its samples sit on the limit to rounding).
  double limit_tolerance = 1e-3;
};

struct TrajectoryCheck {
  bool ok() const { return code == TrajectoryCheckCode::kOk; }
  TrajectoryCheckCode code = TrajectoryCheckCode::kOk;
  //! What broke, with the point, the joint, the value and the bound; empty when ok.
  std::string message;
  int point_index = -1;  //!< The offending point (the segment's end for a collision).
};

//! world (may be null: no collision check) holds the scene and jaw opening to check against.
TrajectoryCheck CheckTrajectory(const ArmModel& model, const collision::CollisionWorld* world,
                                const ArmJoints& measured_rad, const JointTrajectory& trajectory,
                                const TrajectoryCheckOptions& options = {});

}  // namespace armplan::motion
