// Hard planning problems generated in code with a fixed seed (issue 19), shared by
// tests/planner/motion/hard_scenes_test.cc and tests/perf/plan_hard_bench.cc. Families:
//   forest  10-30 posts (radii 15-60 mm) standing around the arm as the LIDAR reports them,
//           3-5 of them on the swept volume of the straight motion: the goal is behind them;
//   gap     two tall posts beside the goal pose with a gap 1.2-2x the padded forearm's width
//           between their surfaces, the start elsewhere: the motion must thread the gap;
//   carry   transfers holding a cylinder, posts on the held object's straight sweep, goals
//           around the vehicle (chassis and LIDAR mast) at up to 2.4 rad of base yaw;
//   shelf   a board above the goal pose and walls beside it: reach under and around.
// Goals are joint vectors (a level pre-grasp pose's IK branch), so the straight joint-space
// line is defined and every planner gets the same goal. A problem is kept only when its start
// and goal are valid and RRT* (OmplReference, until its first solution, within
// oracle_budget_s) solves it: the success rate then measures a planner, not impossible
// problems. The straight line is not used to filter; its failure fraction is measured.
//
//   auto ref = OmplReference::Create(model).value();
//   HardSceneGenerator gen(ref.get(), /*seed=*/1919);
//   HardProblem p = gen.Make("forest");   // p.request is ready for MotionPlanner::Plan
#pragma once

#include <cstdint>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "planner/kinematics/arm_kinematics.h"
#include "planner/motion/motion_planner.h"
#include "tests/planner/motion/ompl_reference.h"

namespace armplan::testing {

//! "forest", "gap", "carry", "shelf".
const std::vector<std::string>& HardFamilies();

struct HardProblem {
  std::string family;
  motion::PlanRequest request;       //!< Joint goal, 100 ms budget, a seed.
  bool straight_line_valid = false;  //!< The joint-space line start -> goal is collision-free.
  double oracle_solve_s = 0;         //!< RRT*'s time to its first solution.
};

struct HardSceneOptions {
  double oracle_budget_s = 3.0;  //!< RRT* budget for the solvability check [s].
  double plan_budget_s = 0.1;    //!< PlanRequest::time_budget_s of the problems [s].
};

//! Candidates drawn and why the rejected ones were dropped, per family.
struct HardSceneCounts {
  int candidates = 0, invalid_start_or_goal = 0, oracle_failed = 0, kept = 0;
};

class HardSceneGenerator {
 public:
  //! `reference` checks validity and runs the oracle; it must outlive the generator.
  HardSceneGenerator(OmplReference* reference, std::uint64_t seed, HardSceneOptions options = {});

  HardProblem Make(const std::string& family);
  const std::map<std::string, HardSceneCounts>& counts() const { return counts_; }

 private:
  struct Pose {
    ArmJoints q{};
    Eigen::Vector3d gripper_m = Eigen::Vector3d::Zero();
  };
  // One candidate (scene, start and goal); false when no valid layout was found.
  bool MakeCandidate(const std::string& family, motion::PlanRequest* r);
  bool Forest(motion::PlanRequest* r);
  bool Gap(motion::PlanRequest* r);
  bool Carry(motion::PlanRequest* r);
  bool Shelf(motion::PlanRequest* r);

  //! A level pose (four-vector IK, front branches) at reach [r_min, r_max], yaw [yaw_min, yaw_max].
  bool LevelPose(double r_min, double r_max, double yaw_min, double yaw_max, double jaw_m,
                 Pose* out);
  //! Home (upright) at a random yaw, or a level pose where a previous grasp left the arm.
  Pose Start(double yaw_min, double yaw_max, double jaw_m);
  //! A post (vertical cylinder) on the swept volume of the straight motion a -> b.
  collision::CylinderObstacle PostOnSweep(const ArmJoints& a, const ArmJoints& b, double r_min,
                                          double r_max, bool held_object, const std::string& name);
  //! Adds the obstacle if start and goal stay valid; else leaves the scene as it was.
  bool AddIfValid(motion::PlanRequest* r, const collision::CylinderObstacle& c);
  bool AddIfValid(motion::PlanRequest* r, const collision::BoxObstacle& b);
  bool EndsValid(const motion::PlanRequest& r);

  double U(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }
  int I(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng_); }

  OmplReference* ref_;
  HardSceneOptions options_;
  ArmModel model_;
  kinematics::ArmKinematics kin_;
  std::mt19937_64 rng_;
  std::map<std::string, HardSceneCounts> counts_;
};

}  // namespace armplan::testing
