// URDF generation from the ArmModel: the frames of forward_kinematics.cc, the collision model's
// shapes, the joint limits and the vehicle.
#include "planner/model/urdf.h"

#include <charconv>
#include <cmath>
#include <numbers>
#include <string>

#include "common/str_format.h"

namespace armplan {
namespace {

namespace f = urdf_frames;

// Shortest text that reads back to the same double (1e-9 m agreement needs more than %g).
std::string Num(double v) {
  char buf[32];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return ec == std::errc() ? std::string(buf, end) : StrFormat("%.17g", v);
}

std::string Triple(double a, double b, double c) { return Num(a) + " " + Num(b) + " " + Num(c); }

std::string Origin(double x, double y, double z, double roll = 0, double pitch = 0,
                   double yaw = 0) {
  return "<origin xyz=\"" + Triple(x, y, z) + "\" rpy=\"" + Triple(roll, pitch, yaw) + "\"/>";
}

// One shape as a <visual> and a <collision> element; the collision one is inflated by padding.
struct Shape {
  std::string name;
  double x = 0, y = 0, z = 0;  // centre in the link frame [m]
  enum Kind { kCylinder, kSphere, kBox } kind = kSphere;
  double radius_m = 0, length_m = 0;  // cylinder (along z), sphere
  double sx = 0, sy = 0, sz = 0;      // box edges [m]
};

// padding_m inflates radii and box edges; a cylinder keeps its length (it is a capsule's body,
// whose end spheres carry the padding).
std::string Geometry(const Shape& s, double padding_m) {
  switch (s.kind) {
    case Shape::kCylinder:
      return "<cylinder radius=\"" + Num(s.radius_m + padding_m) + "\" length=\"" +
             Num(s.length_m) + "\"/>";
    case Shape::kSphere:
      return "<sphere radius=\"" + Num(s.radius_m + padding_m) + "\"/>";
    case Shape::kBox:
      return "<box size=\"" +
             Triple(s.sx + 2 * padding_m, s.sy + 2 * padding_m, s.sz + 2 * padding_m) + "\"/>";
  }
  return "";
}

std::string ShapeElements(const Shape& s, double padding_m, const std::string& material) {
  const std::string origin = Origin(s.x, s.y, s.z);
  return "    <visual name=\"" + s.name + "\">" + origin + "<geometry>" + Geometry(s, 0) +
         "</geometry><material name=\"" + material + "\"/></visual>\n" + "    <collision name=\"" +
         s.name + "\">" + origin + "<geometry>" + Geometry(s, padding_m) +
         "</geometry></collision>\n";
}

// A capsule along the link frame's +z from 0 to length_m: a cylinder and two end spheres.
std::string Capsule(const std::string& name, double length_m, double radius_m, double padding_m,
                    const std::string& material) {
  Shape body{.name = name + "_body",
             .z = 0.5 * length_m,
             .kind = Shape::kCylinder,
             .radius_m = radius_m,
             .length_m = length_m};
  Shape start{.name = name + "_start", .kind = Shape::kSphere, .radius_m = radius_m};
  Shape end{.name = name + "_end", .z = length_m, .kind = Shape::kSphere, .radius_m = radius_m};
  return ShapeElements(body, padding_m, material) + ShapeElements(start, padding_m, material) +
         ShapeElements(end, padding_m, material);
}

// A box of the gripper (GripperBodiesOf), in its link's frame.
std::string GripperBox(const std::string& name, const BodyBox& b, double padding_m) {
  Shape s{.name = name,
          .x = b.center_m[0],
          .y = b.center_m[1],
          .z = b.center_m[2],
          .kind = Shape::kBox,
          .sx = 2 * b.half_m[0],
          .sy = 2 * b.half_m[1],
          .sz = 2 * b.half_m[2]};
  return ShapeElements(s, padding_m, "gripper");
}

// A box of the vehicle, given in the arm base frame (= the vehicle link's frame).
std::string VehicleBox(const std::string& name, const AlignedBoxSpec& b,
                       const std::string& material) {
  Shape s{.name = name,
          .x = 0.5 * (b.x_min_m + b.x_max_m),
          .y = 0.5 * (b.y_min_m + b.y_max_m),
          .z = 0.5 * (b.z_min_m + b.z_max_m),
          .kind = Shape::kBox,
          .sx = b.x_max_m - b.x_min_m,
          .sy = b.y_max_m - b.y_min_m,
          .sz = b.z_max_m - b.z_min_m};
  return ShapeElements(s, b.padding_m, material);
}

std::string Link(std::string_view name, const std::string& body = "") {
  if (body.empty()) return "  <link name=\"" + std::string(name) + "\"/>\n";
  return "  <link name=\"" + std::string(name) + "\">\n" + body + "  </link>\n";
}

std::string FixedJoint(const std::string& name, std::string_view parent, std::string_view child,
                       const std::string& origin) {
  return "  <joint name=\"" + name + "\" type=\"fixed\">\n    <parent link=\"" +
         std::string(parent) + "\"/><child link=\"" + std::string(child) + "\"/>\n    " + origin +
         "\n  </joint>\n";
}

struct Revolute {
  std::string name;
  std::string_view parent, child;
  std::string origin;
  const char* axis;
  const JointSpec* spec;
  double sign = 1;              // -1: a mirrored mimic joint
  const char* mimic = nullptr;  // the joint this one follows
};

std::string RevoluteJoint(const Revolute& j) {
  const JointSpec& s = *j.spec;
  const double lower = j.sign > 0 ? s.min_rad : -s.max_rad;
  const double upper = j.sign > 0 ? s.max_rad : -s.min_rad;
  std::string servos;
  for (const ServoSpec& servo : s.servos) {
    servos += StrFormat(" id %d (direction %+d)", servo.id, servo.direction);
  }
  std::string out = "  <!-- servos" + servos + "; max acceleration " +
                    Num(s.max_acceleration_rad_per_s2) + " rad/s^2 -->\n";
  out += "  <joint name=\"" + j.name + "\" type=\"revolute\">\n    <parent link=\"" +
         std::string(j.parent) + "\"/><child link=\"" + std::string(j.child) + "\"/>\n    " +
         j.origin + "\n    <axis xyz=\"" + j.axis + "\"/>\n";
  // URDF requires an effort limit; armplan models none (position, velocity, acceleration only).
  out += "    <limit lower=\"" + Num(lower) + "\" upper=\"" + Num(upper) +
         "\" effort=\"0\" velocity=\"" + Num(s.max_velocity_rad_per_s) + "\"/>\n";
  if (j.mimic) {
    out += "    <mimic joint=\"" + std::string(j.mimic) + "\" multiplier=\"" + Num(j.sign) +
           "\" offset=\"0\"/>\n";
  }
  return out + "  </joint>\n";
}

const char* kMaterials =
    "  <material name=\"arm\"><color rgba=\"0.85 0.55 0.15 1\"/></material>\n"
    "  <material name=\"gripper\"><color rgba=\"0.3 0.3 0.35 1\"/></material>\n"
    "  <material name=\"vehicle\"><color rgba=\"0.35 0.45 0.35 1\"/></material>\n"
    "  <material name=\"lidar\"><color rgba=\"0.15 0.15 0.2 1\"/></material>\n";

}  // namespace

std::array<std::string_view, kNumJoints> UrdfJointNames() {
  std::array<std::string_view, kNumJoints> names;
  for (std::size_t i = 0; i < kNumJoints; ++i) names[i] = JointName(i);
  return names;
}

std::string ArmModelToUrdf(const ArmModel& m) {
  const ArmGeometry& g = m.geometry;
  const GripperGeometry& grip = g.gripper;
  const CollisionGeometry& c = m.collision;
  const double half_pi = std::numbers::pi / 2;
  const GripperBodies bodies = GripperBodiesOf(grip);
  auto joint = [&](Joint j) { return std::string(JointName(j)); };

  std::string out = "<?xml version=\"1.0\"?>\n";
  out += "<!-- Generated by armplan from arm config '" + m.name +
         "' (planner/model/urdf.cc); do not edit: regenerate with armctl urdf. Frames follow "
         "REP-103 and docs/KINEMATICS.md; shapes are the collision model (docs/MOTION.md), the "
         "collision elements padded. The gripper centre is the midpoint of " +
         std::string(f::kLeftFingerCenter) + " and " + std::string(f::kRightFingerCenter) +
         ". -->\n";
  out += "<robot name=\"" + m.name + "\">\n" + kMaterials;

  std::string vehicle;
  if (c.configured) {
    vehicle = VehicleBox("chassis", c.chassis, "vehicle") +
              VehicleBox("lidar_housing", c.lidar_housing, "lidar");
  }
  out += Link(f::kVehicle, vehicle);
  out += Link(f::kArmBase);
  out += FixedJoint("arm_mount", f::kVehicle, f::kArmBase, Origin(0, 0, 0));
  out += Link(f::kLidar);
  out += FixedJoint(
      "lidar_mount", f::kArmBase, f::kLidar,
      Origin(m.lidar_mount.x_m, m.lidar_mount.y_m, m.lidar_mount.z_m, 0, 0, m.lidar_mount.yaw_rad));

  // Without a collision section the links have no shapes, only frames.
  auto capsule = [&](const char* name, double length_m, const LinkShape& s, const char* material) {
    return c.configured ? Capsule(name, length_m, s.radius_m, s.padding_m, material) : "";
  };
  auto finger = [&](const char* name) {
    return c.configured ? GripperBox(name, bodies.finger, c.finger_padding_m) : "";
  };
  out += Link(f::kTurntable);
  out += RevoluteJoint({joint(Joint::kBaseYaw), f::kArmBase, f::kTurntable, Origin(0, 0, 0),
                        "0 0 1", &m.joint(Joint::kBaseYaw)});
  // Shoulder axis at |A| (cos alpha, 0, sin alpha) from the turntable centre (seed Fig. 3).
  out += Link(f::kUpperArm, capsule("upper_arm", g.upper_arm_m, c.upper_arm, "arm"));
  out += RevoluteJoint({joint(Joint::kShoulder), f::kTurntable, f::kUpperArm,
                        Origin(g.shoulder_offset_m * std::cos(g.shoulder_elevation_rad), 0,
                               g.shoulder_offset_m * std::sin(g.shoulder_elevation_rad)),
                        "0 1 0", &m.joint(Joint::kShoulder)});
  // The forearm points forward at zero elbow: its frame is the upper arm's turned by pi/2.
  out += Link(f::kForearm, capsule("forearm", g.forearm_m, c.forearm, "arm"));
  out +=
      RevoluteJoint({joint(Joint::kElbow), f::kUpperArm, f::kForearm,
                     Origin(0, 0, g.upper_arm_m, 0, half_pi, 0), "0 1 0", &m.joint(Joint::kElbow)});
  // D is perpendicular to C_new (seed Fig. 7); the wrist roll turns about D.
  out += Link(f::kGripper, c.configured ? GripperBox("palm", bodies.palm, c.palm_padding_m) : "");
  out += RevoluteJoint({joint(Joint::kWristRoll), f::kForearm, f::kGripper,
                        Origin(0, 0, g.forearm_m, 0, -half_pi, 0), "0 0 1",
                        &m.joint(Joint::kWristRoll)});
  // Fingers turn about their pivots, +phi opening the left one (seed Fig. 6).
  out += Link(f::kLeftFinger, finger("left_finger"));
  out += RevoluteJoint({joint(Joint::kGripper), f::kGripper, f::kLeftFinger,
                        Origin(grip.pivot_offset_m, 0, grip.palm_reach_m), "0 1 0",
                        &m.joint(Joint::kGripper)});
  out += Link(f::kRightFinger, finger("right_finger"));
  out += RevoluteJoint({std::string(kRightFingerJoint), f::kGripper, f::kRightFinger,
                        Origin(-grip.pivot_offset_m, 0, grip.palm_reach_m), "0 1 0",
                        &m.joint(Joint::kGripper), -1, "gripper"});
  out += Link(f::kLeftFingerCenter);
  out += FixedJoint("left_finger_center_joint", f::kLeftFinger, f::kLeftFingerCenter,
                    Origin(0, 0, grip.finger_length_m));
  out += Link(f::kRightFingerCenter);
  out += FixedJoint("right_finger_center_joint", f::kRightFinger, f::kRightFingerCenter,
                    Origin(0, 0, grip.finger_length_m));
  return out + "</robot>\n";
}

}  // namespace armplan
