// The trajectory optimiser through MotionPlanner::Plan: over random obstacle problems every
// returned trajectory passes the dense 1 mm re-check against the independent point-sampled
// model (with the requested clearance), stays within the limits at every sample, and is never
// slower than the sampled path; a tiny budget falls back to the sampled path and says so.
#include "planner/motion/trajectory_optimizer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <vector>

#include "planner/motion/internal/joint_path.h"
#include "planner/motion/motion_planner.h"
#include "tests/planner/motion/scenes.h"
#include "tests/planner/motion/trajectory_checks.h"
#include "tests/planner/test_model.h"

namespace armplan {
namespace {

std::unique_ptr<motion::MotionPlanner> MakePlanner() {
  StatusOr<std::unique_ptr<motion::MotionPlanner>> p =
      motion::MotionPlanner::Create(testing::ReferenceModel());
  EXPECT_TRUE(p.ok()) << p.status().ToString();
  return p.ok() ? std::move(*p) : nullptr;
}

// A level start and a level pre-grasp on either side of a wall the straight line crosses, plus
// a few posts: the sampler must go over or around, so the optimiser has work.
motion::PlanRequest WallProblem(const ArmModel& m, std::mt19937_64& rng) {
  auto u = [&](double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(rng);
  };
  motion::PlanRequest r;
  r.jaw_opening_m = 0.07;
  const kinematics::ArmKinematics kin(m);
  const double yaw = u(0.4, 0.9), reach = u(0.22, 0.3);
  for (;;) {
    kinematics::IkResult start = kin.SolveFourVector(
        {reach * std::cos(-yaw), reach * std::sin(-yaw)},
        {.jaw_opening_m = 0.07, .wrist_roll_rad = std::numbers::pi / 2, .allow_back = false});
    if (start.ok()) {
      r.start_rad = start.solutions()[0].joints_rad;
      break;
    }
  }
  const double goal_reach = u(0.22, 0.3);
  r.goal =
      motion::PlanGoal::LevelGrasp({goal_reach * std::cos(yaw), goal_reach * std::sin(yaw)}, 0.06);
  const double ground = m.collision.ground_z_m, top = u(0.12, 0.22);
  r.scene.boxes.push_back({"wall",
                           {0.3, u(-0.03, 0.03), 0.5 * (ground + top)},
                           {u(0.2, 0.3), 0.02, top - ground},
                           u(-0.2, 0.2),
                           0.002});
  const int posts = static_cast<int>(u(0, 4));
  for (int i = 0; i < posts; ++i) {
    const double a = u(-1.4, 1.4), rr = u(0.3, 0.42);
    r.scene.cylinders.push_back({"post" + std::to_string(i), rr * std::cos(a), rr * std::sin(a),
                                 ground, u(0.05, 0.3), u(0.012, 0.03), 0.002});
  }
  r.seed = static_cast<std::uint32_t>(rng());
  return r;
}

struct Tally {
  int planned = 0, sampled = 0, optimized = 0;
  std::vector<double> duration_ratio, optimize_s;  // of the optimised plans
};

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Plans r and checks whatever comes back; counts what the optimiser did.
void PlanAndCheck(motion::MotionPlanner* planner, const motion::PlanRequest& r,
                  const std::string& what, Tally* tally) {
  const motion::PlanResult res = planner->Plan(r);
  if (res.code == motion::PlanCode::kGoalInCollision || res.code == motion::PlanCode::kNoIkSolution)
    return;  // generated infeasible
  ASSERT_EQ(res.code, motion::PlanCode::kSuccess) << what << ": " << res.message;
  ++tally->planned;
  const std::string full = what + " (" + res.stats.optimizer_outcome + ")";
  testing::ExpectDenselyClear(*planner, r, res.trajectory, full,
                              res.stats.optimized ? r.min_clearance_m : 0.0);
  testing::ExpectWithinLimits(planner->model(), r, res.trajectory, r.velocity_scaling, full);
  EXPECT_EQ(res.trajectory.points.front().positions_rad, r.start_rad) << full;
  EXPECT_EQ(res.trajectory.points.back().positions_rad, res.path_rad.back()) << full;
  EXPECT_FALSE(res.stats.optimizer_outcome.empty()) << full;
  if (res.stats.direct_connection) {
    EXPECT_FALSE(res.stats.optimized) << full;
    return;
  }
  ++tally->sampled;
  EXPECT_GT(res.stats.sampled_duration_s, 0) << full;
  if (!res.stats.optimized) {
    EXPECT_EQ(res.trajectory.duration_s, res.stats.sampled_duration_s) << full;
    return;
  }
  ++tally->optimized;
  EXPECT_EQ(res.stats.optimizer_outcome, "IMPROVED") << full;
  EXPECT_EQ(res.stats.optimized_duration_s, res.trajectory.duration_s) << full;
  EXPECT_LT(res.trajectory.duration_s, res.stats.sampled_duration_s) << full;
  if (r.min_clearance_m > 0) {
    EXPECT_GE(res.stats.min_clearance_m, r.min_clearance_m) << full;
  }
  tally->duration_ratio.push_back(res.trajectory.duration_s / res.stats.sampled_duration_s);
  tally->optimize_s.push_back(res.stats.optimize_s);
}

// The property: whatever the optimiser does, the returned trajectory is valid.
TEST(TrajectoryOptimizerTest, NeverReturnsAnInvalidTrajectory) {
  std::unique_ptr<motion::MotionPlanner> planner = MakePlanner();
  ASSERT_TRUE(planner);
  std::mt19937_64 rng(1905);
  Tally tally;
  for (int i = 0; i < 40; ++i) {
    motion::PlanRequest r = WallProblem(planner->model(), rng);
    r.velocity_scaling = i % 3 == 2 ? 0.5 : 1.0;
    r.min_clearance_m = i % 2 ? 0.01 : 0.0;
    r.time_budget_s = 30;  // never reached: this test is about validity, not speed
    r.optimize_time_budget_s = 5;
    PlanAndCheck(planner.get(), r, "wall #" + std::to_string(i), &tally);
  }
  testing::ProblemGenerator gen(planner.get(), 77);
  for (const char* family : {"cluttered", "narrow_passage", "place_front"}) {
    for (int i = 0; i < 8; ++i) {
      testing::PlanProblem p = gen.Make(family);
      p.request.time_budget_s = 30;
      p.request.optimize_time_budget_s = 5;
      PlanAndCheck(planner.get(), p.request, std::string(family) + " #" + std::to_string(i),
                   &tally);
    }
  }
  // For the record, not asserted (figures come from the bench).
  std::printf("planned %d, sampled %d, optimised %d; median duration ratio %.3f, median %.1f ms\n",
              tally.planned, tally.sampled, tally.optimized, Median(tally.duration_ratio),
              1e3 * Median(tally.optimize_s));
  EXPECT_GE(tally.sampled, 20);
  // Not a figure (the bench has those): the optimiser must do something on these scenes.
  EXPECT_GE(tally.optimized, tally.sampled / 2);
}

// A budget too small to finish: the validated sampled path comes back, and the stats say why.
TEST(TrajectoryOptimizerTest, ATinyBudgetFallsBackToTheSampledPath) {
  std::unique_ptr<motion::MotionPlanner> planner = MakePlanner();
  ASSERT_TRUE(planner);
  std::mt19937_64 rng(7);
  int fallbacks = 0;
  for (int i = 0; i < 10 && fallbacks < 3; ++i) {
    motion::PlanRequest r = WallProblem(planner->model(), rng);
    r.optimize = false;
    const motion::PlanResult plain = planner->Plan(r);
    if (plain.code != motion::PlanCode::kSuccess || plain.stats.direct_connection) continue;
    EXPECT_TRUE(plain.stats.optimizer_outcome.empty());
    r.optimize = true;
    r.optimize_time_budget_s = 1e-6;
    const motion::PlanResult res = planner->Plan(r);
    ASSERT_EQ(res.code, motion::PlanCode::kSuccess) << res.message;
    ++fallbacks;
    EXPECT_FALSE(res.stats.optimized);
    EXPECT_EQ(res.stats.optimizer_outcome.rfind("TIMED_OUT", 0), 0u) << res.stats.optimizer_outcome;
    // The same seed gives the same sampled path: the fallback is exactly it.
    EXPECT_EQ(res.path_rad, plain.path_rad);
    EXPECT_EQ(res.trajectory.duration_s, plain.trajectory.duration_s);
    EXPECT_EQ(res.stats.sampled_duration_s, plain.trajectory.duration_s);
    testing::ExpectDenselyClear(*planner, r, res.trajectory, "fallback");
  }
  EXPECT_EQ(fallbacks, 3);
}

// The optimiser on its own refuses what it must not touch, with the reason.
TEST(TrajectoryOptimizerTest, RefusesStraightLinesAndCrowdedEndpoints) {
  const ArmModel m = testing::ReferenceModel();
  StatusOr<collision::CollisionWorld> w = collision::CollisionWorld::Create(m);
  ASSERT_TRUE(w.ok());
  const ArmJoints a{0.0, 0.0, std::numbers::pi / 2, 0.0}, b{0.5, 0.0, std::numbers::pi / 2, 0.0};
  motion::OptimizerInput in{&*w, &*w, {a, b}, motion::LimitsFromModel(m, 1, 1), 1.0};
  EXPECT_EQ(motion::OptimizeTrajectory(m, in, {}).outcome, motion::OptimizerOutcome::kSkipped);
  in.path_rad = {a, motion::Lerp(a, b, 0.5), b};
  motion::TrajectoryOptimizerOptions opt;
  opt.min_clearance_m = 0.09;  // the home pose is closer than that to the vehicle
  const motion::OptimizedTrajectory out = motion::OptimizeTrajectory(m, in, opt);
  EXPECT_EQ(out.outcome, motion::OptimizerOutcome::kEndpointClearance);
  EXPECT_NE(out.message.find("expected at least 0.09 m"), std::string::npos) << out.message;
  EXPECT_TRUE(out.path_rad.empty());
}

}  // namespace
}  // namespace armplan
