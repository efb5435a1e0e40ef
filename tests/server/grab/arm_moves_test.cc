// The controller's moves against the emulated AX-18A bus on a real pty, in real time: Home first,
// a joint goal reached, a refused trajectory that sends not one write, Stop preempting a long
// trajectory, and a servo lost mid-move ending in FAULT with a hold (no LIDAR: the scene is the
// request's alone).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <mutex>
#include <thread>
#include <vector>

#include "server/grab/grab_controller.h"
#include "tests/server/grab/arm_on_pty.h"

namespace armplan::grab {
namespace {

MoveToJointsRequest ToJoints(const ArmJoints& q) {
  MoveToJointsRequest r;
  r.joints_rad = q;
  return r;
}

ExecuteTrajectoryRequest Execute(const motion::JointTrajectory& t,
                                 const collision::Scene& scene = {}) {
  ExecuteTrajectoryRequest r;
  r.trajectory = t;
  r.scene = scene;
  return r;
}

class ArmMovesTest : public testing::ArmOnPty {
 protected:
  void SetUp() override {
    ArmOnPty::SetUp();
    GrabOptions o;
    // The emulator runs in real time on a shared machine (as grab_controller_test says).
    o.executor.max_tracking_error_rad = 0.8;
    o.executor.settle_timeout_s = 3.0;
    StatusOr<std::unique_ptr<GrabController>> c =
        GrabController::Create(model_, *io_, /*scans=*/nullptr, clock_, o);
    ASSERT_TRUE(c.ok()) << c.status().ToString();
    controller_ = std::move(*c);
    controller_->SetLogger([](const std::string&) {});
  }
  void HomeArm() {
    StatusOr<GrabResult> home = controller_->Home({});
    ASSERT_TRUE(home.ok()) << home.status().ToString();
    ASSERT_EQ(home->outcome, GrabOutcome::kSucceeded) << home->message;
  }
  ArmJoints Measured() {
    const ArmSnapshot s = controller_->Snapshot();
    EXPECT_TRUE(s.has_feedback);
    const JointVector& q = s.feedback.joints_rad;
    return {q[0], q[1], q[2], q[3]};
  }
  // A slow swing of the base from where the arm is to yaw_rad.
  motion::JointTrajectory Swing(double yaw_rad, double scaling) {
    ArmJoints goal = Measured();
    goal[0] = yaw_rad;
    StatusOr<motion::JointTrajectory> t = motion::TimeParameterize(
        {Measured(), goal}, motion::LimitsFromModel(model_, scaling, scaling), 0.02);
    EXPECT_TRUE(t.ok());
    return t.ok() ? *t : motion::JointTrajectory{};
  }
  struct Recorder {
    std::mutex mutex;
    std::vector<MoveEvent> events;
    MoveSink Sink() {
      return [this](const MoveEvent& e) {
        std::lock_guard<std::mutex> lock(mutex);
        events.push_back(e);
        events.back().trajectory = nullptr;  // points into the move's stack
      };
    }
  };

  SteadyClock clock_;
  std::unique_ptr<GrabController> controller_;
};

TEST_F(ArmMovesTest, NeedsHomeThenReachesAJointGoal) {
  StatusOr<MoveResult> early = controller_->MoveToJoints(ToJoints({0.5, 0, 1.4, 0}), {});
  ASSERT_FALSE(early.ok());
  EXPECT_EQ(early.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(early.status().message().find("not homed"), std::string::npos);
  HomeArm();
  Recorder rec;
  const ArmJoints goal{0.5, 0.2, 1.3, 0.3};
  StatusOr<MoveResult> r = controller_->MoveToJoints(ToJoints(goal), rec.Sink());
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->outcome, MoveOutcome::kSucceeded) << r->message;
  ASSERT_GE(rec.events.size(), 3u);
  EXPECT_EQ(rec.events.front().phase, MovePhase::kAccepted);
  EXPECT_EQ(rec.events.back().phase, MovePhase::kDone);
  EXPECT_TRUE(rec.events.back().final);
  const ArmJoints q = Measured();
  for (std::size_t i = 0; i < kNumArmJoints; ++i) EXPECT_NEAR(q[i], goal[i], 0.06) << i;
  EXPECT_TRUE(controller_->Snapshot().homed);  // a finished move keeps it
}

TEST_F(ArmMovesTest, ARefusedTrajectorySendsNothing) {
  HomeArm();
  motion::JointTrajectory t = Swing(1.0, 0.5);
  for (motion::TrajectoryPoint& p : t.points) p.positions_rad[1] += 0.2;  // not where the arm is
  const int writes = SyncWrites();
  StatusOr<MoveResult> r = controller_->ExecuteTrajectory(Execute(t), {});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(r.status().message().find("START_MISMATCH"), std::string::npos)
      << r.status().message();
  // Through an obstacle of the request's scene: refused as well.
  collision::Scene scene;
  const ArmJoints q = Measured();
  kinematics::ArmKinematics kin(model_);
  const Eigen::Vector3d p = kin.GripperCenter(q, model_.GripperReachFromJawOpening(0.05));
  const double reach = std::hypot(p.x(), p.y());
  scene.cylinders.push_back({"post", reach * std::cos(0.5), reach * std::sin(0.5), -0.2, 0.5,
                             0.02, 0});
  r = controller_->ExecuteTrajectory(Execute(Swing(1.0, 0.5), scene), {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("post"), std::string::npos) << r.status().message();
  EXPECT_EQ(SyncWrites(), writes);  // not one goal left for the servos
}

TEST_F(ArmMovesTest, StopPreemptsALongTrajectory) {
  HomeArm();
  const motion::JointTrajectory slow = Swing(1.2, 0.1);
  ASSERT_GT(slow.duration_s, 2.0);
  // Stopped once the move is under way (a tenth of it), not at a wall-clock time: a stop 0.5 s
  // after a thread started could land before the move begins on a loaded machine (TSan), and
  // the move would then run to its end.
  std::thread stopper;
  Recorder rec;
  const MoveSink record = rec.Sink();
  StatusOr<MoveResult> r =
      controller_->ExecuteTrajectory(Execute(slow), [&](const MoveEvent& e) {
        record(e);
        if (e.fraction_done > 0.1 && !stopper.joinable()) {
          stopper = std::thread(
              [this] { EXPECT_TRUE(controller_->Stop(StopMode::kHoldPosition).ok()); });
        }
      });
  ASSERT_TRUE(stopper.joinable()) << "the move never got a tenth of the way";
  stopper.join();
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->outcome, MoveOutcome::kStopped) << r->message;
  EXPECT_LT(rec.events.back().fraction_done, 0.6);
  EXPECT_LT(Measured()[0], 0.9);
  EXPECT_FALSE(controller_->Snapshot().homed);
}

TEST_F(ArmMovesTest, AServoLostMidMoveFaultsAndHolds) {
  HomeArm();
  // Cut once the move is under way (as above: not at a wall-clock time).
  std::thread cutter;
  StatusOr<MoveResult> r =
      controller_->ExecuteTrajectory(Execute(Swing(1.2, 0.2)), [&](const MoveEvent& e) {
        if (e.fraction_done > 0.1 && !cutter.joinable()) {
          cutter = std::thread([this] { EXPECT_TRUE(emulator_->SetConnected(4, false).ok()); });
        }
      });
  ASSERT_TRUE(cutter.joinable()) << "the move never got a tenth of the way";
  cutter.join();
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->outcome, MoveOutcome::kFaulted) << r->message;
  EXPECT_NE(r->message.find("servo 4"), std::string::npos) << r->message;
  // The servos still listening hold: the base comes to rest on its hold goal (the last good
  // read, taken before the failed read's retries while the base still moved).
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_NEAR(TableValue(1, 30, 2), TableValue(1, 36, 2), 3);
  const ArmSnapshot s = controller_->Snapshot();
  EXPECT_EQ(s.state, GrabState::kFault);
  EXPECT_FALSE(s.homed);
  ASSERT_TRUE(emulator_->SetConnected(4, true).ok());
  StatusOr<MoveResult> again = controller_->MoveToJoints(ToJoints({0, 0, 1.5, 0}), {});
  ASSERT_FALSE(again.ok());
  EXPECT_EQ(again.status().code(), StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace armplan::grab
