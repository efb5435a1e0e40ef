// JSON messages of the standard channels.
#include "server/view/messages.h"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>

#include "common/str_format.h"
#include "planner/model/urdf.h"
#include "server/view/channels.h"

namespace armplan::view {
namespace {

using nlohmann::json;

json Time(std::uint64_t time_ns) {
  return {{"sec", time_ns / 1000000000u}, {"nsec", time_ns % 1000000000u}};
}
json Vec(const Eigen::Vector3d& v) { return {{"x", v.x()}, {"y", v.y()}, {"z", v.z()}}; }
json Quat(const Eigen::Quaterniond& q) {
  return {{"x", q.x()}, {"y", q.y()}, {"z", q.z()}, {"w", q.w()}};
}
json Pose(const Eigen::Vector3d& p, const Eigen::Quaterniond& q = Eigen::Quaterniond::Identity()) {
  return {{"position", Vec(p)}, {"orientation", Quat(q)}};
}
json Rgba(const std::array<double, 4>& c) {
  return {{"r", c[0]}, {"g", c[1]}, {"b", c[2]}, {"a", c[3]}};
}
json Size(double x, double y, double z) { return Vec({x, y, z}); }
json KeyValue(const std::string& key, const std::string& value) {
  return {{"key", key}, {"value", value}};
}
// An entity with every primitive list present (empty), so that strict readers find them all.
json Entity(const std::string& id, std::uint64_t time_ns) {
  return {{"timestamp", Time(time_ns)},
          {"frame_id", kBaseFrame},
          {"id", id},
          {"lifetime", {{"sec", 0}, {"nsec", 0}}},
          {"frame_locked", false},
          {"metadata", json::array()},
          {"arrows", json::array()},
          {"cubes", json::array()},
          {"spheres", json::array()},
          {"cylinders", json::array()},
          {"lines", json::array()},
          {"triangles", json::array()},
          {"texts", json::array()},
          {"models", json::array()}};
}
json Cylinder(const Eigen::Vector3d& centre, const Eigen::Quaterniond& q, double dx, double dy,
              double height, const std::array<double, 4>& color) {
  return {{"pose", Pose(centre, q)},
          {"size", Size(dx, dy, height)},
          {"bottom_scale", 1.0},
          {"top_scale", 1.0},
          {"color", Rgba(color)}};
}
json Label(const Eigen::Vector3d& at, const std::string& text) {
  return {{"pose", Pose(at)},        {"billboard", true},           {"font_size", 14.0},
          {"scale_invariant", true}, {"color", Rgba({1, 1, 1, 1})}, {"text", text}};
}
// A SceneUpdate that replaces everything on its topic with these entities.
std::string ReplaceAll(json entities, std::uint64_t time_ns) {
  json deletion = {{"timestamp", Time(time_ns)}, {"type", 1}, {"id", ""}};
  return json{{"deletions", json::array({deletion})}, {"entities", std::move(entities)}}.dump();
}
// Finite numbers as they are; NaN and infinities (no range) as null.
json Finite(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }

}  // namespace

std::vector<NamedFrame> ArmFrames(const kinematics::ArmKinematics& kinematics,
                                  const JointVector& q_rad) {
  namespace uf = urdf_frames;
  const ArmModel& model = kinematics.model();
  const GripperGeometry& grip = model.geometry.gripper;
  const ArmJoints arm = {q_rad[0], q_rad[1], q_rad[2], q_rad[3]};
  const double phi = q_rad[4];
  const kinematics::LinkFrames f =
      kinematics.Frames(arm, model.GripperReachFromGripperAngle(phi));
  const MountTransform& m = model.lidar_mount;
  Eigen::Isometry3d lidar = Eigen::Isometry3d::Identity();
  lidar.translate(Eigen::Vector3d(m.x_m, m.y_m, m.z_m));
  lidar.rotate(Eigen::AngleAxisd(m.yaw_rad, Eigen::Vector3d::UnitZ()));
  // The finger joints of planner/model/urdf.cc: the pivots at (+-e, 0, D0) in the gripper frame,
  // each finger turned about y by +-phi (seed Fig. 6), its centre L along the finger's z.
  auto finger = [&](double sign) {
    Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
    p.translate(Eigen::Vector3d(sign * grip.pivot_offset_m, 0, grip.palm_reach_m));
    p.rotate(Eigen::AngleAxisd(sign * phi, Eigen::Vector3d::UnitY()));
    return p;
  };
  Eigen::Isometry3d centre = Eigen::Isometry3d::Identity();
  centre.translation() = Eigen::Vector3d(0, 0, grip.finger_length_m);
  auto in = [](const Eigen::Isometry3d& parent, const Eigen::Isometry3d& child) {
    return Eigen::Isometry3d(parent.inverse() * child);
  };
  auto name = [](std::string_view n) { return std::string(n); };
  return {
      {name(uf::kVehicle), name(uf::kArmBase), Eigen::Isometry3d::Identity()},
      {name(uf::kArmBase), name(uf::kLidar), lidar},
      {name(uf::kArmBase), name(uf::kTurntable), f.turntable},
      {name(uf::kTurntable), name(uf::kUpperArm), in(f.turntable, f.upper_arm)},
      {name(uf::kUpperArm), name(uf::kForearm), in(f.upper_arm, f.forearm)},
      {name(uf::kForearm), name(uf::kGripper), in(f.forearm, f.gripper)},
      {name(uf::kGripper), name(uf::kLeftFinger), finger(+1)},
      {name(uf::kGripper), name(uf::kRightFinger), finger(-1)},
      {name(uf::kLeftFinger), name(uf::kLeftFingerCenter), centre},
      {name(uf::kRightFinger), name(uf::kRightFingerCenter), centre},
      {name(uf::kGripper), kToolFrame, in(f.gripper, f.tool)},
  };
}

std::string FrameTransformsJson(const std::vector<NamedFrame>& frames, std::uint64_t time_ns) {
  json transforms = json::array();
  for (const NamedFrame& f : frames) {
    transforms.push_back({{"timestamp", Time(time_ns)},
                          {"parent_frame_id", f.parent},
                          {"child_frame_id", f.child},
                          {"translation", Vec(f.pose.translation())},
                          {"rotation", Quat(Eigen::Quaterniond(f.pose.rotation()))}});
  }
  return json{{"transforms", std::move(transforms)}}.dump();
}

std::string JointStateJson(const ArmModel& model, const dynamixel::ArmFeedback& feedback,
                           std::uint64_t time_ns, std::uint64_t seq) {
  // AX-18A: speed 0.111 rpm per unit, load 0.1 % of the maximum torque per unit (e-Manual).
  constexpr double kRadPerSPerUnit = 0.111 * 2 * std::numbers::pi / 60;
  json name = json::array(), position = json::array(), velocity = json::array(),
       effort = json::array();
  for (std::size_t j = 0; j < kNumJoints; ++j) {
    name.push_back(std::string(JointName(j)));
    position.push_back(feedback.joints_rad[j]);
    double speed = 0, load = 0;
    const JointSpec& spec = model.joints[j];
    if (!spec.servos.empty()) {
      for (const dynamixel::ServoFeedback& s : feedback.servos) {
        if (s.id != spec.servos.front().id) continue;
        speed = spec.servos.front().direction * s.speed * kRadPerSPerUnit;
        load = spec.servos.front().direction * s.load * 0.001;
      }
    }
    velocity.push_back(speed);
    effort.push_back(load);
  }
  return json{{"timestamp", Time(time_ns)}, {"name", name},     {"position", position},
              {"velocity", velocity},       {"effort", effort}, {"seq", seq}}
      .dump();
}

std::string LaserScanJson(const perception::LaserScan& scan, std::uint64_t time_ns) {
  json ranges = json::array();
  for (std::size_t i = 0; i < scan.ranges_m.size(); ++i) {
    const bool valid = perception::ClassifyRay(scan, i) == perception::RayStatus::kValid;
    ranges.push_back(valid ? Finite(scan.ranges_m[i]) : json(nullptr));
  }
  const double end = scan.ranges_m.empty() ? scan.angle_min_rad
                                           : perception::RayAngle(scan, scan.ranges_m.size() - 1);
  return json{{"timestamp", Time(time_ns)},
              {"frame_id", kLidarFrame},
              {"pose", Pose(Eigen::Vector3d::Zero())},
              {"start_angle", scan.angle_min_rad},
              {"end_angle", end},
              {"ranges", std::move(ranges)},
              {"intensities", json::array()}}
      .dump();
}

std::array<double, 4> VerdictColor(const perception::Target& target, bool chosen) {
  if (chosen) return {0.1, 0.45, 1.0, 0.9};
  switch (target.verdict) {
    case perception::TargetVerdict::kGraspable:
      return {0.1, 0.8, 0.2, 0.8};
    case perception::TargetVerdict::kArm:
      return {0.6, 0.6, 0.6, 0.5};
    default:
      return {0.9, 0.2, 0.15, 0.7};
  }
}

std::string TargetsJson(const ArmModel& model, const perception::Detection& detection,
                        std::uint64_t time_ns) {
  constexpr double kDrawnHeightM = 0.10;  // the scan sees a slice: draw a short column
  const double z = model.lidar_mount.z_m;
  json entities = json::array();
  for (std::size_t i = 0; i < detection.targets.size(); ++i) {
    const perception::Target& t = detection.targets[i];
    const bool chosen = static_cast<int>(i) == detection.chosen_index;
    json e = Entity(StrFormat("target%zu", i), time_ns);
    const Eigen::Vector3d centre(t.center_arm_m.x(), t.center_arm_m.y(), z);
    const double d = std::max(2 * t.radius_m, 0.004);
    e["cylinders"].push_back(Cylinder(centre, Eigen::Quaterniond::Identity(), d, d, kDrawnHeightM,
                                      VerdictColor(t, chosen)));
    // The centre's 3-sigma ellipse: axes from the covariance's eigenvectors.
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(t.center_covariance_m2);
    const Eigen::Vector2d sd = eig.eigenvalues().cwiseMax(0).cwiseSqrt();
    const Eigen::Vector2d axis = eig.eigenvectors().col(0);
    const Eigen::Quaterniond yaw(
        Eigen::AngleAxisd(std::atan2(axis.y(), axis.x()), Eigen::Vector3d::UnitZ()));
    e["cylinders"].push_back(Cylinder(centre + Eigen::Vector3d(0, 0, kDrawnHeightM / 2 + 0.002),
                                      yaw, std::max(6 * sd(0), 0.001), std::max(6 * sd(1), 0.001),
                                      0.002, {1.0, 0.85, 0.1, 0.6}));
    const std::string verdict(perception::TargetVerdictName(t.verdict));
    e["texts"].push_back(Label(centre + Eigen::Vector3d(0, 0, kDrawnHeightM / 2 + 0.03),
                               chosen ? verdict + " (chosen)" : verdict));
    e["metadata"] = json::array(
        {KeyValue("verdict", verdict), KeyValue("reason", perception::VerdictMessage(t)),
         KeyValue("chosen", chosen ? "true" : "false"),
         KeyValue("shape", std::string(perception::TargetShapeName(t.shape))),
         KeyValue("radius_m", StrFormat("%.4f", t.radius_m)),
         KeyValue("center_sigma_m", StrFormat("%.4f", t.center_sigma_m)),
         KeyValue("radius_sigma_m", StrFormat("%.4f", t.radius_sigma_m)),
         KeyValue("reach_m", StrFormat("%.4f", t.reach_m))});
    entities.push_back(std::move(e));
  }
  return ReplaceAll(std::move(entities), time_ns);
}

std::vector<Eigen::Vector3d> GripperPath(const kinematics::ArmKinematics& kinematics,
                                         const motion::JointTrajectory& trajectory,
                                         double gripper_rad) {
  const double reach_m = kinematics.model().GripperReachFromGripperAngle(gripper_rad);
  std::vector<Eigen::Vector3d> path;
  path.reserve(trajectory.points.size());
  for (const motion::TrajectoryPoint& p : trajectory.points) {
    path.push_back(kinematics.GripperCenter(p.positions_rad, reach_m));
  }
  return path;
}

std::string PlanJson(const std::vector<Eigen::Vector3d>& path_m, double duration_s,
                     std::uint64_t time_ns) {
  json entities = json::array();
  if (!path_m.empty()) {
    json e = Entity("plan", time_ns);
    json points = json::array();
    for (const Eigen::Vector3d& p : path_m) points.push_back(Vec(p));
    e["lines"].push_back({{"type", 0},  // LINE_STRIP
                          {"pose", Pose(Eigen::Vector3d::Zero())},
                          {"thickness", 0.004},
                          {"scale_invariant", false},
                          {"points", std::move(points)},
                          {"color", Rgba({1.0, 0.55, 0.0, 1.0})},
                          {"colors", json::array()},
                          {"indices", json::array()}});
    e["metadata"] = json::array({KeyValue("duration_s", StrFormat("%.3f", duration_s)),
                                 KeyValue("points", StrFormat("%zu", path_m.size()))});
    entities.push_back(std::move(e));
  }
  return ReplaceAll(std::move(entities), time_ns);
}

std::string GrabLogJson(const grab::GrabEvent& event, std::uint64_t time_ns) {
  int level = 2;  // INFO
  if (event.state == grab::GrabState::kFault) {
    level = 4;  // ERROR
  } else if (event.final && event.outcome != grab::GrabOutcome::kSucceeded) {
    level = 3;  // WARNING
  }
  std::string text =
      StrFormat("%s -> %s [%s] %s", grab::GrabStateName(event.previous),
                grab::GrabStateName(event.state), event.condition.c_str(), event.message.c_str());
  if (event.final) text += StrFormat(" (%s)", grab::GrabOutcomeName(event.outcome));
  return json{{"timestamp", Time(time_ns)},
              {"level", level},
              {"message", text},
              {"name", "grab"},
              {"file", ""},
              {"line", 0}}
      .dump();
}

std::vector<SimObjectShape> SceneShapes(const hokuyo::SceneFile& scene, double wall_thickness_m) {
  std::vector<SimObjectShape> out;
  const perception::PlanarScene& p = scene.scene;
  for (std::size_t i = 0; i < p.cylinders.size(); ++i) {
    out.push_back(
        {.name = StrFormat("cylinder%zu", i),
         .kind = SimObjectShape::Kind::kCylinder,
         .radius_m = p.cylinders[i].radius_m,
         .height_m = i < scene.cylinder_physics.size() ? scene.cylinder_physics[i].height_m : 0.1});
  }
  for (std::size_t i = 0; i < p.boxes.size(); ++i) {
    out.push_back({.name = StrFormat("box%zu", i),
                   .kind = SimObjectShape::Kind::kBox,
                   .size_x_m = p.boxes[i].size_x_m,
                   .size_y_m = p.boxes[i].size_y_m,
                   .height_m = i < scene.box_physics.size() ? scene.box_physics[i].height_m : 0.1});
  }
  for (std::size_t i = 0; i < p.walls.size(); ++i) {
    const perception::SceneWall& w = p.walls[i];
    out.push_back({.name = StrFormat("wall%zu", i),
                   .kind = SimObjectShape::Kind::kWall,
                   .size_x_m = std::hypot(w.x2_m - w.x1_m, w.y2_m - w.y1_m),
                   .size_y_m = wall_thickness_m,
                   .height_m = scene.wall_height_m});
  }
  return out;
}

std::string TruthJson(const rpc::SimTruth& truth, const std::vector<SimObjectShape>& shapes,
                      std::uint64_t time_ns) {
  json entities = json::array();
  for (const rpc::SimObjectTruth& o : truth.objects) {
    const SimObjectShape* shape = nullptr;
    for (const SimObjectShape& s : shapes) {
      if (s.name == o.name) shape = &s;
    }
    json e = Entity("truth_" + o.name, time_ns);
    const std::array<double, 4> color = o.grasped  ? std::array<double, 4>{0.2, 0.6, 1.0, 0.5}
                                        : o.tipped ? std::array<double, 4>{1.0, 0.3, 0.3, 0.5}
                                                   : std::array<double, 4>{0.8, 0.8, 0.8, 0.35};
    if (!shape) {
      e["spheres"].push_back({{"pose", Pose(o.position_m, o.orientation)},
                              {"size", Size(0.02, 0.02, 0.02)},
                              {"color", Rgba(color)}});
    } else if (shape->kind == SimObjectShape::Kind::kCylinder) {
      e["cylinders"].push_back(Cylinder(o.position_m, o.orientation, 2 * shape->radius_m,
                                        2 * shape->radius_m, shape->height_m, color));
    } else {
      e["cubes"].push_back({{"pose", Pose(o.position_m, o.orientation)},
                            {"size", Size(shape->size_x_m, shape->size_y_m, shape->height_m)},
                            {"color", Rgba(color)}});
    }
    e["metadata"] =
        json::array({KeyValue("name", o.name), KeyValue("grasped", o.grasped ? "true" : "false"),
                     KeyValue("tipped", o.tipped ? "true" : "false"),
                     KeyValue("static", o.is_static ? "true" : "false"),
                     KeyValue("tilt_rad", StrFormat("%.4f", o.tilt_rad)),
                     KeyValue("speed_m_per_s", StrFormat("%.4f", o.speed_m_per_s)),
                     KeyValue("sim_time_s", StrFormat("%.4f", truth.time_s))});
    entities.push_back(std::move(e));
  }
  return ReplaceAll(std::move(entities), time_ns);
}

std::string RobotDescriptionJson(const std::string& urdf) { return json{{"data", urdf}}.dump(); }

}  // namespace armplan::view
