// Motion-planning RPCs: PlanMotion and CheckState. The planner checks its own bounds (scaling,
// control period, approach and lift distances, the grasp cylinder index) and its refusals come
// back as INVALID_ARGUMENT; here only what the proto adds (oneofs, optional fields, the server's
// planning-time cap).
#include <algorithm>
#include <cmath>
#include <string>

#include "common/str_format.h"
#include "server/rpc/arm_planner_service.h"
#include "server/rpc/conversions.h"
#include "server/rpc/internal/reactors.h"
#include "server/rpc/request_checks.h"
#include "server/rpc/status_mapping.h"

namespace armplan::rpc {
namespace {

// The approach distance of a level grasp without one [m] (docs/API.md).
constexpr double kDefaultApproachDistanceM = 0.05;

StatusOr<motion::PlanGoal> ReadGoal(const v1::MotionGoal& g) {
  motion::PlanGoal goal;
  switch (g.goal_case()) {
    case v1::MotionGoal::kJoints: {
      goal.kind = motion::PlanGoal::Kind::kJoints;
      ASSIGN_OR_RETURN(goal.joints_rad,
                       ReadJoints(g.joints().joints_rad(), "goal.joints.joints_rad"));
      break;
    }
    case v1::MotionGoal::kPosition: {
      ASSIGN_OR_RETURN(const Eigen::Vector3d p, ReadPoint(g.position(), "goal.position"));
      goal = motion::PlanGoal::Position(p);
      break;
    }
    case v1::MotionGoal::kLevelGrasp: {
      const v1::LevelGraspGoal& l = g.level_grasp();
      goal = motion::PlanGoal::LevelGrasp({l.x_m(), l.y_m()}, l.has_approach_distance_m()
                                                                  ? l.approach_distance_m()
                                                                  : kDefaultApproachDistanceM);
      if (l.has_height_window()) {
        const v1::HeightWindow& w = l.height_window();
        if (!(w.min_height_m() <= w.max_height_m())) {
          return FieldError("goal.level_grasp.height_window", "min_height_m <= max_height_m",
                            StrFormat("[%g, %g] m", w.min_height_m(), w.max_height_m()));
        }
        goal.min_height_m = w.min_height_m();
        goal.max_height_m = w.max_height_m();
      }
      break;
    }
    case v1::MotionGoal::GOAL_NOT_SET:
      return FieldError("goal", "joints, position or level_grasp", "none");
  }
  if (g.has_wrist_roll_rad()) goal.wrist_roll_rad = g.wrist_roll_rad();
  goal.allow_back = !g.front_only();
  return goal;
}

// The request's optional tuning fields, where present, over the planner's defaults.
void ReadTuning(const v1::MotionPlanRequest& req, motion::PlanRequest* r) {
  if (req.has_seed()) r->seed = req.seed();
  r->max_planner_iterations = req.max_planner_iterations();
  if (req.has_velocity_scaling()) r->velocity_scaling = req.velocity_scaling();
  if (req.has_acceleration_scaling()) r->acceleration_scaling = req.acceleration_scaling();
  if (req.has_control_period_s()) r->control_period_s = req.control_period_s();
  r->simplify = !req.skip_simplify();
  r->smooth = !req.skip_smooth();
  r->append_approach = req.append_approach();
  if (req.has_grasp_cylinder_index()) r->grasp_cylinder_index = req.grasp_cylinder_index();
  r->append_lift_retreat = req.append_lift_retreat();
  if (req.has_lift_height_m()) r->lift_height_m = req.lift_height_m();
  r->report_clearance = req.report_clearance();
  if (req.has_optimize()) r->optimize = req.optimize();
  if (req.has_min_clearance_m()) r->min_clearance_m = req.min_clearance_m();
  if (req.has_optimize_time_budget_s()) r->optimize_time_budget_s = req.optimize_time_budget_s();
  if (req.has_duration_weight()) r->duration_weight = req.duration_weight();
  if (req.has_smoothness_weight()) r->smoothness_weight = req.smoothness_weight();
}

}  // namespace

Status ArmPlannerService::Plan(const v1::MotionPlanRequest& req, v1::MotionPlanResponse* res,
                               double time_budget_s) const {
  motion::PlanRequest r;
  ASSIGN_OR_RETURN(r.start_rad, ReadJoints(req.start_joints_rad(), "start_joints_rad"));
  r.jaw_opening_m = req.has_jaw_opening_m() ? req.jaw_opening_m() : default_jaw_opening_m_;
  RETURN_IF_ERROR(CheckJawOpening(model_, "jaw_opening_m", r.jaw_opening_m));
  ASSIGN_OR_RETURN(r.goal, ReadGoal(req.goal()));
  ASSIGN_OR_RETURN(r.scene, ReadScene(req.scene(), limits_.max_scene_objects));
  StatusOr<motion::PlannerId> planner = motion::ParsePlannerId(req.planner_id());
  if (!planner.ok()) return InvalidArgumentError("planner_id: " + planner.status().message());
  r.planner = *planner;
  const double budget_s =
      req.has_time_budget_s() ? req.time_budget_s() : std::min(1.0, limits_.max_planning_time_s);
  if (!(budget_s > 0 && budget_s <= limits_.max_planning_time_s)) {
    return FieldError("time_budget_s", "a value in (0, " + Got(limits_.max_planning_time_s) + "] s",
                      Got(budget_s));
  }
  const bool deadline_bound = time_budget_s < budget_s;
  r.time_budget_s = std::max(std::min(budget_s, time_budget_s), 1e-4);
  ReadTuning(req, &r);

  // Each plan holds a gRPC callback thread for up to its budget: refuse beyond the cap rather
  // than queue behind it.
  ASSIGN_OR_RETURN(ConcurrencyLimit::Slot in_flight, plans_.Acquire());
  StatusOr<std::unique_ptr<motion::MotionPlanner>> planner_obj = planners_.Acquire();
  if (!planner_obj.ok()) {
    return FailedPreconditionError("motion planning needs the config's collision section: " +
                                   planner_obj.status().message());
  }
  const motion::PlanResult out = (*planner_obj)->Plan(r);
  planners_.Release(std::move(*planner_obj));

  RETURN_IF_ERROR(PlanCallStatus(out, deadline_bound));
  res->set_code(ToProto(out.code));
  res->set_message(out.message);
  PlanResultToProto(out, r.planner, res);
  return OkStatus();
}

Status ArmPlannerService::Check(const v1::CheckStateRequest& req,
                                v1::CheckStateResponse* res) const {
  ASSIGN_OR_RETURN(const ArmJoints q, ReadJoints(req.joints_rad(), "joints_rad"));
  const double jaw_m = req.has_jaw_opening_m() ? req.jaw_opening_m() : default_jaw_opening_m_;
  RETURN_IF_ERROR(CheckJawOpening(model_, "jaw_opening_m", jaw_m));
  ASSIGN_OR_RETURN(const collision::Scene scene, ReadScene(req.scene(), limits_.max_scene_objects));
  StatusOr<std::unique_ptr<motion::MotionPlanner>> planner = planners_.Acquire();
  if (!planner.ok()) {
    return FailedPreconditionError("state checks need the config's collision section: " +
                                   planner.status().message());
  }
  const motion::StateCheckResult out = (*planner)->CheckState(q, jaw_m, scene);
  planners_.Release(std::move(*planner));
  res->set_valid(out.valid);
  res->set_message(out.message);
  res->set_clearance_m(out.clearance.distance_m);
  res->set_closest_pair(out.closest_pair);
  return OkStatus();
}

grpc::ServerUnaryReactor* ArmPlannerService::PlanMotion(grpc::CallbackServerContext* ctx,
                                                        const v1::MotionPlanRequest* request,
                                                        v1::MotionPlanResponse* response) {
  return internal::Answer(ctx,
                          [&] { return Plan(*request, response, internal::SecondsLeft(ctx)); });
}

grpc::ServerUnaryReactor* ArmPlannerService::CheckState(grpc::CallbackServerContext* ctx,
                                                        const v1::CheckStateRequest* request,
                                                        v1::CheckStateResponse* response) {
  return internal::Answer(ctx, [&] { return Check(*request, response); });
}

}  // namespace armplan::rpc
