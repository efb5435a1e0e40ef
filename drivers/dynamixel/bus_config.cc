// Strict YAML loading of the Dynamixel bus settings (and of the sections others read from it).
#include "drivers/dynamixel/bus_config.h"

#include <yaml-cpp/yaml.h>

#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

namespace armplan::dynamixel {

struct ConfigSection::Impl {
  YAML::Node node;
  std::string prefix;  // "grab." for keys one level down
  std::string* error;  // the first failure of the whole file
  std::set<std::string> seen;

  void Fail(const std::string& key, const std::string& what) {
    if (error->empty()) *error = prefix + key + ": " + what;
  }
  template <typename T>
  void Number(const std::string& key, T min, T max, T& out) {
    seen.insert(key);
    const YAML::Node n = node[key];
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
  void Bool(const std::string& key, bool& out) {
    seen.insert(key);
    const YAML::Node n = node[key];
    if (!n) return Fail(key, "missing key");
    try {
      out = n.as<bool>();
    } catch (const YAML::Exception&) {
      Fail(key, "expected true or false, got '" + n.as<std::string>("?") + "'");
    }
  }
};

ConfigSection::ConfigSection(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ConfigSection::ConfigSection(ConfigSection&&) noexcept = default;
ConfigSection& ConfigSection::operator=(ConfigSection&&) noexcept = default;
ConfigSection::~ConfigSection() = default;

void ConfigSection::Number(const std::string& key, double min, double max, double& out) {
  impl_->Number(key, min, max, out);
}

void ConfigSection::Number(const std::string& key, int min, int max, int& out) {
  impl_->Number(key, min, max, out);
}

void ConfigSection::Bool(const std::string& key, bool& out) { impl_->Bool(key, out); }

ConfigSection ConfigSection::Map(const std::string& key) {
  impl_->seen.insert(key);
  const YAML::Node n = impl_->node[key];
  if (!n || !n.IsMap()) impl_->Fail(key, "expected a mapping");
  return ConfigSection(
      std::make_unique<Impl>(Impl{n && n.IsMap() ? n : YAML::Node(YAML::NodeType::Map),
                                  impl_->prefix + key + ".",
                                  impl_->error,
                                  {}}));
}

void ConfigSection::RejectUnknownKeys() {
  for (const auto& kv : impl_->node) {
    const std::string k = kv.first.as<std::string>();
    if (!impl_->seen.count(k)) impl_->Fail(k, "unknown key");
  }
}

StatusOr<DynamixelConfig> ParseDynamixelConfig(
    std::string_view yaml_text, std::string_view source_name,
    const std::function<void(ConfigSection&)>& read_grab) {
  YAML::Node root;
  try {
    root = YAML::Load(std::string(yaml_text));
  } catch (const YAML::Exception& e) {
    return InvalidArgumentError(std::string(source_name) + ": " + e.what());
  }
  if (!root.IsMap()) return InvalidArgumentError(std::string(source_name) + ": expected a mapping");
  DynamixelConfig c;
  std::string error;
  ConfigSection top(
      std::make_unique<ConfigSection::Impl>(ConfigSection::Impl{root, "", &error, {}}));
  top.Number("baud_bps", 9600, 3'000'000, c.baud_bps);
  top.Number("max_attempts", 1, 20, c.bus.max_attempts);
  top.Number("latency_allowance_s", 0.0, 1.0, c.bus.latency_allowance_s);
  top.Number("reopen_interval_s", 0.01, 60.0, c.bus.reopen_interval_s);
  top.Number("return_delay_code", 0, 254, c.arm.return_delay_code);
  top.Number("status_return_level", 0, 2, c.arm.status_return_level);
  top.Number("gripper_alarm_shutdown", -1, 127, c.arm.gripper_alarm_shutdown);
  // The executor's and the state machine's numbers: the server reads them (the gripper's close
  // loop is the executor's, so its load threshold and speed are there too).
  ConfigSection grab = top.Map("grab");
  if (read_grab) {
    read_grab(grab);
    grab.RejectUnknownKeys();
  }
  top.RejectUnknownKeys();
  if (!error.empty()) return InvalidArgumentError(std::string(source_name) + ": " + error);
  return c;
}

StatusOr<DynamixelConfig> LoadDynamixelConfig(
    const std::string& path, const std::function<void(ConfigSection&)>& read_grab) {
  std::ifstream in(path);
  if (!in) return NotFoundError(path + ": cannot open");
  std::stringstream text;
  text << in.rdbuf();
  return ParseDynamixelConfig(text.str(), path, read_grab);
}

}  // namespace armplan::dynamixel
