// MotionPlanner: the public API and one plan in order (checks, IK goals, direct connection or
// OMPL search, simplification, time parameterisation); the steps live in the files named in
// internal/motion_planner_impl.h.
#include "planner/motion/motion_planner.h"

#include <ompl/util/Console.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "common/str_format.h"
#include "planner/motion/internal/motion_planner_impl.h"

namespace armplan::motion {

const char* PlanCodeName(PlanCode code) {
  switch (code) {
    case PlanCode::kSuccess:
      return "SUCCESS";
    case PlanCode::kStartStateInCollision:
      return "START_STATE_IN_COLLISION";
    case PlanCode::kGoalInCollision:
      return "GOAL_IN_COLLISION";
    case PlanCode::kNoIkSolution:
      return "NO_IK_SOLUTION";
    case PlanCode::kPlanningFailed:
      return "PLANNING_FAILED";
    case PlanCode::kTimedOut:
      return "TIMED_OUT";
    case PlanCode::kInvalidGoal:
      return "INVALID_GOAL";
    case PlanCode::kInvalidRequest:
      return "INVALID_REQUEST";
  }
  return "UNKNOWN";
}

StatusOr<PlannerId> ParsePlannerId(std::string_view name) {
  std::string lower;
  for (char c : name) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (lower.empty() || lower == "rrtconnect") return PlannerId::kRrtConnect;
  if (lower == "rrtstar" || lower == "rrt*") return PlannerId::kRrtStar;
  return InvalidArgumentError("planner: expected \"RRTConnect\" or \"RRTstar\", got \"" +
                              std::string(name) + "\"");
}

const char* PlannerName(PlannerId id) {
  return id == PlannerId::kRrtStar ? "RRTstar" : "RRTConnect";
}

PlanGoal PlanGoal::Joints(const ArmJoints& q) {
  PlanGoal g;
  g.kind = Kind::kJoints;
  g.joints_rad = q;
  return g;
}
PlanGoal PlanGoal::Position(const Eigen::Vector3d& p_m) {
  PlanGoal g;
  g.kind = Kind::kPosition;
  g.position_m = p_m;
  return g;
}
PlanGoal PlanGoal::LevelGrasp(const Eigen::Vector2d& xy_m, double approach_distance_m) {
  PlanGoal g;
  g.kind = Kind::kLevelGrasp;
  g.grasp_xy_m = xy_m;
  g.approach_distance_m = approach_distance_m;
  return g;
}
StatusOr<std::unique_ptr<MotionPlanner>> MotionPlanner::Create(const ArmModel& model) {
  StatusOr<collision::CollisionWorld> world = collision::CollisionWorld::Create(model);
  if (!world.ok()) return world.status();
  ompl::msg::setLogLevel(ompl::msg::LOG_NONE);
  auto impl = std::make_unique<Impl>(model, std::move(*world));
  impl->lever_m = impl->world.JointLeverArms_m();
  impl->SetUpOmpl();
  return std::unique_ptr<MotionPlanner>(new MotionPlanner(std::move(impl)));
}

MotionPlanner::MotionPlanner(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MotionPlanner::~MotionPlanner() = default;
const ArmModel& MotionPlanner::model() const { return impl_->model; }
const collision::CollisionWorld& MotionPlanner::world() const { return impl_->world; }
int MotionPlanner::MotionSteps(const ArmJoints& a, const ArmJoints& b) const {
  return impl_->Steps(a, b);
}

bool MotionPlanner::MotionValid(const ArmJoints& a, const ArmJoints& b) const {
  return impl_->MotionValid(a, b);
}

std::uint32_t PlanSeed(const PlanRequest& request) {
  std::uint64_t h = 14695981039346656037ULL;  // FNV-1a, 64 bit
  const auto mix = [&h](double v) {
    std::uint64_t bits = 0;
    std::memcpy(&bits, &v, sizeof bits);
    for (int i = 0; i < 8; ++i) {
      h ^= (bits >> (8 * i)) & 0xff;
      h *= 1099511628211ULL;
    }
  };
  for (const double q : request.start_rad) mix(q);
  mix(request.jaw_opening_m);
  const PlanGoal& g = request.goal;
  mix(static_cast<double>(g.kind));
  for (const double q : g.joints_rad) mix(q);
  for (int i = 0; i < 3; ++i) mix(g.position_m[i]);
  for (int i = 0; i < 2; ++i) mix(g.grasp_xy_m[i]);
  mix(g.approach_distance_m);
  return static_cast<std::uint32_t>(h ^ (h >> 32));
}

PlanResult MotionPlanner::Impl::Plan(const PlanRequest& req) {
  const Clock::time_point t0 = Clock::now();
  const std::uint64_t checks0 = world.num_checks();
  PlanResult r;
  r.stats.seed = req.seed ? *req.seed : seed_source();
  RunPlan(req, t0, &r);
  Finish(&r, t0, checks0);
  return r;
}

// The steps of one plan; each failure sets r's code and message and ends it.
void MotionPlanner::Impl::RunPlan(const PlanRequest& req, Clock::time_point t0, PlanResult* r) {
  if (!PrepareWorld(req, r)) return;
  const Clock::time_point deadline = t0 + std::chrono::duration_cast<Clock::duration>(
                                              std::chrono::duration<double>(req.time_budget_s));
  std::vector<GoalCandidate> goals;
  r->code = Goals(req, &goals, &r->message);
  r->stats.grasp_ik_path = grasp_path;
  r->stats.grasp_tilt_rad = grasp_tilt_rad;
  if (r->code != PlanCode::kSuccess) return;
  std::vector<ArmJoints> path;
  const GoalCandidate* reached = ConnectDirect(req, &goals, deadline, &path, &r->stats);
  if (!reached) reached = ConnectVia(req, goals, deadline, &path, &r->stats);
  if (!reached) reached = SearchOmpl(req, goals, t0, deadline, &path, r);
  if (!reached) return;
  const Clock::time_point t_plan = Clock::now();
  r->stats.planning_s = SecondsBetween(t0, t_plan);
  r->stats.goal_branch = reached->branch;
  r->stats.raw_waypoints = path.size();
  if (req.simplify && path.size() > 2) Simplify(&path, req.smooth, r->stats.seed, deadline);
  const Clock::time_point t_simplify = Clock::now();
  r->stats.simplify_s = SecondsBetween(t_plan, t_simplify);
  if (!TimeSegments(req, *reached, path, r)) return;
  r->stats.parameterize_s = SecondsBetween(t_simplify, Clock::now());
  r->stats.sampled_duration_s = r->trajectory.duration_s;
  if (req.optimize) Optimize(req, deadline, &path, r);
  FillPathStats(req, path, &r->stats);
  r->path_rad = std::move(path);
  r->code = PlanCode::kSuccess;
}

// Validates the request, sets the scene and checks the start state.
bool MotionPlanner::Impl::PrepareWorld(const PlanRequest& req, PlanResult* r) {
  if (std::string why = ValidateRequest(req); !why.empty()) {
    r->code = PlanCode::kInvalidRequest;
    r->message = why;
    return false;
  }
  if (Status s = world.SetScene(req.scene, req.jaw_opening_m); !s.ok()) {
    r->code = PlanCode::kInvalidRequest;
    r->message = "scene: " + s.message();
    return false;
  }
  lever_m = world.JointLeverArms_m();  // the held object lengthens the lever arms
  if (!world.IsValid(req.start_rad)) {
    r->code = PlanCode::kStartStateInCollision;
    r->message = "start state " + JointsText(req.start_rad) + ": " +
                 world.Check(req.start_rad).Describe(world.scene());
    return false;
  }
  return true;
}

// Sorts the goals nearest first (by how far the arm's points move) and returns the first one a
// straight joint-space motion reaches, with *path = {start, goal}; nullptr if none does.
const GoalCandidate* MotionPlanner::Impl::ConnectDirect(const PlanRequest& req,
                                                        std::vector<GoalCandidate>* goals,
                                                        Clock::time_point deadline,
                                                        std::vector<ArmJoints>* path,
                                                        PlanStats* stats) {
  auto move_m = [&](const ArmJoints& q) {
    double m = 0;
    for (std::size_t i = 0; i < kNumArmJoints; ++i)
      m += lever_m[i] * std::abs(q[i] - req.start_rad[i]);
    return m;
  };
  std::stable_sort(
      goals->begin(), goals->end(),
      [&](const GoalCandidate& a, const GoalCandidate& b) { return move_m(a.q) < move_m(b.q); });
  for (const GoalCandidate& g : *goals) {
    if (MotionValid(req.start_rad, g.q)) {
      *path = {req.start_rad, g.q};
      stats->direct_connection = true;
      return &g;
    }
    if (Clock::now() >= deadline) break;
  }
  return nullptr;
}

// Before sampling (RRTConnect only: RRT* is asked for the path's quality), a few via-point
// paths to the nearest goal (the first after ConnectDirect's sort), each a fixed shape that needs
// no search: tuck the arm to the neutral shoulder and elbow at the start's yaw, turn to the goal's
// yaw tucked, then reach out to the goal (under a board or between posts, from the base side);
// turn first at the start's arm shape, then move the arm; the tuck with the goal's wrist roll
// throughout. The via states are checked first (cheap refutations), then each motion's interior
// coarse to fine; the first shape whose every motion is valid is the raw path, simplified and
// timed as a searched one. The tuck is for the hard families' shelf (in under the board from
// the base side) and carry (turn with the load close in); forest's posts mostly block it.
const GoalCandidate* MotionPlanner::Impl::ConnectVia(const PlanRequest& req,
                                                     const std::vector<GoalCandidate>& goals,
                                                     Clock::time_point deadline,
                                                     std::vector<ArmJoints>* path,
                                                     PlanStats* stats) {
  // RRT* is asked for the path's quality: it searches.
  if (goals.empty() || req.planner != PlannerId::kRrtConnect) return nullptr;
  const ArmJoints& s = req.start_rad;
  const GoalCandidate& goal = goals.front();
  const ArmJoints& g = goal.q;
  const double shoulder = model.neutral_rad[1], elbow = model.neutral_rad[2];
  const std::array<std::vector<ArmJoints>, 3> shapes = {{
      {{s[0], shoulder, elbow, s[3]}, {g[0], shoulder, elbow, g[3]}},  // tuck, turn, reach
      {{g[0], s[1], s[2], s[3]}},                                      // turn, then the arm
      {{s[0], shoulder, elbow, g[3]}, {g[0], shoulder, elbow, g[3]}},  // the tuck, goal's roll
  }};
  std::vector<ArmJoints> p;
  p.reserve(4);
  for (const std::vector<ArmJoints>& via : shapes) {
    if (Clock::now() >= deadline) break;
    bool ok = true;
    for (const ArmJoints& q : via) ok = ok && LimitsViolation(q).empty() && world.IsValid(q);
    p.assign(1, s);
    p.insert(p.end(), via.begin(), via.end());
    p.push_back(g);
    for (std::size_t k = 1; ok && k < p.size(); ++k)
      ok = Clock::now() < deadline && InteriorValid(p[k - 1], p[k]);
    if (ok) {
      *path = std::move(p);
      stats->via_points = static_cast<int>(via.size());
      return &goal;
    }
  }
  return nullptr;
}

// Times the path, and the approach, lift and retreat when asked (slower, at the approach
// velocity scaling).
bool MotionPlanner::Impl::TimeSegments(const PlanRequest& req, const GoalCandidate& reached,
                                       const std::vector<ArmJoints>& path, PlanResult* r) {
  StatusOr<JointTrajectory> traj =
      TimeParameterize(path, LimitsFromModel(model, req.velocity_scaling, req.acceleration_scaling),
                       req.control_period_s);
  if (!traj.ok()) {
    r->code = PlanCode::kPlanningFailed;
    r->message = traj.status().message();
    return false;
  }
  r->trajectory = std::move(*traj);
  const JointLimits slow = LimitsFromModel(
      model, req.velocity_scaling * req.approach_velocity_scaling, req.acceleration_scaling);
  if (req.append_approach) {
    StatusOr<JointTrajectory> approach =
        TimeParameterize(reached.approach, slow, req.control_period_s);
    if (!approach.ok()) {
      r->code = PlanCode::kPlanningFailed;
      r->message = "approach: " + approach.status().message();
      return false;
    }
    r->approach = std::move(*approach);
    r->approach_path_rad = reached.approach;
  }
  if (req.append_lift_retreat) {
    std::string why =
        LiftAndRetreat(req, reached.approach.back(), reached.approach.front(), &r->lift_path_rad,
                       &r->retreat_path_rad);
    StatusOr<JointTrajectory> lift = InternalError("not timed");
    StatusOr<JointTrajectory> retreat = InternalError("not timed");
    if (why.empty()) {
      lift = TimeParameterize(r->lift_path_rad, slow, req.control_period_s);
      retreat = TimeParameterize(r->retreat_path_rad, slow, req.control_period_s);
      if (!lift.ok() || !retreat.ok())
        why = "lift/retreat timing: " + (lift.ok() ? retreat : lift).status().message();
    }
    if (!why.empty()) {
      r->code = PlanCode::kPlanningFailed;
      r->message = why;
      return false;
    }
    r->lift = std::move(*lift);
    r->retreat = std::move(*retreat);
  }
  return true;
}

void MotionPlanner::Impl::FillPathStats(const PlanRequest& req, const std::vector<ArmJoints>& path,
                                        PlanStats* stats) {
  stats->final_waypoints = path.size();
  for (std::size_t k = 1; k < path.size(); ++k)
    stats->path_length_rad += JointDistance(path[k - 1], path[k]);
  if (req.report_clearance || req.min_clearance_m > 0) {
    double c = std::numeric_limits<double>::infinity();
    for (const ArmJoints& q : path) c = std::min(c, world.Clearance(q).distance_m);
    stats->min_clearance_m = c;
  }
}

// The optimiser after a sampled path; a direct connection is already the shortest path and is
// timed optimally along it, so it is left alone.
void MotionPlanner::Impl::Optimize(const PlanRequest& req, Clock::time_point deadline,
                                   std::vector<ArmJoints>* path, PlanResult* r) {
  const Clock::time_point t0 = Clock::now();
  TrajectoryOptimizerOptions opt;
  opt.min_clearance_m = req.min_clearance_m;
  opt.time_budget_s = std::min(req.optimize_time_budget_s, SecondsBetween(t0, deadline));
  opt.duration_weight = req.duration_weight;
  opt.smoothness_weight = req.smoothness_weight;
  opt.control_period_s = req.control_period_s;
  OptimizerInput in{&world, &world, *path,
                    LimitsFromModel(model, req.velocity_scaling, req.acceleration_scaling),
                    r->trajectory.duration_s};
  OptimizedTrajectory out;
  if (r->stats.direct_connection) {
    out.outcome = OptimizerOutcome::kSkipped;
    out.message = "a direct connection";
  } else if (opt.time_budget_s <= 0) {
    out.outcome = OptimizerOutcome::kTimedOut;
    out.message = "no time left in the plan's budget";
  } else {
    if (req.min_clearance_m > 0) {
      if (!inflated_world || inflated_for_m != req.min_clearance_m) {
        StatusOr<collision::CollisionWorld> w =
            collision::CollisionWorld::Create(InflatedModel(model, req.min_clearance_m));
        inflated_world =
            w.ok() ? std::make_unique<collision::CollisionWorld>(std::move(*w)) : nullptr;
        inflated_for_m = req.min_clearance_m;
      }
      if (inflated_world &&
          inflated_world->SetScene(InflatedScene(req.scene, req.min_clearance_m), req.jaw_opening_m)
              .ok()) {
        in.check_world = inflated_world.get();
      } else {
        in.check_world = nullptr;
      }
    }
    if (in.check_world) {
      out = OptimizeTrajectory(model, in, opt);
    } else {
      out.outcome = OptimizerOutcome::kSolverFailed;
      out.message = "the inflated world could not be made";
    }
  }
  r->stats.optimize_s = SecondsBetween(t0, Clock::now());
  r->stats.optimizer_outcome = OptimizerOutcomeName(out.outcome);
  if (!out.message.empty()) r->stats.optimizer_outcome += ": " + out.message;
  if (out.outcome != OptimizerOutcome::kImproved) return;
  r->stats.optimized = true;
  r->stats.optimized_duration_s = out.trajectory.duration_s;
  r->trajectory = std::move(out.trajectory);
  r->sampled_path_rad = std::move(*path);
  *path = std::move(out.path_rad);
}

PlanResult MotionPlanner::Plan(const PlanRequest& request) { return impl_->Plan(request); }

StateCheckResult MotionPlanner::CheckState(const ArmJoints& q, double jaw_opening_m,
                                           const collision::Scene& scene) {
  StateCheckResult out;
  if (Status s = impl_->world.SetScene(scene, jaw_opening_m); !s.ok()) {
    out.message = "scene: " + s.message();
    return out;
  }
  if (std::string v = impl_->LimitsViolation(q); !v.empty()) {
    out.message = v;
    return out;
  }
  const collision::CollisionReport report = impl_->world.Check(q);
  out.valid = !report.in_collision;
  out.message = report.Describe(scene);
  out.clearance = impl_->world.Clearance(q);
  out.closest_pair = collision::BodyName(out.clearance.a, scene) + " - " +
                     collision::BodyName(out.clearance.b, scene);
  return out;
}

}  // namespace armplan::motion
