// CollisionWorld against an independent point-sampled model, and constructed contacts: fingers
// that follow the jaw, the held object, the vehicle, the ground, and the lever-arm bound.
#include "planner/collision/collision_world.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <numbers>
#include <random>

#include "tests/planner/motion/reference_geometry.h"
#include "tests/planner/test_model.h"

namespace armplan {
namespace {

constexpr double kPi = std::numbers::pi;

ArmJoints RandomJoints(const ArmModel& m, std::mt19937_64& rng) {
  ArmJoints q;
  for (std::size_t i = 0; i < kNumArmJoints; ++i) {
    q[i] = std::uniform_real_distribution<double>(m.joints[i].min_rad, m.joints[i].max_rad)(rng);
  }
  return q;
}

collision::Scene ClutteredScene(int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  collision::Scene s;
  for (int i = 0; i < n; ++i) {
    const double r = 0.12 + 0.25 * (0.5 + 0.5 * u(rng)), a = kPi * u(rng);
    std::string name = "c";
    name += std::to_string(i);
    s.cylinders.push_back({name, r * std::cos(a), r * std::sin(a), -0.13,
                           -0.13 + 0.15 + 0.15 * (0.5 + 0.5 * u(rng)),
                           0.015 + 0.02 * (0.5 + 0.5 * u(rng)), 0.003});
  }
  s.boxes.push_back({"crate", {0.05, 0.3, 0.0}, {0.1, 0.08, 0.12}, 0.4, 0.002});
  return s;
}

StatusOr<collision::CollisionWorld> World(const collision::Scene& scene, double jaw_m) {
  StatusOr<collision::CollisionWorld> w =
      collision::CollisionWorld::Create(testing::ReferenceModel());
  if (w.ok()) {
    Status s = w->SetScene(scene, jaw_m);
    if (!s.ok()) return s;
  }
  return w;
}

TEST(CollisionWorldTest, RefusesAModelWithoutACollisionSection) {
  ArmModel m = testing::ReferenceModel();
  m.collision.configured = false;
  StatusOr<collision::CollisionWorld> w = collision::CollisionWorld::Create(m);
  EXPECT_EQ(w.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(w.status().message().find("no collision section"), std::string::npos);
}

TEST(CollisionWorldTest, NeutralPoseIsFreeWithPositiveClearance) {
  const ArmModel m = testing::ReferenceModel();
  StatusOr<collision::CollisionWorld> w = World({}, 0.06);
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  const ArmJoints q{m.neutral_rad[0], m.neutral_rad[1], m.neutral_rad[2], m.neutral_rad[3]};
  EXPECT_TRUE(w->IsValid(q)) << w->Check(q).Describe(w->scene());
  EXPECT_GT(w->Clearance(q).distance_m, 0.01);
}

// Both models agree on every state whose reference margin is clear of the 1 mm sampling band;
// the scenes exercise the linear scan (few obstacles) and the DynamicAABBTree (many).
void ExpectAgreesWithReference(int num_cylinders, std::uint64_t seed) {
  const ArmModel m = testing::ReferenceModel();
  const collision::Scene scene = ClutteredScene(num_cylinders, seed);
  std::mt19937_64 rng(seed);
  int free = 0, hit = 0;
  StatusOr<collision::CollisionWorld> w = World(scene, 0.05);
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  for (int i = 0; i < 300; ++i) {
    const double jaw = std::uniform_real_distribution<double>(0.01, 0.11)(rng);
    ASSERT_TRUE(w->SetScene(scene, jaw).ok());
    const testing::ReferenceGeometry ref(m, scene, jaw, /*padded=*/true);
    const ArmJoints q = RandomJoints(m, rng);
    const double margin = ref.Margin(q);
    if (std::abs(margin) < 0.001) continue;
    const bool valid = w->IsValid(q);
    EXPECT_EQ(valid, margin > 0) << "state " << i << " margin " << margin
                                 << " m: " << w->Check(q).Describe(scene);
    (valid ? free : hit)++;
    if (margin > 0) {
      EXPECT_NEAR(w->Clearance(q).distance_m, margin, 0.0015) << "state " << i;
    } else {
      EXPECT_EQ(w->Clearance(q).distance_m, 0.0) << "state " << i;
    }
  }
  EXPECT_GT(free, 50);
  EXPECT_GT(hit, 50);
}

TEST(CollisionWorldTest, AgreesWithPointSampledReferenceFewObstacles) {
  ExpectAgreesWithReference(8, 11);
}

TEST(CollisionWorldTest, AgreesWithPointSampledReferenceManyObstaclesThroughTheTree) {
  ExpectAgreesWithReference(30, 12);
}

// The clearance is the exact minimum over every pair (ReferenceGeometry::ExactLinkMargin: a
// ternary search per link-body pair). The known case came from a palm padding of 2 mm: the
// palm capsule over the chassis' top face measured 30.7 mm against an exact 28.7 mm, because
// FCL's default (libccd) GJK distance stopped short of the minimum.
TEST(CollisionWorldTest, ClearanceIsExactForThePalmOverTheChassis) {
  ArmModel m = testing::ReferenceModel();
  m.collision.palm_padding_m = 0.002;
  const collision::Scene scene = ClutteredScene(8, 12);
  StatusOr<collision::CollisionWorld> w = collision::CollisionWorld::Create(m);
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  const double jaw = 0.093891;
  ASSERT_TRUE(w->SetScene(scene, jaw).ok());
  const ArmJoints q{-0.999425, 1.184595, 1.383439, 0.425170};
  const testing::ReferenceGeometry ref(m, scene, jaw, /*padded=*/true);
  const double exact = ref.ExactLinkMargin(q);
  // The bug report's 28.68 mm was the palm capsule's; the gripper is boxes now
  // (GripperBodiesOf), still closest to the chassis' top face here, and FCL must find the exact
  // minimum.
  EXPECT_GT(exact, 0.01);
  const collision::ClearanceReport c = w->Clearance(q);
  EXPECT_NEAR(c.distance_m, exact, 1e-6);
  EXPECT_TRUE(c.a.kind == collision::BodyKind::kPalm ||
              c.a.kind == collision::BodyKind::kLeftFinger ||
              c.a.kind == collision::BodyKind::kRightFinger)
      << collision::BodyName(c.a, scene);
  EXPECT_EQ(c.b.kind, collision::BodyKind::kChassis);
  EXPECT_NEAR(w->SignedClearance(q).distance_m, exact, 1e-6);
}

// Every free state of random scenes, both paddings, linear scan and tree: Clearance equals
// the exact minimum over every pair to 1 um (the FCL solver's tolerance is 1e-8 m).
void ExpectExactClearance(const ArmModel& m, int num_cylinders, std::uint64_t seed) {
  const collision::Scene scene = ClutteredScene(num_cylinders, seed);
  std::mt19937_64 rng(seed);
  StatusOr<collision::CollisionWorld> w = collision::CollisionWorld::Create(m);
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  int checked = 0;
  for (int i = 0; i < 400; ++i) {
    const double jaw = std::uniform_real_distribution<double>(0.01, 0.11)(rng);
    ASSERT_TRUE(w->SetScene(scene, jaw).ok());
    const testing::ReferenceGeometry ref(m, scene, jaw, /*padded=*/true);
    const ArmJoints q = RandomJoints(m, rng);
    const double exact = ref.ExactLinkMargin(q);
    if (exact <= 1e-4) continue;  // touching: Clearance is 0 (tested above)
    ++checked;
    const collision::ClearanceReport c = w->Clearance(q);
    EXPECT_NEAR(c.distance_m, exact, 1e-6)
        << "state " << i << ": closest pair found " << collision::BodyName(c.a, scene) << " - "
        << collision::BodyName(c.b, scene);
    EXPECT_NEAR(w->SignedClearance(q).distance_m, c.distance_m, 1e-9) << "state " << i;
  }
  EXPECT_GT(checked, 100);
}

TEST(CollisionWorldTest, ClearanceIsTheExactMinimumOverEveryPair) {
  ArmModel m = testing::ReferenceModel();
  ExpectExactClearance(m, 8, 21);
  ExpectExactClearance(m, 30, 22);
  m.collision.palm_padding_m = 0.002;
  ExpectExactClearance(m, 8, 12);
  ExpectExactClearance(m, 30, 23);
}

// The held object counts against the upper arm in Clearance as it does in IsValid: folding
// the forearm back brings the object towards the upper arm, and the clearance must fall to 0
// exactly when the world reports the collision.
TEST(CollisionWorldTest, ClearanceCountsTheHeldObjectAgainstTheUpperArm) {
  const ArmModel m = testing::ReferenceModel();
  collision::Scene scene;
  scene.attached = collision::AttachedCylinder{0.03, 0.16, 0.002};
  StatusOr<collision::CollisionWorld> w = World(scene, 0.08);
  ASSERT_TRUE(w.ok()) << w.status().ToString();
  std::mt19937_64 rng(31);
  int upper_arm_closest = 0;
  for (int i = 0; i < 4000; ++i) {
    const ArmJoints q = RandomJoints(m, rng);
    const collision::CollisionReport hit = w->Check(q);
    const collision::ClearanceReport c = w->Clearance(q);
    if (hit.in_collision) {
      EXPECT_EQ(c.distance_m, 0.0) << "state " << i << ": " << hit.Describe(scene);
      EXPECT_LT(w->SignedClearance(q).distance_m, 0.0) << "state " << i;
      continue;
    }
    EXPECT_GT(c.distance_m, 0.0) << "state " << i;
    if (c.a.kind == collision::BodyKind::kUpperArm &&
        c.b.kind == collision::BodyKind::kAttachedObject)
      ++upper_arm_closest;
  }
  EXPECT_GT(upper_arm_closest, 0);
}

// Inside an obstacle the signed clearance is minus the depth: a vertical post beside the
// forearm, 4 mm clear and then 4 mm deep, reads +4 and -4 mm (states where the forearm is
// the body nearest the post).
TEST(CollisionWorldTest, SignedClearanceIsThePenetrationDepth) {
  const ArmModel m = testing::ReferenceModel();
  StatusOr<collision::CollisionWorld> w = World({}, 0.06);
  ASSERT_TRUE(w.ok());
  std::mt19937_64 rng(41);
  int tested = 0;
  for (int i = 0; i < 2000 && tested < 20; ++i) {
    const ArmJoints q = RandomJoints(m, rng);
    ASSERT_TRUE(w->SetScene({}, 0.06).ok());
    if (w->Clearance(q).distance_m < 0.02) continue;
    const collision::Capsule fore = w->LinkCapsules(q)[1];
    Eigen::Vector3d side = (fore.b_m - fore.a_m).cross(Eigen::Vector3d::UnitZ());
    if (side.norm() < 0.05) continue;  // a steep forearm: its side is not well defined
    side.normalize();
    const Eigen::Vector3d mid = 0.5 * (fore.a_m + fore.b_m);
    const double r = 0.01;
    std::array<collision::ClearanceReport, 2> got;
    for (int k = 0; k < 2; ++k) {
      const double depth = k == 0 ? -0.004 : 0.004;
      const Eigen::Vector3d c = mid + side * (r + fore.radius_m - depth);
      collision::Scene scene;
      scene.cylinders.push_back({"post", c.x(), c.y(), std::min(fore.a_m.z(), fore.b_m.z()) - 0.1,
                                 std::max(fore.a_m.z(), fore.b_m.z()) + 0.1, r, 0.0});
      ASSERT_TRUE(w->SetScene(scene, 0.06).ok());
      got[k] = w->SignedClearance(q);
    }
    if (got[0].a.kind != collision::BodyKind::kForearm ||
        got[0].b.kind != collision::BodyKind::kCylinder)
      continue;
    ++tested;
    EXPECT_NEAR(got[0].distance_m, 0.004, 1e-6) << "state " << i;
    EXPECT_NEAR(got[1].distance_m, -0.004, 1e-6) << "state " << i;
    EXPECT_EQ(w->Clearance(q).distance_m, 0.0) << "state " << i;
  }
  EXPECT_EQ(tested, 20);
}

// A level gripper, jaws horizontal, at (0.25, 0): a thin cylinder at the gripper centre fits
// between open fingers and is hit when they close.
TEST(CollisionWorldTest, FingersFollowTheJawOpening) {
  const ArmModel m = testing::ReferenceModel();
  const kinematics::ArmKinematics kin(m);
  for (double jaw : {0.08, 0.012}) {
    kinematics::FourVectorOptions opt{
        .jaw_opening_m = jaw, .wrist_roll_rad = kPi / 2, .allow_back = false};
    kinematics::IkResult ik = kin.SolveFourVector({0.25, 0.0}, opt);
    ASSERT_TRUE(ik.ok()) << ik.Message();
    const kinematics::IkSolution& s = ik.solutions()[0];
    collision::Scene scene;
    scene.cylinders.push_back({"post", 0.25, 0.0, s.gripper_center_m.z() - 0.05,
                               s.gripper_center_m.z() + 0.05, 0.01, 0.0});
    StatusOr<collision::CollisionWorld> w = World(scene, jaw);
    ASSERT_TRUE(w.ok());
    const collision::CollisionReport r = w->Check(s.joints_rad);
    if (jaw > 0.05) {
      EXPECT_FALSE(r.in_collision) << r.Describe(scene);
    } else {
      ASSERT_TRUE(r.in_collision);
      EXPECT_TRUE(r.a.kind == collision::BodyKind::kLeftFinger ||
                  r.a.kind == collision::BodyKind::kRightFinger)
          << r.Describe(scene);
      EXPECT_EQ(r.b.kind, collision::BodyKind::kCylinder);
      EXPECT_NE(r.Describe(scene).find("'post'"), std::string::npos);
      w->AllowFingerContact(0);
      EXPECT_TRUE(w->IsValid(s.joints_rad));
    }
  }
}

// A level grasp pose 0.28 m out, jaws 6 cm open, and a shelf 6 cm below its gripper centre.
void LevelPoseOverAShelf(const ArmModel& m, kinematics::IkSolution* s, collision::Scene* scene) {
  const kinematics::ArmKinematics kin(m);
  kinematics::FourVectorOptions opt{
      .jaw_opening_m = 0.06, .wrist_roll_rad = kPi / 2, .allow_back = false};
  kinematics::IkResult ik = kin.SolveFourVector({0.28, 0.0}, opt);
  ASSERT_TRUE(ik.ok()) << ik.Message();
  *s = ik.solutions()[0];
  const double z = s->gripper_center_m.z();
  scene->boxes.push_back({"shelf", {0.28, 0.0, z - 0.06}, {0.1, 0.1, 0.02}, 0.0, 0.0});
}

// The held object hangs below the jaws: a low box the empty gripper clears stops the loaded one.
TEST(CollisionWorldTest, HeldObjectMovesWithTheGripper) {
  const ArmModel m = testing::ReferenceModel();
  kinematics::IkSolution s;
  collision::Scene scene;
  ASSERT_NO_FATAL_FAILURE(LevelPoseOverAShelf(m, &s, &scene));
  StatusOr<collision::CollisionWorld> w = World(scene, 0.06);
  ASSERT_TRUE(w.ok());
  EXPECT_TRUE(w->IsValid(s.joints_rad)) << w->Check(s.joints_rad).Describe(scene);
  scene.attached = collision::AttachedCylinder{0.025, 0.12, 0.0};
  ASSERT_TRUE(w->SetScene(scene, 0.06).ok());
  const collision::CollisionReport r = w->Check(s.joints_rad);
  ASSERT_TRUE(r.in_collision);
  EXPECT_EQ(r.a.kind, collision::BodyKind::kAttachedObject);
  EXPECT_EQ(r.b.kind, collision::BodyKind::kBox);
  // The reference model agrees.
  EXPECT_LT(testing::ReferenceGeometry(m, scene, 0.06, true).Margin(s.joints_rad), 0.0);
}

TEST(CollisionWorldTest, AHeldCylinderOffItsMiddleIsCheckedWhereItIs) {
  // A tall tube held near one end (CalibrateAuto's): its centre axis_offset_m along the tool's
  // y. Over a shelf just below the jaws, the tube shifted up clears it and shifted down hits it.
  const ArmModel m = testing::ReferenceModel();
  kinematics::IkSolution s;
  collision::Scene scene;
  ASSERT_NO_FATAL_FAILURE(LevelPoseOverAShelf(m, &s, &scene));
  StatusOr<collision::CollisionWorld> w = World(scene, 0.06);
  ASSERT_TRUE(w.ok());
  int valid = 0;
  for (double offset : {0.04, -0.04}) {
    scene.attached = collision::AttachedCylinder{0.025, 0.12, 0.0, offset};
    ASSERT_TRUE(w->SetScene(scene, 0.06).ok());
    valid += w->IsValid(s.joints_rad);
  }
  EXPECT_EQ(valid, 1);
  scene.attached = collision::AttachedCylinder{0.025, 0.12, 0.0, 0.07};  // beyond its half height
  EXPECT_FALSE(w->SetScene(scene, 0.06).ok());
}

TEST(CollisionWorldTest, VehicleGroundAndSelfContactsAreNamed) {
  StatusOr<collision::CollisionWorld> w = World({}, 0.06);
  ASSERT_TRUE(w.ok());
  // Facing backwards and leaning down over the deck: the chassis or the LIDAR mast.
  collision::CollisionReport back = w->Check({kPi * 0.8, 1.5, 0.3, 0});
  ASSERT_TRUE(back.in_collision);
  EXPECT_TRUE(back.b.kind == collision::BodyKind::kChassis ||
              back.b.kind == collision::BodyKind::kLidarHousing)
      << back.Describe(w->scene());
  // Leaning far forward with the gripper pointing down: the ground.
  collision::CollisionReport ground = w->Check({0, 1.7, 1.2, 0});
  ASSERT_TRUE(ground.in_collision);
  EXPECT_EQ(ground.b.kind, collision::BodyKind::kGround) << ground.Describe(w->scene());
  // Elbow folded fully: the fingers come back onto the upper arm.
  collision::CollisionReport self = w->Check({0, 0.5, 2.2, 0});
  ASSERT_TRUE(self.in_collision);
  EXPECT_EQ(self.a.kind, collision::BodyKind::kUpperArm) << self.Describe(w->scene());
}

TEST(CollisionWorldTest, RejectsBadObstaclesWithTheValue) {
  StatusOr<collision::CollisionWorld> w = World({}, 0.06);
  ASSERT_TRUE(w.ok());
  collision::Scene scene;
  scene.cylinders.push_back({"bad", 0.2, 0.0, 0.0, 0.1, -0.02, 0.0});
  const Status s = w->SetScene(scene, 0.06);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("cylinders[0].radius_m"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("-0.02"), std::string::npos) << s.message();
  const Status jaw = w->SetScene({}, 0.5);
  EXPECT_NE(jaw.message().find("got 0.5"), std::string::npos) << jaw.message();
}

// No sampled point of the arm moves more than sum_i lever_i |dq_i| for a joint step.
TEST(CollisionWorldTest, LeverArmsBoundEveryPointsDisplacement) {
  const ArmModel m = testing::ReferenceModel();
  collision::Scene scene;
  scene.attached = collision::AttachedCylinder{0.03, 0.15, 0.002};
  StatusOr<collision::CollisionWorld> w = World(scene, 0.07);
  ASSERT_TRUE(w.ok());
  const std::array<double, kNumArmJoints> lever = w->JointLeverArms_m();
  const testing::ReferenceGeometry ref(m, scene, 0.07, true);
  std::mt19937_64 rng(5);
  for (int i = 0; i < 2000; ++i) {
    const ArmJoints a = RandomJoints(m, rng);
    ArmJoints b = a;
    double bound = 0;
    for (std::size_t j = 0; j < kNumArmJoints; ++j) {
      const double dq = std::uniform_real_distribution<double>(-0.05, 0.05)(rng);
      b[j] += dq;
      bound += lever[j] * std::abs(dq);
    }
    const auto sa = ref.Segments(a), sb = ref.Segments(b);
    for (std::size_t k = 0; k < sa.size(); ++k) {
      // Surface points too: the axis end plus radius in any direction moves at most as much
      // as a point at that distance; the ends bound the segment (rigid links).
      const double move = std::max((sa[k].a - sb[k].a).norm(), (sa[k].b - sb[k].b).norm());
      EXPECT_LE(move, bound) << "link " << k << " state " << i;
    }
  }
}

// The optimiser's cheap clearance never promises more room than there is.
TEST(CollisionWorldTest, TheClearanceBoundIsNeverMoreThanTheClearance) {
  const ArmModel m = testing::ReferenceModel();
  std::mt19937_64 rng(77);
  StatusOr<collision::CollisionWorld> w = World(ClutteredScene(12, 5), 0.05);
  ASSERT_TRUE(w.ok());
  int positive = 0;
  for (int i = 0; i < 3000; ++i) {
    const ArmJoints q = RandomJoints(m, rng);
    const double exact = w->SignedClearance(q).distance_m;
    const double bound = w->SignedClearanceBound(q).distance_m;
    if (exact > 0) {
      ++positive;
      EXPECT_LE(bound, exact + 1e-9) << "state " << i;
    } else {
      EXPECT_LE(bound, 1e-9) << "state " << i << ": in contact, the bound must say so";
    }
  }
  EXPECT_GT(positive, 300);
}

// A motion's scope gives every state on the motion the verdict of the whole world, and a motion
// it calls free has no invalid state: random motions (short and long, in clutter, over the
// tree, with and without a held object), 24 states each.
TEST(CollisionWorldTest, AMotionsScopeKeepsEveryStatesVerdict) {
  const ArmModel m = testing::ReferenceModel();
  std::mt19937_64 rng(2412);
  int states = 0, invalid = 0, free_motions = 0, scoped_motions = 0;
  for (int world = 0; world < 8; ++world) {
    collision::Scene scene = ClutteredScene(world % 2 ? 30 : 4, 90 + world);
    if (world % 4 == 3) scene.attached = collision::AttachedCylinder{0.02, 0.12, 0.002};
    if (world == 0) scene = collision::Scene{};  // the vehicle and the ground alone
    StatusOr<collision::CollisionWorld> w = World(scene, world % 3 ? 0.07 : 0.03);
    ASSERT_TRUE(w.ok()) << w.status().ToString();
    const std::array<double, kNumArmJoints> lever = w->JointLeverArms_m();
    for (int i = 0; i < 400; ++i) {
      const ArmJoints a = RandomJoints(m, rng);
      const double span = i % 2 ? 0.08 : 0.8;  // rad per joint, at most
      ArmJoints b = a;
      double displacement_m = 0;
      for (std::size_t j = 0; j < kNumArmJoints; ++j) {
        const double dq = std::uniform_real_distribution<double>(-span, span)(rng);
        b[j] = std::clamp(a[j] + dq, m.joints[j].min_rad, m.joints[j].max_rad);
        displacement_m += lever[j] * std::abs(b[j] - a[j]);
      }
      const collision::MotionScope scope = w->ScopeOfMotion(a, b, displacement_m);
      ++(scope.free ? free_motions : scoped_motions);
      for (int k = 0; k <= 24; ++k) {
        ArmJoints q;
        for (std::size_t j = 0; j < kNumArmJoints; ++j) q[j] = a[j] + (b[j] - a[j]) * k / 24;
        const bool valid = w->IsValid(q);
        ++states;
        invalid += !valid;
        ASSERT_EQ(w->IsValid(q, scope), valid) << "world " << world << " motion " << i << " state "
                                               << k << (scope.free ? " (free)" : "");
      }
    }
  }
  // The test must see both kinds of motion and both verdicts.
  EXPECT_GT(free_motions, 100);
  EXPECT_GT(scoped_motions, 100);
  EXPECT_GT(invalid, states / 10);
  EXPECT_LT(invalid, states * 9 / 10);
}

}  // namespace
}  // namespace armplan
