// Trajectory checks before execution: form, start, limits, then dense collision checks.
#include "planner/motion/trajectory_checks.h"

#include <algorithm>
#include <cmath>

#include "common/str_format.h"

namespace armplan::motion {
namespace {

TrajectoryCheck Fail(TrajectoryCheckCode code, int index, std::string message) {
  return {code, std::move(message), index};
}

std::string Name(std::size_t joint) { return std::string(JointName(joint)); }

TrajectoryCheck CheckForm(const JointTrajectory& t) {
  if (t.points.empty()) {
    return Fail(TrajectoryCheckCode::kMalformed, -1,
                "trajectory.points: expected at least one point, got none");
  }
  for (std::size_t k = 0; k < t.points.size(); ++k) {
    const TrajectoryPoint& p = t.points[k];
    for (std::size_t i = 0; i < kNumArmJoints; ++i) {
      if (!std::isfinite(p.positions_rad[i]) || !std::isfinite(p.velocities_rad_per_s[i])) {
        return Fail(TrajectoryCheckCode::kMalformed, static_cast<int>(k),
                    StrFormat("point %zu (%s): expected finite positions and velocities, got "
                              "%g rad, %g rad/s",
                              k, Name(i).c_str(), p.positions_rad[i], p.velocities_rad_per_s[i]));
      }
    }
    const double t_s = p.time_from_start_s;
    const double prev_s = k == 0 ? 0.0 : t.points[k - 1].time_from_start_s;
    const bool ok = k == 0 ? (t_s == 0.0) : (std::isfinite(t_s) && t_s > prev_s);
    if (!ok) {
      return Fail(TrajectoryCheckCode::kMalformed, static_cast<int>(k),
                  k == 0 ? StrFormat("point 0: expected time_from_start_s = 0, got %g", t_s)
                         : StrFormat("point %zu: expected time_from_start_s > %g s (the point "
                                     "before), got %g s",
                                     k, prev_s, t_s));
    }
  }
  return {};
}

TrajectoryCheck CheckStart(const ArmJoints& measured, const JointTrajectory& t, double tol_rad) {
  for (std::size_t i = 0; i < kNumArmJoints; ++i) {
    const double d = std::abs(t.points.front().positions_rad[i] - measured[i]);
    if (!(d <= tol_rad)) {
      return Fail(
          TrajectoryCheckCode::kStartMismatch, 0,
          StrFormat("point 0 (%s) starts at %.4f rad but the arm is at %.4f rad: expected "
                    "at most %.3f rad apart, got %.4f",
                    Name(i).c_str(), t.points.front().positions_rad[i], measured[i], tol_rad, d));
    }
  }
  return {};
}

TrajectoryCheck CheckLimits(const ArmModel& model, const JointTrajectory& t, double tol) {
  const JointLimits lim = LimitsFromModel(model, 1.0, 1.0);
  for (std::size_t k = 0; k < t.points.size(); ++k) {
    const TrajectoryPoint& p = t.points[k];
    for (std::size_t i = 0; i < kNumArmJoints; ++i) {
      const JointSpec& s = model.joints[i];
      if (p.positions_rad[i] < s.min_rad || p.positions_rad[i] > s.max_rad) {
        return Fail(TrajectoryCheckCode::kJointLimit, static_cast<int>(k),
                    StrFormat("point %zu (%s): expected a position in [%.4f, %.4f] rad, got %.4f",
                              k, Name(i).c_str(), s.min_rad, s.max_rad, p.positions_rad[i]));
      }
      const double v_max = lim.max_velocity_rad_per_s[i] * (1 + tol);
      // The executor commands |dq| / dt between points, whatever the declared velocity says.
      const double h = k == 0 ? 0 : p.time_from_start_s - t.points[k - 1].time_from_start_s;
      const double v_fd = k == 0 ? 0 : (p.positions_rad[i] - t.points[k - 1].positions_rad[i]) / h;
      const double v = std::max(std::abs(p.velocities_rad_per_s[i]), std::abs(v_fd));
      if (v > v_max) {
        return Fail(TrajectoryCheckCode::kVelocityLimit, static_cast<int>(k),
                    StrFormat("point %zu (%s): expected a speed of at most %.4f rad/s, got %.4f "
                              "rad/s",
                              k, Name(i).c_str(), lim.max_velocity_rad_per_s[i], v));
      }
      if (k == 0) continue;
      const double a = (p.velocities_rad_per_s[i] - t.points[k - 1].velocities_rad_per_s[i]) / h;
      const double a_max = lim.max_acceleration_rad_per_s2[i] * (1 + tol);
      if (std::abs(a) > a_max) {
        return Fail(TrajectoryCheckCode::kAccelerationLimit, static_cast<int>(k),
                    StrFormat("point %zu (%s): expected an acceleration of at most %.4f rad/s^2, "
                              "got %.4f rad/s^2",
                              k, Name(i).c_str(), lim.max_acceleration_rad_per_s2[i], std::abs(a)));
      }
    }
  }
  return {};
}

// Steps so that no point of the arm moves more than the resolution between two checked states
// (the lever arms bound how far a joint step moves any point).
int Steps(const collision::CollisionWorld& world, double resolution_m, const ArmJoints& a,
          const ArmJoints& b) {
  const std::array<double, kNumArmJoints> lever = world.JointLeverArms_m();
  double moved_m = 0;
  for (std::size_t i = 0; i < kNumArmJoints; ++i) moved_m += lever[i] * std::abs(b[i] - a[i]);
  return std::max(1, static_cast<int>(std::ceil(moved_m / resolution_m)));
}

TrajectoryCheck CheckCollisions(const ArmModel& model, const collision::CollisionWorld& world,
                                const JointTrajectory& t) {
  const double resolution_m =
      model.collision.workspace_resolution_m > 0 ? model.collision.workspace_resolution_m : 0.005;
  auto report = [&](std::size_t k, const ArmJoints& q, double time_s) {
    return Fail(TrajectoryCheckCode::kCollision, static_cast<int>(k),
                StrFormat("at t = %.3f s (point %zu): ", time_s, k) +
                    world.Check(q).Describe(world.scene()));
  };
  if (!world.IsValid(t.points.front().positions_rad)) {
    return report(0, t.points.front().positions_rad, 0.0);
  }
  for (std::size_t k = 1; k < t.points.size(); ++k) {
    const ArmJoints& a = t.points[k - 1].positions_rad;
    const ArmJoints& b = t.points[k].positions_rad;
    const int n = Steps(world, resolution_m, a, b);
    for (int s = 1; s <= n; ++s) {
      const double f = static_cast<double>(s) / n;
      ArmJoints q;
      for (std::size_t i = 0; i < kNumArmJoints; ++i) q[i] = a[i] + f * (b[i] - a[i]);
      if (!world.IsValid(q)) {
        const double t0 = t.points[k - 1].time_from_start_s;
        return report(k, q, t0 + f * (t.points[k].time_from_start_s - t0));
      }
    }
  }
  return {};
}

}  // namespace

const char* TrajectoryCheckCodeName(TrajectoryCheckCode code) {
  switch (code) {
    case TrajectoryCheckCode::kOk:
      return "OK";
    case TrajectoryCheckCode::kMalformed:
      return "MALFORMED";
    case TrajectoryCheckCode::kStartMismatch:
      return "START_MISMATCH";
    case TrajectoryCheckCode::kJointLimit:
      return "JOINT_LIMIT";
    case TrajectoryCheckCode::kVelocityLimit:
      return "VELOCITY_LIMIT";
    case TrajectoryCheckCode::kAccelerationLimit:
      return "ACCELERATION_LIMIT";
    case TrajectoryCheckCode::kCollision:
      return "COLLISION";
  }
  return "UNKNOWN";
}

TrajectoryCheck CheckTrajectory(const ArmModel& model, const collision::CollisionWorld* world,
                                const ArmJoints& measured_rad, const JointTrajectory& trajectory,
                                const TrajectoryCheckOptions& options) {
  if (TrajectoryCheck c = CheckForm(trajectory); !c.ok()) return c;
  if (TrajectoryCheck c = CheckLimits(model, trajectory, options.limit_tolerance); !c.ok()) {
    return c;
  }
  if (TrajectoryCheck c = CheckStart(measured_rad, trajectory, options.start_tolerance_rad);
      !c.ok()) {
    return c;
  }
  if (world != nullptr) return CheckCollisions(model, *world, trajectory);
  return {};
}

}  // namespace armplan::motion
