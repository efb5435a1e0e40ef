// OMPL planners as a user would wire them to armplan's own collision world (issue 19): one
// SimpleSetup per algorithm, built once and reused, a state validity checker that calls
// collision::CollisionWorld::IsValid, a motion validator at the planner's own validity
// resolution (MotionSteps), and OMPL's PathSimplifier. The planning bench's fair baseline
// (RRTConnect), its path-quality reference (RRT* for 1 s) and the hard-scene generator's
// solvability oracle (RRT* until its first solution) are all this class.
//
//   std::unique_ptr<OmplReference> ref = OmplReference::Create(model).value();
//   OmplReference::Outcome o = ref->Solve({.start_rad = a, .goal_rad = b, .scene = scene,
//                                          .algorithm = OmplReference::Algorithm::kRrtConnect,
//                                          .budget_s = 1.0, .simplify = true});
//
// Not thread-safe; one Solve() at a time.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/status.h"
#include "planner/collision/collision_world.h"
#include "planner/model/arm_model.h"

namespace armplan::testing {

class OmplReference {
 public:
  enum class Algorithm : std::uint8_t { kRrtConnect = 0, kRrtStar = 1 };

  struct Query {
    ArmJoints start_rad{};
    ArmJoints goal_rad{};
    collision::Scene scene;
    double jaw_opening_m = 0.07;
    Algorithm algorithm = Algorithm::kRrtConnect;
    double budget_s = 1.0;  //!< Wall-clock cap of the search [s].
    //! RRT*: stop at the first exact solution (the oracle) instead of using the whole budget.
    bool stop_at_first_solution = false;
    bool simplify = true;    //!< OMPL's PathSimplifier (SimpleSetup::simplifySolution()).
    std::uint32_t seed = 1;  //!< Seeds the state sampler (RRT*'s goal samples included).
  };

  struct Outcome {
    bool solved = false;              //!< An exact path start -> goal was found.
    std::vector<ArmJoints> path_rad;  //!< After simplification when asked.
    double solve_s = 0, simplify_s = 0;
    std::uint64_t collision_checks = 0;  //!< States checked by the search and the simplifier.
    std::string why;                     //!< Why not solved: start/goal invalid, timeout.
  };

  static StatusOr<std::unique_ptr<OmplReference>> Create(const ArmModel& model);
  ~OmplReference();
  OmplReference(const OmplReference&) = delete;
  OmplReference& operator=(const OmplReference&) = delete;

  Outcome Solve(const Query& query);

  //! Sets the scene for the calls below (Solve sets it itself).
  Status SetScene(const collision::Scene& scene, double jaw_opening_m);
  //! The straight joint-space motion a -> b checked as the planner checks it (a assumed valid).
  bool StraightLineValid(const ArmJoints& a, const ArmJoints& b) const;
  //! Joint-space steps for a -> b so that no arm point moves more than the workspace resolution
  //! between checked states: the rule of MotionPlanner::MotionSteps (docs/MOTION.md).
  int MotionSteps(const ArmJoints& a, const ArmJoints& b) const;
  //! Within the joint limits and collision-free.
  bool StateValid(const ArmJoints& q) const;
  const collision::CollisionWorld& world() const;

  struct Impl;

 private:
  explicit OmplReference(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace armplan::testing
