// Time parameterisation of a joint-space path under per-joint velocity and acceleration limits,
// and its conversion to AX-18A servo commands (docs/MOTION.md, "Time parameterisation").
//
//   StatusOr<JointTrajectory> t = TimeParameterize(waypoints, limits, /*control_period_s=*/0.02);
//   std::vector<ServoSegment> segs = ToServoSegments(*t);
//
// The path is followed exactly (piecewise linear between waypoints); the speed along it comes
// from a phase-plane forward/backward pass (Bobrow; Pham's TOPP-RA in its simplest form) on a
// fine grid, so every joint moves in step and the slowest joint sets the pace.
#pragma once

#include <array>
#include <vector>

#include "common/status.h"
#include "planner/kinematics/arm_kinematics.h"
#include "planner/model/arm_model.h"

namespace armplan::motion {

//! AX-18A moving-speed register: about 0.111 rpm per unit, 1..1023 (0 means "no control").
inline constexpr double kAx18RpmPerSpeedUnit = 0.111;
inline constexpr int kAx18MaxSpeedUnits = 1023;
//! The fastest an AX-18A can be asked to move, 1023 units = 114 rpm, [rad/s].
inline constexpr double kAx18MaxVelocityRadPerS =
    kAx18MaxSpeedUnits * kAx18RpmPerSpeedUnit * 2 * 3.14159265358979323846 / 60.0;

struct JointLimits {
  std::array<double, kNumArmJoints> max_velocity_rad_per_s{};
  std::array<double, kNumArmJoints> max_acceleration_rad_per_s2{};
};
//! Limits from the config, scaled by velocity/acceleration factors in (0, 1] and capped at the
//! AX-18A's 114 rpm.
JointLimits LimitsFromModel(const ArmModel& model, double velocity_scaling,
                            double acceleration_scaling);

struct TrajectoryPoint {
  double time_from_start_s = 0;
  ArmJoints positions_rad{};
  ArmJoints velocities_rad_per_s{};
};

struct JointTrajectory {
  std::vector<TrajectoryPoint> points;  //!< Every control period, then the final point.
  double duration_s = 0;
};

//! Times a piecewise-linear joint path (at least one waypoint) with zero velocity at both ends,
//! sampled every control_period_s. Velocities and accelerations (finite differences between
//! samples) stay within the limits at every sample.
StatusOr<JointTrajectory> TimeParameterize(const std::vector<ArmJoints>& waypoints,
                                           const JointLimits& limits, double control_period_s);

//! Rest-to-rest time over distance under a speed and an acceleration limit: the trapezoid
//! d / v + v / a, or the triangle 2 sqrt(d / a) when d < v^2 / a [s].
double RestToRestDuration(double distance, double max_velocity, double max_acceleration);

//! The physical floor of a path: the least time to follow the piecewise-linear path through the
//! waypoints from rest to rest under the limits (the phase plane's maximum-velocity curve on the
//! same grid as TimeParameterize, but with the whole acceleration budget at every point and no
//! sampling at the control period) [s]. A single joint's straight move gives
//! RestToRestDuration; 0 for a path without length. Limits must be positive.
double MinimumPathDuration(const std::vector<ArmJoints>& waypoints, const JointLimits& limits);

//! One servo command: move to goal_rad over duration_s at the given moving speeds.
struct ServoSegment {
  double duration_s = 0;
  ArmJoints goal_rad{};
  std::array<int, kNumArmJoints> moving_speed_units{};  //!< AX-18A moving-speed register, 1..1023.
};
//! One segment per pair of consecutive trajectory points; speed = |dq| / dt in register units.
std::vector<ServoSegment> ToServoSegments(const JointTrajectory& trajectory);
//! AX-18A moving-speed units for a joint speed [rad/s], rounded up, clamped to 1..1023.
int MovingSpeedUnits(double speed_rad_per_s);

}  // namespace armplan::motion
