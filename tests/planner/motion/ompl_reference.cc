// OmplReference: OMPL's SimpleSetup over armplan's collision world (see the header).
#include "tests/planner/motion/ompl_reference.h"

#include <ompl/base/MotionValidator.h>
#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <queue>
#include <utility>

namespace armplan::testing {
namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace {

// RRT* reaches an exact goal only through goal samples; they come from the seeded sampler
// (as in planner/motion/ompl_search.cc) so that the oracle is reproducible.
constexpr double kRrtStarGoalBias = 0.05;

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
double Seconds(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace

struct OmplReference::Impl {
  ArmModel model;
  collision::CollisionWorld world;
  std::array<double, kNumArmJoints> lever_m{};
  std::uint32_t seed = 1;
  double goal_bias = 0;
  ArmJoints goal_rad{};
  std::unique_ptr<og::SimpleSetup> connect, star;

  Impl(const ArmModel& m, collision::CollisionWorld w) : model(m), world(std::move(w)) {}

  int Steps(const ArmJoints& a, const ArmJoints& b) const {
    const double res = model.collision.workspace_resolution_m;
    double rest = 0;
    for (std::size_t i = 1; i < kNumArmJoints; ++i) rest += lever_m[i] * std::abs(b[i] - a[i]);
    const double dyaw = std::abs(b[0] - a[0]);
    double yaw_lever = lever_m[0];
    if (dyaw * lever_m[0] > 2 * res) {
      yaw_lever =
          std::min(lever_m[0], std::min(world.YawLeverArm_m(a), world.YawLeverArm_m(b)) + rest);
    }
    return std::max(1, static_cast<int>(std::ceil((yaw_lever * dyaw + rest) / res)));
  }

  std::unique_ptr<og::SimpleSetup> MakeSetup(Algorithm algorithm);
};

namespace {

// OMPL's DiscreteMotionValidator (the end state, then midpoints breadth-first), with the
// planner's step count instead of a fraction of the space's extent.
class ResolutionMotionValidator : public ob::MotionValidator {
 public:
  ResolutionMotionValidator(const ob::SpaceInformationPtr& si, const OmplReference::Impl* impl)
      : ob::MotionValidator(si), impl_(impl) {}
  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    const ArmJoints a = ToJoints(s1), b = ToJoints(s2);
    if (!si_->isValid(s2)) return Count(false);
    const int n = impl_->Steps(a, b);
    std::queue<std::pair<int, int>> q;
    if (n >= 2) q.emplace(1, n - 1);
    while (!q.empty()) {
      const auto [lo, hi] = q.front();
      q.pop();
      const int mid = (lo + hi) / 2;
      if (!impl_->world.IsValid(Lerp(a, b, static_cast<double>(mid) / n))) return Count(false);
      if (lo < mid) q.emplace(lo, mid - 1);
      if (mid < hi) q.emplace(mid + 1, hi);
    }
    return Count(true);
  }
  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last_valid) const override {
    const ArmJoints a = ToJoints(s1), b = ToJoints(s2);
    const int n = impl_->Steps(a, b);
    for (int i = 1; i <= n; ++i) {
      if (!impl_->world.IsValid(Lerp(a, b, static_cast<double>(i) / n))) {
        last_valid.second = static_cast<double>(i - 1) / n;
        if (last_valid.first) FromJoints(Lerp(a, b, last_valid.second), last_valid.first);
        return Count(false);
      }
    }
    return Count(true);
  }

 private:
  bool Count(bool ok) const {
    ok ? ++valid_ : ++invalid_;
    return ok;
  }
  const OmplReference::Impl* impl_;
};

class SeededSampler : public ob::RealVectorStateSampler {
 public:
  SeededSampler(const ob::StateSpace* space, const OmplReference::Impl* impl)
      : ob::RealVectorStateSampler(space), impl_(impl) {
    rng_.setLocalSeed(impl->seed);
  }
  void sampleUniform(ob::State* s) override {
    if (impl_->goal_bias > 0 && rng_.uniform01() < impl_->goal_bias) {
      FromJoints(impl_->goal_rad, s);
      return;
    }
    ob::RealVectorStateSampler::sampleUniform(s);
  }

 private:
  const OmplReference::Impl* impl_;
};

}  // namespace

std::unique_ptr<og::SimpleSetup> OmplReference::Impl::MakeSetup(Algorithm algorithm) {
  auto space = std::make_shared<ob::RealVectorStateSpace>(kNumArmJoints);
  ob::RealVectorBounds bounds(kNumArmJoints);
  for (std::size_t i = 0; i < kNumArmJoints; ++i) {
    bounds.setLow(i, model.joints[i].min_rad);
    bounds.setHigh(i, model.joints[i].max_rad);
  }
  space->setBounds(bounds);
  // Samplers are allocated per solve (Planner::clear drops them), so each takes that seed.
  space->setStateSamplerAllocator([this](const ob::StateSpace* s) -> ob::StateSamplerPtr {
    return std::make_shared<SeededSampler>(s, this);
  });
  auto ss = std::make_unique<og::SimpleSetup>(space);
  ss->setStateValidityChecker([this](const ob::State* s) { return world.IsValid(ToJoints(s)); });
  const ob::SpaceInformationPtr& si = ss->getSpaceInformation();
  si->setMotionValidator(std::make_shared<ResolutionMotionValidator>(si, this));
  if (algorithm == Algorithm::kRrtConnect) {
    ss->setPlanner(std::make_shared<og::RRTConnect>(si));
  } else {
    auto rrt_star = std::make_shared<og::RRTstar>(si);
    rrt_star->setGoalBias(0.0);
    ss->setPlanner(rrt_star);
  }
  ss->setup();
  return ss;
}

StatusOr<std::unique_ptr<OmplReference>> OmplReference::Create(const ArmModel& model) {
  StatusOr<collision::CollisionWorld> world = collision::CollisionWorld::Create(model);
  if (!world.ok()) return world.status();
  ompl::msg::setLogLevel(ompl::msg::LOG_NONE);
  auto impl = std::make_unique<Impl>(model, std::move(*world));
  impl->lever_m = impl->world.JointLeverArms_m();
  impl->connect = impl->MakeSetup(Algorithm::kRrtConnect);
  impl->star = impl->MakeSetup(Algorithm::kRrtStar);
  return std::unique_ptr<OmplReference>(new OmplReference(std::move(impl)));
}

OmplReference::OmplReference(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
OmplReference::~OmplReference() = default;
const collision::CollisionWorld& OmplReference::world() const { return impl_->world; }

Status OmplReference::SetScene(const collision::Scene& scene, double jaw_opening_m) {
  RETURN_IF_ERROR(impl_->world.SetScene(scene, jaw_opening_m));
  impl_->lever_m = impl_->world.JointLeverArms_m();  // the held object lengthens them
  return OkStatus();
}

int OmplReference::MotionSteps(const ArmJoints& a, const ArmJoints& b) const {
  return impl_->Steps(a, b);
}

bool OmplReference::StateValid(const ArmJoints& q) const {
  for (std::size_t i = 0; i < kNumArmJoints; ++i) {
    if (!(q[i] >= impl_->model.joints[i].min_rad && q[i] <= impl_->model.joints[i].max_rad))
      return false;
  }
  return impl_->world.IsValid(q);
}

bool OmplReference::StraightLineValid(const ArmJoints& a, const ArmJoints& b) const {
  const int n = impl_->Steps(a, b);
  for (int i = 1; i <= n; ++i) {
    if (!impl_->world.IsValid(Lerp(a, b, static_cast<double>(i) / n))) return false;
  }
  return true;
}

OmplReference::Outcome OmplReference::Solve(const Query& query) {
  Outcome out;
  if (Status s = SetScene(query.scene, query.jaw_opening_m); !s.ok()) {
    out.why = "scene: " + s.message();
    return out;
  }
  if (!StateValid(query.start_rad) || !StateValid(query.goal_rad)) {
    out.why = "start or goal invalid";
    return out;
  }
  const std::uint64_t checks0 = impl_->world.num_checks();
  const bool star = query.algorithm == Algorithm::kRrtStar;
  og::SimpleSetup& ss = star ? *impl_->star : *impl_->connect;
  impl_->seed = query.seed;
  impl_->goal_bias = star ? kRrtStarGoalBias : 0.0;
  impl_->goal_rad = query.goal_rad;
  ss.clear();
  ob::ScopedState<> start(ss.getStateSpace()), goal(ss.getStateSpace());
  FromJoints(query.start_rad, start.get());
  FromJoints(query.goal_rad, goal.get());
  ss.setStartAndGoalStates(start, goal, 1e-9);
  const auto t0 = std::chrono::steady_clock::now();
  ob::PlannerTerminationCondition ptc = ob::timedPlannerTerminationCondition(query.budget_s);
  // RRT* records its path in the problem definition only when solve() returns; its first
  // solution is seen through the intermediate-solution callback.
  bool found = false;
  ss.getProblemDefinition()->setIntermediateSolutionCallback(
      [&found](const ob::Planner*, const std::vector<const ob::State*>&, const ob::Cost&) {
        found = true;
      });
  if (query.stop_at_first_solution) {
    ptc = ob::plannerOrTerminationCondition(
        ptc, ob::PlannerTerminationCondition([&found] { return found; }));
  }
  const ob::PlannerStatus status = ss.solve(ptc);
  ss.getProblemDefinition()->setIntermediateSolutionCallback({});
  const auto t1 = std::chrono::steady_clock::now();
  out.solve_s = Seconds(t0, t1);
  if (status != ob::PlannerStatus::EXACT_SOLUTION) {
    out.why = std::string("no exact solution: ") + status.asString();
    out.collision_checks = impl_->world.num_checks() - checks0;
    return out;
  }
  if (query.simplify) ss.simplifySolution();
  out.simplify_s = Seconds(t1, std::chrono::steady_clock::now());
  for (const ob::State* s : ss.getSolutionPath().getStates()) out.path_rad.push_back(ToJoints(s));
  out.solved = true;
  out.collision_checks = impl_->world.num_checks() - checks0;
  return out;
}

}  // namespace armplan::testing
