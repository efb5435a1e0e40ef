// One grab end to end against the twin, every device through its real driver: scans through
// UrgDriver over the pty Hokuyo emulator, perception finds the cylinder, the four-vector IK
// gives a level grasp, ArmServos drives the servos over the pty bus, and the twin's ground truth
// says whether the cylinder was grasped and lifted without being pushed or tipped. Lockstep for
// the arm (the test advances simulated time between bus transactions); the LIDAR emulator scans
// on its own clock, which is harmless while the scene stands still.
#include <gtest/gtest.h>
#include <unistd.h>

#include "drivers/hokuyo/urg_driver.h"
#include "planner/perception/target_detector.h"
#include "tests/drivers/twin/twin_fixture.h"

namespace armplan::twin {
namespace {

class TwinPipelineTest : public testing::TwinBus {};

TEST_F(TwinPipelineTest, ScanDetectSolveApproachGraspLift) {
  const ArmModel model = armplan::testing::ReferenceModel();
  Start(model, model, testing::OneCylinderScene());
  // Park the arm out of the scan plane: at neutral the upper arm shadows straight ahead.
  JointVector park = model.neutral_rad;
  park[0] = 1.2;
  park[1] = 0.9;
  park[2] = std::numbers::pi / 2 - 0.9;
  ASSERT_TRUE(twin_->ResetJoints(park).ok());
  Hold(park, 100);
  StepAndRead(0.5);

  // Perception through the real LIDAR driver, five scans averaged.
  char dir[] = "/tmp/armplan_twin_pipe_XXXXXX";
  ASSERT_NE(::mkdtemp(dir), nullptr);
  const std::string link = std::string(dir) + "/lidar";
  auto emu = hokuyo::Emulator::Start({.link_path = link, .sensor = {}},
                                     std::make_unique<TwinRangeSource>(twin_));
  ASSERT_TRUE(emu.ok()) << emu.status().ToString();
  hokuyo::DriverOptions opt;
  opt.port_path = link;
  hokuyo::UrgDriver lidar(opt);
  ASSERT_TRUE(lidar.Connect().ok());
  const perception::TargetDetector detector(model);
  Eigen::Vector2d target = Eigen::Vector2d::Zero();
  constexpr int kScans = 5;
  for (int i = 0; i < kScans; ++i) {
    StatusOr<perception::LaserScan> scan = lidar.GrabScan();
    ASSERT_TRUE(scan.ok()) << scan.status().ToString();
    StatusOr<perception::Detection> d = detector.DetectFit(*scan);
    ASSERT_TRUE(d.ok()) << d.status().ToString();
    ASSERT_NE(d->chosen(), nullptr) << "no graspable target";
    target += d->chosen()->center_arm_m / kScans;
  }
  (*emu)->Stop();
  ::rmdir(dir);
  const Eigen::Vector2d truth = twin_->Objects()[0].position_m.head<2>();
  EXPECT_LT((target - truth).norm(), 0.006) << "perception error";

  // Retract, turn to the target, then a level radial approach in 1 cm steps.
  const double open_m = 0.08;
  const double heading = std::atan2(target.y(), target.x());
  const Eigen::Vector2d unit(std::cos(heading), std::sin(heading));
  auto level_at = [&](double r_m) {
    const Eigen::Vector2d p = unit * r_m;
    return testing::LevelPose(model, p.x(), open_m, p.y());
  };
  auto go = [&](const JointVector& q, double seconds) {
    SetGoals(q);
    for (double t = 0; t < seconds; t += 0.02) StepAndRead(0.02);
  };
  JointVector q = model.neutral_rad;
  q[0] = park[0];
  go(q, 1.0);
  q[0] = heading;
  go(q, 1.5);
  const double r_target = target.norm();
  for (double r = r_target - 0.09; r < r_target; r += 0.01) go(level_at(r), 0.15);
  q = level_at(r_target);
  go(q, 0.5);
  std::vector<TwinEvent> events = twin_->DrainEvents();
  for (const TwinEvent& e : events) {
    EXPECT_NE(e.kind, EventKind::kPushed) << e.detail;
    EXPECT_NE(e.kind, EventKind::kTipped) << e.detail;
    EXPECT_NE(e.kind, EventKind::kCollision) << e.detail;
  }
  const double z_rest_m = twin_->Objects()[0].position_m.z();

  // Grip as the executor's load-limited close does, in lockstep: command the close and read the
  // gripper's load through the bus until it passes the shipped threshold
  // (config/dynamixel_bus.yaml, grab.executor.gripper_load_threshold).
  constexpr int kGripperLoadThreshold = 300;
  q[4] = model.GripperAngleFromJawOpening(0.03);
  SetGoals(q);
  int load = 0;
  for (int i = 0; i < 100 && std::abs(load) < kGripperLoadThreshold; ++i) {
    load = Servo(StepAndRead(0.01), 7).load;
  }
  EXPECT_GE(std::abs(load), kGripperLoadThreshold);
  go(q, 0.5);
  EXPECT_TRUE(twin_->Objects()[0].grasped);

  // Level lift.
  q[1] -= 0.35;
  q[2] += 0.35;
  ASSERT_TRUE(arm_->SetMovingSpeed(40).ok());
  go(q, 2.0);
  const ObjectState c = twin_->Objects()[0];
  EXPECT_TRUE(c.grasped);
  EXPECT_GT(c.position_m.z() - z_rest_m, 0.015);
  EXPECT_LT(c.tilt_rad, 0.15);
  events = twin_->DrainEvents();
  for (const TwinEvent& e : events) {
    EXPECT_NE(e.kind, EventKind::kDropped) << e.detail;
    EXPECT_NE(e.kind, EventKind::kTipped) << e.detail;
  }
}

}  // namespace
}  // namespace armplan::twin
