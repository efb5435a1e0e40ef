// Proves the NLopt refinement: it agrees with the analytic models where both answer, never leaves
// the joint limits, honours its caps, solves what the level-gripper model cannot, and keeps the
// approximate mode inside the caller's deviation cap.
#include "planner/kinematics/ik_refinement.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "planner/model/servo_map.h"
#include "tests/planner/test_model.h"

namespace armplan {
namespace {

constexpr double kPi = std::numbers::pi;
// Tests that assert a solve succeeds lift the wall-time cap: on a shared machine a preemption
// would otherwise turn a correct solve into a TIMEOUT. The evaluation budget still bounds them.
constexpr double kNoCap = 10.0;

class IkRefinementTest : public ::testing::Test {
 protected:
  IkRefinementTest() : model_(testing::ReferenceModel()), refiner_(model_), kin_(model_) {}

  double Uniform(double lo, double hi) { return std::uniform_real_distribution<>(lo, hi)(rng_); }
  double UniformIn(Joint j) { return Uniform(model_.joint(j).min_rad, model_.joint(j).max_rad); }
  ArmJoints RandomJoints() {
    return {UniformIn(Joint::kBaseYaw), UniformIn(Joint::kShoulder), UniformIn(Joint::kElbow),
            UniformIn(Joint::kWristRoll)};
  }
  double Reach(double jaw_m) const { return model_.GripperReachFromJawOpening(jaw_m); }
  static double JointDistance(const ArmJoints& a, const ArmJoints& b) {
    double d = 0;
    for (std::size_t i = 0; i < 3; ++i) d = std::max(d, std::abs(a[i] - b[i]));
    return d;
  }
  // Every joint inside the closed limits, no slack.
  void ExpectWithinLimits(const ArmJoints& q, const std::string& context) const {
    for (std::size_t j = 0; j < kNumArmJoints; ++j) {
      EXPECT_GE(q[j], model_.joints[j].min_rad) << JointName(j) << " " << context;
      EXPECT_LE(q[j], model_.joints[j].max_rad) << JointName(j) << " " << context;
    }
  }

  ArmModel model_;
  kinematics::IkRefiner refiner_;
  kinematics::ArmKinematics kin_;
  std::mt19937_64 rng_{3'2026'1213};
};

TEST_F(IkRefinementTest, RefinementAgreesWithTheAnalyticModelWhereBothAnswer) {
  // Two independent algorithms on the same targets: the refined configuration is one of the
  // three-vector model's branches, and both put the gripper on the target.
  int cases = 0;
  for (int i = 0; i < 5000; ++i) {
    const ArmJoints q = RandomJoints();
    const double jaw = Uniform(0.01, 0.1);
    const Eigen::Vector3d p = kin_.GripperCenter(q, Reach(jaw));
    const kinematics::IkResult analytic =
        kin_.SolveThreeVector(p, {.jaw_opening_m = jaw, .wrist_roll_rad = q[3]});
    ASSERT_TRUE(analytic.ok()) << analytic.Message();
    const kinematics::IkSolveResult refined = refiner_.Refine({.target_m = p,
                                                               .jaw_opening_m = jaw,
                                                               .wrist_roll_rad = q[3],
                                                               .position_tolerance_m = 1e-9,
                                                               .time_cap_s = kNoCap});
    ASSERT_TRUE(refined.ok()) << "case " << i << ": " << refined.Message();
    ASSERT_EQ(refined.path, kinematics::IkPath::kRefined);
    EXPECT_LE((kin_.GripperCenter(refined.joints_rad, Reach(jaw)) - p).norm(), 1e-9);
    EXPECT_NEAR(refined.position_error_m,
                (kin_.GripperCenter(refined.joints_rad, Reach(jaw)) - p).norm(), 1e-15);
    double nearest = 1e9;
    kinematics::IkBranch nearest_branch = kinematics::IkBranch::kFrontElbowUp;
    for (const kinematics::IkSolution& s : analytic.solutions()) {
      const double dq = JointDistance(s.joints_rad, refined.joints_rad);
      if (dq < nearest) {
        nearest = dq;
        nearest_branch = s.branch;
      }
    }
    // Away from the singular stretched/folded poses a 1e-9 m residual pins the joints to ~1e-7.
    if (nearest < 1e-4) {
      EXPECT_EQ(refined.branch, nearest_branch) << "case " << i;
      ++cases;
    } else {
      EXPECT_LE(nearest, 1e-3) << "case " << i << " refined to no analytic branch";
    }
    EXPECT_EQ(refined.joints_rad[3], q[3]);
    EXPECT_NEAR(refined.tilt_rad, kinematics::ArmKinematics::GripperTilt(refined.joints_rad),
                1e-15);
  }
  EXPECT_GT(cases, 4900);
}

TEST_F(IkRefinementTest, FullPathSolvesEveryReachableConfigurationAndSaysWhichPath) {
  int analytic = 0;
  for (int i = 0; i < 10000; ++i) {
    const ArmJoints q = RandomJoints();
    const Eigen::Vector3d p = kin_.GripperCenter(q, Reach(0.05));
    const kinematics::IkSolveResult r =
        refiner_.SolveIk({.target_m = p, .wrist_roll_rad = q[3], .time_cap_s = kNoCap});
    ASSERT_TRUE(r.ok()) << r.Message();
    analytic += r.path == kinematics::IkPath::kAnalytic;
    EXPECT_LE(r.position_error_m, 1e-9);
    ExpectWithinLimits(r.joints_rad, "full path");
  }
  // The three-vector model answers every FK target exactly.
  EXPECT_EQ(analytic, 10000);
}

TEST_F(IkRefinementTest, NoReturnedConfigurationEverLeavesTheJointLimits) {
  // Random requests of every kind, reachable or not, with random constraints and objectives.
  int solved = 0, approximate = 0, failed = 0;
  for (int i = 0; i < 20000; ++i) {
    kinematics::IkRequest req;
    req.target_m = {Uniform(-0.5, 0.5), Uniform(-0.5, 0.5), Uniform(-0.35, 0.6)};
    req.kind = i % 4 == 3 ? kinematics::IkTargetKind::kColumn : kinematics::IkTargetKind::kPoint;
    req.jaw_opening_m = Uniform(0.01, 0.11);
    req.wrist_roll_rad = UniformIn(Joint::kWristRoll);
    req.position_tolerance_m = std::pow(10.0, Uniform(-7, -2));
    if (i % 3 == 0) req.max_tilt_rad = Uniform(0, 0.5);
    if (i % 5 == 0) {
      req.min_height_m = Uniform(-0.2, 0.3);
      req.max_height_m = req.min_height_m + Uniform(0, 0.2);
    }
    req.objective = static_cast<kinematics::IkObjective>(i % 4);
    if (i % 7 == 0) req.seed_rad = RandomJoints();
    req.allow_back = i % 6 != 0;
    req.allow_approximate = i % 2 == 0;
    req.max_deviation_m = Uniform(0, 0.05);
    // Mostly uncapped (the counts below must not depend on the machine's load), some with a
    // 20 us cap so that cut-short answers are checked too.
    req.time_cap_s = i % 10 == 9 ? 20e-6 : kNoCap;
    req.quantize_to_ticks = i % 8 == 0;
    const kinematics::IkSolveResult r = i % 2 ? refiner_.SolveIk(req) : refiner_.Refine(req);
    const std::string context = "case " + std::to_string(i) + ": " + r.Message();
    ASSERT_NE(r.failure, kinematics::IkFailure::kInvalidInput) << context;
    if (!r.has_joints) {
      EXPECT_FALSE(r.ok()) << context;
      ++failed;
      continue;
    }
    ExpectWithinLimits(r.joints_rad, context);
    if (r.has_tick_joints) ExpectWithinLimits(r.tick_joints_rad, "ticks " + context);
    EXPECT_EQ(r.joints_rad[3], req.wrist_roll_rad);
    // The reported figures are the truth about the returned joints.
    const Eigen::Vector3d g = kin_.GripperCenter(r.joints_rad, Reach(req.jaw_opening_m));
    EXPECT_LE((g - r.gripper_center_m).norm(), 1e-12) << context;
    Eigen::Vector3d err = g - req.target_m;
    if (req.kind == kinematics::IkTargetKind::kColumn) err.z() = 0;
    EXPECT_NEAR(err.norm(), r.position_error_m, 1e-12) << context;
    // Tilt and height constraints hold for every configuration returned, failures included.
    EXPECT_LE(std::abs(kinematics::ArmKinematics::GripperTilt(r.joints_rad)),
              req.max_tilt_rad + 1e-9)
        << context;
    EXPECT_GE(g.z(), req.min_height_m - 1e-9) << context;
    EXPECT_LE(g.z(), req.max_height_m + 1e-9) << context;
    if (!req.allow_back) {
      EXPECT_GE(g.x() * std::cos(r.joints_rad[0]) + g.y() * std::sin(r.joints_rad[0]), 0)
          << context;
    }
    if (r.path == kinematics::IkPath::kApproximate) {
      ++approximate;
      EXPECT_TRUE(req.allow_approximate) << context;
      EXPECT_LE(r.distance_m, req.max_deviation_m) << context;
    } else if (r.ok()) {
      ++solved;
      EXPECT_LE(r.position_error_m, req.position_tolerance_m) << context;
    } else {
      ++failed;
    }
  }
  // The set exercises all three outcomes.
  EXPECT_GT(solved, 1000);
  EXPECT_GT(approximate, 100);
  EXPECT_GT(failed, 1000);
}

TEST_F(IkRefinementTest, CapsAreHonouredAndTheBestSoFarStaysInsideTheLimits) {
  // A target just off the level-gripper set, so that the refinement has work to do.
  const Eigen::Vector3d p = kin_.GripperCenter({0.4, 0.7, 1.3, 0}, Reach(0.05));
  kinematics::IkRequest req{.target_m = p, .position_tolerance_m = 1e-9, .max_tilt_rad = 0.5};

  req.time_cap_s = 1e-12;  // spent before the first evaluation
  const kinematics::IkSolveResult none = refiner_.Refine(req);
  EXPECT_EQ(none.failure, kinematics::IkFailure::kTimeout) << none.Message();
  EXPECT_TRUE(none.cut_short);
  EXPECT_FALSE(none.ok());
  if (none.has_joints) ExpectWithinLimits(none.joints_rad, "tiny cap");

  req.time_cap_s = kNoCap;
  req.max_evaluations = 3;  // deterministic budget: three evaluations of the first start
  const kinematics::IkSolveResult some = refiner_.Refine(req);
  EXPECT_EQ(some.failure, kinematics::IkFailure::kTimeout) << some.Message();
  EXPECT_LE(some.iterations, 3);
  EXPECT_EQ(some.starts, 1);
  ASSERT_TRUE(some.has_joints);
  ExpectWithinLimits(some.joints_rad, "budget");
  EXPECT_GT(some.position_error_m, req.position_tolerance_m);
  EXPECT_NE(some.Message().find("no solution within the cap"), std::string::npos) << some.Message();

  // Same request, same answer, bit for bit.
  req.max_evaluations = 2000;
  const kinematics::IkSolveResult a = refiner_.Refine(req), b = refiner_.Refine(req);
  ASSERT_TRUE(a.ok()) << a.Message();
  EXPECT_EQ(a.joints_rad, b.joints_rad);
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_FALSE(a.cut_short);
}

TEST_F(IkRefinementTest, AHeightTheFourVectorModelCannotHitIsReachedWithinTheTiltTolerance) {
  const double jaw = 0.05;
  const Eigen::Vector2d xy(0.28, 0.06);
  const kinematics::IkResult level =
      kin_.SolveFourVector(xy, {.jaw_opening_m = jaw, .allow_back = false});
  ASSERT_TRUE(level.ok()) << level.Message();
  const double z_level = level.solutions()[0].gripper_center_m.z();
  const Eigen::Vector3d p(xy.x(), xy.y(), z_level + 0.012);
  // The level-gripper model cannot produce this height: no branch lands within 1 mm of it.
  const kinematics::IkResult windowed = kin_.SolveFourVector(
      xy, {.jaw_opening_m = jaw, .min_height_m = p.z() - 1e-3, .max_height_m = p.z() + 1e-3});
  ASSERT_FALSE(windowed.ok());

  const double max_tilt = 0.15;
  const kinematics::IkSolveResult r =
      refiner_.Refine({.target_m = p,
                       .jaw_opening_m = jaw,
                       .max_tilt_rad = max_tilt,
                       .objective = kinematics::IkObjective::kLeastTilt,
                       .time_cap_s = kNoCap});
  ASSERT_TRUE(r.ok()) << r.Message();
  EXPECT_EQ(r.path, kinematics::IkPath::kRefined);
  EXPECT_LE(r.position_error_m, 1e-5);
  EXPECT_LE(std::abs(r.tilt_rad), max_tilt);
  EXPECT_GT(std::abs(r.tilt_rad), 1e-3);  // it had to tilt

  // The same height as a column target with a height window: the level answer is outside the
  // window, so the refinement tilts the gripper just enough to enter it.
  const kinematics::IkSolveResult c =
      refiner_.SolveIk({.target_m = p,
                        .kind = kinematics::IkTargetKind::kColumn,
                        .jaw_opening_m = jaw,
                        .max_tilt_rad = max_tilt,
                        .min_height_m = p.z() - 2e-3,
                        .max_height_m = p.z() + 2e-3,
                        .objective = kinematics::IkObjective::kLeastTilt,
                        .time_cap_s = kNoCap});
  ASSERT_TRUE(c.ok()) << c.Message();
  EXPECT_LE(c.position_error_m, 1e-5);
  EXPECT_LE(std::abs(c.tilt_rad), max_tilt);
  EXPECT_GE(c.gripper_center_m.z(), p.z() - 2e-3 - 1e-9);
  EXPECT_LE(c.gripper_center_m.z(), p.z() + 2e-3 + 1e-9);
  // Least tilt: the window's lower edge (closest to the level height) is where it ends up.
  EXPECT_NEAR(c.gripper_center_m.z(), p.z() - 2e-3, 1e-5);
  EXPECT_LT(std::abs(c.tilt_rad), std::abs(r.tilt_rad));
}

TEST_F(IkRefinementTest, FullPathFallsBackToRefinementWhenNoBranchMeetsTheRequest) {
  // Tolerance 5 mm and tilt <= 0.03 rad, 8 mm above the level-gripper height: the level branch
  // misses by 8 mm, the exact three-vector branch tilts too much, the refinement trades both.
  const double jaw = 0.05;
  const Eigen::Vector2d xy(0.30, -0.04);
  const kinematics::IkResult level =
      kin_.SolveFourVector(xy, {.jaw_opening_m = jaw, .allow_back = false});
  ASSERT_TRUE(level.ok());
  const Eigen::Vector3d p(xy.x(), xy.y(), level.solutions()[0].gripper_center_m.z() + 0.008);
  const double max_tilt = 0.03;
  const kinematics::IkResult exact = kin_.SolveThreeVector(p, {.jaw_opening_m = jaw});
  for (const kinematics::IkSolution& s : exact.solutions()) {
    ASSERT_GT(std::abs(kinematics::ArmKinematics::GripperTilt(s.joints_rad)), max_tilt);
  }
  const kinematics::IkRequest req{.target_m = p,
                                  .jaw_opening_m = jaw,
                                  .position_tolerance_m = 5e-3,
                                  .max_tilt_rad = max_tilt,
                                  .time_cap_s = kNoCap};
  const kinematics::IkSolveResult r = refiner_.SolveIk(req);
  ASSERT_TRUE(r.ok()) << r.Message();
  EXPECT_EQ(r.path, kinematics::IkPath::kRefined);
  EXPECT_LE(r.position_error_m, 5e-3);
  EXPECT_LE(std::abs(r.tilt_rad), max_tilt);

  // Without the slack it is not possible: the analytic path's verdict stands, with a distance.
  kinematics::IkRequest strict = req;
  strict.position_tolerance_m = 1e-6;
  const kinematics::IkSolveResult s = refiner_.SolveIk(strict);
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.failure, kinematics::IkFailure::kUnreachable) << s.Message();
  // The 5 mm slack was enough, so the closest configuration is closer than that.
  EXPECT_GT(s.distance_m, 1e-5);
  EXPECT_LT(s.distance_m, 5e-3);
  EXPECT_NE(s.Message().find("unreachable"), std::string::npos) << s.Message();
}

TEST_F(IkRefinementTest, ApproximateModeRespectsTheDeviationCap) {
  // 1 cm beyond the stretched arm, along the stretched direction.
  const double jaw = 0.05, d = Reach(jaw);
  // Stretched: C (elbow to gripper centre) in line with B, i.e. elbow = delta - pi/2 where
  // delta is the angle of C from the forearm axis.
  const double delta = std::atan2(d, model_.geometry.forearm_m);
  const ArmJoints q = {0.3, 0.9, delta - kPi / 2, 0};
  const kinematics::LinkFrames f = kin_.Frames(q, d);
  const Eigen::Vector3d s = f.upper_arm.translation(), g = f.tool.translation();
  ASSERT_NEAR((g - s).norm(), kin_.MaxReachFromShoulder(d), 1e-9);
  const Eigen::Vector3d p = g + 0.01 * (g - s).normalized();

  kinematics::IkRequest req{.target_m = p,
                            .jaw_opening_m = jaw,
                            .allow_approximate = true,
                            .max_deviation_m = 0.02,
                            .time_cap_s = kNoCap};
  const kinematics::IkSolveResult ok = refiner_.SolveIk(req);
  ASSERT_TRUE(ok.ok()) << ok.Message();
  EXPECT_EQ(ok.path, kinematics::IkPath::kApproximate);
  EXPECT_NEAR(ok.distance_m, 0.01, 1e-5);
  EXPECT_NEAR(ok.position_error_m, 0.01, 1e-5);
  ExpectWithinLimits(ok.joints_rad, "approximate");
  EXPECT_NE(ok.Message().find("0.0100 m"), std::string::npos) << ok.Message();

  req.max_deviation_m = 0.005;
  const kinematics::IkSolveResult capped = refiner_.SolveIk(req);
  EXPECT_FALSE(capped.ok());
  EXPECT_EQ(capped.failure, kinematics::IkFailure::kUnreachable) << capped.Message();
  EXPECT_NEAR(capped.distance_m, 0.01, 1e-5);

  req.allow_approximate = false;
  req.max_deviation_m = 1.0;
  const kinematics::IkSolveResult refused = refiner_.SolveIk(req);
  EXPECT_FALSE(refused.ok());
  EXPECT_EQ(refused.failure, kinematics::IkFailure::kUnreachable);
}

TEST_F(IkRefinementTest, ObjectivesPickWhatTheyPromise) {
  for (int i = 0; i < 300; ++i) {
    const ArmJoints q = RandomJoints();
    const double jaw = 0.05;
    const Eigen::Vector3d p = kin_.GripperCenter(q, Reach(jaw));
    const kinematics::IkResult analytic = kin_.SolveThreeVector(p, {.jaw_opening_m = jaw});
    ASSERT_TRUE(analytic.ok());
    // Nearest to the seed: with a tight tolerance the answer is the analytic branch nearest the
    // seed (the configuration that produced the target, seeded slightly off).
    const ArmJoints seed = {q[0] + 0.01, q[1] - 0.01, q[2] + 0.01, 0};
    const kinematics::IkSolveResult near =
        refiner_.SolveIk({.target_m = p,
                          .jaw_opening_m = jaw,
                          .position_tolerance_m = 1e-8,
                          .objective = kinematics::IkObjective::kNearestSeed,
                          .seed_rad = seed,
                          .time_cap_s = kNoCap});
    ASSERT_TRUE(near.ok()) << near.Message();
    double best = 1e9;
    for (const kinematics::IkSolution& s : analytic.solutions()) {
      double v = 0;
      for (int j = 0; j < 3; ++j) v += std::pow(s.joints_rad[j] - seed[j], 2);
      best = std::min(best, v);
    }
    EXPECT_LE(near.objective_value, best + 1e-6) << "case " << i;
    EXPECT_LE(JointDistance(near.joints_rad, q), 1e-3) << "case " << i;
  }
  // Least tilt on a column target without a window is the level gripper.
  const kinematics::IkSolveResult level =
      refiner_.SolveIk({.target_m = {0.25, 0.1, 0.3},
                        .kind = kinematics::IkTargetKind::kColumn,
                        .objective = kinematics::IkObjective::kLeastTilt,
                        .time_cap_s = kNoCap});
  ASSERT_TRUE(level.ok()) << level.Message();
  EXPECT_LE(std::abs(level.tilt_rad), 1e-6);
  // Largest margin with 2 cm of slack moves away from the limits compared to the exact branch.
  const Eigen::Vector3d p = kin_.GripperCenter({2.3, 1.5, -0.5, 0}, Reach(0.05));
  const kinematics::IkSolveResult exact = refiner_.SolveIk(
      {.target_m = p, .objective = kinematics::IkObjective::kMaxLimitMargin, .time_cap_s = kNoCap});
  const kinematics::IkSolveResult slack =
      refiner_.SolveIk({.target_m = p,
                        .position_tolerance_m = 0.02,
                        .objective = kinematics::IkObjective::kMaxLimitMargin,
                        .time_cap_s = kNoCap});
  ASSERT_TRUE(exact.ok() && slack.ok());
  EXPECT_LT(slack.objective_value, exact.objective_value - 1e-3);
  EXPECT_EQ(slack.path, kinematics::IkPath::kRefined);
  EXPECT_LE(slack.position_error_m, 0.02);
}

TEST_F(IkRefinementTest, TickQuantisedAnswersAreWholeTicksAndBeatNearestRounding) {
  double worst_m = 0;
  for (int i = 0; i < 2000; ++i) {
    const ArmJoints q = RandomJoints();
    const Eigen::Vector3d p = kin_.GripperCenter(q, Reach(0.05));
    const kinematics::IkSolveResult r = refiner_.SolveIk(
        {.target_m = p, .wrist_roll_rad = q[3], .quantize_to_ticks = true, .time_cap_s = kNoCap});
    ASSERT_TRUE(r.ok()) << r.Message();
    if (!r.has_tick_joints) continue;  // every tick combination around it leaves the limits
    ExpectWithinLimits(r.tick_joints_rad, "ticks");
    for (std::size_t j = 0; j < kNumArmJoints; ++j) {
      const double ticks =
          JointToTicksExact(model_.servo, model_.joints[j].servos.front(), r.tick_joints_rad[j]);
      EXPECT_NEAR(ticks, std::round(ticks), 1e-6) << JointName(j);
      EXPECT_LE(std::abs(r.tick_joints_rad[j] - r.joints_rad[j]), model_.servo.rad_per_tick());
    }
    const Eigen::Vector3d g = kin_.GripperCenter(r.tick_joints_rad, Reach(0.05));
    EXPECT_NEAR((g - p).norm(), r.tick_position_error_m, 1e-12);
    // Rounding each joint to its nearest tick is one of the eight candidates.
    JointVector full{};
    for (std::size_t j = 0; j < kNumArmJoints; ++j) full[j] = r.joints_rad[j];
    const JointVector nearest = QuantizeJoints(model_, full);
    const ArmJoints nearest_arm = {nearest[0], nearest[1], nearest[2], nearest[3]};
    bool nearest_inside = true;
    for (std::size_t j = 0; j < 3; ++j) {
      nearest_inside = nearest_inside && nearest[j] >= model_.joints[j].min_rad &&
                       nearest[j] <= model_.joints[j].max_rad;
    }
    if (nearest_inside) {
      EXPECT_LE(r.tick_position_error_m,
                (kin_.GripperCenter(nearest_arm, Reach(0.05)) - p).norm() + 1e-12);
    }
    worst_m = std::max(worst_m, r.tick_position_error_m);
  }
  // 0.29 deg per joint at ~0.4 m of lever: about a millimetre.
  EXPECT_LT(worst_m, 2e-3);
  EXPECT_GT(worst_m, 1e-4);
}

TEST_F(IkRefinementTest, FailuresSayWhichJointAndWhatWasWrong) {
  // Straight down below the turntable: inside the reach annulus, but only beyond the limits.
  const kinematics::IkSolveResult below =
      refiner_.SolveIk({.target_m = {0.02, 0.0, -0.25}, .time_cap_s = kNoCap});
  EXPECT_EQ(below.failure, kinematics::IkFailure::kJointLimits) << below.Message();
  ASSERT_TRUE(below.has_joints);
  ExpectWithinLimits(below.joints_rad, "below");
  EXPECT_NE(below.Message().find(std::string(JointName(below.limiting_joint))), std::string::npos);
  EXPECT_NE(below.Message().find("at its limit"), std::string::npos) << below.Message();

  const kinematics::IkSolveResult far =
      refiner_.SolveIk({.target_m = {1.0, 0.0, 0.1}, .time_cap_s = kNoCap});
  EXPECT_EQ(far.failure, kinematics::IkFailure::kUnreachable) << far.Message();
  EXPECT_GT(far.distance_m, 0.5);

  const kinematics::IkSolveResult roll =
      refiner_.SolveIk({.target_m = {0.2, 0, 0.1}, .wrist_roll_rad = 3});
  EXPECT_EQ(roll.failure, kinematics::IkFailure::kJointLimits);
  EXPECT_EQ(roll.limiting_joint, Joint::kWristRoll);
  EXPECT_FALSE(roll.has_joints);
  EXPECT_NE(roll.Message().find("wrist_roll: requested 3.0000 rad"), std::string::npos)
      << roll.Message();

  const kinematics::IkSolveResult nan = refiner_.SolveIk({.target_m = {NAN, 0, 0.1}});
  EXPECT_EQ(nan.failure, kinematics::IkFailure::kInvalidInput);
  EXPECT_NE(nan.Message().find("target_m"), std::string::npos) << nan.Message();
  const kinematics::IkSolveResult jaw =
      refiner_.SolveIk({.target_m = {0.2, 0, 0.1}, .jaw_opening_m = 0.5});
  EXPECT_EQ(jaw.failure, kinematics::IkFailure::kInvalidInput);
  EXPECT_NE(jaw.Message().find("jaw_opening_m: expected a jaw opening in [0.0041, 0.1172] m, "
                               "got 0.5"),
            std::string::npos)
      << jaw.Message();
  const kinematics::IkSolveResult window =
      refiner_.SolveIk({.target_m = {0.2, 0, 0.1}, .min_height_m = 0.2, .max_height_m = 0.1});
  EXPECT_EQ(window.failure, kinematics::IkFailure::kInvalidInput);
  EXPECT_NE(window.Message().find("min_height_m <= max_height_m"), std::string::npos)
      << window.Message();
  const kinematics::IkSolveResult cap =
      refiner_.SolveIk({.target_m = {0.2, 0, 0.1}, .time_cap_s = -1});
  EXPECT_EQ(cap.failure, kinematics::IkFailure::kInvalidInput);
  EXPECT_NE(cap.Message().find("time_cap_s: expected"), std::string::npos) << cap.Message();
}

}  // namespace
}  // namespace armplan
