// JSON Schemas of the published messages, built from a few shared pieces (time, vector, pose,
// colour) so that every schema spells them the same way.
#include "server/view/schemas.h"

#include <nlohmann/json.hpp>

namespace armplan::view {
namespace {

using nlohmann::json;

json Number(const char* description) { return {{"type", "number"}, {"description", description}}; }
json Integer(const char* description) {
  return {{"type", "integer"}, {"description", description}};
}
json Text(const char* description) { return {{"type", "string"}, {"description", description}}; }
json Bool(const char* description) { return {{"type", "boolean"}, {"description", description}}; }
json Array(json items, const char* description) {
  return {{"type", "array"}, {"items", std::move(items)}, {"description", description}};
}
json Object(const char* title, const char* description, json properties) {
  return {{"title", title},
          {"description", description},
          {"type", "object"},
          {"properties", std::move(properties)}};
}
json Enum(const char* title, const char* description,
          std::initializer_list<std::pair<const char*, int>> values) {
  json one_of = json::array();
  for (const auto& [name, value] : values) one_of.push_back({{"title", name}, {"const", value}});
  return {{"title", title}, {"description", description}, {"oneOf", one_of}};
}

json Time(const char* description) {
  return {{"type", "object"},
          {"title", "time"},
          {"description", description},
          {"properties",
           {{"sec", {{"type", "integer"}, {"minimum", 0}}},
            {"nsec", {{"type", "integer"}, {"minimum", 0}, {"maximum", 999999999}}}}}};
}
json Duration(const char* description) {
  json d = Time(description);
  d["title"] = "duration";
  d["properties"]["sec"].erase("minimum");
  return d;
}
json Vector3(const char* description) {
  return Object("foxglove.Vector3", description,
                {{"x", Number("x [m]")}, {"y", Number("y [m]")}, {"z", Number("z [m]")}});
}
json Point3(const char* description) {
  return Object("foxglove.Point3", description,
                {{"x", Number("x [m]")}, {"y", Number("y [m]")}, {"z", Number("z [m]")}});
}
json Quaternion(const char* description) {
  return Object("foxglove.Quaternion", description,
                {{"x", Number("x")}, {"y", Number("y")}, {"z", Number("z")}, {"w", Number("w")}});
}
json Pose(const char* description) {
  return Object(
      "foxglove.Pose", description,
      {{"position", Vector3("Position [m]")}, {"orientation", Quaternion("Orientation")}});
}
json Color(const char* description) {
  return Object("foxglove.Color", description,
                {{"r", Number("Red, 0..1")},
                 {"g", Number("Green, 0..1")},
                 {"b", Number("Blue, 0..1")},
                 {"a", Number("Alpha, 0..1")}});
}

json FrameTransform() {
  return Object("foxglove.FrameTransform", "A transform between two reference frames in 3D space",
                {{"timestamp", Time("Timestamp of transform")},
                 {"parent_frame_id", Text("Name of the parent frame")},
                 {"child_frame_id", Text("Name of the child frame")},
                 {"translation", Vector3("Translation component of the transform [m]")},
                 {"rotation", Quaternion("Rotation component of the transform")}});
}

json SceneEntity() {
  json pose_size_color = {{"pose", Pose("Pose of the primitive")},
                          {"size", Vector3("Size along each axis [m]")},
                          {"color", Color("Colour")}};
  json cylinder = pose_size_color;
  cylinder["bottom_scale"] = Number("0..1: bottom face's diameter as a fraction of size");
  cylinder["top_scale"] = Number("0..1: top face's diameter as a fraction of size");
  json line = {{"type", Enum("foxglove.LineType", "Type of the line",
                             {{"LINE_STRIP", 0}, {"LINE_LOOP", 1}, {"LINE_LIST", 2}})},
               {"pose", Pose("Origin of the points")},
               {"thickness", Number("Line thickness [m], or pixels if scale_invariant")},
               {"scale_invariant", Bool("Thickness in screen pixels rather than metres")},
               {"points", Array(Point3("A point"), "Points along the line")},
               {"color", Color("Solid colour of the whole line")},
               {"colors", Array(Color("A colour"), "Per-point colours (overrides color)")},
               {"indices", Array({{"type", "integer"}, {"minimum", 0}}, "Indices into points")}};
  json text = {{"pose", Pose("Position of the text's centre")},
               {"billboard", Bool("Always face the camera")},
               {"font_size", Number("Font size")},
               {"scale_invariant", Bool("Font size in pixels rather than metres")},
               {"color", Color("Colour of the text")},
               {"text", Text("Text")}};
  return Object(
      "foxglove.SceneEntity", "A visual element in a 3D scene",
      {{"timestamp", Time("Timestamp of the entity")},
       {"frame_id", Text("Frame of reference")},
       {"id", Text("Identifier; replaces any prior entity on the topic with this id")},
       {"lifetime", Duration("Removed this long after timestamp; zero: until replaced")},
       {"frame_locked", Bool("Follow frame_id as it moves (true) or stay put (false)")},
       {"metadata", Array(Object("foxglove.KeyValuePair", "A key with its value",
                                 {{"key", Text("Key")}, {"value", Text("Value")}}),
                          "Metadata (here: verdict, reason, uncertainty)")},
       {"arrows", Array(json::object(), "Arrow primitives (unused)")},
       {"cubes", Array(Object("foxglove.CubePrimitive", "A box", pose_size_color), "Boxes")},
       {"spheres",
        Array(Object("foxglove.SpherePrimitive", "An ellipsoid", pose_size_color), "Spheres")},
       {"cylinders",
        Array(Object("foxglove.CylinderPrimitive", "A cylinder or cone", cylinder), "Cylinders")},
       {"lines", Array(Object("foxglove.LinePrimitive", "A line", line), "Lines")},
       {"triangles", Array(json::object(), "Triangle lists (unused)")},
       {"texts", Array(Object("foxglove.TextPrimitive", "A text label", text), "Texts")},
       {"models", Array(json::object(), "Models (unused)")}});
}

}  // namespace

std::string FrameTransformsSchema() {
  return Object("foxglove.FrameTransforms", "An array of FrameTransform messages",
                {{"transforms", Array(FrameTransform(), "Array of transforms")}})
      .dump();
}

std::string LaserScanSchema() {
  return Object("foxglove.LaserScan", "A single scan from a planar laser range-finder",
                {{"timestamp", Time("Timestamp of scan")},
                 {"frame_id", Text("Frame of reference")},
                 {"pose", Pose("Origin of scan relative to frame of reference")},
                 {"start_angle", Number("Bearing of first point [rad]")},
                 {"end_angle", Number("Bearing of last point [rad]")},
                 {"ranges", Array({{"type", json::array({"number", "null"})}},
                                  "Distance of detections from origin [m]; null: no echo")},
                 {"intensities", Array({{"type", "number"}}, "Intensity of detections")}})
      .dump();
}

std::string SceneUpdateSchema() {
  json deletion =
      Object("foxglove.SceneEntityDeletion", "Command to remove previously published entities",
             {{"timestamp", Time("Only matching entities earlier than this are deleted")},
              {"type", Enum("foxglove.SceneEntityDeletionType", "Type of deletion",
                            {{"MATCHING_ID", 0}, {"ALL", 1}})},
              {"id", Text("Identifier which must match if type is MATCHING_ID")}});
  return Object("foxglove.SceneUpdate", "An update to the entities displayed in a 3D scene",
                {{"deletions", Array(deletion, "Scene entities to delete")},
                 {"entities", Array(SceneEntity(), "Scene entities to add or replace")}})
      .dump();
}

std::string LogSchema() {
  return Object("foxglove.Log", "A log message",
                {{"timestamp", Time("Timestamp of log message")},
                 {"level", Enum("foxglove.LogLevel", "Log level",
                                {{"UNKNOWN", 0},
                                 {"DEBUG", 1},
                                 {"INFO", 2},
                                 {"WARNING", 3},
                                 {"ERROR", 4},
                                 {"FATAL", 5}})},
                 {"message", Text("Log message")},
                 {"name", Text("Process or node name")},
                 {"file", Text("Filename")},
                 {"line", {{"type", "integer"}, {"minimum", 0}, {"description", "Line number"}}}})
      .dump();
}

std::string JointStateSchema() {
  json numbers = {{"type", "number"}};
  return Object("armplan.JointState",
                "The servos' present joint angles (like sensor_msgs/JointState), in the API's "
                "joint order",
                {{"timestamp", Time("When the servos were read")},
                 {"name", Array({{"type", "string"}}, "Joint names")},
                 {"position", Array(numbers, "Joint angles [rad]")},
                 {"velocity", Array(numbers, "Joint speeds [rad/s]")},
                 {"effort", Array(numbers, "Load, signed fraction of the maximum torque")},
                 {"seq", Integer("Feedback reads since the server started")}})
      .dump();
}

std::string RobotDescriptionSchema() {
  return Object("armplan.RobotDescription", "The arm's URDF (as std_msgs/String)",
                {{"data", Text("URDF XML")}})
      .dump();
}

}  // namespace armplan::view
