// Checks of a returned trajectory shared by the planner and optimiser tests: the dense 1 mm
// re-check against the independent point-sampled model, and the limits at every sample.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "planner/motion/motion_planner.h"
#include "tests/planner/motion/reference_geometry.h"

namespace armplan::testing {

// Every 1 mm of motion (by the lever-arm bound) between consecutive samples, linearly
// interpolated as the servos would: the real arm touches nothing.
inline void ExpectDenselyClear(const motion::MotionPlanner& planner, const motion::PlanRequest& req,
                               const motion::JointTrajectory& t, const std::string& what,
                               double min_margin_m = 0.0) {
  const ReferenceGeometry ref(planner.model(), req.scene, req.jaw_opening_m,
                              /*padded=*/false);
  const std::array<double, kNumArmJoints> lever = planner.world().JointLeverArms_m();
  int states = 0;
  for (std::size_t j = 1; j < t.points.size(); ++j) {
    const ArmJoints& a = t.points[j - 1].positions_rad;
    const ArmJoints& b = t.points[j].positions_rad;
    double move = 0;
    for (std::size_t i = 0; i < kNumArmJoints; ++i) move += lever[i] * std::abs(b[i] - a[i]);
    const int n = std::max(1, static_cast<int>(std::ceil(move / 0.001)));
    for (int k = (j == 1 ? 0 : 1); k <= n; ++k) {
      ArmJoints q;
      for (std::size_t i = 0; i < kNumArmJoints; ++i) q[i] = a[i] + (b[i] - a[i]) * k / n;
      ++states;
      const double margin = ref.Margin(q, min_margin_m + 0.001);
      ASSERT_GT(margin, min_margin_m) << what << ": collision at sample " << j << " step " << k
                                      << "/" << n << ", margin " << margin << " m";
    }
  }
  EXPECT_GT(states, 0);
}

inline void ExpectWithinLimits(const ArmModel& m, const motion::PlanRequest& req,
                               const motion::JointTrajectory& t, double velocity_scaling,
                               const std::string& what) {
  const motion::JointLimits l =
      motion::LimitsFromModel(m, velocity_scaling, req.acceleration_scaling);
  for (std::size_t j = 0; j < t.points.size(); ++j) {
    for (std::size_t i = 0; i < kNumArmJoints; ++i) {
      const double q = t.points[j].positions_rad[i];
      ASSERT_GE(q, m.joints[i].min_rad - 1e-9) << what;
      ASSERT_LE(q, m.joints[i].max_rad + 1e-9) << what;
      ASSERT_LE(std::abs(t.points[j].velocities_rad_per_s[i]),
                l.max_velocity_rad_per_s[i] * (1 + 1e-9))
          << what << " sample " << j << " joint " << i;
      if (j == 0) continue;
      const double h = t.points[j].time_from_start_s - t.points[j - 1].time_from_start_s;
      const double a =
          (t.points[j].velocities_rad_per_s[i] - t.points[j - 1].velocities_rad_per_s[i]) / h;
      ASSERT_LE(std::abs(a), l.max_acceleration_rad_per_s2[i] * (1 + 1e-6))
          << what << " sample " << j;
    }
  }
}

}  // namespace armplan::testing
