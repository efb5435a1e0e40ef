// MotionPlanner::Impl, shared by the motion files: the planner's state (model, collision world,
// OMPL objects) and its steps. Each step lives in the file named after it:
//   motion_planner.cc        public API, Plan() in order, CheckState
//   request_validation.cc    ValidateRequest, LimitsViolation
//   goal_candidates.cc       Goals: IK branches of the goal that are free of collisions
//   ompl_search.cc           the OMPL space, validators, seeded sampler and the RRT search
//   path_simplification.cc   vertex reduction, shortcuts and corner-cutting smoothing
//   cartesian_approach.cc    the level approach, the lift and the retreat (straight lines by IK)
#pragma once

#include <ompl/base/Planner.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/goals/GoalStates.h>

#include <algorithm>
#include <array>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "common/str_format.h"
#include "planner/motion/internal/joint_path.h"
#include "planner/motion/motion_planner.h"

namespace armplan::motion {

using PlannerClock = std::chrono::steady_clock;

//! Seconds from a to b.
inline double SecondsBetween(PlannerClock::time_point a, PlannerClock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

//! "(0.1, -0.2, 1.3, 1.571) rad", for messages.
inline std::string JointsText(const ArmJoints& q) {
  std::string s = "(";
  for (std::size_t i = 0; i < kNumArmJoints; ++i) s += (i ? ", " : "") + StrFormat("%.4g", q[i]);
  return s + ") rad";
}

//! One goal the planner may end at, with the approach that follows it (level grasps).
struct GoalCandidate {
  ArmJoints q;
  int branch = -1;
  std::vector<ArmJoints> approach;
};

struct MotionPlanner::Impl {
  using Clock = PlannerClock;

  ArmModel model;
  collision::CollisionWorld world;
  std::array<double, kNumArmJoints> lever_m{};
  double resolution_m = 0;
  std::array<double, kNumArmJoints> min_rad{}, max_rad{};

  ompl::base::StateSpacePtr space;
  ompl::base::SpaceInformationPtr si;
  ompl::base::ProblemDefinitionPtr pdef;
  std::shared_ptr<ompl::base::GoalStates> goal_states;
  ompl::base::PlannerPtr rrt_connect, rrt_star;
  ompl::base::State* scratch_a = nullptr;

  // Per-plan inputs of the sampler allocator.
  std::uint32_t seed = 0;
  double goal_bias = 0;
  std::vector<ArmJoints> sampler_goals;
  std::mt19937 seed_source{std::random_device{}()};

  Impl(const ArmModel& m, collision::CollisionWorld w) : model(m), world(std::move(w)) {
    resolution_m = m.collision.workspace_resolution_m;
    for (std::size_t i = 0; i < kNumArmJoints; ++i) {
      min_rad[i] = m.joints[i].min_rad;
      max_rad[i] = m.joints[i].max_rad;
    }
  }
  ~Impl() {
    if (scratch_a) si->freeState(scratch_a);
  }

  // Bound on how far any point of the arm moves along the straight motion a -> b [m].
  // The base yaw's lever is the arm's horizontal reach, which along the motion exceeds its
  // value at a by at most what the other joints move a point; a small yaw step skips the FK.
  double Displacement_m(const ArmJoints& a, const ArmJoints& b) const {
    double rest = 0;
    for (std::size_t i = 1; i < kNumArmJoints; ++i) rest += lever_m[i] * std::abs(b[i] - a[i]);
    const double dyaw = std::abs(b[0] - a[0]);
    double yaw_lever = lever_m[0];
    if (dyaw * lever_m[0] > 2 * resolution_m) {
      yaw_lever =
          std::min(lever_m[0], std::min(world.YawLeverArm_m(a), world.YawLeverArm_m(b)) + rest);
    }
    return yaw_lever * dyaw + rest;
  }

  // Steps so that no point moves more than the resolution between checked states.
  int Steps(double displacement_m) const {
    return std::max(1, static_cast<int>(std::ceil(displacement_m / resolution_m)));
  }
  int Steps(const ArmJoints& a, const ArmJoints& b) const { return Steps(Displacement_m(a, b)); }

  // The states of one motion: a motion of kScopeMinSteps or more checks them against the
  // obstacles its bodies can reach (CollisionWorld::ScopeOfMotion), the same verdicts for
  // fewer pair tests; a shorter one against all (the scope costs two poses).
  static constexpr int kScopeMinSteps = 4;
  struct MotionStates {
    const collision::CollisionWorld& world;
    const ArmJoints& a;
    const ArmJoints& b;
    int n;
    std::optional<collision::MotionScope> scope;
    MotionStates(const collision::CollisionWorld& w, const ArmJoints& a_in, const ArmJoints& b_in,
                 double displacement_m, int steps)
        : world(w), a(a_in), b(b_in), n(steps) {
      if (n >= kScopeMinSteps) scope = world.ScopeOfMotion(a, b, displacement_m);
    }
    bool Valid(const ArmJoints& q) const {
      return scope ? world.IsValid(q, *scope) : world.IsValid(q);
    }
    bool Valid(int i) const { return Valid(Lerp(a, b, static_cast<double>(i) / n)); }
  };
  MotionStates StatesOf(const ArmJoints& a, const ArmJoints& b) const {
    const double d = Displacement_m(a, b);
    return MotionStates(world, a, b, d, Steps(d));
  }

  // b and every intermediate state, coarse to fine (bisection order) so that a blocked motion
  // is usually refuted after a few checks; a is assumed valid (OMPL's convention).
  bool MotionValid(const ArmJoints& a, const ArmJoints& b) const {
    const MotionStates m = StatesOf(a, b);
    return m.Valid(b) && InteriorValid(m);
  }

  // The states strictly between a and b, coarse to fine: for motions whose both ends are known
  // valid (the simplifier's, between points on validated segments).
  bool InteriorValid(const ArmJoints& a, const ArmJoints& b) const {
    return InteriorValid(StatesOf(a, b));
  }
  static bool InteriorValid(const MotionStates& m) {
    if (m.n < 2) return true;
    const unsigned top = std::bit_floor(static_cast<unsigned>(m.n - 1));
    for (unsigned stride = top; stride >= 1; stride /= 2) {
      for (unsigned i = stride; i < static_cast<unsigned>(m.n); i += 2 * stride) {
        if (!m.Valid(static_cast<int>(i))) return false;
      }
    }
    return true;
  }

  // First invalid step in order, for OMPL's lastValid variant.
  bool MotionValidOrdered(const ArmJoints& a, const ArmJoints& b, double* last_valid_t) const {
    const MotionStates m = StatesOf(a, b);
    for (int i = 1; i <= m.n; ++i) {
      if (!m.Valid(i)) {
        *last_valid_t = static_cast<double>(i - 1) / m.n;
        return false;
      }
    }
    *last_valid_t = 1;
    return true;
  }

  void Finish(PlanResult* r, Clock::time_point t0, std::uint64_t checks0) const {
    r->stats.total_s = SecondsBetween(t0, Clock::now());
    r->stats.collision_checks = world.num_checks() - checks0;
  }

  // motion_planner.cc
  PlanResult Plan(const PlanRequest& req);
  void RunPlan(const PlanRequest& req, Clock::time_point t0, PlanResult* r);
  bool PrepareWorld(const PlanRequest& req, PlanResult* r);
  const GoalCandidate* ConnectDirect(const PlanRequest& req, std::vector<GoalCandidate>* goals,
                                     Clock::time_point deadline, std::vector<ArmJoints>* path,
                                     PlanStats* stats);
  const GoalCandidate* ConnectVia(const PlanRequest& req, const std::vector<GoalCandidate>& goals,
                                  Clock::time_point deadline, std::vector<ArmJoints>* path,
                                  PlanStats* stats);
  bool TimeSegments(const PlanRequest& req, const GoalCandidate& reached,
                    const std::vector<ArmJoints>& path, PlanResult* r);
  void FillPathStats(const PlanRequest& req, const std::vector<ArmJoints>& path, PlanStats* stats);
  void Optimize(const PlanRequest& req, Clock::time_point deadline, std::vector<ArmJoints>* path,
                PlanResult* r);

  // The world inflated by half the requested clearance (trajectory_optimizer.h), made when a
  // plan first asks for that clearance.
  std::unique_ptr<collision::CollisionWorld> inflated_world;
  double inflated_for_m = -1;

  // request_validation.cc
  std::string ValidateRequest(const PlanRequest& req) const;
  std::string LimitsViolation(const ArmJoints& q) const;

  // goal_candidates.cc
  PlanCode Goals(const PlanRequest& req, std::vector<GoalCandidate>* goals, std::string* msg);
  PlanCode LevelGraspBranches(const PlanRequest& req, std::vector<kinematics::IkSolution>* pre,
                              std::vector<kinematics::IkSolution>* grasp, std::string* msg);
  // PlanGoal::max_tilt_rad's fallback: one refined (pre-grasp, grasp) pair, or why none; with
  // seeds (the level grasps that collided), more pairs along the tilt family near them.
  PlanCode RefinedGraspPair(const PlanRequest& req, std::vector<kinematics::IkSolution>* pre,
                            std::vector<kinematics::IkSolution>* grasp, std::string* msg,
                            const std::vector<kinematics::IkSolution>* seeds);
  // The grasp of this plan's level-grasp goal: which IK found it (the approach follows), its tilt.
  kinematics::IkPath grasp_path = kinematics::IkPath::kNone;
  double grasp_tilt_rad = 0;
  std::unique_ptr<kinematics::IkRefiner> refiner;  // made at the first fallback
  PlanCode FreeBranches(const PlanRequest& req, const std::vector<kinematics::IkSolution>& pre,
                        const std::vector<kinematics::IkSolution>& grasp,
                        std::vector<GoalCandidate>* goals, std::string* msg);

  // ompl_search.cc
  void SetUpOmpl();
  const GoalCandidate* SearchOmpl(const PlanRequest& req, const std::vector<GoalCandidate>& goals,
                                  Clock::time_point t0, Clock::time_point deadline,
                                  std::vector<ArmJoints>* path, PlanResult* r);

  // path_simplification.cc
  void Simplify(std::vector<ArmJoints>* path, bool smooth, std::uint32_t seed,
                Clock::time_point deadline);
  void ReduceVertices(std::vector<ArmJoints>* path, Clock::time_point deadline) const;
  void Shortcut(std::vector<ArmJoints>* path, std::uint32_t seed, Clock::time_point deadline) const;
  void Smooth(std::vector<ArmJoints>* path, Clock::time_point deadline) const;

  // cartesian_approach.cc
  std::string Approach(const PlanRequest& req, const kinematics::IkSolution& pre,
                       const kinematics::IkSolution& grasp, std::vector<ArmJoints>* out);
  std::string LiftAndRetreat(const PlanRequest& req, const ArmJoints& grasp,
                             const ArmJoints& pre_grasp, std::vector<ArmJoints>* lift,
                             std::vector<ArmJoints>* retreat);
  std::string CartesianLine(const PlanRequest& req, const Eigen::Vector3d& from,
                            const Eigen::Vector3d& to, const char* what, double max_tilt_rad,
                            std::vector<ArmJoints>* out) const;
};

}  // namespace armplan::motion
