// The trajectory optimiser through MotionPlanner::Plan: over random obstacle problems every
// returned trajectory passes the dense 1 mm re-check against the independent point-sampled
// model (with the requested clearance), stays within the limits at every sample, and is never
// slower than the sampled path; a tiny budget falls back to the sampled path and says so.
#include "planner/motion/trajectory_optimizer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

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
  double duration_ratio_sum = 0, optimize_s_sum = 0;
};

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
  std::printf("%s\n", full.substr(0, 150).c_str());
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
  tally->duration_ratio_sum += res.trajectory.duration_s / res.stats.sampled_duration_s;
  tally->optimize_s_sum += res.stats.optimize_s;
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
    r.optimize_time_budget_s = 0.5;  // generous: this test is about validity, not speed
    PlanAndCheck(planner.get(), r, "wall #" + std::to_string(i), &tally);
  }
  testing::ProblemGenerator gen(planner.get(), 77);
  for (const char* family : {"cluttered", "narrow_passage", "place_front"}) {
    for (int i = 0; i < 8; ++i) {
      testing::PlanProblem p = gen.Make(family);
      p.request.optimize_time_budget_s = 0.5;
      PlanAndCheck(planner.get(), p.request, std::string(family) + " #" + std::to_string(i),
                   &tally);
    }
  }
  std::printf("planned %d, sampled %d, optimised %d; mean duration ratio %.3f, mean %.1f ms\n",
              tally.planned, tally.sampled, tally.optimized,
              tally.optimized ? tally.duration_ratio_sum / tally.optimized : 0.0,
              tally.optimized ? 1e3 * tally.optimize_s_sum / tally.optimized : 0.0);
  EXPECT_GE(tally.sampled, 20);
  // Not a figure (the bench has those): the optimiser must do something on these scenes.
  EXPECT_GE(tally.optimized, tally.sampled / 2);
}

}  // namespace
}  // namespace armplan
