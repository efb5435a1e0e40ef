// JSON Schema text of the messages armplan publishes: Foxglove's well-known schemas (the fields
// of foxglove.FrameTransforms, LaserScan, SceneUpdate, Log as docs.foxglove.dev lists them) and
// two of our own (armplan.JointState, armplan.RobotDescription). Foxglove and Lichtblick pick a
// panel by the schema name; the text lets any other reader decode the JSON.
//
//   hub.AddChannel({.topic = "/tf", .schema_name = "foxglove.FrameTransforms",
//                   .schema = FrameTransformsSchema()});
//
// Times in the JSON are {"sec": s, "nsec": ns} (Foxglove's JSON encoding of time).
#pragma once

#include <string>

namespace armplan::view {

std::string FrameTransformsSchema();  //!< foxglove.FrameTransforms
std::string LaserScanSchema();        //!< foxglove.LaserScan
std::string SceneUpdateSchema();      //!< foxglove.SceneUpdate
std::string LogSchema();              //!< foxglove.Log
//! armplan.JointState: {timestamp, name[], position[] [rad], velocity[] [rad/s], effort[]
//! (load, fraction of the servo's maximum torque)}, in the API's joint order, like
//! sensor_msgs/JointState.
std::string JointStateSchema();
//! armplan.RobotDescription: {"data": the URDF text} (the field of ROS's std_msgs/String, so
//! Foxglove's URDF layer reads it from a topic).
std::string RobotDescriptionSchema();

}  // namespace armplan::view
