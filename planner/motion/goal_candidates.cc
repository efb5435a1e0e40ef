// The goals a plan may end at: a joint goal as it is, or every IK branch of a Cartesian goal
// (with its level approach for a grasp) that is free of collisions.
#include <algorithm>
#include <cmath>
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
  const PlanCode free = FreeBranches(req, pre_solutions, grasp_solutions, goals, msg);
  if (free != PlanCode::kGoalInCollision || g.kind != PlanGoal::Kind::kLevelGrasp ||
      !(g.max_tilt_rad > 0)) {
    return free;
  }
  // Every pair collides (at the inner end of the reach the level pose folds the upper arm onto
  // the LIDAR housing) or its approach, lift or retreat does: the refinement within the tilt
  // bound, several configurations along the tilt family, each judged by the same checks.
  const std::string first = *msg;
  std::vector<kinematics::IkSolution> seeds = grasp_solutions;
  pre_solutions.clear();
  grasp_solutions.clear();
  std::string why = first;
  if (RefinedGraspPair(req, &pre_solutions, &grasp_solutions, &why, &seeds) !=
      PlanCode::kSuccess) {
    *msg = first + "; the refinement: " + why;
    return free;
  }
  goals->clear();
  const PlanCode refined = FreeBranches(req, pre_solutions, grasp_solutions, goals, &why);
  if (refined != PlanCode::kSuccess) {
    *msg = first + StrFormat("; and every one of %zu refined pairs within |tilt| <= %.4g rad: ",
                             pre_solutions.size(), g.max_tilt_rad) +
           why;
    grasp_path = kinematics::IkPath::kNone;
    return refined;
  }
  return refined;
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
    if (g.max_tilt_rad > 0) {
      return RefinedGraspPair(req, pre_solutions, grasp_solutions, msg, nullptr);
    }
    return PlanCode::kNoIkSolution;
  }
  grasp_path = kinematics::IkPath::kAnalytic;
  return PlanCode::kSuccess;
}

// No level pair: the NLopt refinement puts the gripper centre on the object's axis inside the
// height window with the least tilt within the bound, then the pre-grasp the approach distance
// short on the radial line, inside the window, nearest the grasp's joints (the same bound).
// *msg holds the level model's reason on entry and gets both on failure.
PlanCode MotionPlanner::Impl::RefinedGraspPair(
    const PlanRequest& req, std::vector<kinematics::IkSolution>* pre_solutions,
    std::vector<kinematics::IkSolution>* grasp_solutions, std::string* msg,
    const std::vector<kinematics::IkSolution>* seeds) {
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
  if (!pre.ok() && seeds == nullptr) {
    *msg += bound + StrFormat(": grasp at height %.4g m, tilt %.4g rad; pre-grasp %.4g m short: ",
                              grasp.gripper_center_m.z(), grasp.tilt_rad, g.approach_distance_m) +
            pre.Message();
    return PlanCode::kNoIkSolution;
  }
  if (pre.ok()) {
    pre_solutions->push_back({pre.joints_rad, pre.branch, pre.gripper_center_m});
    grasp_solutions->push_back({grasp.joints_rad, grasp.branch, grasp.gripper_center_m});
  }
  grasp_path = kinematics::IkPath::kRefined;
  grasp_tilt_rad = grasp.tilt_rad;
  if (seeds != nullptr) {
    // Collision-aware: more of the tilt family than the least tilt, for FreeBranches to judge
    // (the configuration whose arm clears the vehicle and the LIDAR housing is often not the
    // least tilted one). The grasps nearest each seed (the level branches, and the least-tilt
    // answer) with the shoulder turned either way; each with its pre-grasp.
    std::vector<ArmJoints> starts;
    starts.reserve(4 * (seeds->size() + 1));
    std::vector<ArmJoints> bases{grasp.joints_rad};
    for (const kinematics::IkSolution& s : *seeds) bases.push_back(s.joints_rad);
    for (const ArmJoints& b : bases) {
      for (const double d_rad : {-0.3, -0.15, 0.15, 0.3}) {
        ArmJoints q = b;
        q[1] += d_rad;
        q[2] -= d_rad;
        starts.push_back(q);
      }
    }
    const double same_rad = 0.02;  // a configuration this near one found already adds nothing
    for (const ArmJoints& start : starts) {
      kinematics::IkRequest gk = ik;
      gk.target_m = {g.grasp_xy_m.x(), g.grasp_xy_m.y(), 0.5 * (lo + hi)};
      gk.objective = kinematics::IkObjective::kNearestSeed;
      gk.seed_rad = start;
      gk.time_cap_s = 0.02;
      gk.max_evaluations = 4000;
      const kinematics::IkSolveResult alt = refiner->SolveIk(gk);
      if (!alt.ok()) continue;
      const bool known = std::any_of(
          grasp_solutions->begin(), grasp_solutions->end(),
          [&](const kinematics::IkSolution& s) {
            double dq = 0;
            for (std::size_t j = 0; j < kNumArmJoints; ++j) {
              dq = std::max(dq, std::abs(s.joints_rad[j] - alt.joints_rad[j]));
            }
            return dq < same_rad;
          });
      if (known) continue;
      // Its pre-grasp nearest it, and with the shoulder turned either way (another height on the
      // radial line's column: at the inner end the nearest one folds the upper arm onto the
      // LIDAR housing).
      gk.target_m = alt.gripper_center_m;
      gk.target_m.head<2>() -= g.approach_distance_m * radial;
      for (const double d_rad : {0.0, 0.25, -0.25}) {
        ArmJoints seed = alt.joints_rad;
        seed[1] += d_rad;
        seed[2] -= d_rad;
        gk.seed_rad = seed;
        const kinematics::IkSolveResult alt_pre = refiner->SolveIk(gk);
        if (!alt_pre.ok()) continue;
        const bool same_pre = std::any_of(
            pre_solutions->begin(), pre_solutions->end(), [&](const kinematics::IkSolution& s) {
              double dq = 0;
              for (std::size_t j = 0; j < kNumArmJoints; ++j) {
                dq = std::max(dq, std::abs(s.joints_rad[j] - alt_pre.joints_rad[j]));
              }
              return dq < same_rad;
            });
        if (same_pre) continue;
        pre_solutions->push_back({alt_pre.joints_rad, alt_pre.branch, alt_pre.gripper_center_m});
        grasp_solutions->push_back({alt.joints_rad, alt.branch, alt.gripper_center_m});
      }
    }
    if (pre_solutions->empty()) {
      *msg += bound + ": no refined grasp with its pre-grasp " +
              StrFormat("%.4g m short", g.approach_distance_m);
      return PlanCode::kNoIkSolution;
    }
  }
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
      if (req.append_lift_retreat) {
        // A goal whose lift or retreat is blocked (the retreat at the inner end runs the upper
        // arm into the LIDAR housing) is no goal: the next branch, or the fallback.
        std::vector<ArmJoints> lift, retreat;
        why = LiftAndRetreat(req, c.approach.back(), c.approach.front(), &lift, &retreat);
        if (!why.empty()) {
          if (first_reason.empty()) first_reason = branch + ": " + why;
          continue;
        }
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
