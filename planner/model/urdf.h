// The arm as a URDF robot description, generated from the ArmModel (docs/VIEW.md, "URDF").
//
//   const std::string urdf = ArmModelToUrdf(model);   // GetRobotDescription, armctl urdf
//
// The tree follows planner/kinematics/forward_kinematics.cc frame for frame: every link runs
// along its frame's +z from the joint that carries it, so a URDF tool (KDL, urdf-loader, RViz,
// Foxglove) computes the same forward kinematics as ArmKinematics (tests/planner/urdf_test.cc
// proves it to 1e-9 m). Visuals and collisions are the collision model's shapes (docs/MOTION.md):
// capsules as a cylinder and two spheres (URDF 1.0 has no capsule), the vehicle as boxes.
// Collision elements carry the checker's padding, visuals the bare radius.
#pragma once

#include <array>
#include <string>
#include <string_view>

#include "planner/model/arm_model.h"

namespace armplan {

//! Link (frame) names of the description, for consumers that publish transforms or draw
//! points in them (the live view's /tf, the LaserScan's frame_id).
namespace urdf_frames {
inline constexpr std::string_view kVehicle = "vehicle";  //!< Root: the UGV; chassis box.
inline constexpr std::string_view kArmBase = "base";     //!< The arm base frame (the API's frame).
inline constexpr std::string_view kTurntable = "turntable";     //!< After base_yaw.
inline constexpr std::string_view kUpperArm = "upper_arm";      //!< At the shoulder axis.
inline constexpr std::string_view kForearm = "forearm";         //!< At the elbow axis.
//! At the wrist centre (the gripper frame of ArmKinematics::Frames and /tf; the palm capsule).
inline constexpr std::string_view kGripper = "gripper";
inline constexpr std::string_view kLeftFinger = "left_finger";  //!< At its pivot, tool +x side.
inline constexpr std::string_view kRightFinger = "right_finger";
//! The finger (paddle) centres; the gripper centre is their midpoint (|D| changes with the
//! jaw, so it is no fixed frame).
inline constexpr std::string_view kLeftFingerCenter = "left_finger_center";
inline constexpr std::string_view kRightFingerCenter = "right_finger_center";
inline constexpr std::string_view kLidar = "lidar";  //!< The scan frame (lidar_mount).
}  // namespace urdf_frames

//! The joint the right finger's mimic joint follows (multiplier -1): "gripper" drives the left
//! finger, whose angle is the gripper angle phi of GripperGeometry.
inline constexpr std::string_view kRightFingerJoint = "gripper_right_finger";

//! The actuated joints' names, in the order of every joints_rad vector of the API: the URDF's
//! joint names (base_yaw, shoulder, elbow, wrist_roll, gripper).
std::array<std::string_view, kNumJoints> UrdfJointNames();

//! URDF 1.0 XML for a validated model. Numbers are written shortest round-trip exact.
std::string ArmModelToUrdf(const ArmModel& model);

}  // namespace armplan
