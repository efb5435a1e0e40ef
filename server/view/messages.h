// The JSON messages of the standard channels (server/view/channels.h), built from the domain
// types: servo feedback, scans, detections, trajectories, grab events and the twin's truth.
//
//   std::string tf = FrameTransformsJson(ArmFrames(kinematics, fb.joints_rad), NowNs());
//   hub.Publish(channels.tf, NowNs(), tf);
//
// Each schema is in server/view/schemas.h; times are {"sec", "nsec"} since the Unix epoch.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "drivers/dynamixel/arm_servos.h"
#include "drivers/hokuyo/emulator.h"
#include "planner/kinematics/arm_kinematics.h"
#include "planner/model/arm_model.h"
#include "planner/motion/time_parameterization.h"
#include "planner/perception/laser_scan.h"
#include "planner/perception/target_detector.h"
#include "server/grab/grab_controller.h"
#include "server/sim_control.h"

namespace armplan::view {

//! One frame of /tf: child's pose in parent.
struct NamedFrame {
  std::string parent{};
  std::string child{};
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
};

//! The URDF's tree at joints q (q[4] the gripper angle; the right finger mirrors it): every
//! link of ArmModelToUrdf in its URDF parent (the vehicle's root "vehicle" has none), the arm
//! links from our forward kinematics (ArmKinematics::Frames), the fingers at their pivots turned
//! by +-q[4] with their centres finger_length_m along them, and "tool" (the gripper centre) in
//! "gripper". Composed to "base" they are ArmKinematics' frames; the finger centres are
//! the jaw opening apart.
std::vector<NamedFrame> ArmFrames(const kinematics::ArmKinematics& kinematics,
                                  const JointVector& q_rad);

//! foxglove.FrameTransforms.
std::string FrameTransformsJson(const std::vector<NamedFrame>& frames, std::uint64_t time_ns);

//! armplan.JointState from one feedback read: positions [rad], speeds [rad/s] and loads
//! (fraction of the maximum torque) of each joint's first servo, signed as the joint turns.
std::string JointStateJson(const ArmModel& model, const dynamixel::ArmFeedback& feedback,
                           std::uint64_t time_ns, std::uint64_t seq);

//! foxglove.LaserScan in the "lidar" frame. Rays without a range are null.
std::string LaserScanJson(const perception::LaserScan& scan, std::uint64_t time_ns);

//! How a target is drawn: its verdict's colour (graspable green, the chosen one blue, the arm
//! grey, any other refusal red), RGBA 0..1.
std::array<double, 4> VerdictColor(const perception::Target& target, bool chosen);

//! foxglove.SceneUpdate replacing all of /targets: one entity per target ("target<i>") in
//! "base", a cylinder of the fitted radius at the scan plane's height, a flat ellipse of the
//! centre's 3-sigma uncertainty, a label, and metadata (verdict, reason, sigmas, chosen).
std::string TargetsJson(const ArmModel& model, const perception::Detection& detection,
                        std::uint64_t time_ns);

//! The gripper centre along a trajectory (FK at each point; gripper_rad sets the jaw reach).
std::vector<Eigen::Vector3d> GripperPath(const kinematics::ArmKinematics& kinematics,
                                         const motion::JointTrajectory& trajectory,
                                         double gripper_rad);
//! foxglove.SceneUpdate of /plan: the path as a line strip ("plan") in "base", with its
//! duration in the metadata; an empty path clears the plan.
std::string PlanJson(const std::vector<Eigen::Vector3d>& path_m, double duration_s,
                     std::uint64_t time_ns);

//! foxglove.Log of one grab event: "APPROACH -> GRIP [condition] message"; level ERROR for
//! FAULT, WARNING for a final event that did not succeed, INFO otherwise.
std::string GrabLogJson(const grab::GrabEvent& event, std::uint64_t time_ns);

//! A scene object's shape, for drawing the twin's truth (the scene file's sizes).
struct SimObjectShape {
  std::string name{};  //!< cylinder<i>, box<i>, wall<i>, as SimObjectTruth::name.
  enum class Kind { kCylinder, kBox, kWall } kind = Kind::kCylinder;
  double radius_m = 0;                //!< Cylinders.
  double size_x_m = 0, size_y_m = 0;  //!< Boxes and walls (a wall's length along x).
  double height_m = 0;
};

//! The shapes of a scene file's objects, named as the twin names them (walls: boxes of this
//! thickness behind their segment, as the twin builds them).
std::vector<SimObjectShape> SceneShapes(const hokuyo::SceneFile& scene, double wall_thickness_m);

//! foxglove.SceneUpdate of /truth: every object at its true pose in "base", drawn with its
//! shape (a 0.02 m marker when none is known), with grasped/tipped/speed in the metadata.
std::string TruthJson(const rpc::SimTruth& truth, const std::vector<SimObjectShape>& shapes,
                      std::uint64_t time_ns);

//! armplan.RobotDescription: {"data": urdf}.
std::string RobotDescriptionJson(const std::string& urdf);

}  // namespace armplan::view
