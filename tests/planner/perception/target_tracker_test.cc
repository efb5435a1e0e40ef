// Tracking on detections of seeded synthetic scans: a moving cylinder's velocity, stable ids for
// two targets, dropped tracks; the chase gate on a pushed target versus a moving one.
#include "planner/perception/target_tracker.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "tests/planner/perception/synthetic_scan.h"
#include "tests/planner/test_model.h"

namespace armplan::perception {
namespace {

class TrackerTest : public ::testing::Test {
 protected:
  TrackerTest() : model_(armplan::testing::ReferenceModel()), detector_(model_) {}
  Detection Detect(const PlanarScene& scene) {
    testing::SyntheticScanOptions o;
    o.sigma_m = 0.01;
    StatusOr<Detection> d = detector_.DetectFit(testing::SyntheticScan(scene, o, rng_));
    EXPECT_TRUE(d.ok());
    return d.ok() ? *d : Detection{};
  }
  ArmModel model_;
  TargetDetector detector_;
  std::mt19937_64 rng_{99};
};

TEST_F(TrackerTest, EstimatesTheVelocityOfAMovingCylinder) {
  TargetTracker tracker;
  const double dt = 0.025, vx = -0.10, vy = 0.05;  // towards the arm and to the left [m/s]
  int id = -1;
  for (int k = 0; k < 80; ++k) {
    PlanarScene scene;
    scene.cylinders.push_back({0.45 + vx * k * dt, -0.05 + vy * k * dt, 0.03});
    tracker.Update(Detect(scene), k * dt);
    ASSERT_EQ(tracker.tracks().size(), 1u) << "scan " << k;
    if (id < 0) id = tracker.tracks()[0].id;
    EXPECT_EQ(tracker.tracks()[0].id, id) << "scan " << k;
  }
  const Track* t = tracker.Find(id);
  ASSERT_NE(t, nullptr);
  EXPECT_NEAR(t->velocity_m_per_s().x(), vx, 0.03);
  EXPECT_NEAR(t->velocity_m_per_s().y(), vy, 0.03);
  // Arm frame: the mount is 0.10 m behind the yaw axis.
  const Eigen::Vector2d truth(0.45 + vx * 79 * dt - 0.10, -0.05 + vy * 79 * dt);
  EXPECT_LT((t->position_m() - truth).norm(), 0.005);
  EXPECT_NEAR(t->radius_m, 0.03, 0.004);
}

TEST_F(TrackerTest, TwoTargetsKeepTheirIdsAndMissedTracksAreDropped) {
  TrackerOptions opt;
  opt.max_misses = 3;
  TargetTracker tracker(opt);
  PlanarScene both;
  both.cylinders.push_back({0.30, 0.08, 0.03});
  both.cylinders.push_back({0.30, -0.08, 0.025});
  for (int k = 0; k < 10; ++k) tracker.Update(Detect(both), k * 0.025);
  ASSERT_EQ(tracker.tracks().size(), 2u);
  const int left = tracker.Nearest({0.20, 0.08})->id, right = tracker.Nearest({0.20, -0.08})->id;
  EXPECT_NE(left, right);
  PlanarScene one;  // the right one is taken away
  one.cylinders.push_back(both.cylinders[0]);
  for (int k = 10; k < 13; ++k) {
    tracker.Update(Detect(one), k * 0.025);
    EXPECT_EQ(tracker.tracks().size(), 2u);  // coasting through misses
  }
  tracker.Update(Detect(one), 13 * 0.025);
  ASSERT_EQ(tracker.tracks().size(), 1u);
  EXPECT_EQ(tracker.tracks()[0].id, left);
  EXPECT_EQ(tracker.tracks()[0].misses, 0);
}

Track StillTrack(double x, double y) {
  Track t;
  t.id = 1;
  t.state << x, y, 0, 0;
  t.radius_m = 0.03;
  return t;
}

TEST(ChaseGateTest, HoldsWhenTheTargetRecedesOnlyAsTheGripperReachesIt) {
  ChaseGate gate;
  Track target = StillTrack(0.25, 0.0);
  // Approach: far from the target, follow.
  EXPECT_EQ(gate.Evaluate(target, {0.10, 0.0}, 0.0).decision, ChaseDecision::kFollow);
  EXPECT_EQ(gate.Evaluate(target, {0.20, 0.0}, 0.1).decision, ChaseDecision::kFollow);
  // At the target, a finger nudges it: it slides away from the arm by 3 mm, then 12 mm.
  ChaseVerdict v = gate.Evaluate(target, {0.235, 0.0}, 0.2);
  EXPECT_TRUE(v.engaged);
  EXPECT_EQ(v.decision, ChaseDecision::kFollow);
  target.state.x() = 0.253;
  EXPECT_EQ(gate.Evaluate(target, {0.24, 0.0}, 0.3).decision, ChaseDecision::kFollow);
  target.state.x() = 0.262;
  v = gate.Evaluate(target, {0.245, 0.0}, 0.4);
  EXPECT_EQ(v.decision, ChaseDecision::kHold);
  EXPECT_NEAR(v.pushed_m, 0.012, 1e-9);
  EXPECT_NE(v.reason.find("being pushed"), std::string::npos);
  // Still holding while at the target, even if the following gripper catches up again.
  target.state.x() = 0.265;
  EXPECT_EQ(gate.Evaluate(target, {0.26, 0.0}, 0.5).decision, ChaseDecision::kHold);
  // The gripper backs off: the gate re-arms for a fresh approach.
  EXPECT_EQ(gate.Evaluate(target, {0.15, 0.0}, 0.6).decision, ChaseDecision::kFollow);
  EXPECT_EQ(gate.Evaluate(target, {0.25, 0.0}, 0.7).decision, ChaseDecision::kFollow);
}

// Issue 15: the target is chosen from 8 scans fused. A 12 mm cylinder 0.2 m from the yaw axis at
// sigma = 10 mm with a per-scene range bias within +-10 mm: the fused estimate is found in every
// scene, its centre error is smaller than one scan's, and its reported 1-sigma (the bias included)
// covers the error: the 2-sigma ellipse holds most errors and the sigma is not wildly large.
TEST_F(TrackerTest, FusedEstimateOfAThinCylinderUnderNoiseAndBias) {
  std::uniform_real_distribution<double> bias(-0.01, 0.01), bearing(-1.0, 1.0);
  const int kScenes = 100, kScans = 8;
  int found = 0, covered = 0;
  double sum2_single = 0, sum2_fused = 0, sum_sigma = 0;
  int singles = 0;
  for (int i = 0; i < kScenes; ++i) {
    const double a = bearing(rng_);
    const Eigen::Vector2d truth_arm(0.2 * std::cos(a), 0.2 * std::sin(a));
    PlanarScene scene;
    scene.cylinders.push_back({truth_arm.x() + 0.10, truth_arm.y(), 0.012});
    scene.walls.push_back({2.0, -3.0, 2.0, 3.0});
    testing::SyntheticScanOptions o;
    o.sigma_m = 0.01;
    o.bias_m = bias(rng_);
    TrackerOptions opt;
    opt.fuse_window_scans = kScans;
    TargetTracker tracker(opt, detector_.lidar_xy_m());
    for (int k = 0; k < kScans; ++k) {
      StatusOr<Detection> d = detector_.DetectFit(testing::SyntheticScan(scene, o, rng_));
      ASSERT_TRUE(d.ok());
      if (const Target* c = d->chosen(); c != nullptr) {
        sum2_single += (c->center_arm_m - truth_arm).squaredNorm();
        ++singles;
      }
      tracker.Update(*d, 0.025 * k);
    }
    const FusedChoice f = ChooseFusedTarget(tracker, detector_, kScans / 2);
    if (f.track == nullptr || (f.target.center_arm_m - truth_arm).norm() > 0.022) continue;
    ++found;
    const Eigen::Vector2d e = f.target.center_arm_m - truth_arm;
    sum2_fused += e.squaredNorm();
    sum_sigma += f.track->fused_sigma_m;
    covered += e.dot(f.track->fused_covariance_m2.inverse() * e) <= 4.0;
    EXPECT_EQ(f.target.verdict, TargetVerdict::kGraspable);
    EXPECT_NEAR(f.target.radius_m, 0.012, 0.006);
  }
  const double rms_single = std::sqrt(sum2_single / std::max(singles, 1));
  const double rms_fused = std::sqrt(sum2_fused / std::max(found, 1));
  std::printf("fused: found %d of %d, centre rms %.1f mm (one scan %.1f mm), mean sigma %.1f mm, "
              "inside 2 sigma %d\n",
              found, kScenes, 1e3 * rms_fused, 1e3 * rms_single, 1e3 * sum_sigma / found, covered);
  EXPECT_EQ(found, kScenes);
  EXPECT_LT(rms_fused, rms_single);
  EXPECT_GE(covered, found * 80 / 100);
  EXPECT_LT(sum_sigma / found, 0.012);
}

// The window: detections older than fuse_window_scans scans leave the fused estimate, misses
// age it, and a track seen in fewer than min_seen scans is not chosen.
TEST_F(TrackerTest, FusedWindowAgesOutOldDetections) {
  TrackerOptions opt;
  opt.fuse_window_scans = 4;
  TargetTracker tracker(opt, detector_.lidar_xy_m());
  PlanarScene scene;
  scene.cylinders.push_back({0.32, 0.05, 0.015});
  for (int k = 0; k < 6; ++k) tracker.Update(Detect(scene), 0.025 * k);
  ASSERT_EQ(tracker.tracks().size(), 1u);
  EXPECT_EQ(tracker.tracks()[0].window.size(), 4u);
  EXPECT_GE(tracker.tracks()[0].last_target_index, 0);
  for (int k = 6; k < 9; ++k) tracker.Update(Detection{}, 0.025 * k);  // three misses
  ASSERT_EQ(tracker.tracks().size(), 1u);
  EXPECT_EQ(tracker.tracks()[0].window.size(), 1u);
  EXPECT_EQ(tracker.tracks()[0].last_target_index, -1);
  EXPECT_EQ(ChooseFusedTarget(tracker, detector_, 2).track, nullptr);
  EXPECT_NE(ChooseFusedTarget(tracker, detector_, 1).track, nullptr);
  EXPECT_EQ(ChooseFusedTarget(tracker, detector_, 1, nullptr, 0, true).track, nullptr);
}

TEST(ChaseGateTest, FollowsATargetThatWasMovingBeforeTheGripperArrived) {
  ChaseGate gate;
  Track target = StillTrack(0.25, 0.05);
  const Eigen::Vector2d v(0.05, 0.02);  // a moving target (seed §3.5): it was moving all along
  target.state.tail<2>() = v;
  for (int k = 0; k < 20; ++k) {
    const double t_s = 0.05 * k;
    const Eigen::Vector2d p = Eigen::Vector2d(0.25, 0.05) + v * t_s;
    target.state.head<2>() = p;
    // The gripper keeps station 1 cm behind the target centre, engaged the whole time.
    const ChaseVerdict verdict = gate.Evaluate(target, p - Eigen::Vector2d(0.01, 0.0), t_s);
    EXPECT_TRUE(verdict.engaged);
    EXPECT_EQ(verdict.decision, ChaseDecision::kFollow) << "t " << t_s;
    EXPECT_NEAR(verdict.pushed_m, 0.0, 1e-9);
  }
}

}  // namespace
}  // namespace armplan::perception
