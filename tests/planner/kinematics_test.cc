// Proves the kinematics: FK(IK(p)) = p, IK recovers the configuration that made p, the seed's
// formulas as corrected, the Jacobian against finite differences.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "planner/kinematics/arm_kinematics.h"
#include "tests/planner/test_model.h"

namespace armplan {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr int kRoundTripCases = 1'000'000;  // the bar of docs/PERFORMANCE.md

class KinematicsTest : public ::testing::Test {
 protected:
  KinematicsTest() : model_(testing::ReferenceModel()), kin_(model_) {}

  double Uniform(double lo, double hi) { return std::uniform_real_distribution<>(lo, hi)(rng_); }
  double UniformIn(Joint j) { return Uniform(model_.joint(j).min_rad, model_.joint(j).max_rad); }
  double RandomJaw() {
    const auto range = model_.JawOpeningRange();
    return Uniform(range[0], range[1]);
  }
  static double JointDistance(const ArmJoints& a, const ArmJoints& b) {
    double d = 0;
    for (std::size_t i = 0; i < kNumArmJoints; ++i) {
      d = std::max(d, std::abs(std::remainder(a[i] - b[i], 2 * kPi)));
    }
    return d;
  }

  ArmModel model_;
  kinematics::ArmKinematics kin_;
  std::mt19937_64 rng_{20261213};
};

TEST_F(KinematicsTest, ThreeVectorRoundTripOverAMillionConfigurations) {
  double max_error_m = 0, max_recovery_rad = 0;
  int branch_count[kinematics::kNumIkBranches] = {};
  for (int i = 0; i < kRoundTripCases; ++i) {
    const ArmJoints q = {UniformIn(Joint::kBaseYaw), UniformIn(Joint::kShoulder),
                         UniformIn(Joint::kElbow), UniformIn(Joint::kWristRoll)};
    const double jaw = RandomJaw();
    const double d = model_.GripperReachFromJawOpening(jaw);
    const Eigen::Vector3d p = kin_.GripperCenter(q, d);
    const kinematics::IkResult ik =
        kin_.SolveThreeVector(p, {.jaw_opening_m = jaw, .wrist_roll_rad = q[3]});
    ASSERT_TRUE(ik.ok()) << "case " << i << ": " << ik.Message();
    double recovery = 1e9;
    for (const kinematics::IkSolution& s : ik.solutions()) {
      max_error_m = std::max(max_error_m, (kin_.GripperCenter(s.joints_rad, d) - p).norm());
      recovery = std::min(recovery, JointDistance(s.joints_rad, q));
      ++branch_count[static_cast<int>(s.branch)];
      for (std::size_t j = 0; j < kNumArmJoints; ++j) {
        ASSERT_GE(s.joints_rad[j], model_.joints[j].min_rad - 1e-12);
        ASSERT_LE(s.joints_rad[j], model_.joints[j].max_rad + 1e-12);
      }
    }
    max_recovery_rad = std::max(max_recovery_rad, recovery);
  }
  EXPECT_LE(max_error_m, 1e-9);
  // The configuration that produced p is among the solutions (up to round-off near
  // singularities, where two branches meet).
  EXPECT_LE(max_recovery_rad, 1e-5);
  for (int b = 0; b < kinematics::kNumIkBranches; ++b) {
    EXPECT_GT(branch_count[b], 1000)
        << kinematics::IkBranchName(static_cast<kinematics::IkBranch>(b));
  }
}

TEST_F(KinematicsTest, FourVectorRoundTripOverAMillionConfigurations) {
  double max_error_m = 0, max_tilt_rad = 0, max_recovery_rad = 0;
  int branch_count[kinematics::kNumIkBranches] = {};
  int cases = 0;
  while (cases < kRoundTripCases) {
    const double q1 = UniformIn(Joint::kShoulder);
    const double q2 = kPi / 2 - q1;  // level gripper
    if (q2 < model_.joint(Joint::kElbow).min_rad || q2 > model_.joint(Joint::kElbow).max_rad) {
      continue;
    }
    ++cases;
    const ArmJoints q = {UniformIn(Joint::kBaseYaw), q1, q2, UniformIn(Joint::kWristRoll)};
    const double jaw = RandomJaw();
    const double d = model_.GripperReachFromJawOpening(jaw);
    const Eigen::Vector3d p = kin_.GripperCenter(q, d);
    const kinematics::IkResult ik =
        kin_.SolveFourVector(p.head<2>(), {.jaw_opening_m = jaw, .wrist_roll_rad = q[3]});
    ASSERT_TRUE(ik.ok()) << ik.Message();
    double recovery = 1e9;
    for (const kinematics::IkSolution& s : ik.solutions()) {
      const Eigen::Vector3d g = kin_.GripperCenter(s.joints_rad, d);
      max_error_m = std::max(max_error_m, (g - s.gripper_center_m).norm());
      max_error_m = std::max(max_error_m, (g.head<2>() - p.head<2>()).norm());
      max_tilt_rad =
          std::max(max_tilt_rad, std::abs(kinematics::ArmKinematics::GripperTilt(s.joints_rad)));
      recovery = std::min(recovery, JointDistance(s.joints_rad, q));
      ++branch_count[static_cast<int>(s.branch)];
    }
    max_recovery_rad = std::max(max_recovery_rad, recovery);
  }
  EXPECT_LE(max_error_m, 1e-9);
  EXPECT_LE(max_tilt_rad, 1e-12);
  EXPECT_LE(max_recovery_rad, 1e-6);
  // Back elbow-down would need the shoulder beyond pi/2 while reaching backwards: the reference
  // limits exclude it, so only the other three branches occur.
  for (int b = 0; b < 3; ++b) {
    EXPECT_GT(branch_count[b], 100)
        << kinematics::IkBranchName(static_cast<kinematics::IkBranch>(b));
  }
}

TEST_F(KinematicsTest, FourVectorHeightWindowKeepsOnlyBranchesInside) {
  const double jaw = 0.05;
  const double d = model_.GripperReachFromJawOpening(jaw);
  // At 0.351 m both front branches are inside the shoulder's limits.
  const Eigen::Vector2d xy(0.351, 0.0);
  const kinematics::IkResult all =
      kin_.SolveFourVector(xy, {.jaw_opening_m = jaw, .allow_back = false});
  ASSERT_EQ(all.solutions().size(), 2u) << all.Message();
  const double z_up = all.solutions()[0].gripper_center_m.z();
  const kinematics::IkResult windowed = kin_.SolveFourVector(
      xy, {.jaw_opening_m = jaw, .min_height_m = z_up - 0.01, .max_height_m = z_up + 0.01});
  ASSERT_EQ(windowed.solutions().size(), 1u);
  EXPECT_NEAR(kin_.GripperCenter(windowed.solutions()[0].joints_rad, d).z(), z_up, 1e-12);
  const kinematics::IkResult none =
      kin_.SolveFourVector(xy, {.jaw_opening_m = jaw, .min_height_m = 5.0, .max_height_m = 6.0});
  EXPECT_FALSE(none.ok());
  EXPECT_EQ(none.status(), kinematics::IkStatus::kOutsideHeightWindow);
  EXPECT_NE(none.Message().find("height window"), std::string::npos) << none.Message();
}

TEST_F(KinematicsTest, UnreachableTargetsSayWhyWithNumbers) {
  const kinematics::IkResult far = kin_.SolveThreeVector({2.0, 0.0, 0.1}, {.jaw_opening_m = 0.05});
  EXPECT_EQ(far.status(), kinematics::IkStatus::kTooFar);
  EXPECT_NE(far.Message().find("too far"), std::string::npos) << far.Message();
  EXPECT_NE(far.Message().find("the arm reaches"), std::string::npos) << far.Message();

  const kinematics::IkResult far4 = kin_.SolveFourVector({1.0, 0.3}, {.jaw_opening_m = 0.05});
  EXPECT_EQ(far4.status(), kinematics::IkStatus::kTooFar);

  const kinematics::IkResult nan = kin_.SolveThreeVector({NAN, 0.0, 0.1}, {.jaw_opening_m = 0.05});
  EXPECT_EQ(nan.status(), kinematics::IkStatus::kInvalidInput);

  const kinematics::IkResult jaw = kin_.SolveFourVector({0.2, 0.0}, {.jaw_opening_m = 0.5});
  EXPECT_EQ(jaw.status(), kinematics::IkStatus::kJawOutOfRange);
  EXPECT_NE(jaw.Message().find("0.5000"), std::string::npos) << jaw.Message();

  // Straight down below the turntable: geometrically reachable, but only with joints beyond
  // their limits.
  const kinematics::IkResult below =
      kin_.SolveThreeVector({0.02, 0.0, -0.25}, {.jaw_opening_m = 0.05});
  EXPECT_EQ(below.status(), kinematics::IkStatus::kJointLimits) << below.Message();
  EXPECT_NE(below.Message().find("beyond its limit"), std::string::npos) << below.Message();
}

TEST_F(KinematicsTest, VerdictsAgreeWithAnIndependentReachCheck) {
  // For random points in a box, the solver says TOO_FAR/TOO_CLOSE exactly when the distance
  // from the shoulder (computed here from the geometry, not the solver) is outside the
  // annulus; every solution it returns is exact.
  const double jaw = 0.04;
  const double d = model_.GripperReachFromJawOpening(jaw);
  const ArmGeometry& g = model_.geometry;
  const double c = std::hypot(g.forearm_m, d);
  const double ar = g.shoulder_offset_m * std::cos(g.shoulder_elevation_rad);
  const double az = g.shoulder_offset_m * std::sin(g.shoulder_elevation_rad);
  for (int i = 0; i < 200'000; ++i) {
    const Eigen::Vector3d p(Uniform(-0.6, 0.6), Uniform(-0.6, 0.6), Uniform(-0.4, 0.7));
    const kinematics::IkResult ik =
        kin_.SolveThreeVector(p, {.jaw_opening_m = jaw, .allow_back = false});
    const double dist = std::hypot(std::hypot(p.x(), p.y()) - ar, p.z() - az);
    const bool in_annulus = dist <= g.upper_arm_m + c && dist >= std::abs(g.upper_arm_m - c);
    if (std::abs(std::atan2(p.y(), p.x())) > model_.joint(Joint::kBaseYaw).max_rad) {
      EXPECT_FALSE(ik.ok());  // behind the arm: the base cannot turn that far
      EXPECT_EQ(ik.status(), kinematics::IkStatus::kJointLimits);
      ASSERT_EQ(ik.rejections().size(), 1u);
      EXPECT_EQ(ik.rejections()[0].joint, Joint::kBaseYaw);
    } else if (!in_annulus) {
      EXPECT_FALSE(ik.ok());
      EXPECT_TRUE(ik.status() == kinematics::IkStatus::kTooFar ||
                  ik.status() == kinematics::IkStatus::kTooClose);
    } else if (!ik.ok()) {
      EXPECT_EQ(ik.status(), kinematics::IkStatus::kJointLimits) << ik.Message();
    }
    for (const kinematics::IkSolution& s : ik.solutions()) {
      ASSERT_LE((kin_.GripperCenter(s.joints_rad, d) - p).norm(), 1e-9);
    }
  }
}

TEST_F(KinematicsTest, SeedFigure5AsCorrected) {
  // Fig. 5(c): the interior angle psi at the elbow by the law of cosines on |P_A| is right;
  // Fig. 5(e) as printed (dividing by |P|) is not, and with |P_A| it is.
  const double jaw = 0.05;
  const double d = model_.GripperReachFromJawOpening(jaw);
  const ArmGeometry& g = model_.geometry;
  const double c = std::hypot(g.forearm_m, d);
  const ArmJoints q = {0.3, 0.6, 0.4, 0.0};
  const kinematics::LinkFrames f = kin_.Frames(q, d);
  const Eigen::Vector3d s = f.upper_arm.translation(), e = f.forearm.translation(),
                        p = f.tool.translation();
  const double pa = (p - s).norm();
  const double psi = std::acos((-pa * pa + g.upper_arm_m * g.upper_arm_m + c * c) /
                               (2 * g.upper_arm_m * c));
  const double psi_true = std::acos((s - e).normalized().dot((p - e).normalized()));
  EXPECT_NEAR(psi, psi_true, 1e-12);
  const double beta_true = std::acos((e - s).normalized().dot((p - s).normalized()));
  const double beta_corrected = std::asin(c * std::sin(psi) / pa);
  const double beta_printed = std::asin(c * std::sin(psi) / p.norm());
  EXPECT_NEAR(beta_corrected, beta_true, 1e-12);
  EXPECT_GT(std::abs(beta_printed - beta_true), 1e-3);
  // Fig. 5(a) as printed cannot tell left from right; atan2 can.
  const double theta_printed = std::acos(p.x() / std::hypot(p.x(), p.y()));
  EXPECT_NEAR(theta_printed, 0.3, 1e-12);
  const Eigen::Vector3d mirrored(p.x(), -p.y(), p.z());
  EXPECT_NEAR(std::acos(mirrored.x() / std::hypot(mirrored.x(), mirrored.y())), 0.3, 1e-12);
  const kinematics::IkResult ik = kin_.SolveThreeVector(mirrored, {.jaw_opening_m = jaw});
  ASSERT_TRUE(ik.ok());
  EXPECT_NEAR(ik.solutions()[0].joints_rad[0], -0.3, 1e-12);
}

TEST_F(KinematicsTest, SeedFigure8BudgetGivesTheUpperArmElevation) {
  // Fig. 8(a)-(c): Budget = |P_xy| - |A| cos(alpha) - |C| cos(pi/2 - delta), with |C| sin(delta)
  // = |D|; beta = acos(Budget / |B|) is the elevation of B of the elbow-up solution.
  const double jaw = 0.07;
  const double d = model_.GripperReachFromJawOpening(jaw);
  const ArmGeometry& g = model_.geometry;
  const double c = std::hypot(g.forearm_m, d), delta = std::atan2(d, g.forearm_m);
  const Eigen::Vector2d xy(0.22, 0.09);
  const double budget = xy.norm() - g.shoulder_offset_m * std::cos(g.shoulder_elevation_rad) -
                        c * std::cos(kPi / 2 - delta);
  const double beta = std::acos(budget / g.upper_arm_m);
  const kinematics::IkResult ik = kin_.SolveFourVector(xy, {.jaw_opening_m = jaw});
  ASSERT_TRUE(ik.ok());
  ASSERT_EQ(ik.solutions()[0].branch, kinematics::IkBranch::kFrontElbowUp);
  const ArmJoints& q = ik.solutions()[0].joints_rad;
  EXPECT_NEAR(kPi / 2 - q[1], beta, 1e-12);  // elevation of B = pi/2 - shoulder
  const kinematics::LinkFrames f = kin_.Frames(q, d);
  // Level gripper: C_new straight down, D horizontal (Fig. 7).
  EXPECT_NEAR(f.forearm.linear().col(2).z(), -1.0, 1e-12);
  EXPECT_NEAR(f.tool.linear().col(2).z(), 0.0, 1e-12);
}

TEST_F(KinematicsTest, JacobianMatchesFiniteDifferences) {
  for (int i = 0; i < 1000; ++i) {
    const ArmJoints q = {UniformIn(Joint::kBaseYaw), UniformIn(Joint::kShoulder),
                         UniformIn(Joint::kElbow), UniformIn(Joint::kWristRoll)};
    const double d = model_.GripperReachFromJawOpening(RandomJaw());
    const Eigen::Matrix<double, 3, 4> j = kin_.PositionJacobian(q, d);
    for (int k = 0; k < 4; ++k) {
      ArmJoints lo = q, hi = q;
      lo[k] -= 1e-6;
      hi[k] += 1e-6;
      const Eigen::Vector3d fd = (kin_.GripperCenter(hi, d) - kin_.GripperCenter(lo, d)) / 2e-6;
      EXPECT_LE((fd - j.col(k)).norm(), 1e-8) << "column " << k;
    }
  }
}

TEST_F(KinematicsTest, FramesChainTheLinks) {
  const ArmJoints q = {-0.7, 0.4, 1.1, 0.9};
  const double d = model_.GripperReachFromJawOpening(0.03);
  const kinematics::LinkFrames f = kin_.Frames(q, d);
  const ArmGeometry& g = model_.geometry;
  EXPECT_NEAR(f.upper_arm.translation().norm(), g.shoulder_offset_m, 1e-12);
  EXPECT_NEAR((f.forearm.translation() - f.upper_arm.translation()).norm(), g.upper_arm_m, 1e-12);
  EXPECT_NEAR((f.gripper.translation() - f.forearm.translation()).norm(), g.forearm_m, 1e-12);
  EXPECT_NEAR((f.tool.translation() - f.gripper.translation()).norm(), d, 1e-12);
  EXPECT_LE((f.tool.translation() - kin_.GripperCenter(q, d)).norm(), 1e-12);
  // D is perpendicular to C_new (seed Fig. 7), and the wrist roll does not move the centre.
  EXPECT_NEAR(f.forearm.linear().col(2).dot(f.gripper.linear().col(2)), 0.0, 1e-12);
  ArmJoints rolled = q;
  rolled[3] = -2.0;
  EXPECT_LE((kin_.GripperCenter(rolled, d) - kin_.GripperCenter(q, d)).norm(), 1e-15);
  // Zero pose: upper arm up, forearm forward, gripper up.
  const kinematics::LinkFrames z = kin_.Frames({0, 0, 0, 0}, d);
  EXPECT_NEAR(z.upper_arm.linear().col(2).z(), 1.0, 1e-12);
  EXPECT_NEAR(z.forearm.linear().col(2).x(), 1.0, 1e-12);
  EXPECT_NEAR(z.gripper.linear().col(2).z(), 1.0, 1e-12);
}

}  // namespace
}  // namespace armplan
