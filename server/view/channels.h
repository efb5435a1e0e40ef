// The channels armplan-server publishes, by topic: what each carries and in which frame. Every
// consumer (Foxglove server, MCAP recorder, the page) takes them from the hub by these names.
//
//   Hub hub;
//   StatusOr<ArmChannels> ch = AddArmChannels(hub, /*sim=*/true);
//   hub.Publish(ch->grab, NowNs(), json);
#pragma once

#include "common/status.h"
#include "server/view/hub.h"

namespace armplan::view {

//! Frames (REP-103): "base" is the arm base frame (the API's frame for targets and FK); "lidar"
//! is the LIDAR's scan frame (the config's lidar_mount places it in "base"). /tf gives the
//! URDF's tree (planner/model/urdf.h, urdf_frames) at the servos' present angles, each link in
//! its URDF parent as robot_state_publisher does: vehicle -> base -> turntable -> upper_arm ->
//! forearm -> gripper -> left_finger, right_finger -> left/right_finger_center; base -> lidar;
//! and "tool" (the gripper centre, no URDF link) in "gripper". A URDF viewer that adds the
//! URDF's own joint transforms (Foxglove, Lichtblick) gets the same parent of every frame.
inline constexpr const char* kBaseFrame = "base";
inline constexpr const char* kLidarFrame = "lidar";
inline constexpr const char* kToolFrame = "tool";

inline constexpr const char* kTfTopic = "/tf";                     // foxglove.FrameTransforms
inline constexpr const char* kJointStatesTopic = "/joint_states";  // armplan.JointState
inline constexpr const char* kScanTopic = "/scan";                 // foxglove.LaserScan, lidar
inline constexpr const char* kTargetsTopic = "/targets";           // foxglove.SceneUpdate, base
inline constexpr const char* kPlanTopic = "/plan";                 // foxglove.SceneUpdate, base
inline constexpr const char* kGrabTopic = "/grab";                 // foxglove.Log
inline constexpr const char* kTruthTopic = "/truth";               // foxglove.SceneUpdate, base
inline constexpr const char* kRobotDescriptionTopic = "/robot_description";  // latched URDF

//! The ids of the standard channels in one hub; 0 for a channel not added (truth without sim).
struct ArmChannels {
  ChannelId tf = 0;
  ChannelId joint_states = 0;
  ChannelId scan = 0;
  ChannelId targets = 0;
  ChannelId plan = 0;  //!< Latched: the last plan stays visible to a late subscriber.
  ChannelId grab = 0;
  ChannelId truth = 0;              //!< Sim mode only.
  ChannelId robot_description = 0;  //!< Latched; AddRobotDescriptionChannel.
};

//! Adds the standard channels (truth only when sim; not /robot_description) to the hub;
//! ALREADY_EXISTS when one of the topics is there already.
StatusOr<ArmChannels> AddArmChannels(Hub& hub, bool sim);
//! Adds /robot_description (latched) and sets channels->robot_description: for a server that
//! has a URDF to publish (ArmPublisher::PublishRobotDescription).
Status AddRobotDescriptionChannel(Hub& hub, ArmChannels* channels);

}  // namespace armplan::view
