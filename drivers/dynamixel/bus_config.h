// The Dynamixel bus settings file (config/dynamixel_bus.yaml) -> BusOptions + ArmServosOptions,
// and its `grab:` section handed to the server's reader (server/grab/grab_config.h).
//
//   StatusOr<DynamixelConfig> c = LoadDynamixelConfig("config/dynamixel_bus.yaml");
//   Bus bus(std::move(port), c->bus);  ArmServos arm(bus, model, c->arm);
//
// Unknown keys, wrong types and out-of-range values are refused; the message names the key.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "common/status.h"
#include "drivers/dynamixel/arm_servos.h"
#include "drivers/dynamixel/bus.h"

namespace armplan::dynamixel {

struct DynamixelConfig {
  int baud_bps = 1'000'000;
  BusOptions bus;
  ArmServosOptions arm;
};

//! One mapping of the file, read strictly: every key asked for must be there, a number within
//! [min, max]; RejectUnknownKeys() then refuses the rest. The first failure is kept, as
//! "grab.settle_tolerance_rad: expected a value in [0.001, 0.5], got 2".
class ConfigSection {
 public:
  ConfigSection(ConfigSection&&) noexcept;
  ConfigSection& operator=(ConfigSection&&) noexcept;
  ~ConfigSection();

  void Number(const std::string& key, double min, double max, double& out);
  void Number(const std::string& key, int min, int max, int& out);
  //! YAML's true/false (also yes/no, on/off); out unchanged on a failure.
  void Bool(const std::string& key, bool& out);
  //! The mapping under key (empty, and an error, when it is missing or not a mapping).
  ConfigSection Map(const std::string& key);
  void RejectUnknownKeys();

  struct Impl;  // the YAML node and the error so far: bus_config.cc only
  explicit ConfigSection(std::unique_ptr<Impl> impl);

 private:
  std::unique_ptr<Impl> impl_;
};

//! read_grab reads the `grab:` section (required, a mapping) with the same strictness; without
//! it the section's contents are left to whoever reads them.
StatusOr<DynamixelConfig> LoadDynamixelConfig(
    const std::string& path, const std::function<void(ConfigSection&)>& read_grab = {});
//! source_name prefixes error messages.
StatusOr<DynamixelConfig> ParseDynamixelConfig(
    std::string_view yaml_text, std::string_view source_name,
    const std::function<void(ConfigSection&)>& read_grab = {});

}  // namespace armplan::dynamixel
