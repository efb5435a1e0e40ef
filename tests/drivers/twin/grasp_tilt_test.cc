// Issue 15, "The design card's fallback": how far may the gripper tilt from level when it grips
// and lifts a tall cylinder, before the cylinder tips or slips? Measured in the twin (lockstep,
// the joints commanded directly as in twin_events_test.cc): for each tilt, the grab's tilted
// grasp (the gripper centre on the cylinder's axis at that tilt, the straight horizontal
// approach to it by position-only IK, close, lift 4 cm straight up, hold, set it down again at
// the same pose, open, back out along the line). The configured tolerance
// (GrabOptions::grasp_tilt_tolerance_rad) must be at most half the largest tilt up to which
// every tilt of either sign passed. The table it prints is the figure in docs/GRAB.md "Beyond the level grasp".
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "server/grab/grab_controller.h"
#include "tests/drivers/twin/twin_fixture.h"

namespace armplan::twin {
namespace {

using testing::kUprightRollRad;

constexpr double kReachM = 0.25;  // the cylinder's axis from the yaw axis (LIDAR x 0.35)
constexpr double kRadiusM = 0.015;
constexpr double kJawOpenM = 2 * kRadiusM + 0.02;  // the grab's jaw clearance

// The joints with the gripper centre at reach r_m on the +x axis and GripperTilt = tilt_rad:
// s = pi/2 - tilt fixes the forearm and gripper directions, the shoulder takes the rest of the
// horizontal reach (the elbow-up branch), the height follows.
bool PoseAtTilt(const ArmModel& model, double r_m, double tilt_rad, double jaw_m, ArmJoints* q) {
  const ArmGeometry& g = model.geometry;
  const double ar = g.shoulder_offset_m * std::cos(g.shoulder_elevation_rad);
  const double d = model.GripperReachFromJawOpening(jaw_m);
  const double s = std::numbers::pi / 2 - tilt_rad;
  const double sin_q1 = (r_m - ar - g.forearm_m * std::cos(s) - d * std::sin(s)) / g.upper_arm_m;
  if (std::abs(sin_q1) > 1) return false;
  const double q1 = std::asin(sin_q1);
  *q = {0, q1, s - q1, kUprightRollRad};
  for (std::size_t i = 0; i < kNumArmJoints; ++i) {
    if ((*q)[i] < model.joints[i].min_rad || (*q)[i] > model.joints[i].max_rad) return false;
  }
  return true;
}

// Position-only IK at p nearest prev (the grab's tilted approach and lift follow a straight line
// this way).
bool NearestThreeVector(const kinematics::ArmKinematics& kin, const Eigen::Vector3d& p,
                        double jaw_m, const ArmJoints& prev, ArmJoints* q) {
  const kinematics::IkResult ik = kin.SolveThreeVector(
      p, {.jaw_opening_m = jaw_m, .wrist_roll_rad = kUprightRollRad, .allow_back = false});
  double best = 1e9;
  for (const kinematics::IkSolution& s : ik.solutions()) {
    double dist = 0;
    for (std::size_t i = 0; i < kNumArmJoints; ++i) dist += std::abs(s.joints_rad[i] - prev[i]);
    if (dist < best) {
      best = dist;
      *q = s.joints_rad;
    }
  }
  return best < 0.2;  // 5 mm steps: a larger jump is another branch
}

struct TiltTrial {
  double tilt_rad = 0;
  bool reachable = false;
  bool touched_before_grip = false;  // pushed, or an arm collision, before the jaws closed
  bool grasped = false;
  double lift_m = 0;             // the cylinder's rise while held
  double held_tilt_rad = 0;      // its largest tilt while held
  double placed_tilt_rad = 0;    // after the release and the back-out
  bool tipped = false;
  std::string events;
  // level_held_tilt_rad: the level grasp's own swing. A thin tall cylinder pivots about the two
  // paddles' contact line as it is lifted (0.21 rad for this one in the twin, level or not); a
  // tilt passes when it adds no more than kExtraSwingRad to that.
  bool ok(double level_held_tilt_rad) const {
    return reachable && !touched_before_grip && grasped && lift_m > 0.03 &&
           held_tilt_rad <= level_held_tilt_rad + kExtraSwingRad && placed_tilt_rad < 0.05 &&
           !tipped;
  }
  static constexpr double kExtraSwingRad = 0.03;
};

JointVector WithJaw(const ArmModel& model, const ArmJoints& a, double jaw_m) {
  return {a[0], a[1], a[2], a[3], model.GripperAngleFromJawOpening(jaw_m)};
}

TiltTrial Trial(const ArmModel& model, double tilt_rad) {
  TiltTrial t;
  t.tilt_rad = tilt_rad;
  ArmJoints grasp{};
  if (!PoseAtTilt(model, kReachM, tilt_rad, kJawOpenM, &grasp)) return t;
  const kinematics::ArmKinematics kin(model);
  const double d_open = model.GripperReachFromJawOpening(kJawOpenM);
  const Eigen::Vector3d at = kin.GripperCenter(grasp, d_open);
  // The grasp must stand on the cylinder: paddles (30 mm) above the ground, below its top.
  StatusOr<std::unique_ptr<Twin>> made = Twin::Create(
      model, testing::Scene("cylinders:\n  - {x_m: 0.35, y_m: 0.0, radius_m: 0.015}\n"));
  EXPECT_TRUE(made.ok()) << made.status().ToString();
  if (!made.ok()) return t;
  Twin& twin = **made;
  // The approach: 5 cm short to the axis along the horizontal line at the grasp's height.
  std::vector<ArmJoints> line;  // from the grasp back out, then reversed
  ArmJoints prev = grasp;
  for (int k = 0; k <= 10; ++k) {
    ArmJoints q{};
    if (!NearestThreeVector(kin, at - Eigen::Vector3d(0.005 * k, 0, 0), kJawOpenM, prev, &q)) {
      return t;
    }
    line.push_back(q);
    prev = q;
  }
  std::reverse(line.begin(), line.end());
  t.reachable = true;
  EXPECT_TRUE(twin.ResetJoints(WithJaw(model, line.front(), kJawOpenM)).ok());
  auto move = [&](const ArmJoints& q, double jaw_m, double seconds, int speed) {
    EXPECT_TRUE(twin.CommandJoints(WithJaw(model, q, jaw_m), speed, 1023).ok());
    twin.Step(seconds);
  };
  std::vector<TwinEvent> all;
  auto drain = [&] {
    for (const TwinEvent& e : twin.DrainEvents()) {
      all.push_back(e);
      t.events += std::string(EventKindName(e.kind)) + " " + e.object + " " + e.detail + "; ";
    }
  };
  for (const ArmJoints& q : line) move(q, kJawOpenM, 0.15, 60);
  twin.Step(0.3);
  drain();
  for (const TwinEvent& e : all) {
    t.touched_before_grip = t.touched_before_grip || e.kind == EventKind::kPushed ||
                            e.kind == EventKind::kTipped || e.kind == EventKind::kCollision;
  }
  const double z_rest_m = twin.Objects()[0].position_m.z();
  move(line.back(), 0.005, 1.0, 100);  // close past the diameter: the paddles squeeze it
  t.grasped = twin.Objects()[0].grasped;
  // Lift 4 cm straight up, then hold 1 s.
  std::vector<ArmJoints> lift;
  prev = line.back();
  const double d_closed = model.GripperReachFromJawOpening(2 * kRadiusM);
  const Eigen::Vector3d held_at = kin.GripperCenter(line.back(), d_closed);
  for (int k = 1; k <= 8; ++k) {
    ArmJoints q{};
    if (!NearestThreeVector(kin, held_at + Eigen::Vector3d(0, 0, 0.005 * k), 2 * kRadiusM, prev,
                            &q)) {
      break;
    }
    lift.push_back(q);
    prev = q;
  }
  for (const ArmJoints& q : lift) {
    move(q, 0.005, 0.2, 40);
    t.held_tilt_rad = std::max(t.held_tilt_rad, twin.Objects()[0].tilt_rad);
  }
  for (int k = 0; k < 10; ++k) {
    twin.Step(0.1);
    t.held_tilt_rad = std::max(t.held_tilt_rad, twin.Objects()[0].tilt_rad);
  }
  t.lift_m = twin.Objects()[0].position_m.z() - z_rest_m;
  // Down again along the same line, open, and back out.
  for (auto it = lift.rbegin(); it != lift.rend(); ++it) move(*it, 0.005, 0.2, 40);
  move(line.back(), 0.005, 0.3, 40);
  move(line.back(), kJawOpenM, 0.6, 100);
  for (auto it = line.rbegin(); it != line.rend(); ++it) move(*it, kJawOpenM, 0.15, 60);
  twin.Step(1.0);
  drain();
  const ObjectState c = twin.Objects()[0];
  t.placed_tilt_rad = c.tilt_rad;
  t.tipped = c.tipped;
  return t;
}

TEST(GraspTilt, TheConfiguredToleranceGripsLiftsAndSetsDownATallCylinderUpright) {
  const ArmModel model = armplan::testing::ReferenceModel();
  const std::vector<double> tilts = {0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3,
                                     0.35, 0.4, 0.5, 0.6, 0.7, 0.8};
  const double level_swing_rad = Trial(model, 0.0).held_tilt_rad;
  // The largest |tilt| up to which every trial of either sign passed.
  double safe_rad = -1;
  bool broken = false;
  std::printf("tilt_rad  side  reachable  touched  grasped  lift_mm  held_tilt  placed_tilt  ok\n");
  for (double a : tilts) {
    bool all_ok = true;
    for (double sign : {1.0, -1.0}) {
      if (a == 0 && sign < 0) continue;
      const TiltTrial t = Trial(model, sign * a);
      std::printf("%+8.3f  %-4s  %9d  %7d  %7d  %7.1f  %9.3f  %11.3f  %d%s%s\n", t.tilt_rad,
                  sign > 0 ? "up" : "down", t.reachable, t.touched_before_grip, t.grasped,
                  1000 * t.lift_m, t.held_tilt_rad, t.placed_tilt_rad, t.ok(level_swing_rad),
                  t.ok(level_swing_rad) ? "" : "  ",
                  t.ok(level_swing_rad) ? "" : t.events.c_str());
      all_ok = all_ok && t.ok(level_swing_rad);
    }
    if (!broken && all_ok) safe_rad = a;
    broken = broken || !all_ok;
  }
  std::printf("every tilt up to %.3f rad (either sign) gripped, lifted and set down upright, "
              "swinging at most %.3f rad more than the level grasp's %.3f rad\n",
              safe_rad, TiltTrial::kExtraSwingRad, level_swing_rad);
  ASSERT_GE(safe_rad, 0.0) << "even the level grasp failed";
  const double configured = grab::GrabOptions{}.grasp_tilt_tolerance_rad;
  // Half the measured bound: the twin's contact model is an estimate of rubber on a tube.
  EXPECT_LE(configured, 0.5 * safe_rad + 1e-9)
      << "the configured grasp_tilt_tolerance_rad is beyond what the twin measured";
}

}  // namespace
}  // namespace armplan::twin
