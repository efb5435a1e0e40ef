// MJCF text for the twin, generated from the arm config and the scene (one source of truth).
//
// Body frames follow planner/kinematics/forward_kinematics.cc exactly, so MuJoCo's joint angles
// are armplan's: turntable Rz(yaw); upper arm at |A|(cos a, 0, sin a) turned Ry(shoulder);
// forearm at |B| along the upper arm's z, Ry(pi/2) then Ry(elbow); gripper at |C_new| along the
// forearm's z, Ry(-pi/2) then Rz(wrist_roll); each finger pivots at (+-e, 0, D0) in the gripper
// frame about +-y by the gripper angle, its centre L along its own z (seed Fig. 6).
#include <cmath>
#include <iomanip>
#include <numbers>
#include <sstream>

#include "drivers/twin/twin.h"

namespace armplan::twin {
namespace {

// Shortest round-trip text for a double, so the model has the config's exact numbers.
std::string N(double v) {
  std::ostringstream s;
  s << std::setprecision(17) << v;
  return s.str();
}
std::string V3(double x, double y, double z) { return N(x) + " " + N(y) + " " + N(z); }
// Quaternion (w x y z) of a rotation by angle about +y or +z.
std::string QuatAboutY(double a) { return N(std::cos(a / 2)) + " 0 " + N(std::sin(a / 2)) + " 0"; }
std::string QuatAboutZ(double a) { return N(std::cos(a / 2)) + " 0 0 " + N(std::sin(a / 2)); }

std::string JointAttributes(const JointSpec& j, const TwinOptions& o, double armature) {
  return "limited=\"true\" range=\"" + N(j.min_rad) + " " + N(j.max_rad) + "\" armature=\"" +
         N(armature) + "\" damping=\"" + N(o.gear_damping_n_m_s) + "\" frictionloss=\"" +
         N(o.gear_friction_n_m) + "\"";
}

std::string BoxGeom(const std::string& name, const AlignedBoxSpec& b, const char* rgba) {
  return "<geom name=\"" + name + "\" type=\"box\" pos=\"" +
         V3((b.x_min_m + b.x_max_m) / 2, (b.y_min_m + b.y_max_m) / 2, (b.z_min_m + b.z_max_m) / 2) +
         "\" size=\"" +
         V3((b.x_max_m - b.x_min_m) / 2, (b.y_max_m - b.y_min_m) / 2, (b.z_max_m - b.z_min_m) / 2) +
         "\" rgba=\"" + rgba + "\"/>\n";
}

// The inputs GenerateMjcf needs beyond ArmModel::Validate's checks.
Status ValidateInputs(const ArmModel& model, const hokuyo::SceneFile& scene, const TwinOptions& o) {
  if (Status s = model.Validate(); !s.ok()) return s;
  if (!model.collision.configured) {
    return FailedPreconditionError(
        "twin: expected a collision section in the arm config (link radii, chassis, LIDAR "
        "housing), got none");
  }
  if (scene.cylinder_physics.size() != scene.scene.cylinders.size() ||
      scene.box_physics.size() != scene.scene.boxes.size()) {
    return InvalidArgumentError("twin: expected one physics entry per scene object, got " +
                                std::to_string(scene.cylinder_physics.size()) + " for " +
                                std::to_string(scene.scene.cylinders.size()) + " cylinders");
  }
  if (!(o.timestep_s > 0 && o.timestep_s <= 0.01)) {
    return InvalidArgumentError("twin: expected a timestep in (0, 0.01] s, got " + N(o.timestep_s));
  }
  if (!(o.contact_time_constant_s >= 2 * o.timestep_s)) {
    return InvalidArgumentError("twin: expected a contact time constant >= 2 timesteps (" +
                                N(2 * o.timestep_s) + " s), got " + N(o.contact_time_constant_s));
  }
  return OkStatus();
}

// The model's options, the ground, the chassis and the LIDAR; opens <worldbody>.
void WriteWorld(std::ostringstream& x, const ArmModel& model, const TwinOptions& o) {
  const CollisionGeometry& c = model.collision;
  x << "<mujoco model=\"armplan_twin_" << model.name << "\">\n"
    << "<compiler angle=\"radian\"/>\n"
    // Elliptic cones with a high impratio keep a friction grasp from creeping.
    << "<option timestep=\"" << N(o.timestep_s)
    << "\" integrator=\"Euler\" cone=\"elliptic\" impratio=\"10\" noslip_iterations=\""
    << o.noslip_iterations << "\"/>\n"
    << "<size nconmax=\"400\" njmax=\"2000\"/>\n"
    << "<default><geom friction=\"0.6 0.005 0.0001\" rgba=\"0.6 0.6 0.6 1\"/></default>\n"
    << "<worldbody>\n"
    << "<geom name=\"ground\" type=\"plane\" size=\"10 10 0.1\" pos=\"0 0 " << N(c.ground_z_m)
    << "\" rgba=\"0.3 0.35 0.3 1\"/>\n"
    << BoxGeom("chassis", c.chassis, "0.2 0.2 0.25 1") << "<body name=\"lidar_housing\">"
    << BoxGeom("lidar_housing", c.lidar_housing, "0.1 0.1 0.1 1") << "</body>\n"
    << "<site name=\"lidar\" pos=\""
    << V3(model.lidar_mount.x_m, model.lidar_mount.y_m, model.lidar_mount.z_m) << "\" quat=\""
    << QuatAboutZ(model.lidar_mount.yaw_rad) << "\" size=\"0.01\"/>\n";
}

// The arm: turntable, upper arm, forearm, gripper and its two fingers.
void WriteArm(std::ostringstream& x, const ArmModel& model, const TwinOptions& o) {
  const CollisionGeometry& c = model.collision;
  const ArmGeometry& g = model.geometry;
  const GripperGeometry& gr = g.gripper;
  const double a_r = g.shoulder_offset_m * std::cos(g.shoulder_elevation_rad);
  const double a_z = g.shoulder_offset_m * std::sin(g.shoulder_elevation_rad);
  const double pi = std::numbers::pi;
  // The gripper's bodies from its one description (the planner's collision boxes are these).
  const GripperBodies bodies = GripperBodiesOf(gr);
  auto box = [](const BodyBox& b) {
    return "type=\"box\" pos=\"" + V3(b.center_m[0], b.center_m[1], b.center_m[2]) +
           "\" size=\"" + V3(b.half_m[0], b.half_m[1], b.half_m[2]) + "\"";
  };
  const auto& J = model.joints;
  x << "<body name=\"turntable\">\n"
    << "<joint name=\"base_yaw\" type=\"hinge\" axis=\"0 0 1\" "
    << JointAttributes(J[0], o, o.armature_kg_m2)
    << "/>\n"
    // The turntable sits in the chassis deck: inertia only, no contacts.
    << "<geom name=\"turntable\" type=\"cylinder\" size=\"0.03 0.005\" pos=\"0 0 -0.005\" "
       "contype=\"0\" conaffinity=\"0\" mass=\""
    << N(o.turntable_mass_kg) << "\"/>\n"
    << "<body name=\"upper_arm\" pos=\"" << V3(a_r, 0, a_z) << "\">\n"
    << "<joint name=\"shoulder\" type=\"hinge\" axis=\"0 1 0\" "
    << JointAttributes(J[1], o, 2 * o.armature_kg_m2) << "/>\n"
    << "<geom name=\"upper_arm\" type=\"capsule\" fromto=\"0 0 0 0 0 " << N(g.upper_arm_m)
    << "\" size=\"" << N(c.upper_arm.radius_m) << "\" mass=\"" << N(o.upper_arm_mass_kg) << "\"/>\n"
    << "<body name=\"forearm\" pos=\"0 0 " << N(g.upper_arm_m) << "\" quat=\"" << QuatAboutY(pi / 2)
    << "\">\n"
    << "<joint name=\"elbow\" type=\"hinge\" axis=\"0 1 0\" "
    << JointAttributes(J[2], o, 2 * o.armature_kg_m2) << "/>\n"
    << "<geom name=\"forearm\" type=\"capsule\" fromto=\"0 0 0 0 0 " << N(g.forearm_m)
    << "\" size=\"" << N(c.forearm.radius_m) << "\" mass=\"" << N(o.forearm_mass_kg) << "\"/>\n"
    << "<body name=\"gripper\" pos=\"0 0 " << N(g.forearm_m) << "\" quat=\"" << QuatAboutY(-pi / 2)
    << "\">\n"
    << "<joint name=\"wrist_roll\" type=\"hinge\" axis=\"0 0 1\" "
    << JointAttributes(J[3], o, o.armature_kg_m2)
    << "/>\n"
    // The wrist and gripper servos end at the finger pivot line: the palm box.
    << "<geom name=\"palm\" " << box(bodies.palm) << " mass=\"" << N(o.palm_mass_kg) << "\"/>\n"
    << "<site name=\"tool_axis\" pos=\"0 0 0\" size=\"0.005\"/>\n";
  for (int side : {+1, -1}) {
    const std::string name = side > 0 ? "finger_right" : "finger_left";
    const std::string joint = side > 0 ? "gripper" : "gripper_left";
    // One gripper servo turns both fingers through gears: the left finger is coupled by an
    // equality constraint and carries little armature of its own.
    const double armature = side > 0 ? o.armature_kg_m2 : 1e-4;
    x << "<body name=\"" << name << "\" pos=\"" << V3(side * gr.pivot_offset_m, 0, gr.palm_reach_m)
      << "\">\n"
      << "<joint name=\"" << joint << "\" type=\"hinge\" axis=\"0 " << side << " 0\" "
      << JointAttributes(J[4], o, armature) << "/>\n"
      << "<geom name=\"" << name << "\" " << box(bodies.finger) << " condim=\"4\" solref=\"" << N(o.contact_time_constant_s) << " 1\" friction=\""
      << N(o.finger_friction) << " 0.005 0.0001\" mass=\"" << N(o.finger_mass_kg)
      << "\" rgba=\"0.8 0.5 0.2 1\"/>\n"
      << "<site name=\"" << name << "_center\" pos=\"0 0 " << N(gr.finger_length_m)
      << "\" size=\"0.003\"/>\n"
      << "</body>\n";
  }
  x << "</body>\n</body>\n</body>\n</body>\n";
}

// Scene objects: LIDAR frame -> arm base frame through the mount, standing on the ground.
Status WriteSceneObjects(std::ostringstream& x, const ArmModel& model,
                         const hokuyo::SceneFile& scene, const TwinOptions& o) {
  const CollisionGeometry& c = model.collision;
  const MountTransform& mt = model.lidar_mount;
  const double cy = std::cos(mt.yaw_rad), sy = std::sin(mt.yaw_rad);
  auto to_base = [&](double xl, double yl) {
    return std::array<double, 2>{mt.x_m + cy * xl - sy * yl, mt.y_m + sy * xl + cy * yl};
  };
  for (std::size_t i = 0; i < scene.scene.cylinders.size(); ++i) {
    const perception::SceneCylinder& cyl = scene.scene.cylinders[i];
    const hokuyo::ObjectPhysics& p = scene.cylinder_physics[i];
    const auto xy = to_base(cyl.center_x_m, cyl.center_y_m);
    const std::string name = "cylinder" + std::to_string(i);
    x << "<body name=\"" << name << "\" pos=\"" << V3(xy[0], xy[1], c.ground_z_m + p.height_m / 2)
      << "\">" << (p.is_static ? "" : "<freejoint/>") << "<geom name=\"" << name
      << "\" type=\"cylinder\" size=\"" << N(cyl.radius_m) << " " << N(p.height_m / 2)
      // condim 6 with rolling friction: without it a cylinder set down a little tilted rolls
      // on its rim for minutes (a precessing coin) instead of settling as a real one does.
      << "\" condim=\"6\" solref=\"" << N(o.contact_time_constant_s) << " 1\" friction=\""
      << N(p.friction) << " 0.005 " << N(o.object_rolling_friction_m) << "\" mass=\""
      << N(p.mass_kg) << "\" rgba=\"0.2 0.4 0.8 1\"/></body>\n";
  }
  for (std::size_t i = 0; i < scene.scene.boxes.size(); ++i) {
    const perception::SceneBox& b = scene.scene.boxes[i];
    const hokuyo::ObjectPhysics& p = scene.box_physics[i];
    const auto xy = to_base(b.center_x_m, b.center_y_m);
    const std::string name = "box" + std::to_string(i);
    x << "<body name=\"" << name << "\" pos=\"" << V3(xy[0], xy[1], c.ground_z_m + p.height_m / 2)
      << "\" quat=\"" << QuatAboutZ(b.yaw_rad + mt.yaw_rad) << "\">"
      << (p.is_static ? "" : "<freejoint/>") << "<geom name=\"" << name << "\" type=\"box\" size=\""
      << V3(b.size_x_m / 2, b.size_y_m / 2, p.height_m / 2) << "\" friction=\"" << N(p.friction)
      << " 0.005 0.0001\" mass=\"" << N(p.mass_kg) << "\" rgba=\"0.7 0.5 0.3 1\"/></body>\n";
  }
  for (std::size_t i = 0; i < scene.scene.walls.size(); ++i) {
    const perception::SceneWall& w = scene.scene.walls[i];
    const auto a = to_base(w.x1_m, w.y1_m), b = to_base(w.x2_m, w.y2_m);
    const double dx = b[0] - a[0], dy = b[1] - a[1];
    const double len = std::hypot(dx, dy);
    if (!(len > 0)) {
      return InvalidArgumentError("twin: wall " + std::to_string(i) +
                                  ": expected two distinct end points, got one");
    }
    // The segment is the wall's face toward the LIDAR; the thickness goes behind it.
    double nx = -dy / len, ny = dx / len;
    const double mx = (a[0] + b[0]) / 2, my = (a[1] + b[1]) / 2;
    if (nx * (mx - mt.x_m) + ny * (my - mt.y_m) < 0) nx = -nx, ny = -ny;
    const double t = o.wall_thickness_m / 2;
    const std::string name = "wall" + std::to_string(i);
    x << "<body name=\"" << name << "\" pos=\""
      << V3(mx + nx * t, my + ny * t, c.ground_z_m + scene.wall_height_m / 2) << "\" quat=\""
      << QuatAboutZ(std::atan2(dy, dx)) << "\"><geom name=\"" << name << "\" type=\"box\" size=\""
      << V3(len / 2, t, scene.wall_height_m / 2) << "\" rgba=\"0.8 0.8 0.8 1\"/></body>\n";
  }
  return OkStatus();
}

// Closes <worldbody>: the excluded contact pairs, the finger coupling, one motor per servo.
void WriteContactsAndActuators(std::ostringstream& x, const ArmModel& model) {
  x << "</worldbody>\n"
    // The upper arm and the palm do not collide: the forearm and wrist U-brackets straddle the
    // upper arm (the neutral pose folds the forearm down beside it), as in the planner's
    // collision model (docs/MOTION.md); with the pair in contact the arm could not reach neutral.
    << "<contact><exclude body1=\"finger_left\" body2=\"finger_right\"/>"
       "<exclude body1=\"upper_arm\" body2=\"gripper\"/></contact>\n"
    << "<equality><joint joint1=\"gripper_left\" joint2=\"gripper\" polycoef=\"0 1 0 0 0\"/>"
       "</equality>\n"
    << "<actuator>\n";
  for (std::size_t j = 0; j < kNumJoints; ++j) {
    for (const ServoSpec& s : model.joints[j].servos) {
      x << "<motor name=\"servo" << s.id << "\" joint=\"" << JointName(j)
        << "\" gear=\"1\" ctrllimited=\"false\"/>\n";
    }
  }
  x << "</actuator>\n</mujoco>\n";
}

}  // namespace

StatusOr<std::string> GenerateMjcf(const ArmModel& model, const hokuyo::SceneFile& scene,
                                   const TwinOptions& o) {
  RETURN_IF_ERROR(ValidateInputs(model, scene, o));
  std::ostringstream x;
  WriteWorld(x, model, o);
  WriteArm(x, model, o);
  RETURN_IF_ERROR(WriteSceneObjects(x, model, scene, o));
  WriteContactsAndActuators(x, model);
  return x.str();
}

}  // namespace armplan::twin
