// The standard channels of armplan-server.
#include "server/view/channels.h"

#include "server/view/schemas.h"

namespace armplan::view {

StatusOr<ArmChannels> AddArmChannels(Hub& hub, bool sim) {
  ArmChannels ch;
  auto add = [&](ChannelId* id, const char* topic, const char* schema_name, std::string schema,
                 bool latched = false) -> Status {
    ASSIGN_OR_RETURN(*id, hub.AddChannel({.topic = topic,
                                          .schema_name = schema_name,
                                          .schema = std::move(schema),
                                          .latched = latched}));
    return OkStatus();
  };
  const std::string scene = SceneUpdateSchema();
  RETURN_IF_ERROR(add(&ch.tf, kTfTopic, "foxglove.FrameTransforms", FrameTransformsSchema()));
  RETURN_IF_ERROR(
      add(&ch.joint_states, kJointStatesTopic, "armplan.JointState", JointStateSchema()));
  RETURN_IF_ERROR(add(&ch.scan, kScanTopic, "foxglove.LaserScan", LaserScanSchema()));
  RETURN_IF_ERROR(add(&ch.targets, kTargetsTopic, "foxglove.SceneUpdate", scene));
  RETURN_IF_ERROR(add(&ch.plan, kPlanTopic, "foxglove.SceneUpdate", scene, /*latched=*/true));
  RETURN_IF_ERROR(add(&ch.grab, kGrabTopic, "foxglove.Log", LogSchema()));
  if (sim) RETURN_IF_ERROR(add(&ch.truth, kTruthTopic, "foxglove.SceneUpdate", scene));
  return ch;
}

Status AddRobotDescriptionChannel(Hub& hub, ArmChannels* channels) {
  ASSIGN_OR_RETURN(channels->robot_description,
                   hub.AddChannel({.topic = kRobotDescriptionTopic,
                                   .schema_name = "armplan.RobotDescription",
                                   .schema = RobotDescriptionSchema(),
                                   .latched = true}));
  return OkStatus();
}

}  // namespace armplan::view
