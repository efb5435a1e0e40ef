// The Dynamixel bus settings file (config/dynamixel_bus.yaml) -> BusOptions + ArmServosOptions.
//
//   StatusOr<DynamixelConfig> c = LoadDynamixelConfig("config/dynamixel_bus.yaml");
//   Bus bus(std::move(port), c->bus);  ArmServos arm(bus, model, c->arm);
//
// Unknown keys, wrong types and out-of-range values are refused; the message names the key.
#pragma once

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

StatusOr<DynamixelConfig> LoadDynamixelConfig(const std::string& path);
//! source_name prefixes error messages.
StatusOr<DynamixelConfig> ParseDynamixelConfig(std::string_view yaml_text,
                                               std::string_view source_name);

}  // namespace armplan::dynamixel
