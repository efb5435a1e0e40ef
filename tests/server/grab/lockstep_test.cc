// The executor and the state machine on a ManualClock with simulated servos: what the twin's
// lockstep campaign relies on. Deterministic (same run, same numbers), and Stop lands on an exact
// cycle.
#include <gtest/gtest.h>

#include "planner/model/arm_config.h"
#include "planner/motion/time_parameterization.h"
#include "server/grab/executor.h"
#include "server/grab/grab_controller.h"
#include "tests/server/grab/lockstep_arm.h"

namespace armplan::grab {
namespace {

ArmModel LoadModel() {
  StatusOr<ArmModel> m = LoadArmModel(ARMPLAN_SOURCE_DIR "/config/crustcrawler_ax18a.yaml");
  EXPECT_TRUE(m.ok()) << m.status().ToString();
  return *m;
}

motion::JointTrajectory Trajectory(const ArmModel& model, const ArmJoints& from,
                                   const ArmJoints& to) {
  StatusOr<motion::JointTrajectory> t =
      motion::TimeParameterize({from, to}, motion::LimitsFromModel(model, 0.5, 0.5), 0.02);
  EXPECT_TRUE(t.ok());
  return *t;
}

ArmJoints Present(ServoIo& io) {
  StatusOr<dynamixel::ArmFeedback> fb = io.ReadFeedback();
  EXPECT_TRUE(fb.ok());
  return {fb->joints_rad[0], fb->joints_rad[1], fb->joints_rad[2], fb->joints_rad[3]};
}

TEST(LockstepExecutorTest, StopLandsOnTheNextCycleAndTheClockSaysSo) {
  const ArmModel model = LoadModel();
  ManualClock clock;
  testing::LockstepArm arm(model, clock);
  ASSERT_TRUE(arm.SetTorqueEnabled(true).ok());
  TrajectoryExecutor exec(model, arm, clock, {});
  const motion::JointTrajectory t = Trajectory(model, {0, 0, 0, 0}, {1.0, 0.4, 1.0, 0.0});
  ASSERT_GT(t.points.size(), 30u);
  for (int stop_at : {1, 7, 23}) {
    exec.ClearStop();
    // Back to the start first (not timed).
    ASSERT_EQ(exec.Execute(Trajectory(model, Present(arm), {0, 0, 0, 0}), 0.3).code,
              ExecutionCode::kFinished);
    const int writes_before = arm.writes();
    const double t0_s = clock.NowS();
    int cycle = 0;
    double stop_time_s = 0;
    const ExecutionResult r = exec.Execute(t, 0.3, [&](const dynamixel::ArmFeedback&) {
      if (++cycle == stop_at) {
        exec.RequestStop(StopMode::kHoldPosition);
        stop_time_s = clock.NowS();
      }
    });
    ASSERT_EQ(r.code, ExecutionCode::kStopped) << r.message;
    // The pre-read is on_cycle's first call, so `stop_at` calls = stop_at - 1 trajectory writes.
    EXPECT_EQ(r.cycles, stop_at - 1);
    EXPECT_EQ(arm.writes() - writes_before, stop_at);  // ... plus the hold
    // And it came within one stop-poll slice of the request, well inside a control period.
    EXPECT_LE(clock.NowS() - stop_time_s, exec.options().stop_poll_period_s + 1e-9) << stop_at;
    EXPECT_LT(exec.options().stop_poll_period_s, exec.options().control_period_s);
    EXPECT_GE(clock.NowS(), t0_s);
  }
}

TEST(LockstepExecutorTest, TheSameRunGivesTheSameNumbers) {
  const ArmModel model = LoadModel();
  std::vector<double> finals;
  for (int run = 0; run < 2; ++run) {
    ManualClock clock;
    testing::LockstepArm arm(model, clock);
    ASSERT_TRUE(arm.SetTorqueEnabled(true).ok());
    TrajectoryExecutor exec(model, arm, clock, {});
    std::vector<double> trace;
    const ExecutionResult r = exec.Execute(Trajectory(model, {0, 0, 0, 0}, {-0.7, 0.5, 0.8, 1.0}), 0.2,
                                           [&](const dynamixel::ArmFeedback& fb) {
                                             trace.push_back(fb.joints_rad[0]);
                                           });
    ASSERT_EQ(r.code, ExecutionCode::kFinished) << r.message;
    finals.push_back(clock.NowS());
    finals.insert(finals.end(), trace.begin(), trace.end());
  }
  ASSERT_EQ(finals.size() % 2, 0u);
  const std::size_t half = finals.size() / 2;
  for (std::size_t i = 0; i < half; ++i) EXPECT_EQ(finals[i], finals[half + i]) << i;
}

class LockstepGrabTest : public ::testing::Test {
 protected:
  void SetUp() override {
    model_ = LoadModel();
    arm_ = std::make_unique<testing::LockstepArm>(model_, clock_);
    perception::PlanarScene scene;
    scene.cylinders.push_back({0.35, 0.05, 0.015});  // LIDAR frame: (0.25, 0.05) from the arm
    scene.walls.push_back({2.0, -3.0, 2.0, 3.0});
    scans_ = std::make_unique<testing::CastScanSource>(scene, clock_);
    StatusOr<std::unique_ptr<GrabController>> c =
        GrabController::Create(model_, *arm_, scans_.get(), clock_, {});
    ASSERT_TRUE(c.ok()) << c.status().ToString();
    controller_ = std::move(*c);
    controller_->SetLogger([](const std::string&) {});
  }
  void Object() {
    const double contact = JointToTicksExact(model_.servo, model_.joint(Joint::kGripper).servos.front(),
                                             model_.GripperAngleFromJawOpening(0.03));
    arm_->plant(7).SetExternalTorque([=](double ticks) {
      return ticks < contact ? std::min(1.0, 0.05 * (contact - ticks)) : 0.0;
    });
  }
  ArmModel model_;
  ManualClock clock_;
  std::unique_ptr<testing::LockstepArm> arm_;
  std::unique_ptr<testing::CastScanSource> scans_;
  std::unique_ptr<GrabController> controller_;
};

TEST_F(LockstepGrabTest, AWholeGrabRunsOnSimulatedTime) {
  Object();
  StatusOr<GrabResult> home = controller_->Home({});
  ASSERT_TRUE(home.ok()) << home.status().ToString();
  std::vector<std::string> conditions;
  StatusOr<GrabResult> r = controller_->Grab(GrabRequest::Nearest(Eigen::Vector3d(0.2, -0.1, 0)),
                                             [&](const GrabEvent& e) { conditions.push_back(e.condition); });
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  // The ray-cast scene has no physics: the cylinder stays where it was picked, and the looks
  // after the release say so (the twin's campaign and test_grab_sim.py cover the placed case).
  EXPECT_EQ(r->outcome, GrabOutcome::kDropped) << r->message;
  const std::vector<std::string> expected = {
      "grab_accepted", "at_grasp_pose",         "load_threshold_reached", "lifted",
      "at_place_position", "released", "placed_object_missing", "at_neutral"};
  EXPECT_EQ(conditions, expected);
  // Simulated time passed as the motions took it; the servos moved only in the clock's steps.
  EXPECT_GT(arm_->simulated_s(), 2.0);
  EXPECT_NEAR(arm_->simulated_s(), clock_.NowS(), 1e-6);
}

TEST_F(LockstepGrabTest, AServoLostMidGrabFaultsAndTheOthersHold) {
  Object();
  ASSERT_TRUE(controller_->Home({}).ok());
  int events = 0;
  StatusOr<GrabResult> r = controller_->Grab(GrabRequest::Nearest(), [&](const GrabEvent&) {
    if (++events == 2) arm_->Silence(5);  // at GRIP: the elbow's second servo goes quiet
  });
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->outcome, GrabOutcome::kFaulted);
  EXPECT_NE(r->message.find("servo_not_answering"), std::string::npos) << r->message;
  EXPECT_NE(r->message.find("servo 5"), std::string::npos) << r->message;
  EXPECT_EQ(controller_->Snapshot().state, GrabState::kFault);
}

}  // namespace
}  // namespace armplan::grab
