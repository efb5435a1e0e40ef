// The MuJoCo twin (drivers/twin/sim_world.h) behind the service's SimControl: linked only into
// armplan-server, and only when built with ARMPLAN_WITH_TWIN.
#pragma once

#include <memory>
#include <string>

#include "drivers/twin/sim_world.h"
#include "server/sim_control.h"

namespace armplan::rpc {

//! A SimControl that shares ownership of the running world.
std::shared_ptr<SimControl> MakeTwinSimControl(std::shared_ptr<twin::SimWorld> world);

struct StartedSim {
  std::shared_ptr<SimControl> control;  //!< Keeps the world running.
  std::string servo_path;               //!< The servo bus emulator's pty.
  std::string lidar_path;               //!< The LIDAR emulator's pty.
};
//! armplan-server --sim: the twin built from model (its physical truth) and scene, both
//! emulators on ptys, at speed_factor simulated seconds per wall second.
StatusOr<StartedSim> StartTwinSim(const ArmModel& model, const hokuyo::SceneFile& scene,
                                  double speed_factor);

}  // namespace armplan::rpc
