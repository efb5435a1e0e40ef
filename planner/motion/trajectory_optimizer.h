// Trajectory optimisation behind the sampler (docs/MOTION.md, "Trajectory optimisation"): from
// a collision-free joint path, NLopt's SLSQP moves a few knots and their segment durations to
// minimise duration plus a smoothness term under the joint velocity and acceleration limits and
// a clearance constraint from the collision world's signed distances; the knots' cubic B-spline
// is then re-validated densely and timed by TimeParameterize.
//
//   OptimizerInput in{&world, &check_world, path, limits, sampled.duration_s};
//   OptimizedTrajectory out = OptimizeTrajectory(model, in, TrajectoryOptimizerOptions{});
//   if (out.outcome == OptimizerOutcome::kImproved) Use(out.trajectory);  // else keep `path`
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "planner/collision/collision_world.h"
#include "planner/model/arm_model.h"
#include "planner/motion/time_parameterization.h"

namespace armplan::motion {

struct TrajectoryOptimizerOptions {
  //! Signed distance every checked state keeps from every body [m]; 0: collision-free only.
  double min_clearance_m = 0.0;
  //! Wall-clock cap for the optimisation and its re-check [s]: SLSQP gets 85 % of it, and its
  //! point at that limit is re-checked like a converged one (the sampled path stays if it fails).
  double time_budget_s = 0.05;
  //! Objective = duration_weight * duration [s] + smoothness_weight * sum over knots of the
  //! squared second difference [rad^2]: the second term keeps the knot polygon from folding.
  double duration_weight = 1.0;
  double smoothness_weight = 0.5;
  //! Knots along the path: one per knot_spacing_rad of joint-space length, within
  //! [min_knots, max_knots] (the end points included).
  double knot_spacing_rad = 0.2;
  int min_knots = 6, max_knots = 14;
  //! No knot moves farther than this from its start in any joint [rad]: SLSQP has no trust
  //! region of its own, and a long step can jump across a thin obstacle.
  double trust_region_rad = 0.35;
  double control_period_s = 0.02;  //!< Sample period of the returned trajectory [s].
};

//! Why the optimiser returned what it did; only kImproved replaces the sampled path.
enum class OptimizerOutcome : std::uint8_t {
  kImproved = 0,       //!< Valid, within limits and clearance, and faster than the sampled path.
  kSkipped,            //!< Nothing to optimise (a straight line or fewer than 3 waypoints).
  kEndpointClearance,  //!< The start or goal is closer than min_clearance_m to something.
  kSolverFailed,       //!< NLopt stopped with an error and its point failed the re-check.
  kTimedOut,           //!< The time budget ran out (and SLSQP's point then failed the re-check).
  kInCollision,        //!< The dense re-check found a collision or a clearance violation.
  kLimitViolation,     //!< A state outside the joint limits, or timing failed.
  kNotFaster,          //!< Valid, but not shorter in time than the sampled path.
};
//! "IMPROVED", "SKIPPED", "ENDPOINT_CLEARANCE", ...
const char* OptimizerOutcomeName(OptimizerOutcome outcome);

struct OptimizerInput {
  //! SignedClearance for the constraint; its scene and jaw are the plan's.
  const collision::CollisionWorld* world = nullptr;
  //! The dense re-check: IsValid on it means clearance >= min_clearance_m (every body inflated
  //! by half of it, see InflatedModel); `world` itself when min_clearance_m is 0.
  const collision::CollisionWorld* check_world = nullptr;
  std::vector<ArmJoints> path_rad;  //!< Collision-free, start first, at least 2 waypoints.
  JointLimits limits;               //!< The model's limits times the request's scalings.
  double sampled_duration_s = 0;    //!< TimeParameterize of path_rad, to beat.
};

struct OptimizedTrajectory {
  OptimizerOutcome outcome = OptimizerOutcome::kSkipped;
  std::string message;              //!< What failed, with numbers; empty when improved.
  std::vector<ArmJoints> path_rad;  //!< The densely sampled B-spline (when improved).
  JointTrajectory trajectory;       //!< TimeParameterize of path_rad (when improved).
  double solve_s = 0;               //!< NLopt's time [s].
  int evaluations = 0;              //!< Objective evaluations.
};

//! Optimises in.path_rad; never returns an unchecked trajectory: outcome != kImproved leaves
//! path_rad and trajectory empty.
OptimizedTrajectory OptimizeTrajectory(const ArmModel& model, const OptimizerInput& in,
                                       const TrajectoryOptimizerOptions& options);

//! The model with every padding (links, fingers, vehicle) grown by half of clearance_m and the
//! ground raised by as much; with InflatedScene, a state is valid in its world exactly when
//! every checked pair keeps clearance_m in the original one.
ArmModel InflatedModel(const ArmModel& model, double clearance_m);
collision::Scene InflatedScene(const collision::Scene& scene, double clearance_m);

}  // namespace armplan::motion
