// Proves the generated URDF with outside parsers: urdfdom reads the joints, limits and mimic
// joints of the config, and KDL's URDF parser builds chains whose forward kinematics equals
// ArmKinematics (every link frame, and the gripper centre as the finger centres' midpoint) to
// 1e-9 m over 10,000 random configurations.
#include "planner/model/urdf.h"

#include <gtest/gtest.h>
#include <urdf_parser/urdf_parser.h>

#include <cstdio>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/tree.hpp>
#include <kdl_parser/kdl_parser.hpp>
#include <map>
#include <random>
#include <string>

#include "planner/kinematics/arm_kinematics.h"
#include "tests/planner/test_model.h"

namespace armplan {
namespace {

namespace f = urdf_frames;
constexpr int kRandomConfigurations = 10'000;
constexpr double kTolerance_m = 1e-9;

// One KDL chain from the arm base to a link, and which API joint drives each of its joints.
class UrdfChain {
 public:
  UrdfChain(const KDL::Tree& tree, std::string_view tip) {
    ok_ = tree.getChain(std::string(f::kArmBase), std::string(tip), chain_);
    for (const KDL::Segment& s : chain_.segments) {
      if (s.getJoint().getType() != KDL::Joint::None)
        joint_names_.push_back(s.getJoint().getName());
    }
    solver_ = std::make_unique<KDL::ChainFkSolverPos_recursive>(chain_);
  }
  bool ok() const { return ok_; }
  const std::vector<std::string>& joint_names() const { return joint_names_; }

  //! The tip's pose for joint values by URDF joint name (KDL ignores mimic tags: the caller
  //! gives the mimic joint its value).
  Eigen::Isometry3d Pose(const std::map<std::string, double>& q) {
    KDL::JntArray values(chain_.getNrOfJoints());
    for (std::size_t i = 0; i < joint_names_.size(); ++i) values(i) = q.at(joint_names_[i]);
    KDL::Frame frame;
    EXPECT_GE(solver_->JntToCart(values, frame), 0);
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    for (int r = 0; r < 3; ++r) {
      pose.translation()[r] = frame.p(r);
      for (int c = 0; c < 3; ++c) pose.linear()(r, c) = frame.M(r, c);
    }
    return pose;
  }

 private:
  bool ok_ = false;
  KDL::Chain chain_;
  std::vector<std::string> joint_names_;
  std::unique_ptr<KDL::ChainFkSolverPos_recursive> solver_;
};

double FrameError(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  // Rotation columns are unit vectors: their difference in m at 1 m lever arm.
  return std::max((a.translation() - b.translation()).norm(),
                  (a.linear() - b.linear()).cwiseAbs().maxCoeff());
}

class UrdfTest : public ::testing::Test {
 protected:
  UrdfTest() : model_(testing::ReferenceModel()), urdf_(ArmModelToUrdf(model_)) {}
  ArmModel model_;
  std::string urdf_;
};

TEST_F(UrdfTest, UrdfdomReadsTheConfigsJointsLimitsAndMimicJoints) {
  urdf::ModelInterfaceSharedPtr robot = urdf::parseURDF(urdf_);
  ASSERT_TRUE(robot) << urdf_;
  EXPECT_EQ(robot->getName(), model_.name);
  EXPECT_EQ(robot->getRoot()->name, f::kVehicle);
  for (std::size_t i = 0; i < kNumJoints; ++i) {
    const std::string name(UrdfJointNames()[i]);
    EXPECT_EQ(name, JointName(i));
    urdf::JointConstSharedPtr j = robot->getJoint(name);
    ASSERT_TRUE(j) << name;
    EXPECT_EQ(j->type, urdf::Joint::REVOLUTE) << name;
    ASSERT_TRUE(j->limits) << name;
    EXPECT_EQ(j->limits->lower, model_.joints[i].min_rad) << name;
    EXPECT_EQ(j->limits->upper, model_.joints[i].max_rad) << name;
    EXPECT_EQ(j->limits->velocity, model_.joints[i].max_velocity_rad_per_s) << name;
    EXPECT_FALSE(j->mimic) << name;
  }
  urdf::JointConstSharedPtr right = robot->getJoint(std::string(kRightFingerJoint));
  ASSERT_TRUE(right);
  ASSERT_TRUE(right->mimic);
  EXPECT_EQ(right->mimic->joint_name, "gripper");
  EXPECT_EQ(right->mimic->multiplier, -1.0);
  EXPECT_EQ(right->mimic->offset, 0.0);
  EXPECT_EQ(right->limits->lower, -model_.joint(Joint::kGripper).max_rad);
  EXPECT_EQ(right->limits->upper, -model_.joint(Joint::kGripper).min_rad);

  urdf::LinkConstSharedPtr lidar = robot->getLink(std::string(f::kLidar));
  ASSERT_TRUE(lidar);
  const urdf::Pose& mount = lidar->parent_joint->parent_to_joint_origin_transform;
  EXPECT_EQ(lidar->getParent()->name, f::kArmBase);
  EXPECT_EQ(mount.position.x, model_.lidar_mount.x_m);
  EXPECT_EQ(mount.position.z, model_.lidar_mount.z_m);
  // Each capsule is a cylinder and two spheres, the collision ones padded.
  urdf::LinkConstSharedPtr upper = robot->getLink(std::string(f::kUpperArm));
  ASSERT_EQ(upper->visual_array.size(), 3u);
  ASSERT_EQ(upper->collision_array.size(), 3u);
  auto* body = dynamic_cast<const urdf::Cylinder*>(upper->visual_array[0]->geometry.get());
  auto* padded = dynamic_cast<const urdf::Cylinder*>(upper->collision_array[0]->geometry.get());
  ASSERT_TRUE(body && padded);
  EXPECT_EQ(body->length, model_.geometry.upper_arm_m);
  EXPECT_EQ(body->radius, model_.collision.upper_arm.radius_m);
  EXPECT_DOUBLE_EQ(padded->radius,
                   model_.collision.upper_arm.radius_m + model_.collision.upper_arm.padding_m);
  urdf::LinkConstSharedPtr vehicle = robot->getLink(std::string(f::kVehicle));
  ASSERT_EQ(vehicle->visual_array.size(), 2u);  // chassis and LIDAR housing
}

TEST_F(UrdfTest, KdlForwardKinematicsEqualsOursOverRandomConfigurations) {
  KDL::Tree tree;
  ASSERT_TRUE(kdl_parser::treeFromString(urdf_, tree));
  UrdfChain upper(tree, f::kUpperArm), forearm(tree, f::kForearm), palm(tree, f::kGripper),
      left(tree, f::kLeftFingerCenter), right(tree, f::kRightFingerCenter), lidar(tree, f::kLidar);
  for (const UrdfChain* c : {&upper, &forearm, &palm, &left, &right, &lidar}) {
    ASSERT_TRUE(c->ok());
  }
  EXPECT_EQ(left.joint_names(),
            (std::vector<std::string>{"base_yaw", "shoulder", "elbow", "wrist_roll", "gripper"}));
  EXPECT_EQ(right.joint_names().back(), kRightFingerJoint);

  const kinematics::ArmKinematics kin(model_);
  std::mt19937_64 rng(20261218);
  auto uniform = [&](Joint j) {
    return std::uniform_real_distribution<>(model_.joint(j).min_rad, model_.joint(j).max_rad)(rng);
  };
  double worst_m = 0;
  for (int n = 0; n < kRandomConfigurations; ++n) {
    const ArmJoints q = {uniform(Joint::kBaseYaw), uniform(Joint::kShoulder),
                         uniform(Joint::kElbow), uniform(Joint::kWristRoll)};
    const double phi = uniform(Joint::kGripper);
    const std::map<std::string, double> by_name = {
        {"base_yaw", q[0]},   {"shoulder", q[1]}, {"elbow", q[2]},
        {"wrist_roll", q[3]}, {"gripper", phi},   {std::string(kRightFingerJoint), -phi}};
    const double reach_m = model_.GripperReachFromGripperAngle(phi);
    const kinematics::LinkFrames ours = kin.Frames(q, reach_m);
    const Eigen::Vector3d left_m = left.Pose(by_name).translation();
    const Eigen::Vector3d right_m = right.Pose(by_name).translation();
    const double errors[] = {
        FrameError(upper.Pose(by_name), ours.upper_arm),
        FrameError(forearm.Pose(by_name), ours.forearm),
        FrameError(palm.Pose(by_name), ours.gripper),
        (0.5 * (left_m + right_m) - kin.GripperCenter(q, reach_m)).norm(),
        std::abs((left_m - right_m).norm() - model_.JawOpeningFromGripperAngle(phi)),
        (lidar.Pose(by_name).translation() -
         Eigen::Vector3d(model_.lidar_mount.x_m, model_.lidar_mount.y_m, model_.lidar_mount.z_m))
            .norm(),
    };
    for (double e : errors) worst_m = std::max(worst_m, e);
    if (worst_m > kTolerance_m) {
      ADD_FAILURE() << "configuration " << n << ": KDL and ArmKinematics differ by " << worst_m
                    << " m";
      break;
    }
  }
  EXPECT_LE(worst_m, kTolerance_m);
  char worst[32];
  std::snprintf(worst, sizeof worst, "%.3g", worst_m);
  RecordProperty("worst_error_m", worst);
}

TEST_F(UrdfTest, NumbersRoundTripExactly) {
  ArmModel m = model_;
  m.geometry.upper_arm_m = 0.1 + 0.2;  // 0.30000000000000004: %g would lose it
  urdf::ModelInterfaceSharedPtr robot = urdf::parseURDF(ArmModelToUrdf(m));
  ASSERT_TRUE(robot);
  EXPECT_EQ(robot->getJoint("elbow")->parent_to_joint_origin_transform.position.z,
            m.geometry.upper_arm_m);
}

}  // namespace
}  // namespace armplan
