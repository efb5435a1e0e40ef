// YAML <-> ArmModel with strict checking of keys and types.
#include "planner/model/arm_config.h"

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <initializer_list>
#include <limits>
#include <set>
#include <sstream>

namespace armplan {
namespace {

// Reads one YAML mapping, remembering which keys were consumed so that unknown keys (typos)
// are reported instead of silently ignored. The first error wins.
class MapReader {
 public:
  MapReader(const YAML::Node& node, std::string path, Status* error)
      : node_(node), path_(std::move(path)), error_(error) {
    if (error_->ok() && !node_.IsMap()) {
      Fail(path_.empty() ? "document" : path_, "a mapping");
    }
  }

  double Double(const std::string& key) { return Scalar<double>(key, "a number"); }
  int Int(const std::string& key) { return Scalar<int>(key, "an integer"); }

  std::string String(const std::string& key) {
    YAML::Node n = Get(key);
    if (!n) return {};
    if (!n.IsScalar()) {
      Fail(Key(key), "a string", n);
      return {};
    }
    return n.as<std::string>();
  }

  MapReader Map(const std::string& key) {
    YAML::Node n = Get(key);
    return MapReader(n ? n : YAML::Node(YAML::NodeType::Map), Key(key), error_);
  }

  YAML::Node Sequence(const std::string& key) {
    YAML::Node n = Get(key);
    if (n && !n.IsSequence()) Fail(Key(key), "a list", n);
    return n && n.IsSequence() ? n : YAML::Node(YAML::NodeType::Sequence);
  }

  //! True when the optional key is present (and marks it as known).
  bool Has(const std::string& key) {
    used_.insert(key);
    if (!error_->ok() || !node_.IsMap()) return false;
    YAML::Node n = node_[key];
    return n && !n.IsNull();
  }

  std::string Key(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  //! Reports keys present in the file that no one asked for.
  void RejectUnknownKeys() {
    if (!error_->ok() || !node_.IsMap()) return;
    for (const auto& kv : node_) {
      const std::string k = kv.first.as<std::string>();
      if (!used_.count(k)) {
        std::string known;
        for (const auto& u : used_) known += (known.empty() ? "" : ", ") + u;
        *error_ = InvalidArgumentError(Key(k) + ": unknown key; expected one of: " + known);
        return;
      }
    }
  }

  void Fail(const std::string& key, const std::string& expected, const YAML::Node& got) {
    std::ostringstream s;
    s << got;
    Fail(key, expected + ", got '" + s.str() + "'");
  }
  void Fail(const std::string& key, const std::string& what) {
    if (error_->ok()) *error_ = InvalidArgumentError(key + ": expected " + what);
  }

 private:
  // The key's value as T, or 0 (missing, or not a T: the error says what was expected).
  template <typename T>
  T Scalar(const std::string& key, const std::string& expected) {
    YAML::Node n = Get(key);
    if (!n) return T{};
    try {
      return n.as<T>();
    } catch (const YAML::Exception&) {
      Fail(Key(key), expected, n);
      return T{};
    }
  }

  YAML::Node Get(const std::string& key) {
    used_.insert(key);
    if (!error_->ok() || !node_.IsMap()) return YAML::Node();
    YAML::Node n = node_[key];
    if (!n || n.IsNull()) {
      Fail(Key(key), "a value (the key is missing)");
      return YAML::Node();
    }
    return n;
  }

  YAML::Node node_;
  std::string path_;
  Status* error_;
  std::set<std::string> used_;
};

JointSpec ReadJoint(MapReader joint, Status* error) {
  JointSpec j;
  j.min_rad = joint.Double("min_rad");
  j.max_rad = joint.Double("max_rad");
  j.max_velocity_rad_per_s = joint.Double("max_velocity_rad_per_s");
  j.max_acceleration_rad_per_s2 = joint.Double("max_acceleration_rad_per_s2");
  YAML::Node servos = joint.Sequence("servos");
  for (std::size_t k = 0; k < servos.size() && error->ok(); ++k) {
    MapReader s(servos[k], joint.Key("servos[" + std::to_string(k) + "]"), error);
    ServoSpec spec;
    spec.id = s.Int("id");
    spec.direction = s.Int("direction");
    spec.zero_offset_ticks = s.Int("zero_offset_ticks");
    s.RejectUnknownKeys();
    j.servos.push_back(spec);
  }
  joint.RejectUnknownKeys();
  return j;
}

LinkShape ReadLink(MapReader link) {
  LinkShape l;
  l.radius_m = link.Double("radius_m");
  l.padding_m = link.Double("padding_m");
  link.RejectUnknownKeys();
  return l;
}

AlignedBoxSpec ReadBox(MapReader box) {
  AlignedBoxSpec b;
  b.x_min_m = box.Double("x_min_m");
  b.x_max_m = box.Double("x_max_m");
  b.y_min_m = box.Double("y_min_m");
  b.y_max_m = box.Double("y_max_m");
  b.z_min_m = box.Double("z_min_m");
  b.z_max_m = box.Double("z_max_m");
  b.padding_m = box.Double("padding_m");
  box.RejectUnknownKeys();
  return b;
}

CollisionGeometry ReadCollision(MapReader c) {
  CollisionGeometry g;
  g.configured = true;
  MapReader links = c.Map("links");
  g.upper_arm = ReadLink(links.Map("upper_arm"));
  g.forearm = ReadLink(links.Map("forearm"));
  g.palm_padding_m = links.Double("palm_padding_m");
  g.finger_padding_m = links.Double("finger_padding_m");
  links.RejectUnknownKeys();
  g.ground_z_m = c.Double("ground_z_m");
  g.chassis = ReadBox(c.Map("chassis"));
  g.lidar_housing = ReadBox(c.Map("lidar_housing"));
  g.workspace_resolution_m = c.Double("workspace_resolution_m");
  c.RejectUnknownKeys();
  return g;
}

void WriteLink(YAML::Emitter& out, const char* key, const LinkShape& l) {
  out << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginMap;
  out << YAML::Key << "radius_m" << YAML::Value << l.radius_m;
  out << YAML::Key << "padding_m" << YAML::Value << l.padding_m;
  out << YAML::EndMap;
}

void WriteBox(YAML::Emitter& out, const char* key, const AlignedBoxSpec& b) {
  out << YAML::Key << key << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "x_min_m" << YAML::Value << b.x_min_m;
  out << YAML::Key << "x_max_m" << YAML::Value << b.x_max_m;
  out << YAML::Key << "y_min_m" << YAML::Value << b.y_min_m;
  out << YAML::Key << "y_max_m" << YAML::Value << b.y_max_m;
  out << YAML::Key << "z_min_m" << YAML::Value << b.z_min_m;
  out << YAML::Key << "z_max_m" << YAML::Value << b.z_max_m;
  out << YAML::Key << "padding_m" << YAML::Value << b.padding_m;
  out << YAML::EndMap;
}

}  // namespace

StatusOr<ArmModel> ParseArmModel(std::string_view yaml_text, std::string_view source_name) {
  const std::string prefix = std::string(source_name) + ": ";
  YAML::Node root;
  try {
    root = YAML::Load(std::string(yaml_text));
  } catch (const YAML::ParserException& e) {
    return InvalidArgumentError(prefix + "not valid YAML: " + e.what());
  }
  // The layout before the gripper was described once (geometry.gripper's box palm and
  // paddles): say what moved rather than that a key is unknown or missing.
  if (root.IsMap() && root["collision"].IsMap() && root["collision"]["links"].IsMap()) {
    const YAML::Node links = root["collision"]["links"];
    if (links["palm"] || links["finger_tip_beyond_center_m"]) {
      return InvalidArgumentError(
          prefix +
          "collision.links.palm and collision.links.finger_tip_beyond_center_m are from an "
          "older layout: the gripper is now described once in geometry.gripper (add "
          "paddle_depth_m, finger_tip_beyond_center_m, palm_half_width_m, palm_half_depth_m) "
          "and collision.links keeps only palm_padding_m (the old palm.padding_m); see "
          "config/crustcrawler_ax18a.yaml and docs/KINEMATICS.md");
    }
  }
  Status error;
  ArmModel m;
  MapReader top(root, "", &error);
  m.name = top.String("name");
  {
    MapReader g = top.Map("geometry");
    m.geometry.shoulder_offset_m = g.Double("shoulder_offset_m");
    m.geometry.shoulder_elevation_rad = g.Double("shoulder_elevation_rad");
    m.geometry.upper_arm_m = g.Double("upper_arm_m");
    m.geometry.forearm_m = g.Double("forearm_m");
    MapReader gr = g.Map("gripper");
    m.geometry.gripper.palm_reach_m = gr.Double("palm_reach_m");
    m.geometry.gripper.finger_length_m = gr.Double("finger_length_m");
    m.geometry.gripper.pivot_offset_m = gr.Double("pivot_offset_m");
    m.geometry.gripper.finger_width_m = gr.Double("finger_width_m");
    m.geometry.gripper.paddle_depth_m = gr.Double("paddle_depth_m");
    m.geometry.gripper.finger_tip_beyond_center_m = gr.Double("finger_tip_beyond_center_m");
    m.geometry.gripper.palm_half_width_m = gr.Double("palm_half_width_m");
    m.geometry.gripper.palm_half_depth_m = gr.Double("palm_half_depth_m");
    gr.RejectUnknownKeys();
    g.RejectUnknownKeys();
  }
  {
    MapReader s = top.Map("servo");
    m.servo.model_name = s.String("model");
    m.servo.min_ticks = s.Int("min_ticks");
    m.servo.max_ticks = s.Int("max_ticks");
    m.servo.center_ticks = s.Int("center_ticks");
    m.servo.range_rad = s.Double("range_rad");
    s.RejectUnknownKeys();
  }
  {
    MapReader joints = top.Map("joints");
    for (std::size_t i = 0; i < kNumJoints; ++i) {
      m.joints[i] = ReadJoint(joints.Map(std::string(JointName(i))), &error);
    }
    joints.RejectUnknownKeys();
  }
  {
    MapReader neutral = top.Map("neutral_rad");
    for (std::size_t i = 0; i < kNumJoints; ++i) {
      m.neutral_rad[i] = neutral.Double(std::string(JointName(i)));
    }
    neutral.RejectUnknownKeys();
  }
  {
    MapReader mount = top.Map("lidar_mount");
    m.lidar_mount.x_m = mount.Double("x_m");
    m.lidar_mount.y_m = mount.Double("y_m");
    m.lidar_mount.z_m = mount.Double("z_m");
    m.lidar_mount.yaw_rad = mount.Double("yaw_rad");
    mount.RejectUnknownKeys();
  }
  // Optional so that configs written before the collision model still load.
  if (top.Has("collision")) m.collision = ReadCollision(top.Map("collision"));
  top.RejectUnknownKeys();
  if (error.ok()) error = m.Validate();
  if (!error.ok()) return InvalidArgumentError(prefix + error.message());
  return m;
}

StatusOr<ArmModel> LoadArmModel(const std::string& path) {
  std::ifstream in(path);
  if (!in) return NotFoundError(path + ": cannot open the arm config file");
  std::ostringstream text;
  text << in.rdbuf();
  return ParseArmModel(text.str(), path);
}

std::string ArmModelToYaml(const ArmModel& m) {
  YAML::Emitter out;
  out.SetDoublePrecision(std::numeric_limits<double>::max_digits10);
  out << YAML::BeginMap;
  out << YAML::Key << "name" << YAML::Value << m.name;
  out << YAML::Key << "geometry" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "shoulder_offset_m" << YAML::Value << m.geometry.shoulder_offset_m;
  out << YAML::Key << "shoulder_elevation_rad" << YAML::Value << m.geometry.shoulder_elevation_rad;
  out << YAML::Key << "upper_arm_m" << YAML::Value << m.geometry.upper_arm_m;
  out << YAML::Key << "forearm_m" << YAML::Value << m.geometry.forearm_m;
  out << YAML::Key << "gripper" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "palm_reach_m" << YAML::Value << m.geometry.gripper.palm_reach_m;
  out << YAML::Key << "finger_length_m" << YAML::Value << m.geometry.gripper.finger_length_m;
  out << YAML::Key << "pivot_offset_m" << YAML::Value << m.geometry.gripper.pivot_offset_m;
  out << YAML::Key << "finger_width_m" << YAML::Value << m.geometry.gripper.finger_width_m;
  out << YAML::Key << "paddle_depth_m" << YAML::Value << m.geometry.gripper.paddle_depth_m;
  out << YAML::Key << "finger_tip_beyond_center_m" << YAML::Value
      << m.geometry.gripper.finger_tip_beyond_center_m;
  out << YAML::Key << "palm_half_width_m" << YAML::Value << m.geometry.gripper.palm_half_width_m;
  out << YAML::Key << "palm_half_depth_m" << YAML::Value << m.geometry.gripper.palm_half_depth_m;
  out << YAML::EndMap << YAML::EndMap;
  out << YAML::Key << "servo" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "model" << YAML::Value << m.servo.model_name;
  out << YAML::Key << "min_ticks" << YAML::Value << m.servo.min_ticks;
  out << YAML::Key << "max_ticks" << YAML::Value << m.servo.max_ticks;
  out << YAML::Key << "center_ticks" << YAML::Value << m.servo.center_ticks;
  out << YAML::Key << "range_rad" << YAML::Value << m.servo.range_rad;
  out << YAML::EndMap;
  out << YAML::Key << "joints" << YAML::Value << YAML::BeginMap;
  for (std::size_t i = 0; i < kNumJoints; ++i) {
    const JointSpec& j = m.joints[i];
    out << YAML::Key << std::string(JointName(i)) << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "min_rad" << YAML::Value << j.min_rad;
    out << YAML::Key << "max_rad" << YAML::Value << j.max_rad;
    out << YAML::Key << "max_velocity_rad_per_s" << YAML::Value << j.max_velocity_rad_per_s;
    out << YAML::Key << "max_acceleration_rad_per_s2" << YAML::Value
        << j.max_acceleration_rad_per_s2;
    out << YAML::Key << "servos" << YAML::Value << YAML::BeginSeq;
    for (const ServoSpec& s : j.servos) {
      out << YAML::Flow << YAML::BeginMap << YAML::Key << "id" << YAML::Value << s.id << YAML::Key
          << "direction" << YAML::Value << s.direction << YAML::Key << "zero_offset_ticks"
          << YAML::Value << s.zero_offset_ticks << YAML::EndMap;
    }
    out << YAML::EndSeq << YAML::EndMap;
  }
  out << YAML::EndMap;
  out << YAML::Key << "neutral_rad" << YAML::Value << YAML::BeginMap;
  for (std::size_t i = 0; i < kNumJoints; ++i) {
    out << YAML::Key << std::string(JointName(i)) << YAML::Value << m.neutral_rad[i];
  }
  out << YAML::EndMap;
  out << YAML::Key << "lidar_mount" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "x_m" << YAML::Value << m.lidar_mount.x_m;
  out << YAML::Key << "y_m" << YAML::Value << m.lidar_mount.y_m;
  out << YAML::Key << "z_m" << YAML::Value << m.lidar_mount.z_m;
  out << YAML::Key << "yaw_rad" << YAML::Value << m.lidar_mount.yaw_rad;
  out << YAML::EndMap;
  if (m.collision.configured) {
    const CollisionGeometry& c = m.collision;
    out << YAML::Key << "collision" << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "links" << YAML::Value << YAML::BeginMap;
    WriteLink(out, "upper_arm", c.upper_arm);
    WriteLink(out, "forearm", c.forearm);
    out << YAML::Key << "palm_padding_m" << YAML::Value << c.palm_padding_m;
    out << YAML::Key << "finger_padding_m" << YAML::Value << c.finger_padding_m;
    out << YAML::EndMap;
    out << YAML::Key << "ground_z_m" << YAML::Value << c.ground_z_m;
    WriteBox(out, "chassis", c.chassis);
    WriteBox(out, "lidar_housing", c.lidar_housing);
    out << YAML::Key << "workspace_resolution_m" << YAML::Value << c.workspace_resolution_m;
    out << YAML::EndMap;
  }
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

Status SaveArmModel(const ArmModel& model, const std::string& path) {
  std::ofstream out(path);
  if (!out) return UnavailableError(path + ": cannot open for writing");
  out << ArmModelToYaml(model);
  out.close();
  if (!out) return UnavailableError(path + ": write failed");
  return OkStatus();
}

}  // namespace armplan
