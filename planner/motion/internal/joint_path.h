// Joint-space arithmetic shared by the motion files: interpolation and Euclidean distance [rad].
#pragma once

#include <cmath>
#include <cstddef>

#include "planner/kinematics/arm_kinematics.h"

namespace armplan::motion {

//! The point a fraction t of the way from a to b (t = 0: a, t = 1: b).
inline ArmJoints Lerp(const ArmJoints& a, const ArmJoints& b, double t) {
  ArmJoints q;
  for (std::size_t i = 0; i < kNumArmJoints; ++i) q[i] = a[i] + t * (b[i] - a[i]);
  return q;
}

//! Euclidean distance in joint space [rad].
inline double JointDistance(const ArmJoints& a, const ArmJoints& b) {
  double d = 0;
  for (std::size_t i = 0; i < kNumArmJoints; ++i) d += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(d);
}

}  // namespace armplan::motion
