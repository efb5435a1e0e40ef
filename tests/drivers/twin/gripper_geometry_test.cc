// One gripper, one geometry (issue 15): the planner's FCL model and the twin's MJCF are both
// generated from the arm config's gripper description (GripperBodiesOf), so against a standing
// cylinder they must give the same contact verdict. Random configurations and jaw openings, a
// cylinder placed near the gripper; MuJoCo's own collision detection (mj_fwdPosition on the
// generated MJCF) against the planner's CollisionWorld, once without padding (the same solids:
// verdicts equal outside a 1 mm band) and once with the config's padding (every contact the
// twin sees, the planner sees too).
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <random>
#include <string>

#include "drivers/twin/twin.h"
#include "planner/collision/collision_world.h"
#include "planner/kinematics/arm_kinematics.h"
#include "tests/planner/test_model.h"

namespace armplan {
namespace {

constexpr double kCylinderHeightM = 0.6;
constexpr double kBandM = 0.001;  // verdicts this near touching are not compared

// The reference model with every padding of the arm at zero: the solids the twin simulates.
ArmModel Unpadded(ArmModel m) {
  m.collision.upper_arm.padding_m = 0;
  m.collision.forearm.padding_m = 0;
  m.collision.palm_padding_m = 0;
  m.collision.finger_padding_m = 0;
  return m;
}

// The generated MJCF of the arm with one static cylinder at (x, y) in the arm base frame.
class MujocoWorld {
 public:
  MujocoWorld(const ArmModel& model, const Eigen::Vector2d& xy_m, double radius_m) {
    const MountTransform& mt = model.lidar_mount;
    const double c = std::cos(mt.yaw_rad), s = std::sin(mt.yaw_rad);
    const double dx = xy_m.x() - mt.x_m, dy = xy_m.y() - mt.y_m;
    hokuyo::SceneFile scene;
    scene.scene.cylinders.push_back({c * dx + s * dy, -s * dx + c * dy, radius_m});
    hokuyo::ObjectPhysics p;
    p.height_m = kCylinderHeightM;
    p.mass_kg = 0.1;
    p.is_static = true;
    scene.cylinder_physics.push_back(p);
    StatusOr<std::string> xml = twin::GenerateMjcf(model, scene, twin::TwinOptions{});
    EXPECT_TRUE(xml.ok()) << xml.status().ToString();
    char path[] = "/tmp/armplan_gripper_geometry_XXXXXX.xml";
    const int fd = mkstemps(path, 4);
    EXPECT_GE(fd, 0);
    close(fd);
    std::ofstream(path) << (xml.ok() ? *xml : std::string());
    char error[1000] = "";
    model_ = mj_loadXML(path, nullptr, error, sizeof error);
    std::remove(path);
    EXPECT_NE(model_, nullptr) << error;
    if (model_ == nullptr) return;
    data_ = mj_makeData(model_);
    cylinder_geom_ = mj_name2id(model_, mjOBJ_GEOM, "cylinder0");
    cylinder_body_ = mj_name2id(model_, mjOBJ_BODY, "cylinder0");
    for (const char* g : {"upper_arm", "forearm", "palm", "finger_left", "finger_right"}) {
      arm_geoms_.push_back(mj_name2id(model_, mjOBJ_GEOM, g));
    }
  }
  ~MujocoWorld() {
    if (data_) mj_deleteData(data_);
    if (model_) mj_deleteModel(model_);
  }
  MujocoWorld(const MujocoWorld&) = delete;
  MujocoWorld& operator=(const MujocoWorld&) = delete;
  bool ok() const { return model_ != nullptr && cylinder_geom_ >= 0 && cylinder_body_ >= 0; }

  // Moves the static cylinder to (x, y) in the arm base frame with a radius no larger than the
  // one it was made with (its bounding sphere for MuJoCo's broad phase stays that one's).
  void MoveCylinder(const Eigen::Vector2d& xy_m, double radius_m) {
    const std::ptrdiff_t body = 3 * static_cast<std::ptrdiff_t>(cylinder_body_);
    model_->body_pos[body] = xy_m.x();
    model_->body_pos[body + 1] = xy_m.y();
    model_->geom_size[3 * static_cast<std::ptrdiff_t>(cylinder_geom_)] = radius_m;
  }

  // The name of the arm geom touching the cylinder at q with finger angle phi, or "".
  std::string Touching(const ArmJoints& q, double phi_rad) {
    const char* names[] = {"base_yaw", "shoulder", "elbow", "wrist_roll"};
    for (int j = 0; j < 4; ++j) Set(names[j], q[j]);
    Set("gripper", phi_rad);
    Set("gripper_left", phi_rad);
    mj_fwdPosition(model_, data_);
    for (int i = 0; i < data_->ncon; ++i) {
      const mjContact& c = data_->contact[i];
      const int other = c.geom1 == cylinder_geom_ ? c.geom2 : c.geom2 == cylinder_geom_ ? c.geom1 : -1;
      for (int g : arm_geoms_) {
        if (other == g && c.dist < 0) return mj_id2name(model_, mjOBJ_GEOM, g);
      }
    }
    return "";
  }

 private:
  void Set(const char* joint, double v) {
    const int id = mj_name2id(model_, mjOBJ_JOINT, joint);
    ASSERT_GE(id, 0) << joint;
    data_->qpos[model_->jnt_qposadr[id]] = v;
  }

  mjModel* model_ = nullptr;
  mjData* data_ = nullptr;
  int cylinder_geom_ = -1, cylinder_body_ = -1;
  std::vector<int> arm_geoms_;
};

TEST(GripperGeometry, PlannerAndTwinGiveTheSameContactVerdictsAgainstCylinders) {
  const ArmModel padded_model = armplan::testing::ReferenceModel();
  const ArmModel model = Unpadded(padded_model);
  StatusOr<collision::CollisionWorld> bare = collision::CollisionWorld::Create(model);
  StatusOr<collision::CollisionWorld> padded = collision::CollisionWorld::Create(padded_model);
  ASSERT_TRUE(bare.ok() && padded.ok()) << bare.status().ToString();
  const kinematics::ArmKinematics& kin = bare->kinematics();
  const std::array<double, 2> jaw_range = model.JawOpeningRange();
  constexpr double kMaxRadiusM = 0.035;
  MujocoWorld mj(model, {0.3, 0.0}, kMaxRadiusM);
  ASSERT_TRUE(mj.ok());
  std::mt19937_64 rng(15);
  auto u = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };
  int compared = 0, touching = 0, palm_touching = 0, finger_touching = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    // A level-ish, high-ish gripper (clear of the ground and the vehicle) ...
    ArmJoints q{u(-1.5, 1.5), u(-0.6, 0.9), 0, u(-0.5, 0.5)};
    q[2] = std::numbers::pi / 2 - q[1] + u(-0.5, 0.5);
    const double jaw = u(jaw_range[0] + 0.005, 0.1);
    const double phi = model.GripperAngleFromJawOpening(jaw);
    ASSERT_TRUE(bare->SetScene({}, jaw).ok());
    if (!bare->IsValid(q) || bare->Clearance(q).distance_m < 0.005) continue;
    // ... and a cylinder near the jaws: about the gripper centre, between the palm and the tips.
    const kinematics::LinkFrames f = kin.Frames(q, model.GripperReachFromJawOpening(jaw));
    const Eigen::Vector3d centre = f.tool.translation();
    const double radius = u(0.008, kMaxRadiusM);
    const Eigen::Vector2d xy = centre.head<2>() + Eigen::Vector2d(u(-0.06, 0.06), u(-0.06, 0.06));
    const double ground = model.collision.ground_z_m;
    if (centre.z() > ground + kCylinderHeightM - 0.04) continue;  // the top stays above the jaws
    collision::Scene scene;
    scene.cylinders.push_back({"c", xy.x(), xy.y(), ground, ground + kCylinderHeightM, radius, 0});
    ASSERT_TRUE(bare->SetScene(scene, jaw).ok());
    ASSERT_TRUE(padded->SetScene(scene, jaw).ok());
    mj.MoveCylinder(xy, radius);
    const std::string twin_hit = mj.Touching(q, phi);
    // Every contact of the twin's solids is a contact of the planner's padded model.
    if (!twin_hit.empty()) {
      EXPECT_FALSE(padded->IsValid(q)) << "trial " << trial << ": the twin's " << twin_hit
                                       << " touches the cylinder, the padded planner sees none";
    }
    const double signed_m = bare->SignedClearance(q).distance_m;
    if (std::abs(signed_m) < kBandM) continue;
    ++compared;
    const bool planner_hit = !bare->IsValid(q);
    EXPECT_EQ(planner_hit, !twin_hit.empty())
        << "trial " << trial << " jaw " << jaw << " m, radius " << radius << " m: planner "
        << bare->Check(q).Describe(scene) << " (signed clearance " << signed_m
        << " m), twin: " << (twin_hit.empty() ? "free" : twin_hit);
    if (planner_hit) {
      ++touching;
      const collision::BodyKind k = bare->Check(q).a.kind;
      palm_touching += k == collision::BodyKind::kPalm;
      finger_touching += k == collision::BodyKind::kLeftFinger || k == collision::BodyKind::kRightFinger;
    }
  }
  std::cout << "compared " << compared << " states, " << touching << " touching (palm "
            << palm_touching << ", fingers " << finger_touching << ")\n";
  // The sample exercises both verdicts and both kinds of gripper body.
  EXPECT_GT(compared, 150);
  EXPECT_GT(touching, 30);
  EXPECT_LT(touching, compared - 30);
  EXPECT_GT(palm_touching, 5);
  EXPECT_GT(finger_touching, 5);
}

// The generated MJCF carries the description's numbers and no others: the palm and paddle
// geoms have exactly the extents of GripperBodiesOf.
TEST(GripperGeometry, MjcfGeomsAreTheDescriptionsBoxes) {
  const ArmModel model = armplan::testing::ReferenceModel();
  const GripperBodies b = GripperBodiesOf(model.geometry.gripper);
  StatusOr<std::string> xml = twin::GenerateMjcf(model, hokuyo::SceneFile{}, twin::TwinOptions{});
  ASSERT_TRUE(xml.ok()) << xml.status().ToString();
  char error[1000] = "";
  char path[] = "/tmp/armplan_gripper_boxes_XXXXXX.xml";
  const int fd = mkstemps(path, 4);
  ASSERT_GE(fd, 0);
  close(fd);
  std::ofstream(path) << *xml;
  mjModel* m = mj_loadXML(path, nullptr, error, sizeof error);
  std::remove(path);
  ASSERT_NE(m, nullptr) << error;
  auto expect_box = [&](const char* name, const BodyBox& box) {
    const int id = mj_name2id(m, mjOBJ_GEOM, name);
    ASSERT_GE(id, 0) << name;
    EXPECT_EQ(m->geom_type[id], mjGEOM_BOX) << name;
    for (int k = 0; k < 3; ++k) {
      EXPECT_DOUBLE_EQ(m->geom_size[3 * static_cast<std::ptrdiff_t>(id) + k], box.half_m[k])
          << name << " axis " << k;
    }
  };
  expect_box("palm", b.palm);
  expect_box("finger_left", b.finger);
  expect_box("finger_right", b.finger);
  mj_deleteModel(m);
}

}  // namespace
}  // namespace armplan
