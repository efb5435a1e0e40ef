// Home with an object in the jaws (docs/GRAB.md "Home"): after a Stop in any stage that holds
// the object, Home puts it down where it was picked up and goes to neutral. Judged by the MuJoCo
// twin in lockstep (tests/server/grab/twin_rig.h): the object stands upright there, never tipped.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "planner/kinematics/arm_kinematics.h"
#include "tests/planner/test_model.h"
#include "tests/server/grab/twin_rig.h"

namespace armplan::grab {
namespace {

std::string Conditions(const std::vector<GrabEvent>& events) {
  std::string out;
  for (const GrabEvent& e : events) {
    out += std::string(" ") + GrabStateName(e.state) + ":" + e.condition;
  }
  return out;
}

struct StopAt {
  const char* condition;
  double delay_s;
  // Whether Home's own verdict is asserted SUCCEEDED (the twin's truth is asserted always). Not
  // (a) when the stop leaves the arm near bearing 0: its own links hide the point straight
  // ahead, the placement check sees nothing there and says DROPPED; (b) after the lift: the lift
  // pitches the gripper and the tube leans in the jaws, so it is set down 15-21 mm nearer than
  // it was picked, about the 20 mm tolerance: SUCCEEDED or PLACED_OFF_TARGET by the run
  // (docs/GRAB.md "Home").
  bool verdict = true;
};

class PutDownTest : public ::testing::TestWithParam<StopAt> {};

TEST_P(PutDownTest, HomeAfterAStopPutsTheHeldObjectDownUpright) {
  const ArmModel model = armplan::testing::ReferenceModel();
  const Eigen::Vector3d target(0.219, 0.120, 0.015);  // the sim's default scene
  const hokuyo::SceneFile scene = testing::TwinScene(model, {{target, false}}, 11);
  const Eigen::Vector2d place(0.22, -0.12);
  const testing::TwinGrab g = testing::RunTwinGrab(
      model, scene, place, {},
      {.stop_on_condition = GetParam().condition, .stop_delay_s = GetParam().delay_s});
  ASSERT_TRUE(g.result.ok()) << g.result.status().ToString();
  ASSERT_EQ(g.result->outcome, GrabOutcome::kStopped) << g.result->message;
  ASSERT_TRUE(g.home.ok()) << g.home.status().ToString();
  if (GetParam().verdict) {
    EXPECT_EQ(g.home->outcome, GrabOutcome::kSucceeded) << g.home->message << "\n"
                                                        << Conditions(g.home_events);
  }
  ASSERT_EQ(g.objects.size(), 2u);  // the target, the wall
  const twin::ObjectState& t = g.objects[0];
  EXPECT_FALSE(t.tipped) << g.EventsOn(t.name) << "\n" << Conditions(g.home_events);
  // Let go at the ground (a release, not a drop), and standing where the jaws let it go.
  EXPECT_EQ(g.EventsOn(t.name).find("dropped"), std::string::npos) << g.EventsOn(t.name);
  const kinematics::ArmKinematics kinematics(model);
  bool released = false;
  for (const GrabEvent& e : g.home_events) {
    if (e.previous != GrabState::kRelease) continue;
    released = true;
    const JointVector& q = e.joints_rad;
    const Eigen::Vector3d jaws_m = kinematics.GripperCenter(
        {q[0], q[1], q[2], q[3]}, model.GripperReachFromGripperAngle(q[4]));
    EXPECT_LT((t.position_m.head<2>() - jaws_m.head<2>()).norm(), 0.02) << g.EventsOn(t.name);
  }
  EXPECT_TRUE(released) << Conditions(g.home_events);
}

// Just into LIFT (the jaws closed on it, still on the ground), and on the way to the place.
INSTANTIATE_TEST_SUITE_P(Stages, PutDownTest,
                         ::testing::Values(StopAt{"load_threshold_reached", 0},
                                           StopAt{"load_threshold_reached", 0.2},
                                           StopAt{"load_threshold_reached", 0.4},
                                           StopAt{"load_threshold_reached", 0.6},
                                           StopAt{"lifted", 0, /*verdict=*/false},
                                           StopAt{"lifted", 0.5, /*verdict=*/false}));

// A Stop in GRIP, the jaws closing on the target but not yet holding it (docs/GRAB.md "Home with
// the jaws around a target"): Home opens them, backs out and goes to neutral, and the target
// stands, untipped, where it stood when the arm stopped.
class LetGoTest : public ::testing::TestWithParam<double> {};

TEST_P(LetGoTest, HomeAfterAStopInGripLetsGoAndLeavesTheTargetStanding) {
  const ArmModel model = armplan::testing::ReferenceModel();
  const Eigen::Vector3d target(0.219, 0.120, 0.015);
  const hokuyo::SceneFile scene = testing::TwinScene(model, {{target, false}}, 11);
  const testing::TwinGrab g =
      testing::RunTwinGrab(model, scene, Eigen::Vector2d(0.22, -0.12), {},
                           {.stop_on_condition = "at_grasp_pose", .stop_delay_s = GetParam()});
  ASSERT_TRUE(g.result.ok()) << g.result.status().ToString();
  ASSERT_EQ(g.result->outcome, GrabOutcome::kStopped) << g.result->message;
  // Stopped before the grip held it (a hold is PutDownTest's case).
  ASSERT_EQ(Conditions(g.grab_events).find("load_threshold_reached"), std::string::npos)
      << Conditions(g.grab_events);
  ASSERT_TRUE(g.home.ok()) << g.home.status().ToString();
  EXPECT_EQ(g.home->outcome, GrabOutcome::kSucceeded) << g.home->message;
  EXPECT_NE(Conditions(g.home_events).find("NEUTRAL:home_letting_go"), std::string::npos)
      << Conditions(g.home_events);
  ASSERT_EQ(g.objects.size(), 2u);
  ASSERT_EQ(g.objects_at_stop.size(), 2u);
  const twin::ObjectState& t = g.objects[0];
  EXPECT_FALSE(t.tipped) << g.EventsOn(t.name) << "\n" << Conditions(g.home_events);
  const double moved_m =
      (t.position_m.head<2>() - g.objects_at_stop[0].position_m.head<2>()).norm();
  EXPECT_LT(moved_m, 0.005) << "Home moved the target " << 1000 * moved_m << " mm;"
                            << g.EventsOn(t.name) << "\n"
                            << Conditions(g.home_events);
  // Back at neutral with the jaws open (nothing in them).
  ASSERT_FALSE(g.home_events.empty());
  const JointVector& q = g.home_events.back().joints_rad;
  for (std::size_t j = 0; j < 4; ++j) EXPECT_NEAR(q[j], model.neutral_rad[j], 0.05) << j;
}

// As the jaws start to close, and part way.
INSTANTIATE_TEST_SUITE_P(Closing, LetGoTest, ::testing::Values(0.0, 0.07, 0.14));

// A Stop after the release, while the arm backs out, looks at the placed object (the looks wait
// up to placement.settle_timeout_s for it to come to rest) or goes to neutral: the grab ends
// STOPPED within a control cycle and a scan of it, in the twin's simulated time, and Home then
// backs out of the placed object (the open jaws stand at it) and goes to neutral leaving it
// standing (a Home straight to neutral from the back-out knocked it over).
class StopAfterReleaseTest : public ::testing::TestWithParam<double> {};

TEST_P(StopAfterReleaseTest, EndsTheGrabAtOnceAndLeavesThePlacedObjectStanding) {
  const ArmModel model = armplan::testing::ReferenceModel();
  const Eigen::Vector3d target(0.219, 0.120, 0.015);
  const hokuyo::SceneFile scene = testing::TwinScene(model, {{target, false}}, 11);
  const testing::TwinGrab g =
      testing::RunTwinGrab(model, scene, Eigen::Vector2d(0.22, -0.12), {},
                           {.stop_on_condition = "released", .stop_delay_s = GetParam()});
  ASSERT_TRUE(g.result.ok()) << g.result.status().ToString();
  ASSERT_EQ(g.result->outcome, GrabOutcome::kStopped) << g.result->message << "\n"
                                                      << Conditions(g.grab_events);
  ASSERT_FALSE(g.grab_events.empty());
  double released_s = -1;
  for (const GrabEvent& e : g.grab_events) {
    if (e.condition == "released") released_s = e.time_s;
  }
  ASSERT_GE(released_s, 0) << Conditions(g.grab_events);
  const double stop_s = released_s + GetParam();
  std::printf("stop %.2f s after the release: %s\n", GetParam(), g.result->message.c_str());
  EXPECT_LE(g.grab_events.back().time_s - stop_s, 0.1) << g.result->message << "\n"
                                                       << Conditions(g.grab_events);
  ASSERT_TRUE(g.home.ok()) << g.home.status().ToString();
  ASSERT_EQ(g.objects.size(), 2u);
  EXPECT_FALSE(g.objects[0].tipped) << g.EventsOn(g.objects[0].name);
  ASSERT_FALSE(g.home_events.empty());
  const JointVector& q = g.home_events.back().joints_rad;
  for (std::size_t j = 0; j < 4; ++j) EXPECT_NEAR(q[j], model.neutral_rad[j], 0.05) << j;
}

// In the back-out (0.2, 0.6 s), in the looks after it (1.0 s: their wait for rest lasts up to
// 1.5 s) and on the way to neutral (1.4 s); the printed message says which.
INSTANTIATE_TEST_SUITE_P(AfterTheRelease, StopAfterReleaseTest,
                         ::testing::Values(0.2, 0.6, 1.0, 1.4));

}  // namespace
}  // namespace armplan::grab
