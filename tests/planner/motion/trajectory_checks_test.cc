// Trajectory checks before execution: the planner's own trajectories pass at scaling 1 (an
// independent producer), and each kind of bad trajectory is refused with its code, point and
// numbers: malformed, start away from the arm, position / velocity / acceleration limits, and a
// segment through an obstacle of the current scene (found by the dense check, not at a point).
#include "planner/motion/trajectory_checks.h"

#include <gtest/gtest.h>

#include <cmath>

#include "planner/motion/motion_planner.h"
#include "tests/planner/motion/scenes.h"
#include "tests/planner/test_model.h"

namespace armplan {
namespace {

using motion::CheckTrajectory;
using motion::JointTrajectory;
using motion::TrajectoryCheckCode;

ArmJoints LevelAt(const ArmModel& m, double reach_m, double yaw_rad, double jaw_m) {
  kinematics::ArmKinematics kin(m);
  const kinematics::IkResult ik = kin.SolveFourVector(
      {reach_m * std::cos(yaw_rad), reach_m * std::sin(yaw_rad)}, {.jaw_opening_m = jaw_m});
  EXPECT_TRUE(ik.ok()) << ik.Message();
  return ik.ok() ? ik.solutions().front().joints_rad : ArmJoints{};
}

JointTrajectory Timed(const ArmModel& m, const std::vector<ArmJoints>& path, double scaling) {
  StatusOr<JointTrajectory> t =
      motion::TimeParameterize(path, motion::LimitsFromModel(m, scaling, scaling), 0.02);
  EXPECT_TRUE(t.ok()) << t.status().ToString();
  return t.ok() ? *t : JointTrajectory{};
}

class TrajectoryChecksTest : public ::testing::Test {
 protected:
  void SetUp() override {
    model_ = testing::ReferenceModel();
    StatusOr<collision::CollisionWorld> w = collision::CollisionWorld::Create(model_);
    ASSERT_TRUE(w.ok()) << w.status().ToString();
    world_.emplace(std::move(*w));
    ASSERT_TRUE(world_->SetScene({}, kJaw).ok());
    start_ = LevelAt(model_, 0.25, -0.8, kJaw);
    goal_ = LevelAt(model_, 0.25, 0.8, kJaw);
    swing_ = Timed(model_, {start_, goal_}, 1.0);
  }
  static constexpr double kJaw = 0.06;
  ArmModel model_;
  std::optional<collision::CollisionWorld> world_;
  ArmJoints start_{}, goal_{};
  JointTrajectory swing_;
};

TEST_F(TrajectoryChecksTest, PlannedTrajectoriesPassInTheirOwnScene) {
  StatusOr<std::unique_ptr<motion::MotionPlanner>> planner = motion::MotionPlanner::Create(model_);
  ASSERT_TRUE(planner.ok());
  testing::ProblemGenerator gen(planner->get(), 17);
  int planned = 0;
  for (const char* family : {"empty", "one_target", "cluttered"}) {
    for (int i = 0; i < 8; ++i) {
      motion::PlanRequest req = gen.Make(family).request;
      req.seed = 100 + i;
      const motion::PlanResult r = (*planner)->Plan(req);
      if (r.code != motion::PlanCode::kSuccess) continue;
      ++planned;
      ASSERT_TRUE(world_->SetScene(req.scene, req.jaw_opening_m).ok());
      const motion::TrajectoryCheck c =
          CheckTrajectory(model_, &*world_, req.start_rad, r.trajectory);
      EXPECT_TRUE(c.ok()) << family << " " << i << ": " << c.message;
    }
  }
  EXPECT_GE(planned, 12);
}

TEST_F(TrajectoryChecksTest, SwingThroughEmptySpacePasses) {
  const motion::TrajectoryCheck c = CheckTrajectory(model_, &*world_, start_, swing_);
  EXPECT_TRUE(c.ok()) << c.message;
}

TEST_F(TrajectoryChecksTest, MalformedTrajectoriesAreRefused) {
  EXPECT_EQ(CheckTrajectory(model_, nullptr, start_, {}).code, TrajectoryCheckCode::kMalformed);
  JointTrajectory nan = swing_;
  nan.points[3].positions_rad[2] = std::nan("");
  const motion::TrajectoryCheck c = CheckTrajectory(model_, nullptr, start_, nan);
  EXPECT_EQ(c.code, TrajectoryCheckCode::kMalformed);
  EXPECT_EQ(c.point_index, 3);
  JointTrajectory backwards = swing_;
  backwards.points[5].time_from_start_s = backwards.points[4].time_from_start_s;
  EXPECT_EQ(CheckTrajectory(model_, nullptr, start_, backwards).code,
            TrajectoryCheckCode::kMalformed);
  JointTrajectory late = swing_;
  for (motion::TrajectoryPoint& p : late.points) p.time_from_start_s += 0.5;
  EXPECT_EQ(CheckTrajectory(model_, nullptr, start_, late).code, TrajectoryCheckCode::kMalformed);
}

TEST_F(TrajectoryChecksTest, StartTolerance) {
  motion::TrajectoryCheckOptions opt;
  ArmJoints near = start_, far = start_;
  near[1] += opt.start_tolerance_rad * 0.9;
  far[1] += opt.start_tolerance_rad * 1.1;
  EXPECT_TRUE(CheckTrajectory(model_, &*world_, near, swing_, opt).ok());
  const motion::TrajectoryCheck c = CheckTrajectory(model_, &*world_, far, swing_, opt);
  EXPECT_EQ(c.code, TrajectoryCheckCode::kStartMismatch);
  EXPECT_NE(c.message.find("shoulder"), std::string::npos) << c.message;
}

TEST_F(TrajectoryChecksTest, PositionLimit) {
  const JointSpec& elbow = model_.joints[2];
  ArmJoints beyond = start_;
  beyond[2] = elbow.max_rad + 0.05;
  // A slow path out past the limit: speed and acceleration are fine, the position is not.
  const JointTrajectory t = Timed(model_, {start_, beyond}, 0.3);
  const motion::TrajectoryCheck c = CheckTrajectory(model_, nullptr, start_, t);
  EXPECT_EQ(c.code, TrajectoryCheckCode::kJointLimit) << c.message;
  EXPECT_GT(c.point_index, 0);
  EXPECT_GT(t.points[c.point_index].positions_rad[2], elbow.max_rad);
  EXPECT_LE(t.points[c.point_index - 1].positions_rad[2], elbow.max_rad);
}

TEST_F(TrajectoryChecksTest, VelocityLimitByDeclaredSpeedAndByPositionSteps) {
  // The base yaw cruising at 1.5 times its limit (no acceleration anywhere).
  const double v = 1.5 * motion::LimitsFromModel(model_, 1, 1).max_velocity_rad_per_s[0];
  JointTrajectory cruise;
  for (int k = 0; k <= 10; ++k) {
    motion::TrajectoryPoint p;
    p.time_from_start_s = 0.02 * k;
    p.positions_rad = start_;
    p.positions_rad[0] += v * p.time_from_start_s;
    p.velocities_rad_per_s[0] = v;
    cruise.points.push_back(p);
  }
  motion::TrajectoryCheck c = CheckTrajectory(model_, nullptr, start_, cruise);
  EXPECT_EQ(c.code, TrajectoryCheckCode::kVelocityLimit) << c.message;
  EXPECT_EQ(c.point_index, 0);
  // Declared speeds all zero, the points as far apart: the executor would command |dq| / dt,
  // so the finite difference is what counts.
  for (motion::TrajectoryPoint& p : cruise.points) p.velocities_rad_per_s = {};
  c = CheckTrajectory(model_, nullptr, start_, cruise);
  EXPECT_EQ(c.code, TrajectoryCheckCode::kVelocityLimit) << c.message;
  EXPECT_EQ(c.point_index, 1);
  // At 0.9 times the limit, both pass.
  for (motion::TrajectoryPoint& p : cruise.points) {
    p.positions_rad[0] = start_[0] + 0.6 * v * p.time_from_start_s;
  }
  EXPECT_TRUE(CheckTrajectory(model_, nullptr, start_, cruise).ok());
}

TEST_F(TrajectoryChecksTest, AccelerationLimit) {
  const double a_max = motion::LimitsFromModel(model_, 1, 1).max_acceleration_rad_per_s2[0];
  const double v_max = motion::LimitsFromModel(model_, 1, 1).max_velocity_rad_per_s[0];
  // Base yaw from rest to half its top speed in one 20 ms step: v/h far beyond a_max unless the
  // limit is huge; the positions move consistently with the mean speed.
  const double v = 0.5 * v_max, h = 0.02;
  ASSERT_GT(v / h, a_max * 1.01) << "test needs a_max below " << v / h;
  JointTrajectory t;
  t.points.resize(2);
  t.points[0].positions_rad = start_;
  t.points[1].positions_rad = start_;
  t.points[1].positions_rad[0] += 0.5 * v * h;
  t.points[1].velocities_rad_per_s[0] = v;
  t.points[1].time_from_start_s = h;
  t.duration_s = h;
  const motion::TrajectoryCheck c = CheckTrajectory(model_, nullptr, start_, t);
  EXPECT_EQ(c.code, TrajectoryCheckCode::kAccelerationLimit) << c.message;
  EXPECT_EQ(c.point_index, 1);
}

TEST_F(TrajectoryChecksTest, SegmentThroughAnObstacleOfTheCurrentScene) {
  // A cylinder on the swing's arc: neither sample end touches it at the first and last point,
  // and the collision is found between samples by the dense check.
  collision::Scene scene;
  collision::CylinderObstacle c;
  c.name = "post";
  c.x_m = 0.25;
  c.y_m = 0;
  c.z_min_m = -0.3;
  c.z_max_m = 0.4;
  c.radius_m = 0.02;
  scene.cylinders.push_back(c);
  ASSERT_TRUE(world_->SetScene(scene, kJaw).ok());
  ASSERT_TRUE(world_->IsValid(start_));
  ASSERT_TRUE(world_->IsValid(goal_));
  const motion::TrajectoryCheck hit = CheckTrajectory(model_, &*world_, start_, swing_);
  EXPECT_EQ(hit.code, TrajectoryCheckCode::kCollision);
  EXPECT_NE(hit.message.find("post"), std::string::npos) << hit.message;
  // Sparse: only the two end points, which are clear; the dense check still finds it.
  JointTrajectory sparse;
  sparse.points = {swing_.points.front(), swing_.points.back()};
  sparse.points.back().velocities_rad_per_s = {};
  sparse.points.back().time_from_start_s = 60.0;  // slow enough for every limit
  EXPECT_EQ(CheckTrajectory(model_, &*world_, start_, sparse).code,
            TrajectoryCheckCode::kCollision);
  EXPECT_TRUE(CheckTrajectory(model_, nullptr, start_, sparse).ok());
}

}  // namespace
}  // namespace armplan
