// The goals a plan may end at: a joint goal as it is, or every IK branch of a Cartesian goal
// (with its level approach for a grasp) that is free of collisions.
#include <algorithm>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "planner/motion/internal/motion_planner_impl.h"

namespace armplan::motion {

PlanCode MotionPlanner::Impl::Goals(const PlanRequest& req, std::vector<GoalCandidate>* goals,
                                    std::string* msg) {
  const PlanGoal& g = req.goal;
  grasp_path = kinematics::IkPath::kNone;
  grasp_tilt_rad = 0;
  std::vector<kinematics::IkSolution> pre_solutions, grasp_solutions;
  if (g.kind == PlanGoal::Kind::kJoints) {
    if (std::string v = LimitsViolation(g.joints_rad); !v.empty()) {
      *msg = "goal: " + v;
      return PlanCode::kInvalidGoal;
    }
    if (!world.IsValid(g.joints_rad)) {
      *msg = "goal state " + JointsText(g.joints_rad) + ": " +
             world.Check(g.joints_rad).Describe(world.scene());
      return PlanCode::kGoalInCollision;
    }
    goals->push_back({g.joints_rad, -1, {}});
    return PlanCode::kSuccess;
  }
  if (g.kind == PlanGoal::Kind::kPosition) {
    kinematics::IkResult ik =
        world.kinematics().SolveThreeVector(g.position_m, {.jaw_opening_m = req.jaw_opening_m,
                                                           .wrist_roll_rad = g.wrist_roll_rad,
                                                           .allow_back = g.allow_back});
    if (!ik.ok()) {
      *msg = "goal position (" + StrFormat("%.4g", g.position_m.x()) + ", " +
             StrFormat("%.4g", g.position_m.y()) + ", " + StrFormat("%.4g", g.position_m.z()) +
             ") m: " + ik.Message();
      return PlanCode::kNoIkSolution;
    }
    pre_solutions.assign(ik.solutions().begin(), ik.solutions().end());
  } else if (PlanCode code = LevelGraspBranches(req, &pre_solutions, &grasp_solutions, msg);
             code != PlanCode::kSuccess) {
    return code;
  }
  return FreeBranches(req, pre_solutions, grasp_solutions, goals, msg);
}

// The pre-grasp (approach_distance_m short of the grasp along the radial line) and the grasp
// by four-vector IK, paired by branch: pre[k] and grasp[k] are on the same branch.
PlanCode MotionPlanner::Impl::LevelGraspBranches(
    const PlanRequest& req, std::vector<kinematics::IkSolution>* pre_solutions,
    std::vector<kinematics::IkSolution>* grasp_solutions, std::string* msg) {
  const PlanGoal& g = req.goal;
  const kinematics::ArmKinematics& kin = world.kinematics();
  const double r = g.grasp_xy_m.norm();
  if (r <= g.approach_distance_m + 1e-6) {
    *msg = "grasp point " + StrFormat("%.4g", r) +
           " m from the base axis; the approach needs more than " +
           StrFormat("%.4g", g.approach_distance_m) + " m";
    return PlanCode::kNoIkSolution;
  }
  kinematics::FourVectorOptions opt{.jaw_opening_m = req.jaw_opening_m,
                                    .wrist_roll_rad = g.wrist_roll_rad,
                                    .allow_back = g.allow_back,
                                    .min_height_m = g.min_height_m,
                                    .max_height_m = g.max_height_m};
  kinematics::IkResult grasp = kin.SolveFourVector(g.grasp_xy_m, opt);
  opt.min_height_m = -std::numeric_limits<double>::infinity();
  opt.max_height_m = std::numeric_limits<double>::infinity();
  kinematics::IkResult pre =
      kin.SolveFourVector(g.grasp_xy_m * ((r - g.approach_distance_m) / r), opt);
  for (const kinematics::IkSolution& p : pre.solutions()) {
    for (const kinematics::IkSolution& s : grasp.solutions()) {
      if (s.branch == p.branch) {
        pre_solutions->push_back(p);
        grasp_solutions->push_back(s);
      }
    }
  }
  if (pre_solutions->empty()) {
    *msg = "level grasp at (" + StrFormat("%.4g", g.grasp_xy_m.x()) + ", " +
           StrFormat("%.4g", g.grasp_xy_m.y()) + ") m: " +
           (grasp.ok() ? "pre-grasp " + StrFormat("%.4g", g.approach_distance_m) +
                             " m short: " + pre.Message()
                       : grasp.Message());
    if (g.max_tilt_rad > 0) return RefinedGraspPair(req, pre_solutions, grasp_solutions, msg);
    return PlanCode::kNoIkSolution;
  }
  grasp_path = kinematics::IkPath::kAnalytic;
  return PlanCode::kSuccess;
}

// No level pair: the NLopt refinement puts the gripper centre on the object's axis inside the
// height window with the least tilt within the bound, then the pre-grasp the approach distance
// short on the radial line, inside the window, nearest the grasp's joints (the same bound).
// *msg holds the level model's reason on entry and gets both on failure.
PlanCode MotionPlanner::Impl::RefinedGraspPair(const PlanRequest& req,
                                               std::vector<kinematics::IkSolution>* pre_solutions,
                                               std::vector<kinematics::IkSolution>* grasp_solutions,
                                               std::string* msg) {
  const PlanGoal& g = req.goal;
  if (!refiner) refiner = std::make_unique<kinematics::IkRefiner>(model);
  const double lo = std::max(g.min_height_m, -1.0), hi = std::min(g.max_height_m, 1.0);
  kinematics::IkRequest ik;
  ik.target_m = {g.grasp_xy_m.x(), g.grasp_xy_m.y(), 0.5 * (lo + hi)};
  ik.kind = kinematics::IkTargetKind::kColumn;
  ik.jaw_opening_m = req.jaw_opening_m;
  ik.wrist_roll_rad = g.wrist_roll_rad;
  ik.position_tolerance_m = 1e-4;
  ik.max_tilt_rad = g.max_tilt_rad;
  ik.min_height_m = g.min_height_m;
  ik.max_height_m = g.max_height_m;
  ik.objective = kinematics::IkObjective::kLeastTilt;
  ik.allow_back = g.allow_back;
  ik.time_cap_s = 0.05;
  ik.max_evaluations = 20000;
  const kinematics::IkSolveResult grasp = refiner->SolveIk(ik);
  const std::string bound = StrFormat("; refined within |tilt| <= %.4g rad", g.max_tilt_rad);
  if (!grasp.ok()) {
    *msg += bound + ": " + grasp.Message();
    return PlanCode::kNoIkSolution;
  }
  // At the outer end the grasp's height is far from any the tolerance allows 5 cm nearer (the
  // arm stretched low): the pre-grasp is on the radial line's column, inside the window, nearest
  // the grasp's joints, and the approach runs straight from there down or up to the grasp.
  const Eigen::Vector2d radial = g.grasp_xy_m.normalized();
  ik.target_m = grasp.gripper_center_m;
  ik.target_m.head<2>() -= g.approach_distance_m * radial;
  ik.objective = kinematics::IkObjective::kNearestSeed;
  ik.seed_rad = grasp.joints_rad;
  const kinematics::IkSolveResult pre = refiner->SolveIk(ik);
  if (!pre.ok()) {
    *msg += bound + StrFormat(": grasp at height %.4g m, tilt %.4g rad; pre-grasp %.4g m short: ",
                              grasp.gripper_center_m.z(), grasp.tilt_rad, g.approach_distance_m) +
            pre.Message();
    return PlanCode::kNoIkSolution;
  }
  pre_solutions->push_back({pre.joints_rad, pre.branch, pre.gripper_center_m});
  grasp_solutions->push_back({grasp.joints_rad, grasp.branch, grasp.gripper_center_m});
  grasp_path = kinematics::IkPath::kRefined;
  grasp_tilt_rad = grasp.tilt_rad;
  return PlanCode::kSuccess;
}

// The branches whose goal (and approach, when asked) is free; the message names the first
// refused branch when none is.
PlanCode MotionPlanner::Impl::FreeBranches(
    const PlanRequest& req, const std::vector<kinematics::IkSolution>& pre_solutions,
    const std::vector<kinematics::IkSolution>& grasp_solutions, std::vector<GoalCandidate>* goals,
    std::string* msg) {
  std::string first_reason;
  for (std::size_t k = 0; k < pre_solutions.size(); ++k) {
    const kinematics::IkSolution& s = pre_solutions[k];
    const std::string branch = kinematics::IkBranchName(s.branch);
    if (!world.IsValid(s.joints_rad)) {
      if (first_reason.empty()) {
        first_reason = branch + " " + JointsText(s.joints_rad) + ": " +
                       world.Check(s.joints_rad).Describe(world.scene());
      }
      continue;
    }
    GoalCandidate c{s.joints_rad, static_cast<int>(s.branch), {}};
    if (req.append_approach) {
      std::string why = Approach(req, s, grasp_solutions[k], &c.approach);
      if (!why.empty()) {
        if (first_reason.empty()) first_reason = branch + ": " + why;
        continue;
      }
    }
    goals->push_back(std::move(c));
  }
  if (goals->empty()) {
    *msg = "every IK branch of the goal collides (" + std::to_string(pre_solutions.size()) +
           " tried); first: " + first_reason;
    return PlanCode::kGoalInCollision;
  }
  return PlanCode::kSuccess;
}

}  // namespace armplan::motion
