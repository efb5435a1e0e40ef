// The standard channels' JSON: decoded again and checked against the domain values they came
// from (FK, the scan, the detection, the trajectory, the grab event, the twin's truth).
#include "server/view/messages.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <random>

#include "planner/model/urdf.h"
#include "server/view/channels.h"
#include "tests/planner/test_model.h"

namespace armplan::view {
namespace {

using nlohmann::json;

Eigen::Vector3d Vec(const json& j) {
  return {j["x"].get<double>(), j["y"].get<double>(), j["z"].get<double>()};
}
Eigen::Quaterniond Quat(const json& j) {
  return {j["w"].get<double>(), j["x"].get<double>(), j["y"].get<double>(), j["z"].get<double>()};
}

// /tf is the URDF's tree: every link of the URDF (but its root) once, in its URDF parent; composed
// to "base" the arm links are ArmKinematics' frames and the finger centres are the jaw opening
// apart with the gripper centre ("tool") between them.
TEST(ViewMessagesTest, FrameTransformsCarryEveryUrdfLinkAtTheGivenJoints) {
  const ArmModel model = testing::ReferenceModel();
  const kinematics::ArmKinematics kin(model);
  // The URDF's links and their parents, read from the generated XML.
  const std::string urdf = ArmModelToUrdf(model);
  std::map<std::string, std::string> urdf_parent;
  for (std::size_t at = urdf.find("<parent link=\""); at != std::string::npos;
       at = urdf.find("<parent link=\"", at + 1)) {
    const std::size_t p0 = at + 14, p1 = urdf.find('"', p0);
    const std::size_t c0 = urdf.find("<child link=\"", p1) + 13, c1 = urdf.find('"', c0);
    urdf_parent[urdf.substr(c0, c1 - c0)] = urdf.substr(p0, p1 - p0);
  }
  ASSERT_EQ(urdf_parent.size(), 10u);  // 11 links, the root "vehicle" without a parent
  std::mt19937 rng(18);
  for (int trial = 0; trial < 200; ++trial) {
    JointVector q{};
    for (std::size_t j = 0; j < kNumJoints; ++j) {
      std::uniform_real_distribution<double> u(model.joints[j].min_rad, model.joints[j].max_rad);
      q[j] = u(rng);
    }
    const std::uint64_t t = 1700000000123456789ull;
    const json msg = json::parse(FrameTransformsJson(ArmFrames(kin, q), t));
    std::map<std::string, std::pair<std::string, Eigen::Isometry3d>> tf;
    for (const json& f : msg["transforms"]) {
      EXPECT_EQ(f["timestamp"]["sec"], 1700000000u);
      EXPECT_EQ(f["timestamp"]["nsec"], 123456789u);
      EXPECT_NEAR(Quat(f["rotation"]).norm(), 1.0, 1e-12);
      Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
      pose.linear() = Quat(f["rotation"]).normalized().toRotationMatrix();
      pose.translation() = Vec(f["translation"]);
      const std::string child = f["child_frame_id"];
      EXPECT_FALSE(tf.contains(child)) << child << " twice";
      tf[child] = {f["parent_frame_id"].get<std::string>(), pose};
    }
    ASSERT_EQ(tf.size(), urdf_parent.size() + 1);  // and "tool"
    for (const auto& [child, parent] : urdf_parent) {
      ASSERT_TRUE(tf.contains(child)) << child;
      EXPECT_EQ(tf[child].first, parent) << child;
    }
    EXPECT_EQ(tf["tool"].first, "gripper");
    // Composed to "base".
    auto in_base = [&](std::string frame) {
      Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
      while (frame != kBaseFrame) {
        pose = tf.at(frame).second * pose;
        frame = tf.at(frame).first;
      }
      return pose;
    };
    const double reach = model.GripperReachFromGripperAngle(q[4]);
    const kinematics::LinkFrames fk = kin.Frames({q[0], q[1], q[2], q[3]}, reach);
    const std::pair<const char*, const Eigen::Isometry3d*> links[] = {
        {"turntable", &fk.turntable}, {"upper_arm", &fk.upper_arm}, {"forearm", &fk.forearm},
        {"gripper", &fk.gripper},     {"tool", &fk.tool}};
    for (const auto& [frame, expected] : links) {
      const Eigen::Isometry3d got = in_base(frame);
      EXPECT_LT((got.translation() - expected->translation()).norm(), 1e-12) << frame;
      EXPECT_LT((got.linear() - expected->linear()).norm(), 1e-12) << frame;
    }
    const Eigen::Vector3d left = in_base("left_finger_center").translation(),
                          right = in_base("right_finger_center").translation();
    EXPECT_NEAR((left - right).norm(), model.JawOpeningFromGripperAngle(q[4]), 1e-12);
    EXPECT_LT((0.5 * (left + right) - fk.tool.translation()).norm(), 1e-12);
    EXPECT_NEAR(in_base("lidar").translation().z(), model.lidar_mount.z_m, 1e-12);
  }
}

TEST(ViewMessagesTest, JointStateUsesApiNamesAndSignedServoUnits) {
  const ArmModel model = testing::ReferenceModel();
  dynamixel::ArmFeedback fb;
  fb.joints_rad = {0.1, -0.2, 0.3, -0.4, 0.5};
  for (std::size_t j = 0; j < kNumJoints; ++j) {
    for (const ServoSpec& s : model.joints[j].servos) {
      fb.servos.push_back({.id = s.id, .position_ticks = 512, .speed = 100, .load = 250});
    }
  }
  const json msg = json::parse(JointStateJson(model, fb, 5, 42));
  EXPECT_EQ(msg["name"], json({"base_yaw", "shoulder", "elbow", "wrist_roll", "gripper"}));
  for (std::size_t j = 0; j < kNumJoints; ++j) {
    EXPECT_DOUBLE_EQ(msg["position"][j].get<double>(), fb.joints_rad[j]);
    const int dir = model.joints[j].servos.front().direction;
    EXPECT_NEAR(msg["velocity"][j].get<double>(), dir * 100 * 0.111 * 2 * M_PI / 60, 1e-12);
    EXPECT_NEAR(msg["effort"][j].get<double>(), dir * 0.25, 1e-12);
  }
  EXPECT_EQ(msg["seq"], 42);
}

TEST(ViewMessagesTest, LaserScanKeepsGeometryAndNullsInvalidRays) {
  perception::LaserScan scan;
  scan.angle_min_rad = -1.0;
  scan.angle_increment_rad = 0.25;
  scan.range_min_m = 0.1;
  scan.range_max_m = 30;
  scan.ranges_m = {1.0, std::nan(""), 0.05, 2.5};
  const json msg = json::parse(LaserScanJson(scan, 9));
  EXPECT_EQ(msg["frame_id"], kLidarFrame);
  EXPECT_DOUBLE_EQ(msg["start_angle"].get<double>(), -1.0);
  EXPECT_DOUBLE_EQ(msg["end_angle"].get<double>(), -0.25);
  ASSERT_EQ(msg["ranges"].size(), 4u);
  EXPECT_DOUBLE_EQ(msg["ranges"][0].get<double>(), 1.0);
  EXPECT_TRUE(msg["ranges"][1].is_null());
  EXPECT_TRUE(msg["ranges"][2].is_null());  // below range_min
  EXPECT_DOUBLE_EQ(msg["ranges"][3].get<double>(), 2.5);
}

TEST(ViewMessagesTest, TargetsAreCylindersColouredByVerdictWithUncertainty) {
  const ArmModel model = testing::ReferenceModel();
  perception::Detection d;
  perception::Target good;
  good.center_arm_m = {0.25, 0.05};
  good.radius_m = 0.02;
  good.center_covariance_m2 = Eigen::Vector2d(4e-6, 1e-6).asDiagonal();
  perception::Target wide = good;
  wide.center_arm_m = {0.3, -0.1};
  wide.verdict = perception::TargetVerdict::kTooWide;
  d.targets = {wide, good};
  d.chosen_index = 1;
  const json msg = json::parse(TargetsJson(model, d, 1));
  ASSERT_EQ(msg["deletions"].size(), 1u);
  EXPECT_EQ(msg["deletions"][0]["type"], 1);  // ALL: the old targets go
  ASSERT_EQ(msg["entities"].size(), 2u);
  const json& chosen = msg["entities"][1];
  EXPECT_EQ(chosen["frame_id"], kBaseFrame);
  const json& body = chosen["cylinders"][0];
  EXPECT_NEAR(body["pose"]["position"]["x"].get<double>(), 0.25, 1e-12);
  EXPECT_NEAR(body["size"]["x"].get<double>(), 0.04, 1e-12);
  // The ellipse: 3 sigma each way along the covariance's axes (2 mm and 1 mm sigmas).
  const json& ellipse = chosen["cylinders"][1];
  const double a = ellipse["size"]["x"].get<double>(), b = ellipse["size"]["y"].get<double>();
  EXPECT_NEAR(std::max(a, b), 6 * 0.002, 1e-9);
  EXPECT_NEAR(std::min(a, b), 6 * 0.001, 1e-9);
  auto meta = [](const json& e, const std::string& key) {
    for (const json& kv : e["metadata"]) {
      if (kv["key"] == key) return kv["value"].get<std::string>();
    }
    return std::string("<none>");
  };
  EXPECT_EQ(meta(chosen, "chosen"), "true");
  EXPECT_EQ(meta(chosen, "verdict"), "graspable");
  EXPECT_EQ(meta(msg["entities"][0], "verdict"),
            std::string(perception::TargetVerdictName(perception::TargetVerdict::kTooWide)));
  EXPECT_NE(meta(msg["entities"][0], "reason"), "<none>");
  // Colours differ by verdict: refused red, chosen blue.
  EXPECT_GT(msg["entities"][0]["cylinders"][0]["color"]["r"].get<double>(), 0.5);
  EXPECT_GT(body["color"]["b"].get<double>(), 0.5);
}

TEST(ViewMessagesTest, PlanIsTheGripperCentreAlongTheTrajectory) {
  const ArmModel model = testing::ReferenceModel();
  const kinematics::ArmKinematics kin(model);
  motion::JointTrajectory traj;
  for (int i = 0; i <= 10; ++i) {
    motion::TrajectoryPoint p;
    p.time_from_start_s = 0.1 * i;
    p.positions_rad = {0.05 * i, 0.3, -0.6, 0.0};
    traj.points.push_back(p);
  }
  traj.duration_s = 1.0;
  const std::vector<Eigen::Vector3d> path = GripperPath(kin, traj, model.neutral_rad[4]);
  ASSERT_EQ(path.size(), 11u);
  const json msg = json::parse(PlanJson(path, traj.duration_s, 3));
  const json& line = msg["entities"][0]["lines"][0];
  EXPECT_EQ(line["type"], 0);  // LINE_STRIP
  ASSERT_EQ(line["points"].size(), 11u);
  const double reach = model.GripperReachFromGripperAngle(model.neutral_rad[4]);
  for (int i = 0; i <= 10; ++i) {
    EXPECT_LT(
        (Vec(line["points"][i]) - kin.GripperCenter(traj.points[i].positions_rad, reach)).norm(),
        1e-12);
  }
  EXPECT_TRUE(json::parse(PlanJson({}, 0, 4))["entities"].empty());  // clears
}

TEST(ViewMessagesTest, GrabEventLevels) {
  grab::GrabEvent e;
  e.previous = grab::GrabState::kApproach;
  e.state = grab::GrabState::kGrip;
  e.condition = "at_pregrasp";
  e.message = "0.001 m off";
  json msg = json::parse(GrabLogJson(e, 1));
  EXPECT_EQ(msg["level"], 2);
  EXPECT_EQ(msg["message"], "APPROACH -> GRIP [at_pregrasp] 0.001 m off");
  e.state = grab::GrabState::kFault;
  EXPECT_EQ(json::parse(GrabLogJson(e, 1))["level"], 4);
  e.state = grab::GrabState::kNeutral;
  e.final = true;
  e.outcome = grab::GrabOutcome::kMissed;
  msg = json::parse(GrabLogJson(e, 1));
  EXPECT_EQ(msg["level"], 3);
  EXPECT_NE(msg["message"].get<std::string>().find("MISSED"), std::string::npos);
}

TEST(ViewMessagesTest, TruthDrawsEachObjectWithItsShape) {
  rpc::SimTruth truth;
  truth.objects.push_back({.name = "cylinder0", .position_m = {0.3, 0.1, 0.05}});
  truth.objects.push_back({.name = "box0", .is_static = true, .position_m = {0.5, 0, 0.1}});
  truth.objects.push_back({.name = "mystery", .position_m = {1, 1, 1}});
  std::vector<SimObjectShape> shapes = {{.name = "cylinder0",
                                         .kind = SimObjectShape::Kind::kCylinder,
                                         .radius_m = 0.02,
                                         .height_m = 0.1},
                                        {.name = "box0",
                                         .kind = SimObjectShape::Kind::kBox,
                                         .size_x_m = 0.1,
                                         .size_y_m = 0.2,
                                         .height_m = 0.2}};
  const json msg = json::parse(TruthJson(truth, shapes, 1));
  ASSERT_EQ(msg["entities"].size(), 3u);
  const json& c = msg["entities"][0]["cylinders"][0];
  EXPECT_LT((Vec(c["pose"]["position"]) - truth.objects[0].position_m).norm(), 1e-12);
  EXPECT_NEAR(c["size"]["x"].get<double>(), 0.04, 1e-12);
  EXPECT_NEAR(msg["entities"][1]["cubes"][0]["size"]["y"].get<double>(), 0.2, 1e-12);
  EXPECT_EQ(msg["entities"][2]["spheres"].size(), 1u);
  EXPECT_EQ(msg["entities"][0]["id"], "truth_cylinder0");
}

}  // namespace
}  // namespace armplan::view
