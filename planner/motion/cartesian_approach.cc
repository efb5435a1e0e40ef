// The straight Cartesian segments around a grasp: the level approach from the pre-grasp to the
// grasp (four-vector IK on one branch), then the lift and the retreat holding the object
// (position-only IK, nearest solution), every step motion-checked.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "planner/motion/internal/motion_planner_impl.h"

namespace armplan::motion {

// IK samples along the radial line from the pre-grasp to the grasp on the pre-grasp's branch,
// each step motion-checked with finger contact allowed on the grasp target.
std::string MotionPlanner::Impl::Approach(const PlanRequest& req, const kinematics::IkSolution& pre,
                                          const kinematics::IkSolution& grasp,
                                          std::vector<ArmJoints>* out) {
  const PlanGoal& g = req.goal;
  const Eigen::Vector2d xy = g.grasp_xy_m;
  const double r = xy.norm();
  const double d = g.approach_distance_m;
  const int n = std::max(1, static_cast<int>(std::ceil(d / req.approach_step_m)));
  const Eigen::Vector3d a = pre.gripper_center_m, b = grasp.gripper_center_m;
  const Eigen::Vector3d dir = (b - a).normalized();
  if (grasp_path == kinematics::IkPath::kRefined) {
    // The refined grasp is off the level model: the straight line in the radial plane from the
    // pre-grasp to the grasp by position-only IK, the tilt within the goal's bound at every step.
    out->assign(1, pre.joints_rad);
    world.AllowFingerContact(req.grasp_cylinder_index);
    std::string why = CartesianLine(req, a, b, "approach", g.max_tilt_rad, out);
    world.AllowFingerContact(-1);
    return why;
  }
  const kinematics::ArmKinematics& kin = world.kinematics();
  kinematics::FourVectorOptions opt{.jaw_opening_m = req.jaw_opening_m,
                                    .wrist_roll_rad = g.wrist_roll_rad,
                                    .allow_back = g.allow_back};
  out->assign(1, pre.joints_rad);
  world.AllowFingerContact(req.grasp_cylinder_index);
  std::string error;
  for (int k = 1; k <= n && error.empty(); ++k) {
    const double reach = r - d + d * k / n;
    kinematics::IkResult ik = kin.SolveFourVector(xy * (reach / r), opt);
    const kinematics::IkSolution* same = nullptr;
    for (const kinematics::IkSolution& s : ik.solutions()) {
      if (s.branch == pre.branch) same = &s;
    }
    if (!same) {
      error = "approach: no " + std::string(kinematics::IkBranchName(pre.branch)) +
              " solution at reach " + StrFormat("%.4g", reach) + " m: " + ik.Message();
      break;
    }
    const Eigen::Vector3d off = same->gripper_center_m - a;
    const double deviation = (off - off.dot(dir) * dir).norm();
    if (deviation > req.max_approach_deviation_m) {
      error = "approach: the gripper centre leaves the line by " + StrFormat("%.4g", deviation) +
              " m at reach " + StrFormat("%.4g", reach) + " m; the bound is " +
              StrFormat("%.4g", req.max_approach_deviation_m) + " m";
      break;
    }
    if (!MotionValid(out->back(), same->joints_rad)) {
      error = "approach blocked at reach " + StrFormat("%.4g", reach) +
              " m: " + world.Check(same->joints_rad).Describe(world.scene());
      break;
    }
    out->push_back(same->joints_rad);
  }
  world.AllowFingerContact(-1);
  return error;
}

// One straight line from -> to in the base frame by position-only IK, taking at each step the
// solution nearest the previous joints (out->back()); appends to *out, or says why not.
std::string MotionPlanner::Impl::CartesianLine(const PlanRequest& req, const Eigen::Vector3d& from,
                                               const Eigen::Vector3d& to, const char* what,
                                               double max_tilt_rad,
                                               std::vector<ArmJoints>* out) const {
  const kinematics::ArmKinematics& kin = world.kinematics();
  const kinematics::ThreeVectorOptions opt{.jaw_opening_m = req.jaw_opening_m,
                                           .wrist_roll_rad = req.goal.wrist_roll_rad,
                                           .allow_back = req.goal.allow_back};
  const int n = std::max(1, static_cast<int>(std::ceil((to - from).norm() / req.approach_step_m)));
  for (int k = 1; k <= n; ++k) {
    const Eigen::Vector3d p = from + (to - from) * (static_cast<double>(k) / n);
    kinematics::IkResult ik = kin.SolveThreeVector(p, opt);
    const kinematics::IkSolution* best = nullptr;
    for (const kinematics::IkSolution& s : ik.solutions()) {
      if (!best ||
          JointDistance(s.joints_rad, out->back()) < JointDistance(best->joints_rad, out->back()))
        best = &s;
    }
    if (!best)
      return std::string(what) + ": no IK solution at height " + StrFormat("%.4g", p.z()) +
             " m: " + ik.Message();
    const double tilt = std::abs(kinematics::ArmKinematics::GripperTilt(best->joints_rad));
    if (tilt > max_tilt_rad) {
      return std::string(what) + ": the gripper would tilt " + StrFormat("%.4g", tilt) +
             " rad; the bound is " + StrFormat("%.4g", max_tilt_rad) + " rad";
    }
    if (!MotionValid(out->back(), best->joints_rad)) {
      return std::string(what) + " blocked at (" + StrFormat("%.4g", p.x()) + ", " +
             StrFormat("%.4g", p.y()) + ", " + StrFormat("%.4g", p.z()) +
             ") m: " + world.Check(best->joints_rad).Describe(world.scene());
    }
    out->push_back(best->joints_rad);
  }
  return {};
}

// Lift straight up, then retreat radially, holding the object (the grasped cylinder leaves the
// scene and the held object is attached for both).
std::string MotionPlanner::Impl::LiftAndRetreat(const PlanRequest& req, const ArmJoints& grasp,
                                                const ArmJoints& pre_grasp,
                                                std::vector<ArmJoints>* lift,
                                                std::vector<ArmJoints>* retreat) {
  collision::Scene held = req.scene;
  held.cylinders.erase(held.cylinders.begin() + req.grasp_cylinder_index);
  held.attached = req.held_object;
  if (Status s = world.SetScene(held, req.jaw_opening_m); !s.ok())
    return "held object: " + s.message();
  lever_m = world.JointLeverArms_m();
  const double d = model.GripperReachFromJawOpening(req.jaw_opening_m);
  const Eigen::Vector3d start = world.kinematics().GripperCenter(grasp, d);
  const Eigen::Vector2d radial = start.head<2>().normalized();
  const Eigen::Vector3d top = start + Eigen::Vector3d(0, 0, req.lift_height_m);
  Eigen::Vector3d back = top;
  back.head<2>() -=
      (req.retreat_distance_m >= 0 ? req.retreat_distance_m : req.goal.approach_distance_m) *
      radial;
  if (grasp_path == kinematics::IkPath::kRefined) {
    // A refined approach may rise or fall: back along it, lifted (the same heights' tilts).
    back = world.kinematics().GripperCenter(pre_grasp, d) +
           Eigen::Vector3d(0, 0, req.lift_height_m);
  }
  lift->assign(1, grasp);
  std::string why = CartesianLine(req, start, top, "lift", req.max_lift_tilt_rad, lift);
  if (why.empty()) {
    retreat->assign(1, lift->back());
    why = CartesianLine(req, top, back, "retreat", req.max_lift_tilt_rad, retreat);
    if (!why.empty()) {
      // Back toward the yaw axis is blocked (at the inner end of the reach the upper arm folds
      // onto the LIDAR housing): out along the radial line instead, the object held and lifted.
      Eigen::Vector3d out = top;
      out.head<2>() += req.goal.approach_distance_m * radial;
      retreat->assign(1, lift->back());
      const std::string outward =
          CartesianLine(req, top, out, "retreat", req.max_lift_tilt_rad, retreat);
      if (outward.empty()) {
        why.clear();
      } else {
        why += "; outward: " + outward;
      }
    }
  }
  // Leave the world as the request described it (CheckState and clearance read it).
  if (Status s = world.SetScene(req.scene, req.jaw_opening_m); !s.ok() && why.empty())
    why = s.message();
  lever_m = world.JointLeverArms_m();
  return why;
}

}  // namespace armplan::motion
