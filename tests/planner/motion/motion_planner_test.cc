// MotionPlanner end to end: every returned trajectory re-checked every 1 mm of motion with the
// independent point-sampled model (real, unpadded geometry), limits at every sample, same seed
// -> same path, the codes of constructed impossible cases, and a level straight approach.
#include "planner/motion/motion_planner.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "tests/planner/motion/reference_geometry.h"
#include "tests/planner/motion/scenes.h"
#include "tests/planner/motion/trajectory_checks.h"
#include "tests/planner/test_model.h"

namespace armplan {
namespace {

constexpr double kPi = std::numbers::pi;

std::unique_ptr<motion::MotionPlanner> MakePlanner() {
  StatusOr<std::unique_ptr<motion::MotionPlanner>> p =
      motion::MotionPlanner::Create(testing::ReferenceModel());
  EXPECT_TRUE(p.ok()) << p.status().ToString();
  return p.ok() ? std::move(*p) : nullptr;
}

using testing::ExpectDenselyClear;
using testing::ExpectWithinLimits;

TEST(MotionPlannerTest, EveryFamilyPlansAndTheDenseRecheckFindsNoCollision) {
  std::unique_ptr<motion::MotionPlanner> planner = MakePlanner();
  ASSERT_TRUE(planner);
  testing::ProblemGenerator gen(planner.get(), 2024);
  int planned = 0, sampled = 0;
  for (const std::string& family : testing::PlanFamilies()) {
    int ok = 0;
    for (int k = 0; k < 3; ++k) {
      testing::PlanProblem p = gen.Make(family);
      p.request.append_approach = family == "one_target" || family == "cluttered";
      p.request.append_lift_retreat = family == "one_target";
      if (p.request.append_lift_retreat) {
        p.request.held_object = {p.request.scene.cylinders[0].radius_m, 0.06, 0.002};
      }
      p.request.velocity_scaling = k % 2 ? 0.6 : 1.0;
      const motion::PlanResult r = planner->Plan(p.request);
      const std::string what =
          family + " #" + std::to_string(k) + " " + motion::PlanCodeName(r.code) + " " + r.message;
      if (r.code == motion::PlanCode::kGoalInCollision)
        continue;  // generated infeasible; the bench counts these
      ASSERT_EQ(r.code, motion::PlanCode::kSuccess) << what;
      ++ok;
      sampled += r.stats.direct_connection ? 0 : 1;
      EXPECT_EQ(r.trajectory.points.front().positions_rad, p.request.start_rad) << what;
      EXPECT_EQ(r.trajectory.points.back().positions_rad, r.path_rad.back()) << what;
      EXPECT_NEAR(kinematics::ArmKinematics::GripperTilt(r.path_rad.back()), 0.0, 1e-9) << what;
      ExpectDenselyClear(*planner, p.request, r.trajectory, what);
      ExpectWithinLimits(planner->model(), p.request, r.trajectory, p.request.velocity_scaling,
                         what);
      if (p.request.append_approach) {
        ASSERT_GE(r.approach.points.size(), 2u) << what;
        EXPECT_EQ(r.approach.points.front().positions_rad, r.path_rad.back()) << what;
        ExpectDenselyClear(*planner, p.request, r.approach, what + " approach");
        ExpectWithinLimits(planner->model(), p.request, r.approach,
                           p.request.velocity_scaling * p.request.approach_velocity_scaling, what);
      }
      if (p.request.append_lift_retreat) {
        // Holding the object: the grasped cylinder is gone, the held one moves with the gripper.
        motion::PlanRequest held = p.request;
        held.scene.cylinders.erase(held.scene.cylinders.begin());
        held.scene.attached = held.held_object;
        ASSERT_GE(r.lift.points.size(), 2u) << what;
        EXPECT_EQ(r.lift.points.front().positions_rad, r.approach.points.back().positions_rad);
        EXPECT_EQ(r.retreat.points.front().positions_rad, r.lift.points.back().positions_rad);
        ExpectDenselyClear(*planner, held, r.lift, what + " lift");
        ExpectDenselyClear(*planner, held, r.retreat, what + " retreat");
        ExpectWithinLimits(planner->model(), p.request, r.retreat,
                           p.request.velocity_scaling * p.request.approach_velocity_scaling, what);
      }
    }
    EXPECT_GE(ok, 2) << family;
    planned += ok;
  }
  EXPECT_GE(planned, 10);
  EXPECT_GE(sampled, 1) << "no problem needed the sampling planner";
}

// A problem the direct line cannot solve: a wall 0.2 m high along the x axis between a level
// start at yaw -0.6 and a level grasp at yaw +0.6; the arm must lift over it.
motion::PlanRequest HardProblem(const ArmModel& m) {
  motion::PlanRequest r;
  r.jaw_opening_m = 0.07;
  const kinematics::ArmKinematics kin(m);
  kinematics::IkResult start =
      kin.SolveFourVector({0.27 * std::cos(-0.6), 0.27 * std::sin(-0.6)},
                          {.jaw_opening_m = 0.07, .wrist_roll_rad = kPi / 2, .allow_back = false});
  EXPECT_TRUE(start.ok()) << start.Message();
  if (start.ok()) r.start_rad = start.solutions()[0].joints_rad;
  r.goal = motion::PlanGoal::LevelGrasp({0.27 * std::cos(0.6), 0.27 * std::sin(0.6)}, 0.06);
  const double ground = m.collision.ground_z_m;
  r.scene.boxes.push_back(
      {"wall", {0.305, 0.0, 0.5 * (ground + 0.2)}, {0.29, 0.02, 0.2 - ground}, 0.0, 0.0});
  return r;
}

// The re-check is not vacuous: the straight joint-space line of the hard problem crosses the wall.
TEST(MotionPlannerTest, TheDenseRecheckSeesACollidingLine) {
  std::unique_ptr<motion::MotionPlanner> planner = MakePlanner();
  ASSERT_TRUE(planner);
  const motion::PlanRequest req = HardProblem(planner->model());
  kinematics::IkResult goal = planner->world().kinematics().SolveFourVector(
      req.goal.grasp_xy_m * (1 - req.goal.approach_distance_m / req.goal.grasp_xy_m.norm()),
      {.jaw_opening_m = 0.07, .wrist_roll_rad = kPi / 2, .allow_back = false});
  ASSERT_TRUE(goal.ok());
  const testing::ReferenceGeometry ref(planner->model(), req.scene, req.jaw_opening_m, false);
  double worst = 1;
  for (int k = 0; k <= 100; ++k) {
    ArmJoints q;
    for (std::size_t i = 0; i < kNumArmJoints; ++i) {
      q[i] = req.start_rad[i] + (goal.solutions()[0].joints_rad[i] - req.start_rad[i]) * k / 100;
    }
    worst = std::min(worst, ref.Margin(q, 0.001));
  }
  EXPECT_LT(worst, 0.0);
  EXPECT_GT(ref.Margin(req.start_rad), 0.0);
}

TEST(MotionPlannerTest, SameSeedGivesTheSamePath) {
  std::unique_ptr<motion::MotionPlanner> a = MakePlanner(), b = MakePlanner();
  ASSERT_TRUE(a && b);
  motion::PlanRequest req = HardProblem(a->model());
  req.seed = 7;
  // The optimiser stops on its evaluation cap, not the clock; its wall-clock cap only drops
  // its result (TIMED_OUT). Caps no machine reaches, so that every plan here is optimised:
  // the CI ran this under load with the 0.1 s default and got two different paths.
  req.time_budget_s = 60;
  req.optimize_time_budget_s = 10;
  ExpectDenselyClear(*a, req, a->Plan(req).trajectory, "hard problem");
  const motion::PlanResult r1 = a->Plan(req);
  ASSERT_EQ(r1.code, motion::PlanCode::kSuccess) << r1.message;
  ASSERT_FALSE(r1.stats.direct_connection) << "the test needs a problem that samples";
  ASSERT_TRUE(r1.stats.optimized) << r1.stats.optimizer_outcome;
  EXPECT_EQ(r1.stats.seed, 7u);
  const motion::PlanResult r2 = a->Plan(req);  // the same planner again
  const motion::PlanResult r3 = b->Plan(req);  // a fresh one
  EXPECT_EQ(r1.path_rad, r2.path_rad);
  EXPECT_EQ(r1.path_rad, r3.path_rad);
  EXPECT_EQ(r1.sampled_path_rad, r3.sampled_path_rad);
  EXPECT_EQ(r1.trajectory.points.size(), r3.trajectory.points.size());
  EXPECT_EQ(r1.stats.optimizer_outcome, r3.stats.optimizer_outcome);
  req.seed.reset();
  const motion::PlanResult r4 = a->Plan(req);
  ASSERT_EQ(r4.code, motion::PlanCode::kSuccess);
  req.seed = r4.stats.seed;  // the returned seed replays the plan
  const motion::PlanResult r5 = a->Plan(req);
  EXPECT_EQ(r5.path_rad, r4.path_rad)
      << r4.stats.optimizer_outcome << " / " << r5.stats.optimizer_outcome;
  // Without the optimiser too.
  req.optimize = false;
  EXPECT_EQ(a->Plan(req).path_rad, b->Plan(req).path_rad);
}

TEST(MotionPlannerTest, PlanSeedIsAFunctionOfTheStartJawAndGoal) {
  motion::PlanRequest req;
  req.start_rad = {0.1, 0.2, 0.3, 1.5};
  req.goal = motion::PlanGoal::LevelGrasp({0.2, -0.1}, 0.05);
  const std::uint32_t seed = motion::PlanSeed(req);
  EXPECT_EQ(motion::PlanSeed(req), seed);
  motion::PlanRequest other = req;
  other.scene.cylinders.push_back({});  // not part of it: a re-plan around more keeps its seed
  other.time_budget_s = 7;
  EXPECT_EQ(motion::PlanSeed(other), seed);
  // Each of the start, the jaw opening and the goal changes it.
  other = req;
  other.start_rad[2] += 1e-9;
  EXPECT_NE(motion::PlanSeed(other), seed);
  other = req;
  other.jaw_opening_m += 0.001;
  EXPECT_NE(motion::PlanSeed(other), seed);
  other = req;
  other.goal.grasp_xy_m.y() = -0.1001;
  EXPECT_NE(motion::PlanSeed(other), seed);
  other = req;
  other.goal.approach_distance_m = 0.0;
  EXPECT_NE(motion::PlanSeed(other), seed);
  other = req;
  other.goal = motion::PlanGoal::Joints(req.start_rad);
  EXPECT_NE(motion::PlanSeed(other), seed);
}

TEST(MotionPlannerTest, RrtStarWithAnIterationCapIsReproducibleAndValid) {
  std::unique_ptr<motion::MotionPlanner> a = MakePlanner();
  ASSERT_TRUE(a);
  motion::PlanRequest req = HardProblem(a->model());
  req.planner = motion::PlannerId::kRrtStar;
  req.seed = 11;
  req.max_planner_iterations = 600;
  req.time_budget_s = 20;
  const motion::PlanResult r1 = a->Plan(req);
  ASSERT_EQ(r1.code, motion::PlanCode::kSuccess) << r1.message;
  EXPECT_EQ(a->Plan(req).path_rad, r1.path_rad);
  ExpectDenselyClear(*a, req, r1.trajectory, "RRTstar");
}

TEST(MotionPlannerTest, ImpossibleCasesReturnTheirCodes) {
  std::unique_ptr<motion::MotionPlanner> planner = MakePlanner();
  ASSERT_TRUE(planner);
  const ArmModel& m = planner->model();
  const double ground = m.collision.ground_z_m;
  const ArmJoints home{0, 0, kPi / 2, 0};
  motion::PlanRequest base;
  base.start_rad = home;
  base.jaw_opening_m = 0.07;
  base.seed = 1;
  base.goal = motion::PlanGoal::LevelGrasp({0.27, 0.05}, 0.06);

  {  // Target inside a thick cylinder: every branch of the pre-grasp is inside it too.
    motion::PlanRequest r = base;
    r.scene.cylinders.push_back({"drum", 0.25, 0.05, ground, 0.3, 0.08, 0.0});
    const motion::PlanResult res = planner->Plan(r);
    EXPECT_EQ(res.code, motion::PlanCode::kGoalInCollision) << res.message;
    EXPECT_NE(res.message.find("'drum'"), std::string::npos) << res.message;
    EXPECT_EQ(res.stats.collision_checks, 1u + 2u) << "rejected before any sampling";
  }
  {  // Start in collision.
    motion::PlanRequest r = base;
    const std::array<collision::Capsule, collision::kNumLinkCapsules> caps =
        planner->world().LinkCapsules(home);
    const Eigen::Vector3d mid = 0.5 * (caps[1].a_m + caps[1].b_m);  // on the forearm
    r.scene.cylinders.push_back({"post", mid.x(), mid.y(), ground, 0.4, 0.01, 0.0});
    const motion::PlanResult res = planner->Plan(r);
    EXPECT_EQ(res.code, motion::PlanCode::kStartStateInCollision) << res.message;
    EXPECT_NE(res.message.find("collides with cylinder 0 'post'"), std::string::npos)
        << res.message;
  }
  {  // A slot narrower than the forearm in a wall in front of the target.
    motion::PlanRequest r = base;
    const double forearm_d = 2 * m.collision.forearm.radius_m;
    const double gap = 0.6 * forearm_d;
    const Eigen::Vector2d dir = base.goal.grasp_xy_m.normalized(), side(-dir.y(), dir.x());
    const Eigen::Vector2d at = base.goal.grasp_xy_m - 0.1 * dir;
    for (double s : {-1.0, 1.0}) {
      const Eigen::Vector2d c = at + s * (0.5 * gap + 0.08) * side;
      r.scene.boxes.push_back({"wall",
                               {c.x(), c.y(), 0.5 * (ground + 0.3)},
                               {0.02, 0.16, 0.3 - ground},
                               std::atan2(dir.y(), dir.x()),
                               0.0});
    }
    const motion::PlanResult res = planner->Plan(r);
    EXPECT_EQ(res.code, motion::PlanCode::kGoalInCollision) << res.message;
    EXPECT_NE(res.message.find("box"), std::string::npos) << res.message;
  }
  {  // Out of reach.
    motion::PlanRequest r = base;
    r.goal = motion::PlanGoal::LevelGrasp({0.9, 0.0}, 0.06);
    const motion::PlanResult res = planner->Plan(r);
    EXPECT_EQ(res.code, motion::PlanCode::kNoIkSolution) << res.message;
    EXPECT_NE(res.message.find("0.9"), std::string::npos) << res.message;
  }
  {  // Joint goal outside the limits.
    motion::PlanRequest r = base;
    r.goal = motion::PlanGoal::Joints({0, 2.5, 0, 0});
    const motion::PlanResult res = planner->Plan(r);
    EXPECT_EQ(res.code, motion::PlanCode::kInvalidGoal) << res.message;
    EXPECT_NE(res.message.find("shoulder = 2.5 rad"), std::string::npos) << res.message;
  }
  {  // Malformed requests.
    motion::PlanRequest r = base;
    r.start_rad[2] = std::nan("");
    EXPECT_EQ(planner->Plan(r).code, motion::PlanCode::kInvalidRequest);
    r = base;
    r.time_budget_s = 0;
    const motion::PlanResult res = planner->Plan(r);
    EXPECT_EQ(res.code, motion::PlanCode::kInvalidRequest);
    EXPECT_NE(res.message.find("got 0"), std::string::npos) << res.message;
    EXPECT_FALSE(motion::ParsePlannerId("PRM").ok());
    EXPECT_EQ(*motion::ParsePlannerId("rrtstar"), motion::PlannerId::kRrtStar);
  }
  {  // A feasible problem that needs sampling, with no time to sample.
    motion::PlanRequest r = HardProblem(m);
    r.time_budget_s = 1e-5;
    const motion::PlanResult res = planner->Plan(r);
    EXPECT_EQ(res.code, motion::PlanCode::kTimedOut) << res.message;
    EXPECT_LT(res.stats.total_s, 1.0);  // not a timing assertion: a hung deadline would be minutes
  }
}

// Along the approach the gripper stays level and its centre near the straight radial line, and
// the approach ends at the grasp point.
TEST(MotionPlannerTest, ApproachIsStraightAndLevel) {
  std::unique_ptr<motion::MotionPlanner> planner = MakePlanner();
  ASSERT_TRUE(planner);
  const kinematics::ArmKinematics& kin = planner->world().kinematics();
  testing::ProblemGenerator gen(planner.get(), 5);
  int checked = 0;
  for (int k = 0; k < 6; ++k) {
    motion::PlanRequest req = gen.Make("one_target").request;
    req.append_approach = true;
    const motion::PlanResult r = planner->Plan(req);
    if (r.code == motion::PlanCode::kGoalInCollision) continue;
    ASSERT_EQ(r.code, motion::PlanCode::kSuccess) << r.message;
    const double d = planner->model().GripperReachFromJawOpening(req.jaw_opening_m);
    const Eigen::Vector3d a = kin.GripperCenter(r.approach.points.front().positions_rad, d);
    const Eigen::Vector3d b = kin.GripperCenter(r.approach.points.back().positions_rad, d);
    EXPECT_NEAR(std::hypot(b.x(), b.y()), req.goal.grasp_xy_m.norm(), 1e-9);
    EXPECT_NEAR((b - a).head<2>().norm(), req.goal.approach_distance_m, 1e-9);
    const Eigen::Vector3d dir = (b - a).normalized();
    for (const motion::TrajectoryPoint& p : r.approach.points) {
      EXPECT_NEAR(kinematics::ArmKinematics::GripperTilt(p.positions_rad), 0.0, 1e-9);
      const Eigen::Vector3d off = kin.GripperCenter(p.positions_rad, d) - a;
      EXPECT_LE((off - off.dot(dir) * dir).norm(), req.max_approach_deviation_m);
      // Radial: no sideways motion.
      EXPECT_NEAR(p.positions_rad[0], r.approach.points.front().positions_rad[0], 1e-9);
    }
    // Lift: straight up from the grasp by the lift height; retreat: radially back at that height.
    req.append_lift_retreat = true;
    const motion::PlanResult lr = planner->Plan(req);
    ASSERT_EQ(lr.code, motion::PlanCode::kSuccess) << lr.message;
    for (const ArmJoints& q : lr.lift_path_rad) {
      const Eigen::Vector3d c = kin.GripperCenter(q, d);
      EXPECT_NEAR((c - b).head<2>().norm(), 0.0, 1e-9);
      EXPECT_LE(std::abs(kinematics::ArmKinematics::GripperTilt(q)), req.max_lift_tilt_rad);
    }
    const Eigen::Vector3d top = kin.GripperCenter(lr.lift_path_rad.back(), d);
    EXPECT_NEAR(top.z() - b.z(), req.lift_height_m, 1e-9);
    const Eigen::Vector3d back = kin.GripperCenter(lr.retreat_path_rad.back(), d);
    EXPECT_NEAR(back.z(), top.z(), 1e-9);
    EXPECT_NEAR(top.head<2>().norm() - back.head<2>().norm(), req.goal.approach_distance_m, 1e-9);
    ++checked;
  }
  EXPECT_GE(checked, 3);
}

// The motion check's step count: between consecutive checked states of a motion no sampled
// point of the arm or the held object moves more than the workspace resolution.
// The planner's motion check (scoped, coarse to fine) has the verdict of checking every state
// against the whole world: random motions among posts and boards, with and without a held
// object, short and long.
TEST(MotionPlannerTest, AMotionCheckHasTheVerdictOfEveryState) {
  std::unique_ptr<motion::MotionPlanner> planner = MakePlanner();
  ASSERT_TRUE(planner);
  const ArmModel& m = planner->model();
  std::mt19937_64 rng(1912);
  int valid_motions = 0, invalid_motions = 0;
  for (int world = 0; world < 6; ++world) {
    collision::Scene scene;
    std::uniform_real_distribution<double> u(-1, 1);
    for (int i = 0; i < 3 + 2 * world; ++i) {
      const double r = 0.15 + 0.12 * (1 + u(rng)), a = 1.3 * u(rng);
      scene.cylinders.push_back({"post", r * std::cos(a), r * std::sin(a), -0.13,
                                 0.05 + 0.1 * (1 + u(rng)), 0.015 + 0.02 * (1 + u(rng)), 0.002});
    }
    scene.boxes.push_back({"board", {0.22, 0.05 * u(rng), 0.2}, {0.1, 0.15, 0.01}, u(rng), 0.002});
    scene.boxes.push_back({"wall", {0.2, 0.12, 0.05}, {0.1, 0.01, 0.3}, 0.3 * u(rng), 0.002});
    if (world % 2) scene.attached = collision::AttachedCylinder{0.02, 0.08, 0.002};
    planner->CheckState({0, 0, kPi / 2, 0}, 0.05, scene);  // sets the scene
    const collision::CollisionWorld& w = planner->world();
    ASSERT_EQ(w.scene().boxes.size(), 2u);
    for (int i = 0; i < 300; ++i) {
      ArmJoints a, b;
      for (std::size_t j = 0; j < kNumArmJoints; ++j) {
        std::uniform_real_distribution<double> q(m.joints[j].min_rad, m.joints[j].max_rad);
        a[j] = q(rng);
        b[j] = i % 2 ? q(rng) : std::clamp(a[j] + 0.4 * u(rng), m.joints[j].min_rad,
                                           m.joints[j].max_rad);
      }
      if (!w.IsValid(a)) continue;
      const int n = planner->MotionSteps(a, b);
      bool every = w.IsValid(b);
      for (int k = 1; k < n && every; ++k) {
        ArmJoints q;
        for (std::size_t j = 0; j < kNumArmJoints; ++j)
          q[j] = a[j] + (b[j] - a[j]) * (static_cast<double>(k) / n);
        every = w.IsValid(q);
      }
      ASSERT_EQ(planner->MotionValid(a, b), every) << "world " << world << " motion " << i;
      ++(every ? valid_motions : invalid_motions);
    }
  }
  EXPECT_GT(valid_motions, 100);
  EXPECT_GT(invalid_motions, 100);
}

TEST(MotionPlannerTest, CheckedStatesAreAtMostTheResolutionApart) {
  std::unique_ptr<motion::MotionPlanner> planner = MakePlanner();
  ASSERT_TRUE(planner);
  const ArmModel& m = planner->model();
  collision::Scene scene;
  scene.attached = collision::AttachedCylinder{0.02, 0.1, 0.002};
  ASSERT_TRUE(planner->CheckState({0, 0, kPi / 2, 0}, 0.07, scene).valid);  // sets the scene
  const testing::ReferenceGeometry ref(m, scene, 0.07, true);
  const double res = m.collision.workspace_resolution_m;
  std::mt19937_64 rng(21);
  double worst = 0;
  for (int c = 0; c < 300; ++c) {
    ArmJoints a, b;
    for (std::size_t i = 0; i < kNumArmJoints; ++i) {
      std::uniform_real_distribution<double> u(m.joints[i].min_rad, m.joints[i].max_rad);
      a[i] = u(rng);
      b[i] = c % 3 == 0 ? u(rng) : a[i] + 0.3 * (u(rng) - a[i]);
    }
    const int n = planner->MotionSteps(a, b);
    for (int k = 0; k < n; ++k) {
      ArmJoints qa, qb;
      for (std::size_t i = 0; i < kNumArmJoints; ++i) {
        qa[i] = a[i] + (b[i] - a[i]) * k / n;
        qb[i] = a[i] + (b[i] - a[i]) * (k + 1) / n;
      }
      // Fine sub-steps: a point's path between the two checked states, not just its chord.
      double path = 0;
      std::vector<testing::RefSegment> prev = ref.Segments(qa);
      for (int s = 1; s <= 8; ++s) {
        ArmJoints q;
        for (std::size_t i = 0; i < kNumArmJoints; ++i) q[i] = qa[i] + (qb[i] - qa[i]) * s / 8;
        const std::vector<testing::RefSegment> cur = ref.Segments(q);
        double step = 0;
        for (std::size_t j = 0; j < cur.size(); ++j) {
          step = std::max({step, (cur[j].a - prev[j].a).norm(), (cur[j].b - prev[j].b).norm()});
        }
        path += step;
        prev = cur;
      }
      worst = std::max(worst, path / res);
    }
  }
  EXPECT_LE(worst, 1.0);
  EXPECT_GT(worst, 0.5) << "the bound should not be wildly loose";
}

TEST(MotionPlannerTest, CheckStateReportsValidityAndClearance) {
  std::unique_ptr<motion::MotionPlanner> planner = MakePlanner();
  ASSERT_TRUE(planner);
  collision::Scene scene;
  scene.cylinders.push_back({"c", 0.3, 0.0, -0.13, 0.2, 0.02, 0.0});
  const motion::StateCheckResult free = planner->CheckState({0, 0, kPi / 2, 0}, 0.07, scene);
  EXPECT_TRUE(free.valid) << free.message;
  EXPECT_GT(free.clearance.distance_m, 0.0);
  const motion::StateCheckResult out = planner->CheckState({0, 3.0, 0, 0}, 0.07, scene);
  EXPECT_FALSE(out.valid);
  EXPECT_NE(out.message.find("shoulder = 3 rad outside"), std::string::npos) << out.message;
}

}  // namespace
}  // namespace armplan

namespace armplan {
namespace {

// One gripper, one geometry (issue 15): with the palm the box of the gripper's description, a
// level grasp with its straight approach fits every cylinder the jaws span with the grab's 20 mm
// clearance, up to MaxLevelGraspRadius (about 33 mm with the reference config), at several
// places of the reach; just past that radius the palm's padded front meets the cylinder.
TEST(MotionPlannerTest, LevelGraspFitsEveryCylinderTheJawsSpan) {
  std::unique_ptr<motion::MotionPlanner> planner = MakePlanner();
  ASSERT_TRUE(planner);
  const ArmModel& m = planner->model();
  constexpr double kClearanceM = 0.02;  // config/dynamixel_bus*.yaml grab.jaw_clearance_m
  const double max_r = MaxLevelGraspRadius(m, kClearanceM);
  EXPECT_GT(max_r, 0.025);
  std::vector<double> radii;
  for (int mm = 10; mm <= 25; ++mm) radii.push_back(0.001 * mm);
  radii.push_back(max_r - 0.0005);
  int planned = 0;
  for (double r : radii) {
    for (double reach : {0.22, 0.27}) {
      for (double yaw : {-0.6, 0.0, 0.6}) {
        const Eigen::Vector2d xy(reach * std::cos(yaw), reach * std::sin(yaw));
        motion::PlanRequest req;
        const ArmJoints home{m.neutral_rad[0], m.neutral_rad[1], m.neutral_rad[2],
                             m.neutral_rad[3]};
        req.start_rad = home;
        req.jaw_opening_m = 2 * r + kClearanceM;
        req.goal = motion::PlanGoal::LevelGrasp(xy, 0.05);
        const kinematics::IkResult ik = planner->world().kinematics().SolveFourVector(
            xy, {.jaw_opening_m = req.jaw_opening_m});
        ASSERT_TRUE(ik.ok()) << ik.Message();
        const double z_top = ik.solutions()[0].gripper_center_m.z() + 0.04;
        req.scene.cylinders.push_back(
            {"target", xy.x(), xy.y(), m.collision.ground_z_m, z_top, r, 0.0});
        req.grasp_cylinder_index = 0;
        req.append_approach = true;
        const motion::PlanResult res = planner->Plan(req);
        EXPECT_EQ(res.code, motion::PlanCode::kSuccess)
            << "radius " << 1000 * r << " mm at reach " << reach << " m, yaw " << yaw << ": "
            << res.message;
        planned += res.code == motion::PlanCode::kSuccess;
        if (r > max_r - 0.001 && yaw == 0.0) {  // 2 mm wider: refused, and the palm is why
          req.scene.cylinders[0].radius_m = max_r + 0.002;
          req.jaw_opening_m = 2 * (max_r + 0.002) + kClearanceM;
          const motion::PlanResult wide = planner->Plan(req);
          EXPECT_NE(wide.code, motion::PlanCode::kSuccess) << "radius " << 1000 * (max_r + 0.002);
          EXPECT_NE(wide.message.find("palm"), std::string::npos) << wide.message;
        }
      }
    }
  }
  EXPECT_EQ(planned, static_cast<int>(radii.size()) * 6);
}

}  // namespace
}  // namespace armplan
