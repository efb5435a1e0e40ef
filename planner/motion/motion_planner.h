// Joint-space motion planning for the arm (docs/MOTION.md): OMPL planners over the four arm
// joints, the collision world of planner/collision, path simplification and smoothing, the
// straight level approach to a grasp, and time parameterisation. One MotionPlanner per arm
// model, built once and reused: OMPL's space, planners and buffers are made in Create().
//
//   StatusOr<std::unique_ptr<MotionPlanner>> planner = MotionPlanner::Create(model);
//   PlanRequest req;
//   req.start_rad = current;
//   req.goal = PlanGoal::LevelGrasp({0.25, 0.05}, /*approach_distance_m=*/0.05);
//   req.scene = scene_from_perception;
//   PlanResult res = (*planner)->Plan(req);
//   if (res.code == PlanCode::kSuccess) Execute(ToServoSegments(res.trajectory));
//
// Not thread-safe: one Plan() at a time per MotionPlanner (make one per worker thread).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"
#include "planner/collision/collision_world.h"
#include "planner/kinematics/arm_kinematics.h"
#include "planner/kinematics/ik_refinement.h"
#include "planner/model/arm_model.h"
#include "planner/motion/time_parameterization.h"
#include "planner/motion/trajectory_optimizer.h"

namespace armplan::motion {

//! MoveIt-like outcome of a plan; the server maps each to one gRPC status in one place.
enum class PlanCode : std::uint8_t {
  kSuccess = 0,
  kStartStateInCollision,  //!< Start touches something (message names the pair).
  kGoalInCollision,        //!< Every goal branch (or its approach) touches something.
  kNoIkSolution,           //!< The Cartesian goal has no IK solution (message says why).
  kPlanningFailed,         //!< The planner stopped without a path before the deadline.
  kTimedOut,               //!< The time budget ran out without a path.
  kInvalidGoal,            //!< Goal outside the joint limits, or the approach leaves its line.
  kInvalidRequest,         //!< Malformed request: NaN, bad budget, unknown planner, bad scene.
};
//! "SUCCESS", "START_STATE_IN_COLLISION", ...
const char* PlanCodeName(PlanCode code);

enum class PlannerId : std::uint8_t {
  kRrtConnect = 0,  //!< Bidirectional RRT: stops at the first path (default).
  kRrtStar,         //!< Asymptotically optimal: improves the path until the time budget ends.
};
//! "RRTConnect" or "RRTstar" (case-insensitive); "" is RRTConnect.
StatusOr<PlannerId> ParsePlannerId(std::string_view name);
const char* PlannerName(PlannerId id);

//! Where to go: a joint vector, a gripper position (three-vector IK, gripper tilt free) or a
//! level grasp of a vertical object at (x, y) (four-vector IK; the height follows from the reach).
struct PlanGoal {
  enum class Kind : std::uint8_t { kJoints, kPosition, kLevelGrasp };
  Kind kind = Kind::kJoints;
  ArmJoints joints_rad{};                                //!< kJoints.
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  //!< kPosition: gripper centre, base frame.
  Eigen::Vector2d grasp_xy_m = Eigen::Vector2d::Zero();  //!< kLevelGrasp: the object's axis.
  //! kLevelGrasp: the plan ends this far short of the grasp along the radial line (pre-grasp).
  double approach_distance_m = 0.05;
  double wrist_roll_rad = 1.5707963267948966;      //!< IK goals; pi/2 puts the jaws horizontal.
  bool allow_back = true;                          //!< IK goals: also try over-the-back branches.
  double min_height_m = -1e9, max_height_m = 1e9;  //!< kLevelGrasp: grasp height window [m].
  //! kLevelGrasp, the design card's fallback: when no four-vector (level) branch pair reaches the
  //! grasp inside the height window, the NLopt refinement (ik_refinement.h) looks for a grasp on
  //! the object's axis inside the window with |tilt| within this (the least tilt), the pre-grasp
  //! the approach distance short on the radial line inside the window (nearest the grasp's
  //! joints), and the approach follows the straight line between them by position-only IK within
  //! the same bound. 0: level only [rad].
  double max_tilt_rad = 0;

  static PlanGoal Joints(const ArmJoints& q);
  static PlanGoal Position(const Eigen::Vector3d& p_m);
  static PlanGoal LevelGrasp(const Eigen::Vector2d& xy_m, double approach_distance_m);
};

struct PlanRequest {
  ArmJoints start_rad{};
  double jaw_opening_m = 0.06;  //!< Held fixed during the plan; shapes the fingers [m].
  PlanGoal goal;
  collision::Scene scene;  //!< World obstacles and the held object.
  PlannerId planner = PlannerId::kRrtConnect;
  //! Wall-clock cap for the whole call (validation, IK, planning, simplification) [s]; the
  //! server passes min(request budget, time left to the gRPC deadline).
  double time_budget_s = 1.0;
  //! Seed for the planner's sampler and the shortcutting; empty draws one (returned in stats).
  std::optional<std::uint32_t> seed;
  //! Iteration cap for the planner (0: none); with a seed, makes RRT* reproducible.
  unsigned max_planner_iterations = 0;
  double velocity_scaling = 1.0;      //!< (0, 1], times the configured joint limits.
  double acceleration_scaling = 1.0;  //!< (0, 1].
  double control_period_s = 0.02;     //!< Trajectory sample period [s].
  bool simplify = true;               //!< Shortcut and reduce vertices (each re-validated).
  bool smooth = true;                 //!< B-spline smoothing after simplifying (re-validated).
  //! kLevelGrasp: also return the straight level approach from the pre-grasp to the grasp.
  bool append_approach = false;
  //! The scene cylinder being grasped (its fingers may touch it during the approach), or -1.
  int grasp_cylinder_index = -1;
  double approach_step_m = 0.005;  //!< IK samples along the approach line [m].
  //! Bound on the gripper centre's distance from the approach line [m].
  double max_approach_deviation_m = 0.01;
  double approach_velocity_scaling = 0.3;  //!< The approach is slower than the transfer.
  bool report_clearance = false;  //!< Fill stats.min_clearance_m (costs FCL distance calls).
  //! With append_approach and a grasp cylinder: after the grasp, lift the object straight up by
  //! lift_height_m, then retreat radially by the approach distance. The grasp cylinder leaves
  //! the scene and `held_object` is attached for both segments.
  bool append_lift_retreat = false;
  collision::AttachedCylinder held_object{0.015, 0.08, 0.002};
  double lift_height_m = 0.04;
  //! The retreat after the lift runs this far back along the radial line; negative: the
  //! approach distance (to above the pre-grasp) [m].
  double retreat_distance_m = -1;
  //! The lift and retreat use position-only IK, so the gripper may tilt; this bounds it [rad].
  double max_lift_tilt_rad = 0.35;
  //! After a sampled (not direct) path: optimise knots and durations (trajectory_optimizer.h);
  //! the sampled path stays when the optimiser fails, times out or is not faster.
  bool optimize = true;
  //! Signed distance the optimised path keeps from every body [m]; 0: collision-free only.
  //! The sampled path is not held to it (stats.min_clearance_m says what it has).
  double min_clearance_m = 0.0;
  //! Cap on the optimisation [s], within what is left of time_budget_s.
  double optimize_time_budget_s = 0.1;
  double duration_weight = 1.0;    //!< Objective weight of the duration [1/s].
  double smoothness_weight = 0.5;  //!< Of the knots' squared second differences [1/rad^2].
};

struct PlanStats {
  double total_s = 0;              //!< Whole call.
  double planning_s = 0;           //!< Validation, IK, direct connection and the OMPL planner.
  double simplify_s = 0;           //!< Shortcutting, vertex reduction and smoothing.
  double parameterize_s = 0;       //!< Time parameterisation (and the approach).
  std::uint32_t seed = 0;          //!< The seed used (given or drawn).
  bool direct_connection = false;  //!< The straight joint-space line was valid: no sampling.
  int via_points = 0;              //!< A via-point path was valid (its vias): no sampling.
  int goal_branch = -1;            //!< IkBranch of the goal reached, -1 for a joint goal.
  //! kLevelGrasp: which IK found the grasp (ANALYTIC: the four-vector model, level; REFINED: the
  //! NLopt fallback within PlanGoal::max_tilt_rad), and the grasp's GripperTilt [rad].
  kinematics::IkPath grasp_ik_path = kinematics::IkPath::kNone;
  double grasp_tilt_rad = 0;
  std::size_t raw_waypoints = 0, final_waypoints = 0;
  double path_length_rad = 0;          //!< Euclidean joint-space length of the final path.
  //! Over the final waypoints when report_clearance or min_clearance_m > 0, else -1.
  double min_clearance_m = -1;
  std::uint64_t collision_checks = 0;  //!< States checked during this call.
  bool optimized = false;              //!< The returned trajectory is the optimiser's.
  //! "IMPROVED", or why the sampled path was kept ("SKIPPED: a straight line", "NOT_FASTER:
  //! ...", "TIMED_OUT: ..."); empty when not asked.
  std::string optimizer_outcome;
  double optimize_s = 0;            //!< Optimisation and its dense re-check.
  double sampled_duration_s = 0;    //!< The sampled (shortcut, smoothed) path's duration.
  double optimized_duration_s = 0;  //!< The optimiser's duration when optimized, else 0.
};

struct PlanResult {
  PlanCode code = PlanCode::kPlanningFailed;
  std::string message;              //!< Why, with numbers; empty on success.
  std::vector<ArmJoints> path_rad;  //!< Final (simplified, smoothed) waypoints, start first.
  JointTrajectory trajectory;       //!< Start to goal (the pre-grasp for kLevelGrasp).
  std::vector<ArmJoints> approach_path_rad;  //!< Pre-grasp to grasp, when append_approach.
  JointTrajectory approach;                  //!< Timed approach (starts and ends at rest).
  std::vector<ArmJoints> lift_path_rad, retreat_path_rad;  //!< When append_lift_retreat.
  JointTrajectory lift, retreat;  //!< Timed, each from rest to rest, holding the object.
  //! When the optimiser replaced it (stats.optimized): the sampled path's waypoints (shortcut
  //! and smoothed), for plots and comparisons; empty otherwise.
  std::vector<ArmJoints> sampled_path_rad;
  PlanStats stats;
};

//! Validity and clearance of one state, for CheckState.
struct StateCheckResult {
  bool valid = false;
  std::string message;  //!< "free", the colliding pair, or what is out of limits.
  collision::ClearanceReport clearance;
  std::string closest_pair;  //!< "forearm - cylinder 0 'c0' ..."
};

//! A seed that is a function of the request's start, jaw opening and goal (FNV-1a over their
//! values): a caller that plans without choosing seeds gets the same plan for the same request,
//! and a different stream for a different start or goal.
std::uint32_t PlanSeed(const PlanRequest& request);

class MotionPlanner {
 public:
  static StatusOr<std::unique_ptr<MotionPlanner>> Create(const ArmModel& model);
  ~MotionPlanner();
  MotionPlanner(const MotionPlanner&) = delete;
  MotionPlanner& operator=(const MotionPlanner&) = delete;

  PlanResult Plan(const PlanRequest& request);
  StateCheckResult CheckState(const ArmJoints& q, double jaw_opening_m,
                              const collision::Scene& scene);

  const ArmModel& model() const;
  //! The world as the last call left it (its scene and jaw), e.g. for tests and plots.
  const collision::CollisionWorld& world() const;
  //! Joint-space interpolation steps for a motion a -> b at the configured workspace resolution.
  int MotionSteps(const ArmJoints& a, const ArmJoints& b) const;
  //! The planner's own check of the motion a -> b in the world as the last call left it: b and
  //! the MotionSteps - 1 states between, coarse to fine, against the motion's scope
  //! (docs/MOTION.md "Validity resolution"); a is not checked. For tests: the verdict of
  //! checking every one of those states against the whole world.
  bool MotionValid(const ArmJoints& a, const ArmJoints& b) const;

  struct Impl;

 private:
  explicit MotionPlanner(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace armplan::motion
