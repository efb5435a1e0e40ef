// The grab's closed loop in the twin (issue 16; docs/GRAB.md "The closed loop"): the watched
// approach with the chase gate, and the centring before the grip, judged by the twin's truth
// (the rig of tests/server/grab/twin_rig.h: the real controller in lockstep with MuJoCo).
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "server/grab/grab_controller.h"
#include "tests/planner/test_model.h"
#include "tests/server/grab/twin_rig.h"

namespace armplan::grab {
namespace {

// One target cylinder (r 15 mm) at reach_m on bearing_rad, range bias bias_m, sliding friction
// friction; a wall far behind.
hokuyo::SceneFile OneTarget(const ArmModel& model, double reach_m, double bearing_rad,
                            double bias_m, double friction, unsigned seed) {
  hokuyo::SceneFile scene;
  scene.noise.sigma_m = 0.005;
  scene.noise.bias_m = bias_m;
  scene.noise.seed = seed;
  const double lx = -model.lidar_mount.x_m, ly = -model.lidar_mount.y_m;
  scene.scene.cylinders.push_back(
      {reach_m * std::cos(bearing_rad) + lx, reach_m * std::sin(bearing_rad) + ly, 0.015});
  hokuyo::ObjectPhysics p = hokuyo::kDefaultCylinderPhysics;
  p.friction = friction;
  scene.cylinder_physics.push_back(p);
  scene.scene.walls.push_back({2.0, -3.0, 2.0, 3.0});
  return scene;
}

// How far the target stood from its start when GRIP began (at the end without a GRIP) [m].
double PushBeforeGrip(const testing::TwinGrab& g) {
  const std::vector<twin::ObjectState>& then = g.at_grip.empty() ? g.objects : g.at_grip;
  if (g.at_start.empty() || then.empty()) return -1;
  return (then[0].position_m.head<2>() - g.at_start[0].position_m.head<2>()).norm();
}

std::string Transitions(const testing::TwinGrab& g) {
  std::string s;
  for (const GrabEvent& e : g.grab_events) {
    s += std::string("\n  ") + GrabStateName(e.state) + " [" + e.condition + "] " + e.message;
  }
  return s;
}

TEST(ClosedLoopTwinTest, ASlipperyTargetSeenFartherIsNotPushedMoreThan30MmBeforeTheGrip) {
  const ArmModel model = armplan::testing::ReferenceModel();
  // Seen 18 mm farther than it stands: the open-loop approach ran the palm 18 mm into it. On
  // friction 0.08 a touch slides it (the seed's chase).
  const hokuyo::SceneFile scene = OneTarget(model, 0.20, 0.8, 0.018, 0.08, 7);
  const Eigen::Vector2d place(0.20 * std::cos(-0.8), 0.20 * std::sin(-0.8));
  // The approach's chase gate, from neutral: with the shadow move (on as shipped) the transfer
  // from the look's pose sweeps the open fingers in front of this target, seen 18 mm farther
  // than the fused uncertainty allows, and pushes it over before any approach (a known failure,
  // the campaign's nudge #21: docs/GRAB.md "The shadow move").
  GrabOptions options;
  options.shadow_move = false;
  const testing::TwinGrab g = testing::RunTwinGrab(model, scene, place, options);
  ASSERT_TRUE(g.result.ok()) << g.result.status().ToString();
  ASSERT_FALSE(g.objects.empty());
  const double push_m = PushBeforeGrip(g);
  ASSERT_GE(push_m, 0);
  EXPECT_LE(push_m, 0.030) << g.EventsOn(g.objects[0].name) << Transitions(g);
  EXPECT_FALSE(g.objects[0].tipped) << g.EventsOn(g.objects[0].name);
  // Either grabbed and placed, or refused as evading: never chased across the ground.
  EXPECT_TRUE(g.result->outcome == GrabOutcome::kSucceeded ||
              g.result->outcome == GrabOutcome::kTargetEvades)
      << GrabOutcomeName(g.result->outcome) << ": " << g.result->message
      << g.EventsOn(g.objects[0].name) << Transitions(g);
}

TEST(ClosedLoopTwinTest, TheCentringLooksAtTheGraspPoseAndSayWhatTheyMeasured) {
  const ArmModel model = armplan::testing::ReferenceModel();
  const hokuyo::SceneFile scene = OneTarget(model, 0.21, -0.7, -0.012, 0.8, 11);
  const Eigen::Vector2d place(0.20 * std::cos(0.7), 0.20 * std::sin(0.7));
  const testing::TwinGrab g = testing::RunTwinGrab(model, scene, place);
  ASSERT_TRUE(g.result.ok()) << g.result.status().ToString();
  bool at_grasp = false;
  for (const GrabEvent& e : g.grab_events) {
    if (e.condition != "at_grasp_pose") continue;
    at_grasp = true;
    // The tolerance is stated from the jaw opening and the radius: 0.5 x (50 / 2 - 15) mm.
    EXPECT_NE(e.message.find("centring:"), std::string::npos) << e.message;
  }
  EXPECT_TRUE(at_grasp) << Transitions(g);
  EXPECT_EQ(g.result->outcome, GrabOutcome::kSucceeded) << g.result->message << Transitions(g);
  ASSERT_FALSE(g.objects.empty());
  EXPECT_LT((g.objects[0].position_m.head<2>() - place).norm(), 0.025)
      << g.EventsOn(g.objects[0].name);
  EXPECT_LE(PushBeforeGrip(g), 0.030) << g.EventsOn(g.objects[0].name);
}

}  // namespace
}  // namespace armplan::grab
