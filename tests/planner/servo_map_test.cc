// Joint angle <-> AX-18A ticks, mirrored pairs, refusal outside limits, quantisation error.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "planner/kinematics/arm_kinematics.h"
#include "planner/model/servo_map.h"
#include "tests/planner/test_model.h"

namespace armplan {
namespace {

TEST(ServoMapTest, EveryTickRoundTrips) {
  const ArmModel m = testing::ReferenceModel();
  for (const ServoSpec spec : {ServoSpec{1, 1, 0}, ServoSpec{3, -1, 7}, ServoSpec{5, -1, -12}}) {
    for (int t = m.servo.min_ticks; t <= m.servo.max_ticks; ++t) {
      const double angle = TicksToJoint(m.servo, spec, t);
      EXPECT_NEAR(JointToTicksExact(m.servo, spec, angle), t, 1e-9);
    }
  }
}

TEST(ServoMapTest, AxTicksFollowTheDatasheet) {
  const ArmModel m = testing::ReferenceModel();
  const ServoSpec plain{1, 1, 0};
  EXPECT_DOUBLE_EQ(JointToTicksExact(m.servo, plain, 0.0), 512.0);
  // 150 degrees past centre is the end of the 300-degree range: 512 + 511.5 ticks.
  EXPECT_NEAR(JointToTicksExact(m.servo, plain, 150.0 * M_PI / 180.0), 1023.5, 1e-9);
  EXPECT_NEAR(m.servo.rad_per_tick() * 180.0 / M_PI, 300.0 / 1023.0, 1e-12);
}

TEST(ServoMapTest, MirroredPairsGetMirroredTicks) {
  ArmModel m = testing::ReferenceModel();
  m.joint(Joint::kShoulder).servos[1].zero_offset_ticks = 5;
  JointVector q = m.neutral_rad;
  q[static_cast<int>(Joint::kShoulder)] = 0.8;
  StatusOr<std::vector<ServoGoal>> goals = JointsToServoGoals(m, q);
  ASSERT_TRUE(goals.ok()) << goals.status().ToString();
  ASSERT_EQ(goals->size(), 7u);
  int t2 = -1, t3 = -1;
  for (const ServoGoal& g : *goals) {
    if (g.id == 2) t2 = g.ticks;
    if (g.id == 3) t3 = g.ticks;
  }
  // ticks2 = 512 + a, ticks3 = 512 - a + 5
  EXPECT_EQ(t2 + t3, 2 * 512 + 5);
  EXPECT_EQ(t2, std::lround(512 + 0.8 / m.servo.rad_per_tick()));
}

TEST(ServoMapTest, RefusesAnglesOutsideLimitsAndSendsNothing) {
  const ArmModel m = testing::ReferenceModel();
  JointVector q = m.neutral_rad;
  q[static_cast<int>(Joint::kElbow)] = 2.3;
  StatusOr<std::vector<ServoGoal>> goals = JointsToServoGoals(m, q);
  ASSERT_FALSE(goals.ok());
  EXPECT_EQ(goals.status().code(), StatusCode::kOutOfRange);
  EXPECT_NE(goals.status().message().find("elbow: expected an angle in [-2.2000, 2.2000] rad, got 2.3"),
            std::string::npos) << goals.status().message();
  q[static_cast<int>(Joint::kElbow)] = NAN;
  EXPECT_FALSE(JointsToServoGoals(m, q).ok());
}

TEST(ServoMapTest, QuantisationMovesTheGripperByAtMostAboutAMillimetre) {
  const ArmModel m = testing::ReferenceModel();
  const kinematics::ArmKinematics kin(m);
  std::mt19937_64 rng(7);
  double worst_m = 0, worst_rad = 0;
  for (int i = 0; i < 100000; ++i) {
    JointVector q;
    for (std::size_t j = 0; j < kNumJoints; ++j) {
      q[j] = std::uniform_real_distribution<>(m.joints[j].min_rad, m.joints[j].max_rad)(rng);
    }
    const JointVector qq = QuantizeJoints(m, q);
    const double d = m.GripperReachFromGripperAngle(q[4]);
    const ArmJoints a{q[0], q[1], q[2], q[3]}, b{qq[0], qq[1], qq[2], qq[3]};
    worst_m = std::max(worst_m, (kin.GripperCenter(a, d) - kin.GripperCenter(b, d)).norm());
    for (std::size_t j = 0; j < kNumJoints; ++j) worst_rad = std::max(worst_rad, std::abs(q[j] - qq[j]));
  }
  EXPECT_LE(worst_rad, 0.5 * m.servo.rad_per_tick() + 1e-12);
  EXPECT_GT(worst_m, 1e-4);   // quantisation is real...
  EXPECT_LT(worst_m, 2.5e-3);  // ...and about a millimetre at full reach (KINEMATICS.md)
}

}  // namespace
}  // namespace armplan
