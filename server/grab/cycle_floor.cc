// The physical floor of a grab's motions: the phase-plane minimum along each path.
#include "server/grab/cycle_floor.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

namespace armplan::grab {

double TrajectoryFloorS(const ArmModel& model, const motion::JointTrajectory& trajectory) {
  std::vector<ArmJoints> path;
  path.reserve(trajectory.points.size());
  for (const motion::TrajectoryPoint& p : trajectory.points) path.push_back(p.positions_rad);
  return motion::MinimumPathDuration(path, motion::LimitsFromModel(model, 1.0, 1.0));
}

double GripperFloorS(const ArmModel& model, double from_rad, double to_rad,
                     int moving_speed_units) {
  const JointSpec& g = model.joints[static_cast<std::size_t>(Joint::kGripper)];
  const double speed_rad_per_s = std::min(
      g.max_velocity_rad_per_s,
      moving_speed_units * motion::kAx18RpmPerSpeedUnit * 2 * std::numbers::pi / 60.0);
  // At its moving speed throughout: the AX-18A reaches it within a few ms (the twin's gripper
  // closed 0.2 rad in 0.17 s at 1.16 rad/s), far faster than the planning acceleration limit.
  return speed_rad_per_s > 0 ? std::abs(to_rad - from_rad) / speed_rad_per_s : 0;
}

}  // namespace armplan::grab
