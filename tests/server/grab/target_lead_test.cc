// The lead (server/grab/target_lead.h): a cylinder carried past the LIDAR, tracked on seeded
// synthetic scans stamped by a manual clock as the grab looks (the fused looks, the transfer's
// gap, the look at the pre-grasp), is aimed at where it is when the jaws arrive; a still one is
// not led; a stale estimate is carried over its age; the lead is clipped.
#include "server/grab/target_lead.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <utility>

#include "planner/perception/target_detector.h"
#include "planner/perception/target_tracker.h"
#include "server/grab/clock.h"
#include "server/grab/grab_controller.h"
#include "tests/planner/perception/synthetic_scan.h"
#include "tests/planner/test_model.h"

namespace armplan::grab {
namespace {

constexpr double kScanPeriodS = 0.025;  // 40 Hz

struct Estimate {
  Eigen::Vector2d xy_m;
  Eigen::Matrix2d covariance_m2;
  double stamp_s;
};

// One cylinder (LIDAR frame start, velocity v) as the grab looks at it: the fused looks (8 scans
// at 40 Hz: the estimate a plan is made from), the transfer to the pre-grasp (gap_s without a
// scan: the arm moves) and the look there; each scan stamped with the manual clock's time.
// Returns the two estimates.
std::pair<Estimate, Estimate> LooksAt(const Eigen::Vector2d& start_m,
                                      const Eigen::Vector2d& v_m_per_s, double gap_s,
                                      ManualClock* clock, unsigned seed) {
  const ArmModel model = armplan::testing::ReferenceModel();
  perception::TargetDetector detector(model);
  perception::TargetTracker tracker({}, detector.lidar_xy_m());
  std::mt19937_64 rng(seed);
  const double t0_s = clock->NowS();
  const auto look = [&]() -> Estimate {
    const Eigen::Vector2d p = start_m + v_m_per_s * (clock->NowS() - t0_s);
    perception::PlanarScene scene;
    scene.cylinders.push_back({p.x(), p.y(), 0.015});
    perception::testing::SyntheticScanOptions o;
    o.sigma_m = 0.005;
    StatusOr<perception::Detection> d =
        detector.DetectFit(perception::testing::SyntheticScan(scene, o, rng));
    EXPECT_TRUE(d.ok());
    tracker.Update(d.ok() ? *d : perception::Detection{}, clock->NowS());
    EXPECT_EQ(tracker.tracks().size(), 1u);
    if (tracker.tracks().empty()) return {Eigen::Vector2d::Zero(), Eigen::Matrix2d::Zero(), 0};
    const perception::Track& t = tracker.tracks()[0];
    return {t.position_m(), t.covariance.topLeftCorner<2, 2>(), clock->NowS()};
  };
  Estimate planned{};
  for (int k = 0; k < 8; ++k) {
    if (k > 0) clock->SleepUntil(clock->NowS() + kScanPeriodS);
    planned = look();
  }
  clock->SleepUntil(clock->NowS() + gap_s);
  return {planned, look()};
}

// Arm frame: the mount is 0.10 m behind the yaw axis (the reference model).
Eigen::Vector2d ArmFrame(const Eigen::Vector2d& lidar_m) {
  return lidar_m - Eigen::Vector2d(0.10, 0);
}

TEST(TargetLeadTest, ACarriedCylinderIsAimedAtWhereItIsWhenTheJawsArrive) {
  // 15 mm/s across the line of sight and along it (away), as the campaign's moving family.
  const Eigen::Vector2d start(0.32, 0.10);
  for (const Eigen::Vector2d& v :
       {Eigen::Vector2d(0.0, -0.015), Eigen::Vector2d(Eigen::Vector2d(0.32, 0.10).normalized() * 0.015)}) {
    for (unsigned seed = 1; seed <= 10; ++seed) {
      ManualClock clock(10.0);
      const auto [planned, pre_grasp] = LooksAt(start, v, 2.0, &clock, seed);  // a 2 s transfer
      const TwoPointVelocity tv =
          VelocityBetween(planned.xy_m, planned.covariance_m2, planned.stamp_s, pre_grasp.xy_m,
                          pre_grasp.covariance_m2, pre_grasp.stamp_s);
      ASSERT_TRUE(tv.valid);
      EXPECT_GT(tv.chi2, GrabOptions{}.replan_chi2) << "seed " << seed;
      EXPECT_LT((tv.velocity_m_per_s - v).norm(), 0.004) << "seed " << seed;
      const double arrive_in_s = 1.5;  // the watched approach and the centring
      const Lead lead = LeadTarget(pre_grasp.xy_m, tv.velocity_m_per_s, clock.NowS(),
                                   clock.NowS(), arrive_in_s);
      const Eigen::Vector2d truth_then =
          ArmFrame(start + v * (clock.NowS() - 10.0 + arrive_in_s));
      EXPECT_NEAR(lead.horizon_s, arrive_in_s, 1e-12);
      EXPECT_FALSE(lead.clipped);
      // Unled, the jaws would close 22 mm behind it (beyond the 10 mm room beside a 30 mm tube
      // in 50 mm jaws); led, within the centring tolerance (5 mm) and a little.
      EXPECT_GT((pre_grasp.xy_m - truth_then).norm(), 0.015) << "seed " << seed;
      EXPECT_LT((lead.aim_m - truth_then).norm(), 0.008)
          << "seed " << seed << " aim " << lead.aim_m.transpose() << " truth "
          << truth_then.transpose();
    }
  }
}

TEST(TargetLeadTest, AStillCylinderHasNoSignificantDisplacementAndASlowOneIsNotLed) {
  for (unsigned seed = 1; seed <= 10; ++seed) {
    ManualClock clock(0.0);
    const auto [planned, pre_grasp] =
        LooksAt({0.30, -0.05}, Eigen::Vector2d::Zero(), 2.0, &clock, seed);
    const TwoPointVelocity tv =
        VelocityBetween(planned.xy_m, planned.covariance_m2, planned.stamp_s, pre_grasp.xy_m,
                        pre_grasp.covariance_m2, pre_grasp.stamp_s);
    // The grab leads only beyond both (GrabOptions::replan_threshold_m and replan_chi2).
    EXPECT_TRUE(tv.chi2 <= GrabOptions{}.replan_chi2 || (pre_grasp.xy_m - planned.xy_m).norm() <= 0.01)
        << "seed " << seed << ": chi2 " << tv.chi2;
  }
  // Too soon after the plan's estimate: no velocity.
  EXPECT_FALSE(VelocityBetween({0, 0}, Eigen::Matrix2d::Identity(), 1.0, {0.01, 0},
                               Eigen::Matrix2d::Identity(), 1.1)
                   .valid);
  // Below min_speed_m_per_s: no lead however long the horizon.
  const Lead slow = LeadTarget({0.2, 0.0}, {0.002, 0.0}, 1.0, 1.0, 5.0);
  EXPECT_EQ(slow.lead_m, Eigen::Vector2d::Zero());
  EXPECT_EQ(slow.aim_m, Eigen::Vector2d(0.2, 0.0));
}

TEST(TargetLeadTest, AStaleEstimateIsCarriedOverItsAgeAndTheLeadIsClipped) {
  ManualClock clock(3.0);
  const double seen_s = clock.NowS();
  clock.SleepUntil(3.5);  // half a second unseen (the arm hides it)
  const Lead l = LeadTarget({0.2, 0.0}, {0.01, 0.0}, seen_s, clock.NowS(), 1.0);
  EXPECT_NEAR(l.horizon_s, 1.5, 1e-12);
  EXPECT_NEAR(l.aim_m.x(), 0.2 + 0.015, 1e-12);
  LeadOptions o;
  o.max_lead_m = 0.02;
  const Lead c = LeadTarget({0.2, 0.0}, {0.0, 0.02}, clock.NowS(), clock.NowS(), 3.0, o);
  EXPECT_TRUE(c.clipped);
  EXPECT_NEAR(c.lead_m.norm(), 0.02, 1e-12);
  EXPECT_NEAR(c.aim_m.y(), 0.02, 1e-12);
}

}  // namespace
}  // namespace armplan::grab
