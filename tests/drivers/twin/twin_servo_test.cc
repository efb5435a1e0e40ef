// The twin's servos through the REAL Dynamixel driver (ArmServos over Bus over the pty
// emulator, TwinServoPlant behind each ID). Lockstep: the test advances simulated time between
// bus transactions, so the figures do not depend on the machine's speed.
#include <gtest/gtest.h>

#include <cmath>

#include "drivers/dynamixel/ax18a.h"
#include "tests/drivers/twin/twin_fixture.h"

namespace armplan::twin {
namespace {

using testing::TwinBus;

constexpr double kRadPerSpeedUnit = 0.111 * 2 * std::numbers::pi / 60;  // rad/s per unit

class TwinServoTest : public TwinBus {};

TEST_F(TwinServoTest, GoalMovesTheMujocoJointThereAtTheMovingSpeed) {
  const ArmModel model = armplan::testing::ReferenceModel();
  Start(model, model, hokuyo::SceneFile{});
  const double tick_rad = model.servo.rad_per_tick();
  JointVector q = model.neutral_rad;
  ASSERT_TRUE(twin_->ResetJoints(q).ok());
  Hold(q, 100);
  for (int i = 0; i < 30; ++i) StepAndRead(0.01);

  for (std::size_t joint : {std::size_t{0}, std::size_t{1}}) {
    SCOPED_TRACE(std::string(JointName(joint)));
    const double from = q[joint], to = from + 0.8;
    q[joint] = to;
    SetGoals(q);
    const double t0 = twin_->time_s();
    double t_quarter = -1, t_three_quarters = -1;
    int mid_speed = 0;
    dynamixel::ArmFeedback fb;
    for (int i = 0; i < 300; ++i) {
      fb = StepAndRead(0.01);
      const double done = (fb.joints_rad[joint] - from) / (to - from);
      if (t_quarter < 0 && done >= 0.25) t_quarter = twin_->time_s();
      if (t_three_quarters < 0 && done >= 0.75) {
        t_three_quarters = twin_->time_s();
        mid_speed = Servo(fb, model.joints[joint].servos[0].id).speed;
      }
    }
    ASSERT_GT(t_quarter, t0);
    ASSERT_GT(t_three_quarters, t_quarter);
    // 100 units = 11.1 rpm = 1.162 rad/s; the driver sees the same through present position
    // and present speed.
    const double speed = 0.5 * (to - from) / (t_three_quarters - t_quarter);
    EXPECT_NEAR(speed, 100 * kRadPerSpeedUnit, 0.05 * 100 * kRadPerSpeedUnit);
    EXPECT_NEAR(std::abs(mid_speed), 100, 10);
    // Arrived and holding. The base within 2 ticks; the shoulder pair sags under the arm's
    // weight (~0.5 N m at 0.8 rad, 0.25 N m a servo: 1 + 0.25 / 1.8 x 32 = 5.4 ticks of
    // compliance), as a real AX-18A does.
    EXPECT_NEAR(fb.joints_rad[joint], to, (joint == 0 ? 2 : 7) * tick_rad);
    EXPECT_NEAR(twin_->JointPositions()[joint], fb.joints_rad[joint], 1.0 * tick_rad);
    EXPECT_LT(fb.max_pair_mismatch_rad, 2 * tick_rad);
  }
}

TEST_F(TwinServoTest, MovingSpeedZeroIsCappedByTheMotorsNoLoadSpeed) {
  const ArmModel model = armplan::testing::ReferenceModel();
  Start(model, model, hokuyo::SceneFile{});
  JointVector q = model.neutral_rad;
  ASSERT_TRUE(twin_->ResetJoints(q).ok());
  Hold(q, 0);
  q[0] = 2.0;
  SetGoals(q);
  double fastest = 0;
  for (int i = 0; i < 100; ++i) {
    const dynamixel::ArmFeedback fb = StepAndRead(0.005);
    fastest = std::max<double>(fastest, std::abs(Servo(fb, 1).speed) * kRadPerSpeedUnit);
  }
  const double no_load = 97 * 2 * std::numbers::pi / 60;
  EXPECT_LT(fastest, no_load * 1.01);
  EXPECT_GT(fastest, no_load * 0.7);
}

TEST_F(TwinServoTest, LoadRisesWhenTheGripperClosesOnACylinder) {
  const ArmModel model = armplan::testing::ReferenceModel();
  // Closing on air and closing on the cylinder: the same command, only the scene differs.
  int load_on_cylinder = 0, load_on_air = 0;
  double jaw_on_cylinder = 0, jaw_on_air = 0;
  for (bool cylinder : {true, false}) {
    SCOPED_TRACE(cylinder ? "cylinder" : "air");
    if (bus_) {
      arm_.reset();
      bus_.reset();
      emulator_.reset();
      twin_.reset();
    }
    Start(model, model, cylinder ? testing::OneCylinderScene() : hokuyo::SceneFile{});
    // Level and centred: the gripper centre on the cylinder's axis, jaws open 80 mm.
    JointVector q = testing::LevelPose(model, testing::kCylinderAxisM, 0.08);
    ASSERT_TRUE(twin_->ResetJoints(q).ok());
    Hold(q, 0);
    dynamixel::ArmFeedback fb = StepAndRead(0.2);
    EXPECT_LT(std::abs(Servo(fb, 7).load), 100) << "open jaws should not be loaded";
    q[4] = model.GripperAngleFromJawOpening(0.03);
    SetGoals(q);
    for (int i = 0; i < 100; ++i) fb = StepAndRead(0.01);
    const int load = Servo(fb, 7).load;
    const double jaw = model.JawOpeningFromGripperAngle(fb.joints_rad[4]);
    (cylinder ? load_on_cylinder : load_on_air) = load;
    (cylinder ? jaw_on_cylinder : jaw_on_air) = jaw;
  }
  // On the cylinder the jaws stop at its diameter plus a paddle and the servo pushes near its
  // torque limit (closing is the CW direction, so the load is negative); on air they close to
  // the goal and the load falls back.
  EXPECT_LT(load_on_cylinder, -500);
  // The fingers swing on circles (seed Fig. 6) and meet the cylinder's near side a little before
  // they reach its diameter.
  EXPECT_GT(jaw_on_cylinder, 0.06 + model.geometry.gripper.finger_width_m - 0.002);
  EXPECT_LT(jaw_on_cylinder, 0.08);
  EXPECT_LT(std::abs(load_on_air), 100);
  EXPECT_NEAR(jaw_on_air, 0.03, 0.003);
}

TEST_F(TwinServoTest, AStalledGripperWarmsUpAndAnIdleServoDoesNot) {
  const ArmModel model = armplan::testing::ReferenceModel();
  Start(model, model, testing::OneCylinderScene());
  JointVector q = testing::LevelPose(model, testing::kCylinderAxisM, 0.08);
  ASSERT_TRUE(twin_->ResetJoints(q).ok());
  Hold(q, 0);
  auto temperature = [&](int id) { return *bus_->Read1(id, 43); };  // present temperature, deg C
  const int gripper_before = temperature(7), wrist_before = temperature(6);
  q[4] = model.GripperAngleFromJawOpening(0.03);  // squeeze the cylinder at full torque
  SetGoals(q);
  dynamixel::ArmFeedback fb;
  for (int i = 0; i < 12; ++i) fb = StepAndRead(10.0);  // two simulated minutes
  EXPECT_LT(Servo(fb, 7).load, -900) << "still squeezing the cylinder";
  // Heat goes with torque squared: the stalled gripper climbs toward 25 + 3 K/W x 26 W; the
  // unloaded wrist stays at ambient.
  EXPECT_GT(temperature(7), gripper_before + 15);
  EXPECT_LE(std::abs(temperature(6) - wrist_before), 1);
}

TEST_F(TwinServoTest, AWrongPairOffsetMakesThePairFightAndShowsUpAsLoad) {
  const ArmModel model = armplan::testing::ReferenceModel();
  auto pair_loads = [&](int offset_ticks) {
    ArmModel believed = model;
    believed.joint(Joint::kShoulder).servos[1].zero_offset_ticks = offset_ticks;
    if (bus_) {
      arm_.reset();
      bus_.reset();
      emulator_.reset();
      twin_.reset();
    }
    Start(model, believed, hokuyo::SceneFile{});
    const JointVector q = model.neutral_rad;
    EXPECT_TRUE(twin_->ResetJoints(q).ok());
    Hold(q, 0);
    dynamixel::ArmFeedback fb;
    for (int i = 0; i < 100; ++i) fb = StepAndRead(0.01);
    return std::array<int, 2>{Servo(fb, 2).load, Servo(fb, 3).load};
  };
  const std::array<int, 2> right = pair_loads(0);
  const std::array<int, 2> wrong = pair_loads(30);
  EXPECT_LT(std::abs(right[0]), 80);
  EXPECT_LT(std::abs(right[1]), 80);
  // Each servo pulls toward its own idea of the goal: large loads that cancel on the joint
  // (the servos face opposite ways, so opposite joint torques have the same load sign).
  EXPECT_GT(std::abs(wrong[0]), 250);
  EXPECT_GT(std::abs(wrong[1]), 250);
  const int direction2 = model.joint(Joint::kShoulder).servos[0].direction;
  const int direction3 = model.joint(Joint::kShoulder).servos[1].direction;
  EXPECT_LT(direction2 * wrong[0] * direction3 * wrong[1], 0);
}

}  // namespace
}  // namespace armplan::twin
