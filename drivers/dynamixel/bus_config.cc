// Strict YAML loading of the Dynamixel bus settings.
#include "drivers/dynamixel/bus_config.h"

#include <yaml-cpp/yaml.h>

#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

namespace armplan::dynamixel {
namespace {

class Reader {
 public:
  Reader(const YAML::Node& node, std::string prefix, std::string* error)
      : node_(node), prefix_(std::move(prefix)), error_(error) {}

  template <typename T>
  void Number(const std::string& key, T min, T max, T& out) {
    seen_.insert(key);
    const YAML::Node n = node_[key];
    if (!n) return Fail(key, "missing key");
    T v{};
    try {
      v = n.as<T>();
    } catch (const YAML::Exception&) {
      return Fail(key, "expected a number, got '" + n.as<std::string>("?") + "'");
    }
    if (!(v >= min && v <= max)) {
      std::ostringstream m;
      m << "expected a value in [" << min << ", " << max << "], got " << v;
      return Fail(key, m.str());
    }
    out = v;
  }

  Reader Map(const std::string& key) {
    seen_.insert(key);
    const YAML::Node n = node_[key];
    if (!n || !n.IsMap()) Fail(key, "expected a mapping");
    return Reader(n && n.IsMap() ? n : YAML::Node(YAML::NodeType::Map), prefix_ + key + ".", error_);
  }

  void RejectUnknownKeys() {
    for (const auto& kv : node_) {
      const std::string k = kv.first.as<std::string>();
      if (!seen_.count(k)) Fail(k, "unknown key");
    }
  }

 private:
  void Fail(const std::string& key, const std::string& what) {
    if (error_->empty()) *error_ = prefix_ + key + ": " + what;
  }
  YAML::Node node_;
  std::string prefix_;
  std::string* error_;
  std::set<std::string> seen_;
};

}  // namespace

StatusOr<DynamixelConfig> ParseDynamixelConfig(std::string_view yaml_text,
                                               std::string_view source_name) {
  YAML::Node root;
  try {
    root = YAML::Load(std::string(yaml_text));
  } catch (const YAML::Exception& e) {
    return InvalidArgumentError(std::string(source_name) + ": " + e.what());
  }
  if (!root.IsMap()) return InvalidArgumentError(std::string(source_name) + ": expected a mapping");
  DynamixelConfig c;
  std::string error;
  Reader top(root, "", &error);
  top.Number("baud_bps", 9600, 3'000'000, c.baud_bps);
  top.Number("max_attempts", 1, 20, c.bus.max_attempts);
  top.Number("latency_allowance_s", 0.0, 1.0, c.bus.latency_allowance_s);
  top.Number("reopen_interval_s", 0.01, 60.0, c.bus.reopen_interval_s);
  top.Number("return_delay_code", 0, 254, c.arm.return_delay_code);
  top.Number("status_return_level", 0, 2, c.arm.status_return_level);
  Reader gripper = top.Map("gripper");
  gripper.Number("load_threshold", 1, 1023, c.arm.gripper_load_threshold);
  gripper.Number("moving_speed", 0, 1023, c.arm.gripper_moving_speed);
  gripper.Number("close_timeout_s", 0.01, 60.0, c.arm.gripper_close_timeout_s);
  gripper.Number("poll_period_s", 0.0, 1.0, c.arm.gripper_poll_period_s);
  gripper.RejectUnknownKeys();
  top.RejectUnknownKeys();
  if (!error.empty()) return InvalidArgumentError(std::string(source_name) + ": " + error);
  return c;
}

StatusOr<DynamixelConfig> LoadDynamixelConfig(const std::string& path) {
  std::ifstream in(path);
  if (!in) return NotFoundError(path + ": cannot open");
  std::stringstream text;
  text << in.rdbuf();
  return ParseDynamixelConfig(text.str(), path);
}

}  // namespace armplan::dynamixel
