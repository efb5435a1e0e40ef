// The OMPL side of the planner: the joint space with its seeded sampler, the validators on the
// collision world, and one RRTConnect / RRT* search to the goal branches.
#include <ompl/base/MotionValidator.h>
#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/StateValidityChecker.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/base/terminationconditions/IterationTerminationCondition.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>

#include <limits>

#include "planner/motion/internal/motion_planner_impl.h"

namespace armplan::motion {
namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace {

// RRT* finds exact goal states only through goal samples, which it draws from its own
// (unseedable) RNG; this sampler draws them instead, from the seeded one.
constexpr double kRrtStarGoalBias = 0.05;
// RRTConnect's step [rad]: OMPL's default is 0.2 x the space's extent (1.8 rad here). On the
// hard families (tests/perf/plan_hard_bench.cc, --quick, 48 problems) the search median was
// 366 us at the default, 202 at 0.9, 173 at 0.7 and 180 at 0.5, forest's 789 / 651 / 762 /
// 480: shorter steps fail less often far from the tree among posts and boards.
constexpr double kRrtConnectRangeRad = 0.5;

ArmJoints ToJoints(const ob::State* s) {
  const auto* v = s->as<ob::RealVectorStateSpace::StateType>();
  return {v->values[0], v->values[1], v->values[2], v->values[3]};
}

void FromJoints(const ArmJoints& q, ob::State* s) {
  auto* v = s->as<ob::RealVectorStateSpace::StateType>();
  for (std::size_t i = 0; i < kNumArmJoints; ++i) v->values[i] = q[i];
}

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

// Built once per planner: the space within the joint limits, both planners and a scratch state.
void MotionPlanner::Impl::SetUpOmpl() {
  auto real_space = std::make_shared<ob::RealVectorStateSpace>(kNumArmJoints);
  ob::RealVectorBounds bounds(kNumArmJoints);
  for (std::size_t i = 0; i < kNumArmJoints; ++i) {
    bounds.setLow(i, min_rad[i]);
    bounds.setHigh(i, max_rad[i]);
  }
  real_space->setBounds(bounds);
  real_space->setStateSamplerAllocator([this](const ob::StateSpace* s) -> ob::StateSamplerPtr {
    return std::make_shared<SeededSampler>(s, seed, &sampler_goals, goal_bias);
  });
  space = real_space;
  si = std::make_shared<ob::SpaceInformation>(space);
  si->setStateValidityChecker(std::make_shared<ArmValidityChecker>(si, this));
  si->setMotionValidator(std::make_shared<ArmMotionValidator>(si, this));
  si->setup();
  pdef = std::make_shared<ob::ProblemDefinition>(si);
  goal_states = std::make_shared<ob::GoalStates>(si);
  goal_states->setThreshold(1e-9);
  pdef->setGoal(goal_states);
  rrt_connect = std::make_shared<og::RRTConnect>(si);
  std::static_pointer_cast<og::RRTConnect>(rrt_connect)->setRange(kRrtConnectRangeRad);
  auto star = std::make_shared<og::RRTstar>(si);
  star->setGoalBias(0.0);
  rrt_star = star;
  for (const ob::PlannerPtr& planner : {rrt_connect, rrt_star}) {
    planner->setProblemDefinition(pdef);
    planner->setup();
  }
  scratch_a = si->allocState();
}

// Runs the request's planner to every goal branch within the time left; fills *path and
// returns the goal reached (the branch nearest the path's end), or sets r's failure and
// returns nullptr.
const GoalCandidate* MotionPlanner::Impl::SearchOmpl(const PlanRequest& req,
                                                     const std::vector<GoalCandidate>& goals,
                                                     Clock::time_point t0,
                                                     Clock::time_point deadline,
                                                     std::vector<ArmJoints>* path, PlanResult* r) {
  const double left_s = SecondsBetween(Clock::now(), deadline);
  if (left_s <= 0) {
    r->code = PlanCode::kTimedOut;
    r->message =
        "time budget of " + StrFormat("%.4g", req.time_budget_s) + " s used before planning";
    return nullptr;
  }
  seed = r->stats.seed;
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
    r->code = late ? PlanCode::kTimedOut : PlanCode::kPlanningFailed;
    r->message = std::string(PlannerName(req.planner)) + " found no path to any of " +
                 std::to_string(goals.size()) + " goal branches " +
                 (late ? "within the time budget of " + StrFormat("%.4g", req.time_budget_s) + " s"
                       : "before stopping (iteration cap " +
                             std::to_string(req.max_planner_iterations) + ")");
    r->stats.planning_s = SecondsBetween(t0, Clock::now());
    return nullptr;
  }
  const auto* geo = pdef->getSolutionPath()->as<og::PathGeometric>();
  for (std::size_t k = 0; k < geo->getStateCount(); ++k)
    path->push_back(ToJoints(geo->getState(k)));
  // The goal reached is the branch nearest to the path's end.
  const GoalCandidate* reached = nullptr;
  double best = std::numeric_limits<double>::infinity();
  for (const GoalCandidate& g : goals) {
    const double d = JointDistance(g.q, path->back());
    if (d < best) {
      best = d;
      reached = &g;
    }
  }
  return reached;
}

}  // namespace armplan::motion
