// Joint angle <-> AX-18A ticks.
#include "planner/model/servo_map.h"

#include <cmath>
#include <string>

#include "common/str_format.h"

namespace armplan {

double JointToTicksExact(const ServoModel& servo, const ServoSpec& spec, double angle_rad) {
  return servo.center_ticks + spec.direction * angle_rad / servo.rad_per_tick() +
         spec.zero_offset_ticks;
}

double TicksToJoint(const ServoModel& servo, const ServoSpec& spec, int ticks) {
  return spec.direction * (ticks - servo.center_ticks - spec.zero_offset_ticks) *
         servo.rad_per_tick();
}

StatusOr<std::vector<ServoGoal>> JointsToServoGoals(const ArmModel& model, const JointVector& q) {
  std::vector<ServoGoal> goals;
  goals.reserve(2 * kNumJoints);
  for (std::size_t i = 0; i < kNumJoints; ++i) {
    const JointSpec& j = model.joints[i];
    if (!(q[i] >= j.min_rad && q[i] <= j.max_rad)) {
      return OutOfRangeError(StrFormat("%s: expected an angle in [%.4f, %.4f] rad, got %.6g rad",
                                       std::string(JointName(i)).c_str(), j.min_rad, j.max_rad,
                                       q[i]));
    }
    for (const ServoSpec& s : j.servos) {
      const long ticks = std::lround(JointToTicksExact(model.servo, s, q[i]));
      if (ticks < model.servo.min_ticks || ticks > model.servo.max_ticks) {
        return OutOfRangeError(
            StrFormat("%s: servo %d would get %ld ticks; expected ticks in [%d, %d]",
                      std::string(JointName(i)).c_str(), s.id, ticks, model.servo.min_ticks,
                      model.servo.max_ticks));
      }
      goals.push_back({s.id, static_cast<int>(ticks)});
    }
  }
  return goals;
}

JointVector QuantizeJoints(const ArmModel& model, const JointVector& q) {
  JointVector out{};
  for (std::size_t i = 0; i < kNumJoints; ++i) {
    const ServoSpec& s = model.joints[i].servos.front();
    const long ticks = std::lround(JointToTicksExact(model.servo, s, q[i]));
    out[i] = TicksToJoint(model.servo, s, static_cast<int>(ticks));
  }
  return out;
}

}  // namespace armplan
