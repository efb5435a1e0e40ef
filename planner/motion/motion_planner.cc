// MotionPlanner: request checks, IK goals, direct connection, OMPL planning, simplification,
// the level approach and time parameterisation.
#include "planner/motion/motion_planner.h"

#include <ompl/base/MotionValidator.h>
#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/StateValidityChecker.h>
#include <ompl/base/goals/GoalStates.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/base/terminationconditions/IterationTerminationCondition.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <numbers>
#include <random>
#include <sstream>

#include "common/str_format.h"

namespace armplan {
namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

std::string JointsText(const ArmJoints& q) {
  std::string s = "(";
  for (std::size_t i = 0; i < kNumArmJoints; ++i) s += (i ? ", " : "") + StrFormat("%.4g", q[i]);
  return s + ") rad";
}

ArmJoints ToJoints(const ob::State* s) {
  const auto* v = s->as<ob::RealVectorStateSpace::StateType>();
  return {v->values[0], v->values[1], v->values[2], v->values[3]};
}

void FromJoints(const ArmJoints& q, ob::State* s) {
  auto* v = s->as<ob::RealVectorStateSpace::StateType>();
  for (std::size_t i = 0; i < kNumArmJoints; ++i) v->values[i] = q[i];
}

ArmJoints Lerp(const ArmJoints& a, const ArmJoints& b, double t) {
  ArmJoints q;
  for (std::size_t i = 0; i < kNumArmJoints; ++i) q[i] = a[i] + t * (b[i] - a[i]);
  return q;
}

double JointDistance(const ArmJoints& a, const ArmJoints& b) {
  double d = 0;
  for (std::size_t i = 0; i < kNumArmJoints; ++i) d += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(d);
}

// RRT* finds exact goal states only through goal samples, which it draws from its own
// (unseedable) RNG; this sampler draws them instead, from the seeded one.
constexpr double kRrtStarGoalBias = 0.05;
// Corner-cutting passes of the smoothing; three make a corner into eight short chords.
constexpr int kSmoothingPasses = 3;

}  // namespace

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

// One goal the planner may end at, with the approach that follows it (level grasps).
struct GoalCandidate {
  ArmJoints q;
  int branch = -1;
  std::vector<ArmJoints> approach;
};

struct MotionPlanner::Impl {
  ArmModel model;
  CollisionWorld world;
  std::array<double, kNumArmJoints> lever_m{};
  double resolution_m = 0;
  std::array<double, kNumArmJoints> min_rad{}, max_rad{};

  ob::StateSpacePtr space;
  ob::SpaceInformationPtr si;
  ob::ProblemDefinitionPtr pdef;
  std::shared_ptr<ob::GoalStates> goal_states;
  ob::PlannerPtr rrt_connect, rrt_star;
  ob::State* scratch_a = nullptr;

  // Per-plan inputs of the sampler allocator.
  std::uint32_t seed = 0;
  double goal_bias = 0;
  std::vector<ArmJoints> sampler_goals;
  std::mt19937 seed_source{std::random_device{}()};

  Impl(const ArmModel& m, CollisionWorld w) : model(m), world(std::move(w)) {
    resolution_m = m.collision.workspace_resolution_m;
    for (std::size_t i = 0; i < kNumArmJoints; ++i) {
      min_rad[i] = m.joints[i].min_rad;
      max_rad[i] = m.joints[i].max_rad;
    }
  }
  ~Impl() {
    if (scratch_a) si->freeState(scratch_a);
  }

  // Steps so that no point moves more than the resolution between checked states.
  // The base yaw's lever is the arm's horizontal reach, which along the motion exceeds its
  // value at a by at most what the other joints move a point; a small yaw step skips the FK.
  int Steps(const ArmJoints& a, const ArmJoints& b) const {
    double rest = 0;
    for (std::size_t i = 1; i < kNumArmJoints; ++i) rest += lever_m[i] * std::abs(b[i] - a[i]);
    const double dyaw = std::abs(b[0] - a[0]);
    double yaw_lever = lever_m[0];
    if (dyaw * lever_m[0] > 2 * resolution_m) {
      yaw_lever = std::min(lever_m[0], std::min(world.YawLeverArm_m(a), world.YawLeverArm_m(b)) + rest);
    }
    return std::max(1, static_cast<int>(std::ceil((yaw_lever * dyaw + rest) / resolution_m)));
  }

  // b and every intermediate state, coarse to fine (bisection order) so that a blocked motion
  // is usually refuted after a few checks; a is assumed valid (OMPL's convention).
  bool MotionValid(const ArmJoints& a, const ArmJoints& b) const {
    if (!world.IsValid(b)) return false;
    const int n = Steps(a, b);
    if (n < 2) return true;
    const unsigned top = std::bit_floor(static_cast<unsigned>(n - 1));
    for (unsigned stride = top; stride >= 1; stride /= 2) {
      for (unsigned i = stride; i < static_cast<unsigned>(n); i += 2 * stride) {
        if (!world.IsValid(Lerp(a, b, static_cast<double>(i) / n))) return false;
      }
    }
    return true;
  }

  // First invalid step in order, for OMPL's lastValid variant.
  bool MotionValidOrdered(const ArmJoints& a, const ArmJoints& b, double* last_valid_t) const {
    const int n = Steps(a, b);
    for (int i = 1; i <= n; ++i) {
      if (!world.IsValid(Lerp(a, b, static_cast<double>(i) / n))) {
        *last_valid_t = static_cast<double>(i - 1) / n;
        return false;
      }
    }
    *last_valid_t = 1;
    return true;
  }

  bool PathValid(const std::vector<ArmJoints>& path) const {
    for (std::size_t k = 1; k < path.size(); ++k) {
      if (!MotionValid(path[k - 1], path[k])) return false;
    }
    return true;
  }

  std::string LimitsViolation(const ArmJoints& q) const {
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

  void Finish(PlanResult* r, Clock::time_point t0, std::uint64_t checks0) const {
    r->stats.total_s = Seconds(t0, Clock::now());
    r->stats.collision_checks = world.num_checks() - checks0;
  }

  PlanResult Plan(const PlanRequest& req);
  std::string ValidateRequest(const PlanRequest& req) const;
  PlanCode Goals(const PlanRequest& req, std::vector<GoalCandidate>* goals, std::string* msg);
  std::string Approach(const PlanRequest& req, const IkSolution& pre, const IkSolution& grasp,
                       std::vector<ArmJoints>* out);
  void Simplify(std::vector<ArmJoints>* path, bool smooth, std::uint32_t seed,
                Clock::time_point deadline);
  std::string LiftAndRetreat(const PlanRequest& req, const ArmJoints& grasp,
                             std::vector<ArmJoints>* lift, std::vector<ArmJoints>* retreat);
};

namespace {

class ArmValidityChecker : public ob::StateValidityChecker {
 public:
  ArmValidityChecker(const ob::SpaceInformationPtr& si, const MotionPlanner::Impl* impl)
      : ob::StateValidityChecker(si), impl_(impl) {}
  bool isValid(const ob::State* s) const override { return impl_->world.IsValid(ToJoints(s)); }

 private:
  const MotionPlanner::Impl* impl_;
};

class ArmMotionValidator : public ob::MotionValidator {
 public:
  ArmMotionValidator(const ob::SpaceInformationPtr& si, const MotionPlanner::Impl* impl)
      : ob::MotionValidator(si), impl_(impl) {}
  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    const bool ok = impl_->MotionValid(ToJoints(s1), ToJoints(s2));
    ok ? ++valid_ : ++invalid_;
    return ok;
  }
  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last_valid) const override {
    double t = 0;
    const ArmJoints a = ToJoints(s1), b = ToJoints(s2);
    const bool ok = impl_->MotionValidOrdered(a, b, &t);
    if (!ok) {
      last_valid.second = t;
      if (last_valid.first) FromJoints(Lerp(a, b, t), last_valid.first);
    }
    ok ? ++valid_ : ++invalid_;
    return ok;
  }

 private:
  const MotionPlanner::Impl* impl_;
};

class SeededSampler : public ob::RealVectorStateSampler {
 public:
  SeededSampler(const ob::StateSpace* space, std::uint32_t seed,
                const std::vector<ArmJoints>* goals, double goal_bias)
      : ob::RealVectorStateSampler(space), goals_(goals), goal_bias_(goal_bias) {
    rng_.setLocalSeed(seed);
  }
  void sampleUniform(ob::State* s) override {
    if (goal_bias_ > 0 && !goals_->empty() && rng_.uniform01() < goal_bias_) {
      FromJoints((*goals_)[rng_.uniformInt(0, static_cast<int>(goals_->size()) - 1)], s);
      return;
    }
    ob::RealVectorStateSampler::sampleUniform(s);
  }

 private:
  const std::vector<ArmJoints>* goals_;
  double goal_bias_;
};

}  // namespace

StatusOr<std::unique_ptr<MotionPlanner>> MotionPlanner::Create(const ArmModel& model) {
  StatusOr<CollisionWorld> world = CollisionWorld::Create(model);
  if (!world.ok()) return world.status();
  ompl::msg::setLogLevel(ompl::msg::LOG_NONE);
  auto impl = std::make_unique<Impl>(model, std::move(*world));
  Impl* p = impl.get();
  p->lever_m = p->world.JointLeverArms_m();

  auto space = std::make_shared<ob::RealVectorStateSpace>(kNumArmJoints);
  ob::RealVectorBounds bounds(kNumArmJoints);
  for (std::size_t i = 0; i < kNumArmJoints; ++i) {
    bounds.setLow(i, p->min_rad[i]);
    bounds.setHigh(i, p->max_rad[i]);
  }
  space->setBounds(bounds);
  space->setStateSamplerAllocator([p](const ob::StateSpace* s) -> ob::StateSamplerPtr {
    return std::make_shared<SeededSampler>(s, p->seed, &p->sampler_goals, p->goal_bias);
  });
  p->space = space;
  p->si = std::make_shared<ob::SpaceInformation>(space);
  p->si->setStateValidityChecker(std::make_shared<ArmValidityChecker>(p->si, p));
  p->si->setMotionValidator(std::make_shared<ArmMotionValidator>(p->si, p));
  p->si->setup();
  p->pdef = std::make_shared<ob::ProblemDefinition>(p->si);
  p->goal_states = std::make_shared<ob::GoalStates>(p->si);
  p->goal_states->setThreshold(1e-9);
  p->pdef->setGoal(p->goal_states);
  p->rrt_connect = std::make_shared<og::RRTConnect>(p->si);
  auto star = std::make_shared<og::RRTstar>(p->si);
  star->setGoalBias(0.0);
  p->rrt_star = star;
  for (const ob::PlannerPtr& planner : {p->rrt_connect, p->rrt_star}) {
    planner->setProblemDefinition(p->pdef);
    planner->setup();
  }
  p->scratch_a = p->si->allocState();
  return std::unique_ptr<MotionPlanner>(new MotionPlanner(std::move(impl)));
}

MotionPlanner::MotionPlanner(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MotionPlanner::~MotionPlanner() = default;
const ArmModel& MotionPlanner::model() const { return impl_->model; }
const CollisionWorld& MotionPlanner::world() const { return impl_->world; }
int MotionPlanner::MotionSteps(const ArmJoints& a, const ArmJoints& b) const {
  return impl_->Steps(a, b);
}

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
  if (!std::isfinite(req.control_period_s) || req.control_period_s <= 0 ||
      req.control_period_s > 1) {
    return "control period: expected a value in (0, 1] s, got " +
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
  return {};
}

// IK samples along the radial line from the pre-grasp to the grasp on the pre-grasp's branch,
// each step motion-checked with finger contact allowed on the grasp target.
std::string MotionPlanner::Impl::Approach(const PlanRequest& req, const IkSolution& pre,
                                          const IkSolution& grasp, std::vector<ArmJoints>* out) {
  const PlanGoal& g = req.goal;
  const Eigen::Vector2d xy = g.grasp_xy_m;
  const double r = xy.norm();
  const double d = g.approach_distance_m;
  const int n = std::max(1, static_cast<int>(std::ceil(d / req.approach_step_m)));
  const Eigen::Vector3d a = pre.gripper_center_m, b = grasp.gripper_center_m;
  const Eigen::Vector3d dir = (b - a).normalized();
  const ArmKinematics& kin = world.kinematics();
  FourVectorOptions opt{.jaw_opening_m = req.jaw_opening_m,
                        .wrist_roll_rad = g.wrist_roll_rad,
                        .allow_back = g.allow_back};
  out->assign(1, pre.joints_rad);
  world.AllowFingerContact(req.grasp_cylinder_index);
  std::string error;
  for (int k = 1; k <= n && error.empty(); ++k) {
    const double reach = r - d + d * k / n;
    IkResult ik = kin.SolveFourVector(xy * (reach / r), opt);
    const IkSolution* same = nullptr;
    for (const IkSolution& s : ik.solutions()) {
      if (s.branch == pre.branch) same = &s;
    }
    if (!same) {
      error = "approach: no " + std::string(IkBranchName(pre.branch)) + " solution at reach " +
              StrFormat("%.4g", reach) + " m: " + ik.Message();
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

// Straight lines in the base frame by position-only IK, taking at each step the solution
// nearest the previous joints, holding the object (the grasped cylinder leaves the scene).
std::string MotionPlanner::Impl::LiftAndRetreat(const PlanRequest& req, const ArmJoints& grasp,
                                                std::vector<ArmJoints>* lift,
                                                std::vector<ArmJoints>* retreat) {
  Scene held = req.scene;
  held.cylinders.erase(held.cylinders.begin() + req.grasp_cylinder_index);
  held.attached = req.held_object;
  if (Status s = world.SetScene(held, req.jaw_opening_m); !s.ok())
    return "held object: " + s.message();
  lever_m = world.JointLeverArms_m();
  const ArmKinematics& kin = world.kinematics();
  const double d = model.GripperReachFromJawOpening(req.jaw_opening_m);
  const Eigen::Vector3d start = kin.GripperCenter(grasp, d);
  const Eigen::Vector2d radial = start.head<2>().normalized();
  const ThreeVectorOptions opt{.jaw_opening_m = req.jaw_opening_m,
                               .wrist_roll_rad = req.goal.wrist_roll_rad,
                               .allow_back = req.goal.allow_back};
  auto line = [&](const Eigen::Vector3d& from, const Eigen::Vector3d& to, const char* what,
                  std::vector<ArmJoints>* out) -> std::string {
    const int n =
        std::max(1, static_cast<int>(std::ceil((to - from).norm() / req.approach_step_m)));
    for (int k = 1; k <= n; ++k) {
      const Eigen::Vector3d p = from + (to - from) * (static_cast<double>(k) / n);
      IkResult ik = kin.SolveThreeVector(p, opt);
      const IkSolution* best = nullptr;
      for (const IkSolution& s : ik.solutions()) {
        if (!best ||
            JointDistance(s.joints_rad, out->back()) < JointDistance(best->joints_rad, out->back()))
          best = &s;
      }
      if (!best)
        return std::string(what) + ": no IK solution at height " + StrFormat("%.4g", p.z()) +
               " m: " + ik.Message();
      const double tilt = std::abs(ArmKinematics::GripperTilt(best->joints_rad));
      if (tilt > req.max_lift_tilt_rad) {
        return std::string(what) + ": the gripper would tilt " + StrFormat("%.4g", tilt) +
               " rad; the bound is " + StrFormat("%.4g", req.max_lift_tilt_rad) + " rad";
      }
      if (!MotionValid(out->back(), best->joints_rad)) {
        return std::string(what) + " blocked at (" + StrFormat("%.4g", p.x()) + ", " +
               StrFormat("%.4g", p.y()) + ", " + StrFormat("%.4g", p.z()) +
               ") m: " + world.Check(best->joints_rad).Describe(world.scene());
      }
      out->push_back(best->joints_rad);
    }
    return {};
  };
  const Eigen::Vector3d top = start + Eigen::Vector3d(0, 0, req.lift_height_m);
  Eigen::Vector3d back = top;
  back.head<2>() -= req.goal.approach_distance_m * radial;
  lift->assign(1, grasp);
  std::string why = line(start, top, "lift", lift);
  if (why.empty()) {
    retreat->assign(1, lift->back());
    why = line(top, back, "retreat", retreat);
  }
  // Leave the world as the request described it (CheckState and clearance read it).
  if (Status s = world.SetScene(req.scene, req.jaw_opening_m); !s.ok() && why.empty())
    why = s.message();
  lever_m = world.JointLeverArms_m();
  return why;
}

PlanCode MotionPlanner::Impl::Goals(const PlanRequest& req, std::vector<GoalCandidate>* goals,
                                    std::string* msg) {
  const PlanGoal& g = req.goal;
  const ArmKinematics& kin = world.kinematics();
  std::vector<IkSolution> pre_solutions, grasp_solutions;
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
    IkResult ik = kin.SolveThreeVector(g.position_m, {.jaw_opening_m = req.jaw_opening_m,
                                                      .wrist_roll_rad = g.wrist_roll_rad,
                                                      .allow_back = g.allow_back});
    if (!ik.ok()) {
      *msg = "goal position (" + StrFormat("%.4g", g.position_m.x()) + ", " +
             StrFormat("%.4g", g.position_m.y()) + ", " + StrFormat("%.4g", g.position_m.z()) +
             ") m: " + ik.Message();
      return PlanCode::kNoIkSolution;
    }
    pre_solutions.assign(ik.solutions().begin(), ik.solutions().end());
  } else {
    const double r = g.grasp_xy_m.norm();
    if (r <= g.approach_distance_m + 1e-6) {
      *msg = "grasp point " + StrFormat("%.4g", r) +
             " m from the base axis; the approach needs more than " +
             StrFormat("%.4g", g.approach_distance_m) + " m";
      return PlanCode::kNoIkSolution;
    }
    FourVectorOptions opt{.jaw_opening_m = req.jaw_opening_m,
                          .wrist_roll_rad = g.wrist_roll_rad,
                          .allow_back = g.allow_back,
                          .min_height_m = g.min_height_m,
                          .max_height_m = g.max_height_m};
    IkResult grasp = kin.SolveFourVector(g.grasp_xy_m, opt);
    opt.min_height_m = -std::numeric_limits<double>::infinity();
    opt.max_height_m = std::numeric_limits<double>::infinity();
    IkResult pre = kin.SolveFourVector(g.grasp_xy_m * ((r - g.approach_distance_m) / r), opt);
    for (const IkSolution& p : pre.solutions()) {
      for (const IkSolution& s : grasp.solutions()) {
        if (s.branch == p.branch) {
          pre_solutions.push_back(p);
          grasp_solutions.push_back(s);
        }
      }
    }
    if (pre_solutions.empty()) {
      *msg = "level grasp at (" + StrFormat("%.4g", g.grasp_xy_m.x()) + ", " +
             StrFormat("%.4g", g.grasp_xy_m.y()) + ") m: " +
             (grasp.ok() ? "pre-grasp " + StrFormat("%.4g", g.approach_distance_m) +
                               " m short: " + pre.Message()
                         : grasp.Message());
      return PlanCode::kNoIkSolution;
    }
  }
  std::string first_reason;
  for (std::size_t k = 0; k < pre_solutions.size(); ++k) {
    const IkSolution& s = pre_solutions[k];
    const std::string branch = IkBranchName(s.branch);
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

// Greedy vertex reduction, seeded random shortcuts, then B-spline smoothing by corner cutting;
// every change is motion-checked, so the path stays valid.
void MotionPlanner::Impl::Simplify(std::vector<ArmJoints>* path, bool smooth, std::uint32_t s,
                                   Clock::time_point deadline) {
  auto late = [&] { return Clock::now() >= deadline; };
  std::vector<ArmJoints>& p = *path;
  for (std::size_t i = 0; i + 2 < p.size() && !late(); ++i) {
    for (std::size_t j = p.size() - 1; j > i + 1; --j) {
      if (MotionValid(p[i], p[j])) {
        p.erase(p.begin() + i + 1, p.begin() + j);
        break;
      }
    }
  }
  std::mt19937 rng(s);
  int failures = 0;
  const int attempts = std::min<int>(24, 4 * static_cast<int>(p.size()));
  for (int a = 0; a < attempts && p.size() > 2 && failures < 6 && !late(); ++a) {
    // Two points on different segments; replace what lies between by a straight line.
    std::uniform_int_distribution<std::size_t> seg(0, p.size() - 2);
    std::size_t i = seg(rng), j = seg(rng);
    if (i == j) continue;
    if (i > j) std::swap(i, j);
    std::uniform_real_distribution<double> u(0, 1);
    const ArmJoints qa = Lerp(p[i], p[i + 1], u(rng)), qb = Lerp(p[j], p[j + 1], u(rng));
    double old_len = JointDistance(qa, p[i + 1]) + JointDistance(p[j], qb);
    for (std::size_t k = i + 1; k < j; ++k) old_len += JointDistance(p[k], p[k + 1]);
    if (JointDistance(qa, qb) >= old_len - 1e-6 || !MotionValid(qa, qb)) {
      ++failures;
      continue;
    }
    failures = 0;
    std::vector<ArmJoints> next(p.begin(), p.begin() + i + 1);
    next.push_back(qa);
    next.push_back(qb);
    next.insert(next.end(), p.begin() + j + 1, p.end());
    p = std::move(next);
  }
  if (!smooth) return;
  // Chaikin corner cutting: each pass replaces a corner by points a quarter of the way along its
  // two segments, so the path converges to the quadratic B-spline of its vertices. Only the new
  // cut needs a check (the rest lies on validated segments); a blocked cut keeps its corner.
  for (int pass = 0; pass < kSmoothingPasses && p.size() > 2 && !late(); ++pass) {
    std::vector<ArmJoints> next = {p.front()};
    for (std::size_t i = 1; i + 1 < p.size(); ++i) {
      const ArmJoints a = Lerp(p[i - 1], p[i], i == 1 ? 0.5 : 0.75);
      const ArmJoints b = Lerp(p[i], p[i + 1], i + 2 == p.size() ? 0.5 : 0.25);
      next.push_back(a);
      if (!MotionValid(a, b)) next.push_back(p[i]);
      next.push_back(b);
    }
    next.push_back(p.back());
    p = std::move(next);
  }
}

PlanResult MotionPlanner::Impl::Plan(const PlanRequest& req) {
  const Clock::time_point t0 = Clock::now();
  const std::uint64_t checks0 = world.num_checks();
  PlanResult r;
  r.stats.seed = req.seed ? *req.seed : seed_source();
  if (std::string why = ValidateRequest(req); !why.empty()) {
    r.code = PlanCode::kInvalidRequest;
    r.message = why;
    Finish(&r, t0, checks0);
    return r;
  }
  const Clock::time_point deadline = t0 + std::chrono::duration_cast<Clock::duration>(
                                              std::chrono::duration<double>(req.time_budget_s));
  if (Status s = world.SetScene(req.scene, req.jaw_opening_m); !s.ok()) {
    r.code = PlanCode::kInvalidRequest;
    r.message = "scene: " + s.message();
    Finish(&r, t0, checks0);
    return r;
  }
  lever_m = world.JointLeverArms_m();  // the held object lengthens the lever arms
  if (!world.IsValid(req.start_rad)) {
    r.code = PlanCode::kStartStateInCollision;
    r.message = "start state " + JointsText(req.start_rad) + ": " +
                world.Check(req.start_rad).Describe(world.scene());
    Finish(&r, t0, checks0);
    return r;
  }
  std::vector<GoalCandidate> goals;
  r.code = Goals(req, &goals, &r.message);
  if (r.code != PlanCode::kSuccess) {
    Finish(&r, t0, checks0);
    return r;
  }
  // Nearest goal (by how far the arm's points move) first, for the direct connection.
  auto move_m = [&](const ArmJoints& q) {
    double m = 0;
    for (std::size_t i = 0; i < kNumArmJoints; ++i)
      m += lever_m[i] * std::abs(q[i] - req.start_rad[i]);
    return m;
  };
  std::stable_sort(goals.begin(), goals.end(), [&](const GoalCandidate& a, const GoalCandidate& b) {
    return move_m(a.q) < move_m(b.q);
  });
  std::vector<ArmJoints> path;
  const GoalCandidate* reached = nullptr;
  for (const GoalCandidate& g : goals) {
    if (MotionValid(req.start_rad, g.q)) {
      path = {req.start_rad, g.q};
      reached = &g;
      r.stats.direct_connection = true;
      break;
    }
    if (Clock::now() >= deadline) break;
  }
  if (!reached) {
    const double left_s = Seconds(Clock::now(), deadline);
    if (left_s <= 0) {
      r.code = PlanCode::kTimedOut;
      r.message =
          "time budget of " + StrFormat("%.4g", req.time_budget_s) + " s used before planning";
      Finish(&r, t0, checks0);
      return r;
    }
    seed = r.stats.seed;
    goal_bias = req.planner == PlannerId::kRrtStar ? kRrtStarGoalBias : 0.0;
    sampler_goals.clear();
    pdef->clearStartStates();
    pdef->clearSolutionPaths();
    FromJoints(req.start_rad, scratch_a);
    pdef->addStartState(scratch_a);
    goal_states->clear();
    for (const GoalCandidate& g : goals) {
      FromJoints(g.q, scratch_a);
      goal_states->addState(scratch_a);
      sampler_goals.push_back(g.q);
    }
    const ob::PlannerPtr& planner = req.planner == PlannerId::kRrtStar ? rrt_star : rrt_connect;
    planner->clear();
    ob::PlannerTerminationCondition ptc = ob::timedPlannerTerminationCondition(left_s);
    if (req.max_planner_iterations > 0) {
      ptc = ob::plannerOrTerminationCondition(
          ptc, ob::IterationTerminationCondition(req.max_planner_iterations));
    }
    planner->solve(ptc);
    if (!pdef->hasExactSolution()) {
      const bool late = Clock::now() >= deadline;
      r.code = late ? PlanCode::kTimedOut : PlanCode::kPlanningFailed;
      r.message = std::string(PlannerName(req.planner)) + " found no path to any of " +
                  std::to_string(goals.size()) + " goal branches " +
                  (late ? "within the time budget of " + StrFormat("%.4g", req.time_budget_s) + " s"
                        : "before stopping (iteration cap " +
                              std::to_string(req.max_planner_iterations) + ")");
      r.stats.planning_s = Seconds(t0, Clock::now());
      Finish(&r, t0, checks0);
      return r;
    }
    const auto* geo = pdef->getSolutionPath()->as<og::PathGeometric>();
    for (std::size_t k = 0; k < geo->getStateCount(); ++k)
      path.push_back(ToJoints(geo->getState(k)));
    // The goal reached is the branch nearest to the path's end.
    double best = std::numeric_limits<double>::infinity();
    for (const GoalCandidate& g : goals) {
      const double d = JointDistance(g.q, path.back());
      if (d < best) {
        best = d;
        reached = &g;
      }
    }
  }
  const Clock::time_point t_plan = Clock::now();
  r.stats.planning_s = Seconds(t0, t_plan);
  r.stats.goal_branch = reached->branch;
  r.stats.raw_waypoints = path.size();
  if (req.simplify && path.size() > 2) Simplify(&path, req.smooth, r.stats.seed, deadline);
  const Clock::time_point t_simplify = Clock::now();
  r.stats.simplify_s = Seconds(t_plan, t_simplify);

  StatusOr<JointTrajectory> traj =
      TimeParameterize(path, LimitsFromModel(model, req.velocity_scaling, req.acceleration_scaling),
                       req.control_period_s);
  if (!traj.ok()) {
    r.code = PlanCode::kPlanningFailed;
    r.message = traj.status().message();
    Finish(&r, t0, checks0);
    return r;
  }
  r.trajectory = std::move(*traj);
  if (req.append_approach) {
    StatusOr<JointTrajectory> approach = TimeParameterize(
        reached->approach,
        LimitsFromModel(model, req.velocity_scaling * req.approach_velocity_scaling,
                        req.acceleration_scaling),
        req.control_period_s);
    if (!approach.ok()) {
      r.code = PlanCode::kPlanningFailed;
      r.message = "approach: " + approach.status().message();
      Finish(&r, t0, checks0);
      return r;
    }
    r.approach = std::move(*approach);
    r.approach_path_rad = reached->approach;
  }
  if (req.append_lift_retreat) {
    std::string why =
        LiftAndRetreat(req, reached->approach.back(), &r.lift_path_rad, &r.retreat_path_rad);
    const JointLimits slow = LimitsFromModel(
        model, req.velocity_scaling * req.approach_velocity_scaling, req.acceleration_scaling);
    StatusOr<JointTrajectory> lift = InternalError("not timed");
    StatusOr<JointTrajectory> retreat = InternalError("not timed");
    if (why.empty()) {
      lift = TimeParameterize(r.lift_path_rad, slow, req.control_period_s);
      retreat = TimeParameterize(r.retreat_path_rad, slow, req.control_period_s);
      if (!lift.ok() || !retreat.ok())
        why = "lift/retreat timing: " + (lift.ok() ? retreat : lift).status().message();
    }
    if (!why.empty()) {
      r.code = PlanCode::kPlanningFailed;
      r.message = why;
      Finish(&r, t0, checks0);
      return r;
    }
    r.lift = std::move(*lift);
    r.retreat = std::move(*retreat);
  }
  r.stats.parameterize_s = Seconds(t_simplify, Clock::now());
  r.stats.final_waypoints = path.size();
  for (std::size_t k = 1; k < path.size(); ++k)
    r.stats.path_length_rad += JointDistance(path[k - 1], path[k]);
  if (req.report_clearance) {
    double c = std::numeric_limits<double>::infinity();
    for (const ArmJoints& q : path) c = std::min(c, world.Clearance(q).distance_m);
    r.stats.min_clearance_m = c;
  }
  r.path_rad = std::move(path);
  r.code = PlanCode::kSuccess;
  Finish(&r, t0, checks0);
  return r;
}

PlanResult MotionPlanner::Plan(const PlanRequest& request) { return impl_->Plan(request); }

StateCheckResult MotionPlanner::CheckState(const ArmJoints& q, double jaw_opening_m,
                                           const Scene& scene) {
  StateCheckResult out;
  if (Status s = impl_->world.SetScene(scene, jaw_opening_m); !s.ok()) {
    out.message = "scene: " + s.message();
    return out;
  }
  if (std::string v = impl_->LimitsViolation(q); !v.empty()) {
    out.message = v;
    return out;
  }
  const CollisionReport report = impl_->world.Check(q);
  out.valid = !report.in_collision;
  out.message = report.Describe(scene);
  out.clearance = impl_->world.Clearance(q);
  out.closest_pair = BodyName(out.clearance.a, scene) + " - " + BodyName(out.clearance.b, scene);
  return out;
}

}  // namespace armplan
