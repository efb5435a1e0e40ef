// Issue 15, "The design card's fallback" and "Never touch the target before the grip", on the
// lockstep rig (simulated servos, ray-cast scans, a ManualClock): which IK path the grab takes for
// a target at the outer end of the reach and for one in the middle, the refusal of one beyond
// every configuration within the tolerances before anything moves, and the geometry of every
// motion before GRIP against the target's padded cylinder: the transfer keeps clear of it
// entirely, the final approach (the straight pre-grasp-to-grasp segment, run in watched steps)
// lets only the fingers in; and where PLACE sets the held object down when the level pose at the
// place stands lower than the grasp (docs/GRAB.md "Why placed tubes tip").
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "planner/collision/collision_world.h"
#include "planner/model/arm_config.h"
#include "planner/motion/motion_planner.h"
#include "planner/motion/trajectory_checks.h"
#include "server/grab/grab_controller.h"
#include "tests/server/grab/lockstep_arm.h"

namespace armplan::grab {
namespace {

constexpr double kRadiusM = 0.015;
constexpr double kBearingRad = 0.35;  // 20 deg left: the upper arm at neutral hides nothing

ArmModel LoadModel() {
  StatusOr<ArmModel> m = LoadArmModel(ARMPLAN_SOURCE_DIR "/config/crustcrawler_ax18a.yaml");
  EXPECT_TRUE(m.ok()) << m.status().ToString();
  return *m;
}

Eigen::Vector3d AtReach(double reach_m, double bearing_rad) {
  return {reach_m * std::cos(bearing_rad), reach_m * std::sin(bearing_rad), 0};
}

// The level (four-vector) grasp's outer end on the bearing, to the millimetre [m].
double LevelOuterEnd(const ArmModel& model, double jaw_m) {
  const kinematics::ArmKinematics kin(model);
  double r = 0.2;
  while (kin.SolveFourVector(AtReach(r + 0.001, kBearingRad).head<2>(), {.jaw_opening_m = jaw_m})
             .ok()) {
    r += 0.001;
  }
  return r;
}

// What a grab did, in order: its events and the trajectories it ran (with their gripper goal).
struct Trace {
  struct Step {
    bool is_event = false;
    GrabEvent event;
    motion::JointTrajectory trajectory;
    double gripper_rad = 0;
  };
  std::vector<Step> steps;
};

class GrabReachTest : public ::testing::Test {
 protected:
  // One cylinder at this reach and bearing from the yaw axis (the LIDAR is 0.10 m behind it).
  void Start(double reach_m, double bearing_rad = kBearingRad, GrabOptions options = {}) {
    model_ = LoadModel();
    arm_ = std::make_unique<testing::LockstepArm>(model_, clock_);
    perception::PlanarScene scene;
    const Eigen::Vector3d c = AtReach(reach_m, bearing_rad);
    scene.cylinders.push_back({c.x() - model_.lidar_mount.x_m, c.y(), kRadiusM});
    scene.walls.push_back({2.0, -3.0, 2.0, 3.0});
    scans_ = std::make_unique<testing::CastScanSource>(scene, clock_);
    StatusOr<std::unique_ptr<GrabController>> made =
        GrabController::Create(model_, *arm_, scans_.get(), clock_, options);
    ASSERT_TRUE(made.ok()) << made.status().ToString();
    controller_ = std::move(*made);
    controller_->SetLogger([](const std::string&) {});
    GrabObserver o;
    o.trajectory = [this](const motion::JointTrajectory& t, double gripper_rad) {
      Trace::Step s;
      s.trajectory = t;
      s.gripper_rad = gripper_rad;
      trace_.steps.push_back(std::move(s));
    };
    o.event = [this](const GrabEvent& e) {
      Trace::Step s;
      s.is_event = true;
      s.event = e;
      trace_.steps.push_back(std::move(s));
    };
    controller_->SetObserver(std::move(o));
    // Something between the jaws: the gripper's load rises past a 30 mm opening.
    const double contact =
        JointToTicksExact(model_.servo, model_.joint(Joint::kGripper).servos.front(),
                          model_.GripperAngleFromJawOpening(2 * kRadiusM));
    arm_->plant(7).SetExternalTorque([=](double ticks) {
      return ticks < contact ? std::min(1.0, 0.05 * (contact - ticks)) : 0.0;
    });
    ASSERT_TRUE(controller_->Home({}).ok());
    trace_.steps.clear();
  }

  // The trajectories before the jaws close, in order: the final approach's are those whose every
  // sample of the gripper centre lies on the straight segment from the pre-grasp (where the first
  // motion, the transfer, ends) to the grasp pose (where the last one ends), within the planner's
  // bound on the approach's deviation from it: the approach's watched steps with a look between
  // them, and any centring correction along it. Every other one (the transfer, a branch change at
  // the pre-grasp) is a transfer.
  struct Motions {
    std::vector<const Trace::Step*> transfers;
    std::vector<const Trace::Step*> approach;
  };

  // Every trajectory before the jaws close, checked densely against the target's cylinder
  // padded as the grab pads it: the transfers with no contact at all, the final approach with
  // only the fingers allowed in (and the padding capped at approach_padding_cap_m). The
  // pre-grasp stands approach_m short of the grasp (< 0: the options' approach_distance_m). The
  // grab pads the radius it measured: radius_m is the target's, less what that may be short.
  Motions CheckMotionsBeforeGrip(double approach_padding_cap_m, double approach_m = -1,
                                 double radius_m = kRadiusM) {
    Motions out;
    const GrabEvent* accepted = nullptr;
    std::vector<const Trace::Step*> motions;
    for (const Trace::Step& s : trace_.steps) {
      if (s.is_event && s.event.condition == "grab_accepted") accepted = &s.event;
      if (s.is_event && s.event.condition == "at_grasp_pose") break;
      if (!s.is_event) motions.push_back(&s);
    }
    EXPECT_NE(accepted, nullptr);
    if (accepted == nullptr || motions.size() < 2) {
      ADD_FAILURE() << "expected a transfer and an approach before the grip, got " << motions.size()
                    << " motions";
      return out;
    }
    const GrabOptions& o = controller_->options();
    const kinematics::ArmKinematics kin(model_);
    const auto centre = [&](const Trace::Step& m, const ArmJoints& q) -> Eigen::Vector3d {
      const double jaw_m = model_.JawOpeningFromGripperAngle(m.gripper_rad);
      return kin.GripperCenter(q, model_.GripperReachFromJawOpening(jaw_m));
    };
    const Eigen::Vector3d pre =
        centre(*motions.front(), motions.front()->trajectory.points.back().positions_rad);
    const Eigen::Vector3d grasp =
        centre(*motions.back(), motions.back()->trajectory.points.back().positions_rad);
    // The pre-grasp: approach_distance_m short of the grasp along the target's bearing.
    const Eigen::Vector2d bearing = accepted->target_m.head<2>().normalized();
    const Eigen::Vector2d short_of = (grasp - pre).head<2>();
    EXPECT_NEAR(short_of.dot(bearing), approach_m < 0 ? o.approach_distance_m : approach_m, 0.002);
    EXPECT_NEAR(std::abs(short_of.x() * bearing.y() - short_of.y() * bearing.x()), 0, 0.002);
    const double length_m = (grasp - pre).norm();
    const Eigen::Vector3d along = (grasp - pre) / length_m;
    const double deviation_m = motion::PlanRequest{}.max_approach_deviation_m;
    for (std::size_t k = 0; k < motions.size(); ++k) {
      double off_m = 0;
      for (const motion::TrajectoryPoint& p : motions[k]->trajectory.points) {
        const Eigen::Vector3d d = centre(*motions[k], p.positions_rad) - pre;
        const double t_m = d.dot(along);
        off_m = std::max({off_m, (d - t_m * along).norm(), -t_m, t_m - length_m});
      }
      (k > 0 && off_m <= deviation_m ? out.approach : out.transfers).push_back(motions[k]);
    }
    EXPECT_EQ(out.transfers.front(), motions.front());
    EXPECT_FALSE(out.approach.empty() || out.approach.back() != motions.back())
        << "the last motion before the grip is not on the approach segment";
    const double padding_m =
        std::min(o.max_target_padding_m, o.target_padding_sigmas * accepted->target_sigma_m);
    StatusOr<collision::CollisionWorld> world = collision::CollisionWorld::Create(model_);
    EXPECT_TRUE(world.ok());
    if (!world.ok()) return out;
    for (std::size_t k = 0; k < motions.size(); ++k) {
      const bool approach =
          std::find(out.approach.begin(), out.approach.end(), motions[k]) != out.approach.end();
      collision::Scene scene;
      collision::CylinderObstacle c;
      c.name = "padded target";
      c.x_m = accepted->target_m.x();
      c.y_m = accepted->target_m.y();
      c.z_min_m = model_.collision.ground_z_m;
      c.z_max_m = o.target_top_z_m;
      c.radius_m = radius_m + (approach ? std::min(padding_m, approach_padding_cap_m) : padding_m);
      scene.cylinders.push_back(c);
      const double jaw_m = model_.JawOpeningFromGripperAngle(motions[k]->gripper_rad);
      EXPECT_TRUE(world->SetScene(scene, jaw_m).ok());
      world->AllowFingerContact(approach ? 0 : -1);
      const motion::JointTrajectory& t = motions[k]->trajectory;
      const motion::TrajectoryCheck check =
          motion::CheckTrajectory(model_, &*world, t.points.front().positions_rad, t);
      EXPECT_TRUE(check.ok()) << (approach ? "a step of the final approach" : "a transfer")
                              << " (motion " << k << " of " << motions.size() << ", padding "
                              << 1000 * c.radius_m - 1000 * kRadiusM << " mm): " << check.message;
    }
    return out;
  }

  std::string Condition(const std::string& name) const {
    for (const Trace::Step& s : trace_.steps) {
      if (s.is_event && s.event.condition == name) return s.event.message;
    }
    return "(no " + name + " event)";
  }

  ArmModel model_;
  ManualClock clock_;
  std::unique_ptr<testing::LockstepArm> arm_;
  std::unique_ptr<testing::CastScanSource> scans_;
  std::unique_ptr<GrabController> controller_;
  Trace trace_;
};

TEST_F(GrabReachTest, ATargetInTheMiddleOfTheReachIsGraspedLevelByTheAnalyticModel) {
  Start(0.22);
  StatusOr<GrabResult> r = controller_->Grab(
      GrabRequest::AtPoint(AtReach(0.22, kBearingRad), AtReach(0.22, -kBearingRad)), {});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_NE(Condition("grab_accepted").find("grasp by the level IK ANALYTIC"), std::string::npos)
      << Condition("grab_accepted");
  EXPECT_NE(Condition("at_grasp_pose").find("IK ANALYTIC (level)"), std::string::npos)
      << Condition("at_grasp_pose");
  const Motions m = CheckMotionsBeforeGrip(MaxLevelGraspRadius(model_, 0.02) - kRadiusM);
  EXPECT_GE(m.transfers.size(), 1u);
  EXPECT_GE(m.approach.size(), 1u);
}

TEST_F(GrabReachTest, ATargetPastTheLevelReachIsGraspedByTheRefinementWithinTheTolerance) {
  // 5 mm past the level model's outer end at the grab's jaw opening: it does not reach it at all.
  const double reach_m = LevelOuterEnd(LoadModel(), 2 * kRadiusM + 0.02) + 0.005;
  Start(reach_m);
  const kinematics::ArmKinematics kin(model_);
  ASSERT_FALSE(kin.SolveFourVector(AtReach(reach_m, kBearingRad).head<2>(),
                                   {.jaw_opening_m = 2 * kRadiusM + 0.02})
                   .ok());
  StatusOr<GrabResult> r = controller_->Grab(
      GrabRequest::AtPoint(AtReach(reach_m, kBearingRad), AtReach(0.25, -kBearingRad)), {});
  std::printf("level outer end + 5 mm: %.3f m\n", reach_m);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const std::string accepted = Condition("grab_accepted");
  EXPECT_NE(accepted.find("grasp by the tilted fallback's IK"), std::string::npos) << accepted;
  const std::string at_grasp = Condition("at_grasp_pose");
  ASSERT_NE(at_grasp.find("IK REFINED, tilt "), std::string::npos) << at_grasp << "; " << r->message;
  const double tilt = std::stod(at_grasp.substr(at_grasp.find("tilt ") + 5));
  EXPECT_GT(std::abs(tilt), controller_->options().move.level_tilt_rad) << at_grasp;
  EXPECT_LE(std::abs(tilt), controller_->options().grasp_tilt_tolerance_rad + 1e-9) << at_grasp;
  const Motions m = CheckMotionsBeforeGrip(MaxLevelGraspRadius(model_, 0.02) - kRadiusM);
  EXPECT_GE(m.transfers.size(), 1u);
  ASSERT_GE(m.approach.size(), 1u);
  // Every sample of the final approach (its steps, the last motions before GRIP) is within the
  // tolerance.
  for (const Trace::Step* s : m.approach) {
    for (const motion::TrajectoryPoint& p : s->trajectory.points) {
      EXPECT_LE(std::abs(kinematics::ArmKinematics::GripperTilt(p.positions_rad)),
                controller_->options().grasp_tilt_tolerance_rad + 1e-3);
    }
  }
  // The grip closed on it and it was lifted (the ray-cast scene has no physics: the looks after
  // the release still see it where it stood, so the outcome is DROPPED, as in lockstep_test).
  EXPECT_NE(Condition("load_threshold_reached"), "(no load_threshold_reached event)");
  EXPECT_NE(Condition("lifted"), "(no lifted event)") << r->message;
  // Grasped below half the scan plane's height above the ground (the object's centre of mass is
  // at least that high): the carry to the place runs at low_grasp_carry_scaling of the
  // acceleration, the square root of it of the velocity (unscaled, this 0.7 rad yaw swing would
  // reach 0.6 of the base's limit).
  const GrabOptions& o = controller_->options();
  const double ground_z_m = model_.collision.ground_z_m;
  const Trace::Step& grasp = *m.approach.back();
  const double grasp_z_m =
      kinematics::ArmKinematics(model_)
          .GripperCenter(grasp.trajectory.points.back().positions_rad,
                         model_.GripperReachFromJawOpening(
                             model_.JawOpeningFromGripperAngle(grasp.gripper_rad)))
          .z();
  ASSERT_LT(grasp_z_m - ground_z_m, 0.5 * (model_.lidar_mount.z_m - ground_z_m));
  int carries = 0;
  bool lifted = false;
  for (const Trace::Step& s : trace_.steps) {
    if (s.is_event && s.event.condition == "lifted") lifted = true;
    if (s.is_event && s.event.condition == "at_place_position") break;
    if (!lifted || s.is_event) continue;
    ++carries;
    for (const motion::TrajectoryPoint& p : s.trajectory.points) {
      for (std::size_t j = 0; j < kNumArmJoints; ++j) {
        EXPECT_LE(std::abs(p.velocities_rad_per_s[j]),
                  std::sqrt(o.low_grasp_carry_scaling) * o.velocity_scaling *
                          model_.joints[j].max_velocity_rad_per_s * (1 + 1e-3) +
                      1e-9)
            << "joint " << j << " at t = " << p.time_from_start_s << " s of a carry";
      }
    }
  }
  EXPECT_GE(carries, 1);
}

TEST_F(GrabReachTest, ATargetBeyondEveryTiltWithinTheToleranceIsRefusedBeforeAnythingMoves) {
  Start(0.40);
  const int writes = arm_->writes();
  StatusOr<GrabResult> r = controller_->Grab(
      GrabRequest::AtPoint(AtReach(0.40, kBearingRad), AtReach(0.25, -kBearingRad)), {});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kOutOfRange) << r.status().ToString();
  for (const char* words : {"no grasp with the gripper centre on its axis at a height in [",
                            "level: ", "within the tilt tolerance (|tilt| <= 0.200 rad)",
                            "nothing moved"}) {
    EXPECT_NE(r.status().message().find(words), std::string::npos) << r.status().message();
  }
  EXPECT_EQ(arm_->writes(), writes);
  EXPECT_TRUE(trace_.steps.empty());
}

// Whether a level (four-vector) pose at a reach on a bearing, the jaws open for a kRadiusM
// target, is free of the robot's own bodies (the vehicle, the LIDAR housing) in an empty scene.
class LevelPoseFree {
 public:
  LevelPoseFree(const ArmModel& model, double bearing_rad)
      : kin_(model),
        world_(collision::CollisionWorld::Create(model)),
        bearing_rad_(bearing_rad),
        jaw_m_(2 * kRadiusM + GrabOptions{}.jaw_clearance_m) {
    ok_ = world_.ok() && world_->SetScene({}, jaw_m_).ok();
  }
  bool ok() const { return ok_; }
  bool operator()(double reach_m) const {
    const kinematics::IkResult ik =
        kin_.SolveFourVector(AtReach(reach_m, bearing_rad_).head<2>(), {.jaw_opening_m = jaw_m_});
    return ik.ok() && std::any_of(ik.solutions().begin(), ik.solutions().end(),
                                  [&](const kinematics::IkSolution& s) {
                                    return world_->IsValid(s.joints_rad);
                                  });
  }

 private:
  kinematics::ArmKinematics kin_;
  StatusOr<collision::CollisionWorld> world_;
  double bearing_rad_, jaw_m_;
  bool ok_ = false;
};

// At the inner end of the reach the level pre-grasp approach_distance_m short folds the upper arm
// onto the LIDAR housing though the grasp pose itself is clear of it: the grab approaches from
// nearer (the checker judging each pre-grasp, the fingers against the padded target included)
// rather than refuse a target it can get its jaws around.
TEST_F(GrabReachTest, AnInnerEndTargetWhosePreGraspHitsTheLidarHousingIsApproachedFromNearer) {
  constexpr double kBearing = 0.55;  // 31.5 deg: the upper arm leans back toward the housing
  // The level pose at a reach on the bearing: free of the vehicle and the LIDAR housing?
  const LevelPoseFree free_at(LoadModel(), kBearing);
  ASSERT_TRUE(free_at.ok());
  // The farthest reach whose grasp is free but whose pre-grasp 50 mm short is not, and 30 mm
  // short is.
  const double approach_m = GrabOptions{}.approach_distance_m;
  double reach_m = 0;
  for (double r = 0.16; r > 0.11; r -= 0.001) {
    if (free_at(r) && !free_at(r - approach_m) && free_at(r - 0.03)) {
      reach_m = r;
      break;
    }
  }
  ASSERT_GT(reach_m, 0) << "no reach on this bearing where only the full approach collides";
  std::printf("inner-end target at %.3f m (bearing %.2f rad)\n", reach_m, kBearing);
  // The transfer into the pocket beside the housing is a long search: a budget no build runs
  // out of (the sanitizers' is several times slower), so that the seeded planner finds the same
  // path in every build. RRTConnect stops at its first path.
  GrabOptions options;
  options.plan_time_budget_s = 30;
  Start(reach_m, kBearing, options);
  std::vector<std::string> logs;
  controller_->SetLogger([&](const std::string& line) { logs.push_back(line); });
  StatusOr<GrabResult> r = controller_->Grab(
      GrabRequest::AtPoint(AtReach(reach_m, kBearing), AtReach(reach_m, -kBearing)), {});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_NE(Condition("load_threshold_reached"), "(no load_threshold_reached event)") << r->message;
  const auto shortened = std::find_if(logs.begin(), logs.end(), [](const std::string& l) {
    return l.rfind("approach shortened to ", 0) == 0;
  });
  ASSERT_NE(shortened, logs.end()) << r->message;
  EXPECT_NE(shortened->find("LIDAR housing"), std::string::npos) << *shortened;
  std::printf("%s\n", shortened->c_str());
  const double used_m =
      0.001 * std::stod(shortened->substr(std::string("approach shortened to ").size()));
  EXPECT_LT(used_m, approach_m - 0.005);
  EXPECT_GE(used_m, controller_->options().min_approach_distance_m - 1e-9);
  // The shorter approach still keeps every motion before the grip off the padded target but for
  // the fingers on the final approach. The transfer ends beside the target here and passes
  // within a millimetre of the padding: checked against the radius the scans measure (14.7 mm
  // for this 15 mm cylinder), 1 mm less than the truth.
  CheckMotionsBeforeGrip(MaxLevelGraspRadius(model_, 0.02) - kRadiusM, used_m, kRadiusM - 0.001);
}

// Nearer still at the inner end, every pre-grasp from approach_distance_m down to
// min_approach_distance_m short folds the upper arm onto the LIDAR housing: no approach can
// start, so the grab is refused before anything moves (not aborted after the look), for a point
// target and for the nearest alike.
TEST_F(GrabReachTest, AnInnerEndTargetWithNoClearPreGraspIsRefusedBeforeAnythingMoves) {
  constexpr double kBearing = 0.55;
  const GrabOptions o;
  const LevelPoseFree free_at(LoadModel(), kBearing);
  ASSERT_TRUE(free_at.ok());
  // The farthest reach whose grasp pose is clear of the robot but none of whose pre-grasps is.
  double reach_m = 0;
  for (double r = 0.16; r > 0.09 && reach_m == 0; r -= 0.001) {
    bool none = free_at(r);
    for (double d = o.min_approach_distance_m; none && d <= o.approach_distance_m + 1e-9;
         d += 0.01) {
      none = !free_at(r - d);
    }
    if (none) reach_m = r;
  }
  ASSERT_GT(reach_m, 0) << "no reach on this bearing whose every pre-grasp collides";
  std::printf("inner-end target at %.3f m (bearing %.2f rad)\n", reach_m, kBearing);
  for (const bool nearest : {false, true}) {
    SCOPED_TRACE(nearest ? "the nearest target" : "a point target");
    trace_.steps.clear();
    Start(reach_m, kBearing);
    const int writes = arm_->writes();
    const Eigen::Vector3d place = AtReach(0.2, -kBearing);
    StatusOr<GrabResult> r =
        controller_->Grab(nearest ? GrabRequest::Nearest(place)
                                  : GrabRequest::AtPoint(AtReach(reach_m, kBearing), place),
                          {});
    ASSERT_FALSE(r.ok()) << GrabOutcomeName(r->outcome) << ": " << r->message;
    EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition) << r.status().ToString();
    for (const char* words : {"no pre-grasp on its approach line can be reached", "50 mm short",
                              "LIDAR housing", "20 mm short: ", "nothing moved"}) {
      EXPECT_NE(r.status().message().find(words), std::string::npos) << r.status().message();
    }
    EXPECT_EQ(arm_->writes(), writes);
    EXPECT_TRUE(trace_.steps.empty());
  }
}

// The last trajectory before the first event with this condition.
const Trace::Step* LastMotionBefore(const Trace& trace, const std::string& condition) {
  const Trace::Step* last = nullptr;
  for (const Trace::Step& s : trace.steps) {
    if (s.is_event && s.event.condition == condition) return last;
    if (!s.is_event) last = &s;
  }
  return nullptr;
}

// "Why placed tubes tip" (docs/GRAB.md): a level place pose lower than the grasp presses the
// clamped object into the ground. A place 80 mm farther out than a grasp at 0.16 m is set down
// place_drop_m above the grasp's height (0: at it), its gripper pitch within the tolerance of
// the grasp's, on the place's bearing: nearer than asked, since the pitch there would be more.
TEST_F(GrabReachTest, APlaceFartherOutThanTheGraspIsSetDownAtTheGraspsHeightNeverPressed) {
  Start(0.16);
  const Eigen::Vector3d asked = AtReach(0.24, -kBearingRad);
  StatusOr<GrabResult> r =
      controller_->Grab(GrabRequest::AtPoint(AtReach(0.16, kBearingRad), asked), {});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const std::string raised = Condition("set_down_at_grasp_height");
  ASSERT_NE(raised.find("below the grasp's height and would press"), std::string::npos) << raised;
  EXPECT_NE(raised.find("toward the grasp's reach on its bearing"), std::string::npos) << raised;
  const Trace::Step* grasp = LastMotionBefore(trace_, "at_grasp_pose");
  const Trace::Step* place = LastMotionBefore(trace_, "at_place_position");
  ASSERT_NE(grasp, nullptr);
  ASSERT_NE(place, nullptr);
  const kinematics::ArmKinematics kin(model_);
  const double reach_m =
      model_.GripperReachFromJawOpening(model_.JawOpeningFromGripperAngle(place->gripper_rad));
  const ArmJoints& q_grasp = grasp->trajectory.points.back().positions_rad;
  const ArmJoints& q_place = place->trajectory.points.back().positions_rad;
  const Eigen::Vector3d c_grasp = kin.GripperCenter(q_grasp, reach_m);
  const Eigen::Vector3d c_place = kin.GripperCenter(q_place, reach_m);
  const GrabOptions& o = controller_->options();
  // The level pose at the asked place stands lower than the grasp (what pressed before).
  const kinematics::IkResult level = kin.SolveFourVector(
      asked.head<2>(), {.jaw_opening_m = model_.JawOpeningFromGripperAngle(place->gripper_rad),
                        .wrist_roll_rad = q_place[3]});
  ASSERT_TRUE(level.ok()) << level.Message();
  EXPECT_LT(kin.GripperCenter(level.solutions().front().joints_rad, reach_m).z(), c_grasp.z());
  EXPECT_NEAR(c_place.z(), c_grasp.z() + o.place_drop_m, 1e-4);
  const double pitch_change_rad = kinematics::ArmKinematics::GripperTilt(q_place) -
                                  kinematics::ArmKinematics::GripperTilt(q_grasp);
  // The tolerance the event states: the floor, or the tip fraction of the angle past which a
  // place_object_height_m tube of the radius the scans measured (within 0.5 mm of the truth, a
  // millirad of the tolerance) tips over its rim, whichever is more.
  const std::size_t at = raised.find("more pitch than ");
  ASSERT_NE(at, std::string::npos) << raised;
  const double tolerance_rad =
      std::stod(raised.substr(at + std::string("more pitch than ").size()));
  EXPECT_NEAR(tolerance_rad,
              std::max(o.place_pitch_tolerance_rad,
                       o.place_tip_fraction * std::atan2(2 * kRadiusM, o.place_object_height_m)),
              1.5e-3);
  EXPECT_GT(tolerance_rad, o.place_pitch_tolerance_rad);  // 15 mm: more than the floor
  EXPECT_LE(std::abs(pitch_change_rad), tolerance_rad + 1e-3);
  // On the asked place's bearing, between the grasp's reach and the asked one (the pitch there
  // is within the tolerance, farther out it would not be).
  EXPECT_NEAR(std::atan2(c_place.y(), c_place.x()), -kBearingRad, 1e-3);
  EXPECT_GT(c_place.head<2>().norm(), c_grasp.head<2>().norm());
  EXPECT_LT(c_place.head<2>().norm(), asked.head<2>().norm());
  EXPECT_GT(std::abs(pitch_change_rad), tolerance_rad - 1e-3);
  // The object turns with the jaws about the grip: its foot, the grasp's height above the
  // ground below the gripper centre, stands out by that height x sin(the pitch change), and the
  // outcome is judged there.
  const std::size_t foot = raised.find("the object's foot ");
  ASSERT_NE(foot, std::string::npos) << raised;
  const double foot_mm = std::stod(raised.substr(foot + std::string("the object's foot ").size()));
  EXPECT_NEAR(foot_mm,
              1000 * (c_grasp.z() - model_.collision.ground_z_m) * std::sin(pitch_change_rad), 0.2)
      << raised;
  EXPECT_GT(foot_mm, 5.0) << raised;
}

// Nearer than the grasp the level pose stands higher: set down level there, as before.
TEST_F(GrabReachTest, APlaceWhoseLevelPoseIsAboveTheGraspIsSetDownLevelWhereAsked) {
  Start(0.22);
  const Eigen::Vector3d asked = AtReach(0.18, -kBearingRad);
  StatusOr<GrabResult> r =
      controller_->Grab(GrabRequest::AtPoint(AtReach(0.22, kBearingRad), asked), {});
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(Condition("set_down_at_grasp_height"), "(no set_down_at_grasp_height event)");
  const Trace::Step* place = LastMotionBefore(trace_, "at_place_position");
  ASSERT_NE(place, nullptr);
  const ArmJoints& q_place = place->trajectory.points.back().positions_rad;
  EXPECT_LE(std::abs(kinematics::ArmKinematics::GripperTilt(q_place)), 1e-3);
  const kinematics::ArmKinematics kin(model_);
  const Eigen::Vector3d c = kin.GripperCenter(
      q_place,
      model_.GripperReachFromJawOpening(model_.JawOpeningFromGripperAngle(place->gripper_rad)));
  EXPECT_LT((c.head<2>() - asked.head<2>()).norm(), 1e-3);
}

}  // namespace
}  // namespace armplan::grab
