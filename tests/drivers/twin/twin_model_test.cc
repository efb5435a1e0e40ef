// The generated MuJoCo world agrees with armplan's own model: forward kinematics to 1e-9 m over
// random configurations, the scene's objects where the LIDAR mount puts them, and strict errors.
#include <gtest/gtest.h>

#include <random>

#include "drivers/twin/twin.h"
#include "planner/kinematics/arm_kinematics.h"
#include "planner/perception/target_detector.h"
#include "tests/planner/test_model.h"

namespace armplan::twin {
namespace {

hokuyo::SceneFile DefaultScene() {
  StatusOr<hokuyo::SceneFile> s =
      hokuyo::LoadSceneFile(armplan::testing::SourcePath("config/scenes/default.yaml"));
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return s.ok() ? *s : hokuyo::SceneFile{};
}

void ExpectSameFrame(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, const char* what) {
  EXPECT_LT((a.translation() - b.translation()).norm(), 1e-9) << what;
  EXPECT_LT((a.linear() - b.linear()).norm(), 1e-9) << what;
}

TEST(TwinModel, MujocoBodiesMatchForwardKinematicsOverRandomConfigurations) {
  const ArmModel model = armplan::testing::ReferenceModel();
  StatusOr<std::unique_ptr<Twin>> twin = Twin::Create(model, DefaultScene());
  ASSERT_TRUE(twin.ok()) << twin.status().ToString();
  const kinematics::ArmKinematics kin(model);
  std::mt19937_64 rng(7);
  double worst_m = 0;
  for (int n = 0; n < 2000; ++n) {
    JointVector q{};
    for (std::size_t j = 0; j < kNumJoints; ++j) {
      // Stay a tick inside the limits: the servo map refuses anything beyond them.
      std::uniform_real_distribution<double> u(model.joints[j].min_rad + 0.01,
                                               model.joints[j].max_rad - 0.01);
      q[j] = u(rng);
    }
    ASSERT_TRUE((*twin)->ResetJoints(q).ok());
    const ArmJoints arm{q[0], q[1], q[2], q[3]};
    const double reach_m = model.GripperReachFromGripperAngle(q[4]);
    const kinematics::LinkFrames f = kin.Frames(arm, reach_m);
    ExpectSameFrame(*(*twin)->BodyPose("turntable"), f.turntable, "turntable");
    ExpectSameFrame(*(*twin)->BodyPose("upper_arm"), f.upper_arm, "upper_arm");
    ExpectSameFrame(*(*twin)->BodyPose("forearm"), f.forearm, "forearm");
    ExpectSameFrame(*(*twin)->BodyPose("gripper"), f.gripper, "gripper");
    // The gripper centre lies between the finger centres (seed Fig. 6), the jaw opening apart.
    const Eigen::Vector3d right = *(*twin)->SitePosition("finger_right_center");
    const Eigen::Vector3d left = *(*twin)->SitePosition("finger_left_center");
    const Eigen::Vector3d centre = (right + left) / 2;
    worst_m = std::max(worst_m, (centre - kin.GripperCenter(arm, reach_m)).norm());
    EXPECT_NEAR((right - left).norm(), model.JawOpeningFromGripperAngle(q[4]), 1e-9);
    // Jaws open across the tool frame's x axis.
    EXPECT_LT(std::abs((right - left).normalized().dot(f.tool.linear().col(0))) - 1, 1e-9);
    const JointVector back = (*twin)->JointPositions();
    for (std::size_t j = 0; j < kNumJoints; ++j) EXPECT_DOUBLE_EQ(back[j], q[j]);
  }
  EXPECT_LT(worst_m, 1e-9);
}

TEST(TwinModel, SceneObjectsStandWhereTheLidarMountPutsThem) {
  const ArmModel model = armplan::testing::ReferenceModel();
  const hokuyo::SceneFile scene = DefaultScene();
  StatusOr<std::unique_ptr<Twin>> twin = Twin::Create(model, scene);
  ASSERT_TRUE(twin.ok()) << twin.status().ToString();
  const perception::TargetDetector detector(model);
  const std::vector<ObjectState> objects = (*twin)->Objects();
  ASSERT_EQ(objects.size(),
            scene.scene.cylinders.size() + scene.scene.boxes.size() + scene.scene.walls.size());
  for (std::size_t i = 0; i < scene.scene.cylinders.size(); ++i) {
    const perception::SceneCylinder& c = scene.scene.cylinders[i];
    const Eigen::Vector2d arm_xy = detector.SensorToArm({c.center_x_m, c.center_y_m});
    EXPECT_EQ(objects[i].name, "cylinder" + std::to_string(i));
    EXPECT_FALSE(objects[i].is_static);
    EXPECT_LT((objects[i].position_m.head<2>() - arm_xy).norm(), 1e-12);
    EXPECT_NEAR(objects[i].position_m.z(),
                model.collision.ground_z_m + scene.cylinder_physics[i].height_m / 2, 1e-12);
  }
  // A second of physics at the neutral pose: the cylinders stand still, nothing is reported.
  (*twin)->AdvanceTo(1.0);
  for (std::size_t i = 0; i < scene.scene.cylinders.size(); ++i) {
    const ObjectState o = (*twin)->Objects()[i];
    EXPECT_LT(o.tilt_rad, 1e-3) << o.name;
    EXPECT_LT(o.speed_m_per_s, 1e-3) << o.name;
  }
  EXPECT_TRUE((*twin)->DrainEvents().empty());
}

TEST(TwinModel, RefusesAConfigWithoutCollisionGeometryAndBadOptions) {
  ArmModel model = armplan::testing::ReferenceModel();
  TwinOptions bad;
  bad.timestep_s = 0;
  StatusOr<std::unique_ptr<Twin>> t = Twin::Create(model, DefaultScene(), bad);
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.status().message().find("expected a timestep"), std::string::npos);
  model.collision.configured = false;
  t = Twin::Create(model, DefaultScene());
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.status().code(), StatusCode::kFailedPrecondition);
}

TEST(TwinModel, OldSceneFilesLoadWithPhysicalDefaultsAndNewKeysAreChecked) {
  StatusOr<hokuyo::SceneFile> s = hokuyo::ParseSceneYaml(
      "cylinders:\n  - {x_m: 0.3, y_m: 0, radius_m: 0.03}\n"
      "  - {x_m: 0.4, y_m: 0, radius_m: 0.02, height_m: 0.3, mass_kg: 0.5, friction: 0.4,"
      " static: true}\nboxes:\n  - {x_m: 1, y_m: 0, size_x_m: 0.2, size_y_m: 0.2}\n",
      "<test>");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ASSERT_EQ(s->cylinder_physics.size(), 2u);
  EXPECT_DOUBLE_EQ(s->cylinder_physics[0].height_m, hokuyo::kDefaultCylinderPhysics.height_m);
  EXPECT_FALSE(s->cylinder_physics[0].is_static);
  EXPECT_DOUBLE_EQ(s->cylinder_physics[1].height_m, 0.3);
  EXPECT_DOUBLE_EQ(s->cylinder_physics[1].mass_kg, 0.5);
  EXPECT_DOUBLE_EQ(s->cylinder_physics[1].friction, 0.4);
  EXPECT_TRUE(s->cylinder_physics[1].is_static);
  EXPECT_TRUE(s->box_physics[0].is_static);
  StatusOr<hokuyo::SceneFile> bad = hokuyo::ParseSceneYaml(
      "cylinders:\n  - {x_m: 0.3, y_m: 0, radius_m: 0.03, mass_kg: -1}\n", "<test>");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("cylinders[0].mass_kg"), std::string::npos);
  bad = hokuyo::ParseSceneYaml(
      "cylinders:\n  - {x_m: 0.3, y_m: 0, radius_m: 0.03, static: maybe}\n", "<test>");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("static"), std::string::npos);
}

}  // namespace
}  // namespace armplan::twin
