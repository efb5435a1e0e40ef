// The seed's failure modes, reproduced in the twin, and the grasp that avoids them (seed §4).
// These drive the joints through the servo commands directly (Twin::CommandJoints, lockstep):
// the bus is proved in twin_servo_test.cc; here the physics of the grab is the subject.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "planner/model/servo_map.h"
#include "tests/drivers/twin/twin_fixture.h"

namespace armplan::twin {
namespace {

using testing::kCylinderAxisM;
using testing::kUprightRollRad;

constexpr int kApproachSpeed = 60;  // 6.7 rpm: a careful approach

std::unique_ptr<Twin> MakeTwin(const ArmModel& model) {
  StatusOr<std::unique_ptr<Twin>> t = Twin::Create(model, testing::OneCylinderScene());
  EXPECT_TRUE(t.ok()) << t.status().ToString();
  return t.ok() ? std::move(*t) : nullptr;
}

// Commands q and gives the servos time to get there (moving speed limited).
void MoveTo(Twin& twin, const JointVector& q, double seconds, int speed = kApproachSpeed) {
  ASSERT_TRUE(twin.CommandJoints(q, speed, 1023).ok());
  twin.Step(seconds);
}

bool Has(const std::vector<TwinEvent>& events, EventKind kind) {
  for (const TwinEvent& e : events) {
    if (e.kind == kind && e.object == "cylinder0") return true;
  }
  return false;
}

std::string Describe(const std::vector<TwinEvent>& events) {
  std::string s;
  for (const TwinEvent& e : events) {
    s += std::to_string(e.time_s) + " " + EventKindName(e.kind) + " " + e.object + " " + e.detail +
         "\n";
  }
  return s;
}

// Position-only (three-vector) IK along a horizontal line at height z: the seed's first
// model. It reaches the point but leaves the gripper tilted.
JointVector ThreeVectorPose(const ArmModel& model, double r_m, double z_m, double jaw_m) {
  const kinematics::ArmKinematics kin(model);
  kinematics::IkResult ik = kin.SolveThreeVector(
      {r_m, 0, z_m},
      {.jaw_opening_m = jaw_m, .wrist_roll_rad = kUprightRollRad, .allow_back = false});
  EXPECT_TRUE(ik.ok()) << ik.Message();
  if (!ik.ok()) return model.neutral_rad;
  const ArmJoints& a = ik.solutions()[0].joints_rad;
  return {a[0], a[1], a[2], a[3], model.GripperAngleFromJawOpening(jaw_m)};
}

TEST(TwinEvents, ATiltedApproachPushesTheCylinderOver) {
  const ArmModel model = armplan::testing::ReferenceModel();
  std::unique_ptr<Twin> twin = MakeTwin(model);
  ASSERT_NE(twin, nullptr);
  const double jaw_m = 0.08, z_m = 0.25;  // high on the 0.45 m cylinder, above its centre
  JointVector q = ThreeVectorPose(model, 0.16, z_m, jaw_m);
  ASSERT_TRUE(twin->ResetJoints(q).ok());
  // The straight-line approach to the axis and on through it, as a planner that believes the
  // jaws will straddle the cylinder would command.
  for (double r = 0.16; r <= kCylinderAxisM + 0.05 + 1e-9; r += 0.01) {
    q = ThreeVectorPose(model, r, z_m, jaw_m);
    MoveTo(*twin, q, 0.15);
  }
  const double tilt = kinematics::ArmKinematics::GripperTilt({q[0], q[1], q[2], q[3]});
  EXPECT_GT(std::abs(tilt), 0.4) << "the approach should be tilted, not level";
  twin->Step(2.0);  // let it fall
  const std::vector<TwinEvent> events = twin->DrainEvents();
  EXPECT_TRUE(Has(events, EventKind::kPushed)) << Describe(events);
  EXPECT_TRUE(Has(events, EventKind::kTipped)) << Describe(events);
  const ObjectState c = twin->Objects()[0];
  EXPECT_TRUE(c.tipped);
  EXPECT_GT(c.tilt_rad, 1.0) << "a tipped cylinder lies on the ground";
}

TEST(TwinEvents, ALevelCentredGraspHoldsTheCylinderThroughALift) {
  const ArmModel model = armplan::testing::ReferenceModel();
  std::unique_ptr<Twin> twin = MakeTwin(model);
  ASSERT_NE(twin, nullptr);
  const double open_m = 0.08;
  // Level (four-vector) approach along the cylinder's axis line, jaws straddling it.
  JointVector q = testing::LevelPose(model, 0.16, open_m);
  ASSERT_TRUE(twin->ResetJoints(q).ok());
  for (double r = 0.16; r <= kCylinderAxisM + 1e-9; r += 0.01) {
    q = testing::LevelPose(model, r, open_m);
    MoveTo(*twin, q, 0.15);
  }
  twin->Step(0.3);
  std::vector<TwinEvent> events = twin->DrainEvents();
  EXPECT_FALSE(Has(events, EventKind::kPushed)) << Describe(events);
  EXPECT_FALSE(Has(events, EventKind::kCollision)) << Describe(events);
  // The open paddles may brush the cylinder's sides as they straddle it (the fingers swing on
  // circles about pivots only 12 mm off the axis), but they must not move it.
  std::vector<TwinEvent> all = events;
  const double z_rest_m = twin->Objects()[0].position_m.z();

  // Close well past the diameter: the paddles stop on the cylinder and squeeze it.
  q[4] = model.GripperAngleFromJawOpening(0.03);
  MoveTo(*twin, q, 1.0, 100);
  EXPECT_TRUE(twin->Objects()[0].grasped);
  // Lift: lean the shoulder back and keep the gripper level (elbow = pi/2 - shoulder).
  const double lift_rad = 0.35;
  q[1] -= lift_rad;
  q[2] += lift_rad;
  MoveTo(*twin, q, 1.5, 40);
  twin->Step(1.0);  // hold it up
  events = twin->DrainEvents();
  all.insert(all.end(), events.begin(), events.end());
  const ObjectState c = twin->Objects()[0];
  EXPECT_TRUE(Has(all, EventKind::kGrasped)) << Describe(all);
  // Held through the lift and the hold: the fingers' resting contacts flicker step by step,
  // which is neither a drop nor a release.
  EXPECT_FALSE(Has(events, EventKind::kDropped)) << Describe(events);
  EXPECT_FALSE(Has(events, EventKind::kReleased)) << Describe(events);
  EXPECT_FALSE(Has(events, EventKind::kTipped)) << Describe(events);
  EXPECT_TRUE(c.grasped);
  EXPECT_GT(c.position_m.z() - z_rest_m, 0.015) << "the cylinder should be off the ground";
  EXPECT_LT(c.tilt_rad, 0.15);

  // Opening the jaws in the air drops it.
  q[4] = model.GripperAngleFromJawOpening(open_m);
  MoveTo(*twin, q, 0.5, 0);
  events = twin->DrainEvents();
  EXPECT_TRUE(Has(events, EventKind::kDropped)) << Describe(events);
}

TEST(TwinEvents, AnOffCentreApproachNudgesTheCylinderWithAFinger) {
  const ArmModel model = armplan::testing::ReferenceModel();
  std::unique_ptr<Twin> twin = MakeTwin(model);
  ASSERT_NE(twin, nullptr);
  // Level, but aimed 30 mm to the side (a stale target): one paddle runs into the cylinder.
  const double open_m = 0.08, side_m = 0.03;
  JointVector q = testing::LevelPose(model, 0.16, open_m, side_m);
  ASSERT_TRUE(twin->ResetJoints(q).ok());
  for (double r = 0.16; r <= kCylinderAxisM + 1e-9; r += 0.01) {
    q = testing::LevelPose(model, r, open_m, side_m);
    MoveTo(*twin, q, 0.15);
  }
  twin->Step(0.5);
  const std::vector<TwinEvent> events = twin->DrainEvents();
  EXPECT_TRUE(Has(events, EventKind::kPushed)) << Describe(events);
  EXPECT_FALSE(twin->Objects()[0].grasped);
}

TEST(TwinEvents, ACarriedCylindersOwnMotionIsNoPushButTheArmsIs) {
  const ArmModel model = armplan::testing::ReferenceModel();
  // 0.25 m in front of the arm, carried sideways at 5 mm/s; the arm swung away from it.
  StatusOr<std::unique_ptr<Twin>> t = Twin::Create(
      model, testing::Scene("cylinders:\n  - {x_m: 0.35, y_m: 0.0, radius_m: 0.03, "
                            "velocity_m_per_s: [0.0, 0.005]}\n"));
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  Twin& twin = **t;
  JointVector away = model.neutral_rad;
  away[0] = -1.2;
  MoveTo(twin, away, 6.0, 200);  // 30 mm carried
  std::vector<TwinEvent> events = twin.DrainEvents();
  EXPECT_FALSE(Has(events, EventKind::kPushed)) << Describe(events);
  EXPECT_GT(twin.Objects()[0].position_m.y(), 0.025);
  // Swung through it at its height: the arm's push is one.
  JointVector through = testing::LevelPose(model, kCylinderAxisM, 0.02, -0.15);
  ASSERT_TRUE(twin.ResetJoints(through).ok());
  for (double y = -0.15; y <= 0.12; y += 0.01) {
    MoveTo(twin, testing::LevelPose(model, kCylinderAxisM, 0.02, y), 0.1, 300);
  }
  twin.Step(1.0);
  events = twin.DrainEvents();
  EXPECT_TRUE(Has(events, EventKind::kPushed) || Has(events, EventKind::kTipped))
      << Describe(events);
}

TEST(TwinEvents, DrivingIntoTheGroundIsACollision) {
  const ArmModel model = armplan::testing::ReferenceModel();
  std::unique_ptr<Twin> twin = MakeTwin(model);
  ASSERT_NE(twin, nullptr);
  JointVector q = model.neutral_rad;
  q[0] = -1.2;  // away from the cylinder
  q[1] = 1.7;   // lean far forward and down
  q[2] = 0.3;
  MoveTo(*twin, q, 2.0, 200);
  const std::vector<TwinEvent> events = twin->DrainEvents();
  bool ground = false;
  for (const TwinEvent& e : events) {
    ground |= e.kind == EventKind::kCollision && e.detail.find("ground") != std::string::npos;
  }
  EXPECT_TRUE(ground) << Describe(events);
}

TEST(TwinEvents, AGoalOutsideTheJointLimitsIsCountedOnceAsAnUnsafeCommand) {
  const ArmModel model = armplan::testing::ReferenceModel();
  std::unique_ptr<Twin> twin = MakeTwin(model);
  ASSERT_NE(twin, nullptr);
  const ServoSpec& elbow = model.joints[2].servos[0];
  dynamixel::PlantCommand c;
  c.torque_enabled = true;
  auto goal_ticks = [&](double q_rad) {
    return static_cast<int>(std::lround(JointToTicksExact(model.servo, elbow, q_rad)));
  };
  c.goal_position_ticks = goal_ticks(model.joints[2].max_rad);  // at the limit: allowed
  ASSERT_TRUE(twin->SetServoCommand(elbow.id, c).ok());
  EXPECT_EQ(twin->unsafe_commands(), 0u);
  c.goal_position_ticks = goal_ticks(model.joints[2].max_rad + 0.05);
  for (int tick = 0; tick < 5; ++tick) {  // the emulator passes the same table every tick
    ASSERT_TRUE(twin->SetServoCommand(elbow.id, c).ok());
  }
  EXPECT_EQ(twin->unsafe_commands(), 1u);
  c.torque_enabled = false;  // limp: a goal moves nothing
  c.goal_position_ticks = goal_ticks(model.joints[2].min_rad - 0.1);
  ASSERT_TRUE(twin->SetServoCommand(elbow.id, c).ok());
  EXPECT_EQ(twin->unsafe_commands(), 1u);
  c.torque_enabled = true;  // torque on with that goal: the arm would go there
  ASSERT_TRUE(twin->SetServoCommand(elbow.id, c).ok());
  EXPECT_EQ(twin->unsafe_commands(), 2u);
  std::vector<TwinEvent> unsafe;
  for (const TwinEvent& e : twin->DrainEvents()) {
    if (e.kind == EventKind::kUnsafeCommand) unsafe.push_back(e);
  }
  ASSERT_EQ(unsafe.size(), 2u);
  EXPECT_EQ(unsafe[0].object, "elbow");
  EXPECT_NE(unsafe[0].detail.find("servo " + std::to_string(elbow.id)), std::string::npos)
      << unsafe[0].detail;
}

}  // namespace
}  // namespace armplan::twin
