// TrajectoryExecutor over a real pty to the AX-18A emulator: the trajectory is followed and its
// last point reached, mirrored pairs get their goals in the same SYNC_WRITE, nothing outside the
// limits leaves, Stop halts within one cycle, and lost servos, alarms and stalls abort.
#include "server/grab/executor.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include "planner/motion/time_parameterization.h"
#include "tests/server/grab/arm_on_pty.h"

namespace armplan::grab {
namespace {

class ExecutorTest : public testing::ArmOnPty {
 protected:
  ArmJoints Present() {
    StatusOr<dynamixel::ArmFeedback> fb = io_->ReadFeedback();
    EXPECT_TRUE(fb.ok()) << fb.status().ToString();
    return {fb->joints_rad[0], fb->joints_rad[1], fb->joints_rad[2], fb->joints_rad[3]};
  }
  motion::JointTrajectory To(const ArmJoints& goal, double scaling = 0.5) {
    StatusOr<motion::JointTrajectory> t = motion::TimeParameterize(
        {Present(), goal}, motion::LimitsFromModel(model_, scaling, scaling), 0.02);
    EXPECT_TRUE(t.ok()) << t.status().ToString();
    return *t;
  }
  SteadyClock clock_;
};

TEST_F(ExecutorTest, FollowsTheTrajectoryAndSettlesOnItsLastPoint) {
  TrajectoryExecutor exec(model_, *io_, clock_, {});
  const ArmJoints goal = {0.4, 0.3, 0.9, -0.5};
  const motion::JointTrajectory t = To(goal);
  const int writes_before = SyncWrites();
  double worst_lag = 0;
  std::size_t cycle = 0;
  const ExecutionResult r = exec.Execute(t, 0.3, [&](const dynamixel::ArmFeedback& fb) {
    // Read-back against the trajectory at the same time index (one period behind at most).
    const std::size_t k = std::min(cycle, t.points.size() - 1);
    worst_lag = std::max(worst_lag, std::abs(fb.joints_rad[0] - t.points[k].positions_rad[0]));
    ++cycle;
  });
  ASSERT_EQ(r.code, ExecutionCode::kFinished) << r.message;
  // One write per segment, and the last goal once more at the settle speed.
  EXPECT_EQ(r.cycles, static_cast<int>(t.points.size()));
  EXPECT_EQ(SyncWrites() - writes_before, r.cycles);            // and nothing else
  EXPECT_LT(worst_lag, exec.options().max_tracking_error_rad);
  for (std::size_t j = 0; j < kNumArmJoints; ++j) {
    EXPECT_NEAR(r.last_feedback.joints_rad[j], goal[j], exec.options().settle_tolerance_rad) << j;
  }
  // Both servos of each mirrored pair hold the ticks of the same joint angle.
  StatusOr<std::vector<ServoGoal>> ticks = JointsToServoGoals(model_, {goal[0], goal[1], goal[2], goal[3], 0.3});
  ASSERT_TRUE(ticks.ok());
  for (const ServoGoal& g : *ticks) EXPECT_EQ(TableValue(g.id, 30, 2), g.ticks) << "servo " << g.id;
  EXPECT_NE(TableValue(2, 32, 2), 0);  // a moving speed came with the goal
}

TEST_F(ExecutorTest, RefusesATrajectoryOutsideTheLimitsAndSendsNothing) {
  TrajectoryExecutor exec(model_, *io_, clock_, {});
  motion::JointTrajectory t = To({0.2, 0.2, 0.2, 0.0});
  const double too_far = model_.joint(Joint::kShoulder).max_rad + 0.05;
  t.points[t.points.size() / 2].positions_rad[1] = too_far;
  const int writes_before = SyncWrites();
  ExecutionResult r = exec.Execute(t, 0.3);
  EXPECT_EQ(r.code, ExecutionCode::kLimitViolation);
  EXPECT_NE(r.message.find("shoulder: expected a command in"), std::string::npos) << r.message;
  EXPECT_EQ(r.cycles, 0);
  // A gripper angle outside its limits is refused the same way.
  r = exec.Execute(To({0.1, 0.1, 0.1, 0.0}), model_.joint(Joint::kGripper).max_rad + 0.1);
  EXPECT_EQ(r.code, ExecutionCode::kLimitViolation);
  EXPECT_NE(r.message.find("gripper"), std::string::npos) << r.message;
  EXPECT_EQ(SyncWrites(), writes_before);
}

TEST_F(ExecutorTest, StopMidMotionHaltsWithinOneCycleAndHolds) {
  TrajectoryExecutor exec(model_, *io_, clock_, {});
  const motion::JointTrajectory t = To({1.0, 0.5, 1.2, 0.0}, 0.3);
  ASSERT_GT(t.points.size(), 40u);
  int cycle = 0;
  int writes_at_stop = -1;
  const ExecutionResult r = exec.Execute(t, 0.3, [&](const dynamixel::ArmFeedback&) {
    if (++cycle == 20) {
      exec.RequestStop(StopMode::kHoldPosition);
      writes_at_stop = SyncWrites();
    }
  });
  ASSERT_EQ(r.code, ExecutionCode::kStopped) << r.message;
  // No trajectory write after the request: the only write that follows is the hold itself.
  EXPECT_EQ(SyncWrites() - writes_at_stop, 1);
  EXPECT_LT(r.cycles, static_cast<int>(t.points.size()) / 2);
  // The goal registers now say "stay where you are", not the trajectory's end.
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const ArmJoints still = Present();
  EXPECT_NEAR(still[0], r.last_feedback.joints_rad[0], 0.02);
  EXPECT_LT(still[0], 0.9);
  EXPECT_EQ(TableValue(1, 24, 1), 1);  // torque stays on when holding
}

TEST_F(ExecutorTest, StopCanDisableTorque) {
  TrajectoryExecutor exec(model_, *io_, clock_, {});
  int cycle = 0;
  const ExecutionResult r = exec.Execute(To({0.8, 0.0, 0.5, 0.0}, 0.3), 0.3,
                                         [&](const dynamixel::ArmFeedback&) {
                                           if (++cycle == 5) exec.RequestStop(StopMode::kDisableTorque);
                                         });
  ASSERT_EQ(r.code, ExecutionCode::kStopped);
  for (int id = 1; id <= 7; ++id) EXPECT_EQ(TableValue(id, 24, 1), 0) << "servo " << id;
  // Sticky until cleared: the next motion does not start.
  EXPECT_EQ(exec.Execute(To({0.0, 0.0, 0.0, 0.0}), 0.3).code, ExecutionCode::kStopped);
}

TEST_F(ExecutorTest, AServoThatStopsAnsweringAbortsTheMotion) {
  TrajectoryExecutor exec(model_, *io_, clock_, {});
  int cycle = 0;
  const ExecutionResult r = exec.Execute(To({0.6, 0.3, 0.6, 0.0}, 0.3), 0.3,
                                         [&](const dynamixel::ArmFeedback&) {
                                           if (++cycle == 5) {
                                             ASSERT_TRUE(emulator_->SetConnected(4, false).ok());
                                           }
                                         });
  EXPECT_EQ(r.code, ExecutionCode::kServoLost) << r.message;
  EXPECT_NE(r.message.find("servo 4"), std::string::npos) << r.message;
  EXPECT_EQ(r.cycles, 5);
}

TEST_F(ExecutorTest, AnAlarmBitAbortsTheMotion) {
  TrajectoryExecutor exec(model_, *io_, clock_, {});
  int cycle = 0;
  const ExecutionResult r = exec.Execute(
      To({0.6, 0.3, 0.6, 0.0}, 0.3), 0.3, [&](const dynamixel::ArmFeedback&) {
        if (++cycle == 3) {
          ASSERT_TRUE(emulator_->SetAlarm(6, dynamixel::error_bit::kOverload).ok());
        }
      });
  EXPECT_EQ(r.code, ExecutionCode::kServoAlarm) << r.message;
  EXPECT_NE(r.message.find("servo 6"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("overload"), std::string::npos) << r.message;
}

TEST_F(ExecutorTest, AJointThatCannotFollowIsATrackingError) {
  // Something holds the base: a torque the motor cannot beat opposes turning clockwise.
  ASSERT_TRUE(emulator_
                  ->WithPlant(1, [](dynamixel::Plant& p) {
                    static_cast<dynamixel::FirstOrderPlant&>(p).SetExternalTorque(
                        [](double) { return 1.0; });
                  })
                  .ok());
  TrajectoryExecutor exec(model_, *io_, clock_, {});
  const ExecutionResult r = exec.Execute(To({-1.0, 0.0, 0.0, 0.0}), 0.3);
  EXPECT_EQ(r.code, ExecutionCode::kTrackingError) << r.message;
  EXPECT_NE(r.message.find("base_yaw lags its command"), std::string::npos) << r.message;
}

TEST_F(ExecutorTest, CloseGripperStopsOnLoadOrClosesFullyOnNothing) {
  TrajectoryExecutor exec(model_, *io_, clock_, {});
  const ArmJoints arm = Present();
  // Open first, then close on an object 40 ticks short of the closed limit's side of centre.
  GripperCloseResult open = exec.MoveGripper(arm, 0.8, 300, false);
  ASSERT_EQ(open.execution.code, ExecutionCode::kFinished) << open.execution.message;
  const auto& spec = model_.joint(Joint::kGripper).servos.front();
  const double contact_ticks = JointToTicksExact(model_.servo, spec, 0.3);
  PutObjectInGripper(contact_ticks);
  GripperCloseResult grip = exec.CloseGripper(arm);
  ASSERT_EQ(grip.execution.code, ExecutionCode::kFinished) << grip.execution.message;
  EXPECT_TRUE(grip.load_reached);
  EXPECT_LE(grip.load, -exec.options().gripper_load_threshold);
  EXPECT_LT(grip.gripper_rad, 0.3);
  EXPECT_GT(grip.gripper_rad, 0.3 - 25 * model_.servo.rad_per_tick());  // stalls ~20 ticks in
  // It holds just past where it stopped (gripper_squeeze_rad toward closed, so the motor keeps
  // pressing), not at the closed limit.
  EXPECT_NEAR(grip.hold_rad, grip.gripper_rad - exec.options().gripper_squeeze_rad, 1e-9);
  EXPECT_NEAR(TableValue(spec.id, 30, 2), JointToTicksExact(model_.servo, spec, grip.hold_rad), 2);
  EXPECT_GT(std::abs(TableValue(spec.id, 30, 2) -
                     JointToTicksExact(model_.servo, spec, model_.joint(Joint::kGripper).min_rad)),
            50);

  // Without the object the same close runs to the closed limit: a miss.
  ASSERT_TRUE(emulator_->WithPlant(spec.id, [](dynamixel::Plant& p) {
    static_cast<dynamixel::FirstOrderPlant&>(p).SetExternalTorque({});
  }).ok());
  ASSERT_EQ(exec.MoveGripper(arm, 0.8, 300, false).execution.code, ExecutionCode::kFinished);
  const GripperCloseResult miss = exec.CloseGripper(arm);
  ASSERT_EQ(miss.execution.code, ExecutionCode::kFinished) << miss.execution.message;
  EXPECT_FALSE(miss.load_reached);
  EXPECT_NEAR(miss.gripper_rad, model_.joint(Joint::kGripper).min_rad,
              exec.options().gripper_closed_tolerance_rad);
}

// Grip tuning's close: no threshold; it ends where the jaws stall on the object (holding there,
// not squeezing) or at the closed limit on nothing.
TEST_F(ExecutorTest, AMeasuringCloseStopsWhereTheJawsStallOrAtTheClosedLimit) {
  TrajectoryExecutor exec(model_, *io_, clock_, {});
  const ArmJoints arm = Present();
  const auto& spec = model_.joint(Joint::kGripper).servos.front();
  const double closed_rad = model_.joint(Joint::kGripper).min_rad;
  GripperMotion measure;
  measure.goal_rad = closed_rad;
  measure.moving_speed_units = exec.options().gripper_moving_speed_units;
  measure.stop_on_stall = true;
  ASSERT_EQ(exec.MoveGripper(arm, 0.8, 300, false).execution.code, ExecutionCode::kFinished);
  PutObjectInGripper(JointToTicksExact(model_.servo, spec, 0.3));
  const GripperCloseResult contact = exec.MoveGripperUntil(arm, measure);
  ASSERT_EQ(contact.execution.code, ExecutionCode::kFinished) << contact.execution.message;
  EXPECT_TRUE(contact.stalled);
  EXPECT_FALSE(contact.load_reached);
  EXPECT_LT(contact.gripper_rad, 0.3);
  EXPECT_GT(contact.gripper_rad, 0.3 - 25 * model_.servo.rad_per_tick());
  EXPECT_GT(contact.peak_load, 0);  // toward closed, whatever the servo's sign
  EXPECT_NEAR(contact.hold_rad, contact.gripper_rad, 1e-9);  // holds, does not press on
  EXPECT_NEAR(TableValue(spec.id, 30, 2), JointToTicksExact(model_.servo, spec, contact.hold_rad),
              2);

  ASSERT_TRUE(emulator_
                  ->WithPlant(spec.id,
                              [](dynamixel::Plant& p) {
                                static_cast<dynamixel::FirstOrderPlant&>(p).SetExternalTorque({});
                              })
                  .ok());
  ASSERT_EQ(exec.MoveGripper(arm, 0.8, 300, false).execution.code, ExecutionCode::kFinished);
  const GripperCloseResult air = exec.MoveGripperUntil(arm, measure);
  ASSERT_EQ(air.execution.code, ExecutionCode::kFinished) << air.execution.message;
  EXPECT_FALSE(air.stalled);
  EXPECT_NEAR(air.gripper_rad, closed_rad, exec.options().gripper_closed_tolerance_rad);
  EXPECT_LT(air.peak_load, contact.peak_load);
}

}  // namespace
}  // namespace armplan::grab
