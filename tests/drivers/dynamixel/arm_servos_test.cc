// ArmServos against the emulator: start-up configuration report, mirrored pairs in one
// SYNC_WRITE with zero offsets, feedback in joint space (the gripper's load-limited close is the
// grab executor's: tests/server/grab/executor_test.cc).
#include "drivers/dynamixel/arm_servos.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <thread>

#include "drivers/dynamixel/ax18a.h"
#include "planner/model/arm_config.h"
#include "tests/drivers/dynamixel/emulated_bus.h"

namespace armplan::dynamixel {
namespace {

class ArmServosTest : public testing::EmulatedBus {
 protected:
  void SetUp() override {
    StartBus();
    StatusOr<ArmModel> m = LoadArmModel(ARMPLAN_SOURCE_DIR "/config/crustcrawler_ax18a.yaml");
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    model_ = *m;
  }

  // Waits (bounded) until no servo reports moving.
  void WaitUntilStill(ArmServos& arm) {
    for (int i = 0; i < 300; ++i) {
      bool moving = false;
      for (int id : arm.ServoIds()) moving |= *bus_->Read1(id, 46) != 0;
      if (!moving) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    FAIL() << "servos still moving after 3 s";
  }

  ArmModel model_;
};

TEST_F(ArmServosTest, ConfigureSetsReturnDelayAndReportsEachServo) {
  ArmServos arm(*bus_, model_);
  StatusOr<StartupReport> report = arm.Configure();
  ASSERT_TRUE(report.ok()) << report.status().ToString();
  ASSERT_EQ(report->servos.size(), 7u);
  EXPECT_TRUE(report->all_ok()) << report->ToString();
  for (const ServoStartup& s : report->servos) {
    EXPECT_EQ(s.model_number, ax18a::kModelNumber);
    EXPECT_EQ(s.return_delay_before, 250);
    EXPECT_EQ(s.return_delay_after, 0);
    EXPECT_EQ(TableValue(s.id, 5, 1), 0);
  }
  EXPECT_NE(report->ToString().find("servo 3: AX-18A (model 18, firmware 41); return delay 500 us "
                                    "-> 0 us; status return level 2 -> 2"),
            std::string::npos)
      << report->ToString();
}

TEST_F(ArmServosTest, ConfigureReportsASilentServoAndALowerStatusLevel) {
  ASSERT_TRUE(emulator_->SetConnected(5, false).ok());
  ArmServosOptions options;
  options.status_return_level = 1;
  ArmServos arm(*bus_, model_, options);
  StatusOr<StartupReport> report = arm.Configure();
  ASSERT_TRUE(report.ok());
  EXPECT_FALSE(report->all_ok());
  const std::string text = report->ToString();
  EXPECT_NE(text.find("servo 5: PING to servo 5 failed after 3 attempts: no reply"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("status return level 2 -> 1"), std::string::npos) << text;
  EXPECT_EQ(TableValue(2, 16, 1), 1);
  EXPECT_EQ(bus_->StatusReturnLevel(2), 1);
}

TEST_F(ArmServosTest, ConfigureFindsAServoAtStatusLevelZero) {
  ASSERT_TRUE(bus_->Write1(4, 16, 0).ok());
  ArmServos arm(*bus_, model_);
  StatusOr<StartupReport> report = arm.Configure();
  ASSERT_TRUE(report.ok());
  const ServoStartup& s4 = report->servos[3];
  ASSERT_EQ(s4.id, 4);
  EXPECT_EQ(s4.status_return_level_before, 0);
  EXPECT_EQ(s4.status_return_level_after, 2);
  EXPECT_TRUE(s4.problem.empty()) << s4.problem;
  EXPECT_EQ(TableValue(4, 16, 1), 2);
  EXPECT_EQ(TableValue(4, 5, 1), 0);
}

TEST_F(ArmServosTest, MirroredPairsGoInOneSyncWriteWithZeroOffsets) {
  model_.joint(Joint::kElbow).servos[1].zero_offset_ticks = 7;  // calibration of servo 5
  ArmServos arm(*bus_, model_);
  const JointVector q = {0.3, 0.5, -0.4, 0.1, 0.2};
  const int sync_before = emulator_->InstructionCounts()[0x83];
  const int writes_before = emulator_->InstructionCounts()[0x03];
  ASSERT_TRUE(arm.SetGoalJoints(q).ok());
  ASSERT_TRUE(bus_->Ping(1).ok());  // SYNC_WRITE has no reply: a PING after it is the barrier
  EXPECT_EQ(emulator_->InstructionCounts()[0x83], sync_before + 1);
  EXPECT_EQ(emulator_->InstructionCounts()[0x03], writes_before);  // no per-servo WRITE
  // Cross-check against the joint angle directly: ticks = 512 +- angle / rad_per_tick + offset.
  const double per_tick = model_.servo.rad_per_tick();
  EXPECT_EQ(TableValue(2, 30, 2), std::lround(512 + 0.5 / per_tick));
  EXPECT_EQ(TableValue(3, 30, 2), std::lround(512 - 0.5 / per_tick));
  EXPECT_EQ(TableValue(4, 30, 2), std::lround(512 - 0.4 / per_tick));
  EXPECT_EQ(TableValue(5, 30, 2), std::lround(512 + 0.4 / per_tick + 7));
  EXPECT_EQ(TableValue(1, 30, 2), std::lround(512 + 0.3 / per_tick));
}

TEST_F(ArmServosTest, OutOfRangeJointSendsNothing) {
  ArmServos arm(*bus_, model_);
  const int sync_before = emulator_->InstructionCounts()[0x83];
  const Status s = arm.SetGoalJoints({0, 3.0, 0, 0, 0});
  EXPECT_EQ(s.code(), StatusCode::kOutOfRange);
  EXPECT_NE(s.message().find("shoulder: expected an angle in [-1.7500, 1.7500] rad, got 3"),
            std::string::npos)
      << s.message();
  ASSERT_TRUE(bus_->Ping(1).ok());  // barrier: anything sent before it has been handled
  EXPECT_EQ(emulator_->InstructionCounts()[0x83], sync_before);
}

TEST_F(ArmServosTest, FeedbackReachesTheGoalInJointSpace) {
  ArmServos arm(*bus_, model_);
  ASSERT_TRUE(arm.Configure().ok());
  ASSERT_TRUE(arm.SetTorqueEnabled(true).ok());
  const JointVector q = {-0.6, 0.4, 1.2, -0.3, 0.5};
  ASSERT_TRUE(arm.SetGoalJoints(q).ok());
  WaitUntilStill(arm);
  StatusOr<ArmFeedback> fb = arm.ReadFeedback();
  ASSERT_TRUE(fb.ok()) << fb.status().ToString();
  const JointVector expected = QuantizeJoints(model_, q);
  for (std::size_t j = 0; j < kNumJoints; ++j) {
    EXPECT_NEAR(fb->joints_rad[j], expected[j], model_.servo.rad_per_tick()) << JointName(j);
  }
  EXPECT_LE(fb->max_pair_mismatch_rad, model_.servo.rad_per_tick() + 1e-12);
  ASSERT_EQ(fb->servos.size(), 7u);
  for (const ServoFeedback& s : fb->servos) EXPECT_EQ(s.alarm_bits, 0);
}

TEST_F(ArmServosTest, TorqueOnAfterAnAlarmShutdownRestoresTheTorqueLimit) {
  ArmServos arm(*bus_, model_);
  ASSERT_TRUE(arm.Configure().ok());
  ASSERT_TRUE(arm.SetTorqueEnabled(true).ok());
  ASSERT_TRUE(emulator_->SetAlarm(1, 0x20).ok());  // overload: alarm shutdown (register 18)
  for (int i = 0; i < 100 && TableValue(1, 34, 2) != 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(TableValue(1, 34, 2), 0) << "the emulator's alarm shutdown";
  ASSERT_TRUE(emulator_->SetAlarm(1, 0).ok());
  ASSERT_TRUE(arm.SetTorqueEnabled(true).ok());
  // SYNC_WRITEs have no reply: a read behind them means the emulator has applied them.
  ASSERT_TRUE(arm.ReadFeedback().ok());
  EXPECT_EQ(TableValue(1, 34, 2), TableValue(1, 14, 2));  // Max Torque, the power-up value
  EXPECT_GT(TableValue(1, 34, 2), 0);
  const JointVector goal{0.3, 0, 1.2, 0, 0.2};
  ASSERT_TRUE(arm.SetGoalJoints(goal).ok());
  WaitUntilStill(arm);
  StatusOr<ArmFeedback> fb = arm.ReadFeedback();
  ASSERT_TRUE(fb.ok()) << fb.status().ToString();
  EXPECT_NEAR(fb->joints_rad[0], 0.3, 0.02);  // the base moves again
}

// The gripper's Alarm Shutdown is written (only the gripper's): an overload there leaves its
// torque, so the jaws keep holding, while the base still shuts down on one.
TEST_F(ArmServosTest, TheGrippersAlarmShutdownSparesOverloadAndTheOthersKeepTheFactorys) {
  ArmServosOptions options;
  options.gripper_alarm_shutdown = 0x04;
  ArmServos arm(*bus_, model_, options);
  StatusOr<StartupReport> report = arm.Configure();
  ASSERT_TRUE(report.ok()) << report.status().ToString();
  EXPECT_TRUE(report->all_ok()) << report->ToString();
  const int gripper_id = model_.joints[static_cast<std::size_t>(Joint::kGripper)].servos.front().id;
  for (const ServoStartup& s : report->servos) {
    EXPECT_EQ(TableValue(s.id, 18, 1), s.id == gripper_id ? 0x04 : 0x24) << "servo " << s.id;
  }
  EXPECT_NE(report->ToString().find("alarm shutdown 0x24 -> 0x04"), std::string::npos)
      << report->ToString();
  ASSERT_TRUE(arm.SetTorqueEnabled(true).ok());
  ASSERT_TRUE(emulator_->SetAlarm(gripper_id, 0x20).ok());
  ASSERT_TRUE(emulator_->SetAlarm(1, 0x20).ok());
  for (int i = 0; i < 100 && TableValue(1, 34, 2) != 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_EQ(TableValue(1, 34, 2), 0);
  EXPECT_EQ(TableValue(gripper_id, 34, 2), TableValue(gripper_id, 14, 2));
  StatusOr<ArmFeedback> fb = arm.ReadFeedback();
  ASSERT_TRUE(fb.ok()) << fb.status().ToString();
  for (const ServoFeedback& s : fb->servos) {
    if (s.id == gripper_id || s.id == 1) {
      EXPECT_EQ(s.alarm_bits & 0x20, 0x20) << "servo " << s.id;
    }
  }
  // A second start finds it set and leaves the EEPROM alone (read, not written).
  StatusOr<StartupReport> again = arm.Configure();
  ASSERT_TRUE(again.ok());
  EXPECT_NE(again->ToString().find("alarm shutdown 0x04 -> 0x04"), std::string::npos)
      << again->ToString();
}

TEST_F(ArmServosTest, AnAlarmShutdownOutsideTheRegistersRangeIsRefused) {
  ArmServosOptions options;
  options.gripper_alarm_shutdown = 200;
  ArmServos arm(*bus_, model_, options);
  StatusOr<StartupReport> report = arm.Configure();
  ASSERT_FALSE(report.ok());
  EXPECT_EQ(report.status().message(),
            "gripper_alarm_shutdown: expected -1 (leave it) or 0..127, got 200");
}

}  // namespace
}  // namespace armplan::dynamixel
