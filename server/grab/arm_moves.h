// What the controller's moves take and report (MoveToJoints, MoveToPoint, ExecuteTrajectory in
// GrabController, arm_moves.cc): one checked motion at a time, sharing the grab's exclusivity,
// executor and Stop.
//
//   StatusOr<MoveResult> r = controller.MoveToJoints(
//       MoveToJointsRequest{.joints_rad = {0, 0.2, 1.4, 0}, .jaw_opening_m = 0.05}, sink);
//   // refused (nothing moved): !r.ok(), the status says why; else r->outcome
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "planner/collision/collision_world.h"
#include "planner/model/arm_model.h"
#include "planner/model/servo_map.h"
#include "planner/motion/time_parameterization.h"
#include "planner/motion/trajectory_checks.h"

namespace armplan::grab {

enum class MoveOutcome : std::uint8_t {
  kSucceeded = 0,  //!< Followed and settled on the last point.
  kStopped,        //!< Stop: holding (or limp) where it was; not homed any more.
  kFaulted,        //!< A device fault: FAULT, holding where it was; not homed any more.
};
const char* MoveOutcomeName(MoveOutcome outcome);

enum class MovePhase : std::uint8_t {
  kAccepted = 0,  //!< Every check passed; the trajectory that will run is in the event.
  kMoving,        //!< One per control cycle while it runs.
  kDone,          //!< The final event, with the outcome.
};
const char* MovePhaseName(MovePhase phase);

struct MoveEvent {
  MovePhase phase = MovePhase::kAccepted;
  double fraction_done = 0;  //!< Time along the trajectory over its duration, 0..1.
  JointVector joints_rad{};  //!< Read back this cycle (the gripper last) [rad].
  //! Largest |measured - planned at this time| of the arm joints [rad].
  double tracking_error_rad = 0;
  double time_s = 0;                                           //!< Controller clock [s].
  Eigen::Vector3d gripper_center_m = Eigen::Vector3d::Zero();  //!< FK of joints_rad [m].
  double jaw_opening_m = 0;  //!< From the gripper angle read back [m].
  bool final = false;
  MoveOutcome outcome = MoveOutcome::kSucceeded;        //!< When final.
  std::string message;                                  //!< Accepted: how; final: why it ended.
  const motion::JointTrajectory* trajectory = nullptr;  //!< Accepted: what will run.
  double duration_s = 0;                                //!< The trajectory's [s].
};
using MoveSink = std::function<void(const MoveEvent&)>;

struct MoveResult {
  MoveOutcome outcome = MoveOutcome::kSucceeded;
  std::string message;
  int cycles = 0;
};

//! Checks and planning of the moves; GrabOptions::move holds the server's.
struct MoveOptions {
  motion::TrajectoryCheckOptions check;
  //! A level gripper (MoveToPoint without a tilt bound) is |tilt| within this [rad]: ComputeIk's
  //! refinement default, well inside what a tall cylinder tolerates.
  double level_tilt_rad = 0.02;
  double ik_position_tolerance_m = 1e-4;  //!< Gripper centre on the target within this [m].
  double ik_time_cap_s = 0.05;            //!< Refinement's cap; far below the move itself [s].
};

struct MoveToJointsRequest {
  ArmJoints joints_rad{};               //!< base_yaw, shoulder, elbow, wrist_roll [rad].
  std::optional<double> jaw_opening_m;  //!< Empty: the jaws stay as measured.
  collision::Scene scene;               //!< Besides the live scan's cylinders.
};

struct MoveToPointRequest {
  Eigen::Vector3d target_m = Eigen::Vector3d::Zero();  //!< Gripper centre, arm base frame [m].
  std::optional<double> max_tilt_rad;  //!< Empty: level (MoveOptions::level_tilt_rad).
  std::optional<double> jaw_opening_m;
  std::optional<double> wrist_roll_rad;  //!< Empty: as measured.
  bool allow_back = false;               //!< Also over-the-back configurations.
  collision::Scene scene;
};

struct ExecuteTrajectoryRequest {
  motion::JointTrajectory trajectory;
  std::optional<double> jaw_opening_m;
  collision::Scene scene;
};

//! What a move runs: the trajectory, the gripper goal held through it, and how it was made.
struct MovePlan {
  motion::JointTrajectory trajectory;
  double gripper_rad = 0;
  double jaw_opening_m = 0;
  std::string how;  //!< For the accepted event, e.g. "IK REFINED, tilt 0.0031 rad; planned".
};

}  // namespace armplan::grab
