// Time parameterisation: analytic single-joint times, synchronised joints, limits at every
// sample on random paths, and the AX-18A speed-register conversion.
#include "planner/motion/time_parameterization.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "tests/planner/test_model.h"

namespace armplan {
namespace {

motion::JointLimits Limits() {
  return motion::LimitsFromModel(testing::ReferenceModel(), 1.0, 1.0);
}

// Rest-to-rest time of one joint under velocity v and acceleration a: trapezoid or triangle.
double RestToRest(double d, double v, double a) {
  return d > v * v / a ? d / v + v / a : 2 * std::sqrt(d / a);
}

void ExpectWithinLimits(const motion::JointTrajectory& t, const motion::JointLimits& l) {
  for (std::size_t j = 0; j < t.points.size(); ++j) {
    for (std::size_t i = 0; i < kNumArmJoints; ++i) {
      EXPECT_LE(std::abs(t.points[j].velocities_rad_per_s[i]),
                l.max_velocity_rad_per_s[i] * (1 + 1e-9))
          << "sample " << j << " joint " << i;
      if (j == 0) continue;
      const double h = t.points[j].time_from_start_s - t.points[j - 1].time_from_start_s;
      ASSERT_GT(h, 0);
      const double a =
          (t.points[j].velocities_rad_per_s[i] - t.points[j - 1].velocities_rad_per_s[i]) / h;
      EXPECT_LE(std::abs(a), l.max_acceleration_rad_per_s2[i] * (1 + 1e-6))
          << "sample " << j << " joint " << i;
    }
  }
}

TEST(TimeParameterizationTest, SingleJointMatchesTheAnalyticRestToRestTime) {
  const motion::JointLimits l = Limits();
  for (double d : {0.05, 0.5, 2.0}) {
    StatusOr<motion::JointTrajectory> t =
        motion::TimeParameterize({{0, 0, 0, 0}, {0, d, 0, 0}}, l, 0.01);
    ASSERT_TRUE(t.ok()) << t.status().ToString();
    // Near time-optimal: within 0.5 % of the analytic optimum, never faster.
    const double best =
        RestToRest(d, l.max_velocity_rad_per_s[1], l.max_acceleration_rad_per_s2[1]);
    EXPECT_GE(t->duration_s, best * (1 - 1e-9)) << d;
    EXPECT_LE(t->duration_s, best * 1.005) << d;
    ExpectWithinLimits(*t, l);
    EXPECT_EQ(t->points.back().positions_rad[1], d);
    EXPECT_EQ(t->points.front().velocities_rad_per_s[1], 0.0);
  }
}

// All joints start and stop together; the slowest joint sets the time; the others move in step.
TEST(TimeParameterizationTest, JointsAreSynchronised) {
  const motion::JointLimits l = Limits();
  const ArmJoints goal{1.0, -0.3, 0.6, 0.2};
  StatusOr<motion::JointTrajectory> t = motion::TimeParameterize({{0, 0, 0, 0}, goal}, l, 0.02);
  ASSERT_TRUE(t.ok());
  double slowest = 0;
  for (std::size_t i = 0; i < kNumArmJoints; ++i) {
    slowest = std::max(slowest, RestToRest(std::abs(goal[i]), l.max_velocity_rad_per_s[i],
                                           l.max_acceleration_rad_per_s2[i]));
  }
  EXPECT_GE(t->duration_s, slowest * (1 - 1e-9));
  EXPECT_LE(t->duration_s, slowest * 1.005);
  for (const motion::TrajectoryPoint& p : t->points) {
    for (std::size_t i = 1; i < kNumArmJoints; ++i) {
      EXPECT_NEAR(p.positions_rad[i] * goal[0], p.positions_rad[0] * goal[i], 1e-12);
      EXPECT_NEAR(p.velocities_rad_per_s[i] * goal[0], p.velocities_rad_per_s[0] * goal[i], 1e-9);
    }
  }
}

TEST(TimeParameterizationTest, RandomPathsStayWithinLimitsAndOnThePath) {
  const motion::JointLimits l = motion::LimitsFromModel(testing::ReferenceModel(), 0.5, 0.7);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int c = 0; c < 40; ++c) {
    std::vector<ArmJoints> path(2 + c % 6);
    for (ArmJoints& q : path) q = {u(rng), u(rng), u(rng), u(rng)};
    StatusOr<motion::JointTrajectory> t = motion::TimeParameterize(path, l, 0.02);
    ASSERT_TRUE(t.ok()) << t.status().ToString();
    ExpectWithinLimits(*t, l);
    EXPECT_EQ(t->points.front().positions_rad, path.front());
    EXPECT_EQ(t->points.back().positions_rad, path.back());
    EXPECT_NEAR(t->points.back().time_from_start_s, t->duration_s, 1e-12);
  }
}

// The floor (MinimumPathDuration) of one joint's straight move is the trapezoid's (or the
// triangle's) closed form, from a short move that never reaches full speed to a long one.
TEST(MinimumPathDurationTest, SingleJointIsTheTrapezoidsClosedForm) {
  const motion::JointLimits l = Limits();
  for (std::size_t j = 0; j < kNumArmJoints; ++j) {
    const double v = l.max_velocity_rad_per_s[j], a = l.max_acceleration_rad_per_s2[j];
    for (double d : {0.02, 0.3, v * v / a, 1.5, 3.0}) {
      ArmJoints goal{0, 0, 0, 0};
      goal[j] = -d;
      const double closed = d > v * v / a ? d / v + v / a : 2 * std::sqrt(d / a);
      EXPECT_NEAR(motion::RestToRestDuration(d, v, a), closed, 1e-12);
      EXPECT_NEAR(motion::RestToRestDuration(-d, v, a), closed, 1e-12);
      const double floor_s = motion::MinimumPathDuration({{0, 0, 0, 0}, goal}, l);
      EXPECT_NEAR(floor_s, closed, 0.005 * closed) << "joint " << j << " d " << d;
    }
  }
  // Splitting the line at a waypoint changes nothing (no corner: no stop).
  const double one = motion::MinimumPathDuration({{0, 0, 0, 0}, {0, 1.2, 0, 0}}, l);
  const double split =
      motion::MinimumPathDuration({{0, 0, 0, 0}, {0, 0.4, 0, 0}, {0, 1.2, 0, 0}}, l);
  EXPECT_NEAR(split, one, 0.005 * one);
  EXPECT_EQ(motion::MinimumPathDuration({{0.1, 0.2, 0.3, 0.4}}, l), 0);
  EXPECT_EQ(motion::RestToRestDuration(0, 3, 6), 0);
}

// A straight line of several joints: along its length L the path speed is bounded by the
// tightest joint's v_i L / |dq_i| and the path acceleration by a_i L / |dq_i| (the two may bind
// at different joints).
TEST(MinimumPathDurationTest, StraightLineOfSeveralJoints) {
  motion::JointLimits l = Limits();
  l.max_acceleration_rad_per_s2[2] = 1.0;  // the elbow binds the acceleration, the yaw the speed
  const ArmJoints goal{2.0, -0.3, 0.6, 0.2};
  double length = 0;
  for (double q : goal) length += q * q;
  length = std::sqrt(length);
  double v = 1e9, a = 1e9;
  for (std::size_t i = 0; i < kNumArmJoints; ++i) {
    v = std::min(v, l.max_velocity_rad_per_s[i] * length / std::abs(goal[i]));
    a = std::min(a, l.max_acceleration_rad_per_s2[i] * length / std::abs(goal[i]));
  }
  const double closed = motion::RestToRestDuration(length, v, a);
  EXPECT_NEAR(motion::MinimumPathDuration({{0, 0, 0, 0}, goal}, l), closed, 0.005 * closed);
}

// The floor is a floor: never above what TimeParameterize gives the same path at the same
// limits, and a corner costs time (the joints must turn).
TEST(MinimumPathDurationTest, NeverAboveTheTimedTrajectory) {
  const motion::JointLimits l = Limits();
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int c = 0; c < 30; ++c) {
    std::vector<ArmJoints> path(2 + c % 5);
    for (ArmJoints& q : path) q = {u(rng), u(rng), u(rng), u(rng)};
    StatusOr<motion::JointTrajectory> t = motion::TimeParameterize(path, l, 0.02);
    ASSERT_TRUE(t.ok());
    const double floor_s = motion::MinimumPathDuration(path, l);
    EXPECT_GT(floor_s, 0);
    EXPECT_LE(floor_s, t->duration_s * (1 + 1e-6)) << "path " << c;
  }
  const double straight = motion::MinimumPathDuration({{0, 0, 0, 0}, {0, 1, 1, 0}}, l);
  const double corner =
      motion::MinimumPathDuration({{0, 0, 0, 0}, {0, 1, 0, 0}, {0, 1, 1, 0}}, l);
  EXPECT_GT(corner, straight * 1.1);
}

TEST(TimeParameterizationTest, RejectsBadInput) {
  EXPECT_EQ(motion::TimeParameterize({}, Limits(), 0.02).status().code(),
            StatusCode::kInvalidArgument);
  const Status s = motion::TimeParameterize({{0, 0, 0, 0}}, Limits(), -1).status();
  EXPECT_NE(s.message().find("got -1"), std::string::npos) << s.message();
}

TEST(TimeParameterizationTest, ServoSegmentsUseTheAx18SpeedRegister) {
  // 114 rpm is the register's top (1023 units of 0.111 rpm); 1 rad/s is 9.55 rpm = 86.03 units.
  EXPECT_EQ(motion::MovingSpeedUnits(114 * 2 * M_PI / 60), 1023);
  EXPECT_EQ(motion::MovingSpeedUnits(50.0), 1023);
  EXPECT_EQ(motion::MovingSpeedUnits(1.0), 87);
  EXPECT_EQ(motion::MovingSpeedUnits(0.0), 1);  // 0 would mean "full speed, no control"
  StatusOr<motion::JointTrajectory> t =
      motion::TimeParameterize({{0, 0, 0, 0}, {0.5, 0, 0, 0}}, Limits(), 0.02);
  ASSERT_TRUE(t.ok());
  const std::vector<motion::ServoSegment> segs = motion::ToServoSegments(*t);
  ASSERT_EQ(segs.size(), t->points.size() - 1);
  EXPECT_EQ(segs.back().goal_rad[0], 0.5);
  double total = 0;
  for (const motion::ServoSegment& s : segs) total += s.duration_s;
  EXPECT_NEAR(total, t->duration_s, 1e-12);
}

TEST(TimeParameterizationTest, LimitsScaledToNearlyNothingAreRefusedWithTheDuration) {
  // 1e-120: as the fuzzer's PlanMotion request, whose scaled limits made a path of 4e162 s, whose
  // sample count overflowed an int. 1e-300: the phase plane's sdot^2 underflows to zero, and the
  // path took no time at all.
  for (const auto& [limit, expected] :
       {std::pair{1e-120, "would last "}, std::pair{1e-300, "would last inf s"}}) {
    motion::JointLimits l;
    for (std::size_t i = 0; i < kNumArmJoints; ++i) {
      l.max_velocity_rad_per_s[i] = limit;
      l.max_acceleration_rad_per_s2[i] = limit;
    }
    const StatusOr<motion::JointTrajectory> t =
        motion::TimeParameterize({{0, 0, 0, 0}, {0.5, 0.2, -0.3, 0.1}}, l, 0.02);
    ASSERT_FALSE(t.ok()) << limit << " rad/s: a trajectory of " << t->duration_s << " s";
    EXPECT_EQ(t.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(t.status().message().find(expected), std::string::npos) << t.status().message();
    EXPECT_NE(t.status().message().find("control periods"), std::string::npos)
        << t.status().message();
  }
}

}  // namespace
}  // namespace armplan
