// Checks of a PlanRequest at the API edge: every message says what was expected and what came.
#include <cmath>
#include <string>
#include <utility>

#include "planner/motion/internal/motion_planner_impl.h"

namespace armplan::motion {

std::string MotionPlanner::Impl::LimitsViolation(const ArmJoints& q) const {
  for (std::size_t i = 0; i < kNumArmJoints; ++i) {
    if (!std::isfinite(q[i])) return std::string(JointName(i)) + " is " + StrFormat("%.4g", q[i]);
    if (q[i] < min_rad[i] - 1e-9 || q[i] > max_rad[i] + 1e-9) {
      return std::string(JointName(i)) + " = " + StrFormat("%.4g", q[i]) +
             " rad outside its limits [" + StrFormat("%.4g", min_rad[i]) + ", " +
             StrFormat("%.4g", max_rad[i]) + "] rad";
    }
  }
  return {};
}

// One check after another, each a line or two; the first failure is the message.
std::string MotionPlanner::Impl::ValidateRequest(const PlanRequest& req) const {
  if (std::string v = LimitsViolation(req.start_rad); !v.empty()) return "start state: " + v;
  if (!std::isfinite(req.time_budget_s) || req.time_budget_s <= 0 || req.time_budget_s > 600) {
    return "time budget: expected a value in (0, 600] s, got " +
           StrFormat("%.4g", req.time_budget_s);
  }
  for (const auto& [name, v] :
       {std::pair{"velocity scaling", req.velocity_scaling},
        std::pair{"acceleration scaling", req.acceleration_scaling},
        std::pair{"approach velocity scaling", req.approach_velocity_scaling}}) {
    if (!std::isfinite(v) || v <= 0 || v > 1) {
      return std::string(name) + ": expected a value in (0, 1], got " + StrFormat("%.4g", v);
    }
  }
  // At least 1 ms: a finer trajectory is no smoother at the servos' 20 ms cycle, only larger
  // (a 1 s plan at 1 us would be a million points).
  if (!(req.control_period_s >= 0.001 && req.control_period_s <= 1)) {
    return "control period: expected a value in [0.001, 1] s, got " +
           StrFormat("%.4g", req.control_period_s);
  }
  if (req.grasp_cylinder_index < -1 ||
      req.grasp_cylinder_index >= static_cast<int>(req.scene.cylinders.size())) {
    return "grasp cylinder index: expected -1 or an index below " +
           std::to_string(req.scene.cylinders.size()) + ", got " +
           std::to_string(req.grasp_cylinder_index);
  }
  if (!std::isfinite(req.approach_step_m) || req.approach_step_m < 0.0005 ||
      req.approach_step_m > 0.05) {
    return "approach step: expected a value in [0.0005, 0.05] m, got " +
           StrFormat("%.4g", req.approach_step_m);
  }
  if (!std::isfinite(req.max_approach_deviation_m) || req.max_approach_deviation_m < 0) {
    return "approach deviation bound: expected a value >= 0 m, got " +
           StrFormat("%.4g", req.max_approach_deviation_m);
  }
  const PlanGoal& g = req.goal;
  if (g.kind == PlanGoal::Kind::kPosition && !g.position_m.allFinite()) {
    return "goal position: expected finite numbers";
  }
  if (g.kind == PlanGoal::Kind::kLevelGrasp) {
    if (!g.grasp_xy_m.allFinite()) return "goal grasp point: expected finite numbers";
    if (!std::isfinite(g.approach_distance_m) || g.approach_distance_m < 0 ||
        g.approach_distance_m > 0.3) {
      return "approach distance: expected a value in [0, 0.3] m, got " +
             StrFormat("%.4g", g.approach_distance_m);
    }
    if (!(g.max_tilt_rad >= 0 && g.max_tilt_rad < 1.0)) {
      return "grasp tilt tolerance: expected a value in [0, 1) rad, got " +
             StrFormat("%.4g", g.max_tilt_rad);
    }
  }
  if (g.kind != PlanGoal::Kind::kLevelGrasp && req.append_approach) {
    return "append_approach: expected a level-grasp goal";
  }
  if (req.append_lift_retreat && (!req.append_approach || req.grasp_cylinder_index < 0)) {
    return "append_lift_retreat: expected append_approach and a grasp cylinder index";
  }
  if (req.append_lift_retreat &&
      (!std::isfinite(req.lift_height_m) || req.lift_height_m <= 0 || req.lift_height_m > 0.3)) {
    return "lift height: expected a value in (0, 0.3] m, got " +
           StrFormat("%.4g", req.lift_height_m);
  }
  if (!std::isfinite(g.wrist_roll_rad)) return "goal wrist roll: expected a finite angle";
  if (!std::isfinite(req.min_clearance_m) || req.min_clearance_m < 0 || req.min_clearance_m > 0.1) {
    return "min clearance: expected a value in [0, 0.1] m, got " +
           StrFormat("%.4g", req.min_clearance_m);
  }
  if (!std::isfinite(req.optimize_time_budget_s) || req.optimize_time_budget_s < 0 ||
      req.optimize_time_budget_s > 10) {
    return "optimize time budget: expected a value in [0, 10] s, got " +
           StrFormat("%.4g", req.optimize_time_budget_s);
  }
  for (const auto& [name, v] : {std::pair{"duration weight", req.duration_weight},
                                std::pair{"smoothness weight", req.smoothness_weight}}) {
    if (!std::isfinite(v) || v < 0 || v > 1e3) {
      return std::string(name) + ": expected a value in [0, 1000], got " + StrFormat("%.4g", v);
    }
  }
  if (req.optimize && req.duration_weight == 0 && req.smoothness_weight == 0) {
    return "duration and smoothness weights: expected at least one above 0, got both 0";
  }
  return {};
}

}  // namespace armplan::motion
