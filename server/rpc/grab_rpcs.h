// Options of the motion half of the service: the servo bus and the grab controller behind Grab,
// Place, Stop, Home and WatchState.
//
//   MotionOptions m{.servo_port = "/dev/ttyUSB0", .bus_config_path = "config/dynamixel_bus.yaml"};
//   service->AttachServos(m);
#pragma once

#include <optional>
#include <string>

#include "server/grab/executor.h"
#include "server/grab/grab_controller.h"

namespace armplan::rpc {

struct MotionOptions {
  std::string servo_port;       //!< USB2Dynamixel device or an emulator's pty link.
  std::string bus_config_path;  //!< config/dynamixel_bus.yaml; "" uses its defaults.
  grab::StopMode stop_mode = grab::StopMode::kHoldPosition;  //!< Stop without a mode.
  //! Executor and state machine settings without a bus config (its `grab:` section replaces them).
  grab::GrabOptions grab;
  //! --max-tracking-error-rad: over the bus config's [rad].
  std::optional<double> max_tracking_error_rad;
  double health_period_s = 0.5;  //!< How often an idle server checks that the servos answer.
};

//! "hold" or "disable-torque".
StatusOr<grab::StopMode> ParseStopMode(const std::string& text);

}  // namespace armplan::rpc
