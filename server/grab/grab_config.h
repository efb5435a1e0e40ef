// The `grab:` section of the bus config (config/dynamixel_bus.yaml) -> GrabOptions: every
// threshold and tolerance of the executor and the state machine, each key required and range
// checked ("grab.executor.settle_tolerance_rad: expected a value in [0.001, 0.5], got 2").
//
//   GrabOptions grab;
//   StatusOr<dynamixel::DynamixelConfig> bus = LoadBusAndGrabConfig(path, &grab);
//
// docs/GRAB.md says why each shipped value is what it is.
#pragma once

#include <string>
#include <string_view>

#include "common/status.h"
#include "drivers/dynamixel/bus_config.h"
#include "server/grab/grab_controller.h"

namespace armplan::grab {

//! Reads every key of the section into *options (the loader refuses keys it did not ask for).
void ReadGrabSection(dynamixel::ConfigSection& grab, GrabOptions* options);

//! The whole file: the bus's settings returned, the grab's in *grab. Stop mode is not in the
//! file (a server flag); *grab keeps the one it has.
StatusOr<dynamixel::DynamixelConfig> LoadBusAndGrabConfig(const std::string& path,
                                                          GrabOptions* grab);
StatusOr<dynamixel::DynamixelConfig> ParseBusAndGrabConfig(std::string_view yaml_text,
                                                           std::string_view source_name,
                                                           GrabOptions* grab);

}  // namespace armplan::grab
