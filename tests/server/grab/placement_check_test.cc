// The placement check (placement_check.h) on fake scans: UTM-30LX-shaped scans ray-cast from a
// planar scene with 10 mm range noise, through the real detector, judged at a place point.
#include "server/grab/placement_check.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>
#include <random>

#include "planner/model/arm_config.h"
#include "planner/perception/planar_scene.h"

namespace armplan::grab {
namespace {

constexpr double kRadiusM = 0.015;
constexpr double kSigmaM = 0.01;  // the UTM-30LX's range noise at these ranges

class PlacementCheck : public ::testing::Test {
 protected:
  void SetUp() override {
    StatusOr<ArmModel> m = LoadArmModel(ARMPLAN_SOURCE_DIR "/config/crustcrawler_ax18a.yaml");
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    model_ = *m;
    lidar_xy_ = {model_.lidar_mount.x_m, model_.lidar_mount.y_m};
  }
  // Arm frame -> the LIDAR frame the scene is in (the mount has no yaw).
  double Lx(double x_arm) const { return x_arm - lidar_xy_.x(); }
  double Ly(double y_arm) const { return y_arm - lidar_xy_.y(); }

  // The grab's looks at the scene (placement.scans), each with its own noise, through the detector
  // and the known-radius axis near the place point, as the grab takes them.
  std::vector<perception::Detection> Looks(const perception::PlanarScene& scene,
                                           double radius_m = kRadiusM) {
    return Looks(scene, place_, radius_m);
  }
  std::vector<perception::Detection> Looks(const perception::PlanarScene& scene,
                                           const Eigen::Vector2d& place_xy_m, double radius_m,
                                           double bias_m = 0, int count = -1) {
    const perception::TargetDetector detector(model_);
    std::vector<perception::Detection> looks;
    std::normal_distribution<double> noise(0.0, kSigmaM);
    for (int i = 0; i < (count < 0 ? options_.scans : count); ++i) {
      perception::LaserScan scan;
      scan.angle_min_rad = -0.75 * std::numbers::pi;
      scan.angle_increment_rad = std::numbers::pi / 720;
      scan.range_min_m = 0.023;
      scan.range_max_m = 60.0;
      scan.scan_time_s = 0.025;
      for (int k = 0; k < 1081; ++k) {
        const double r = scene.CastRay(scan.angle_min_rad + k * scan.angle_increment_rad);
        scan.ranges_m.push_back(std::isfinite(r) ? r + bias_m + noise(rng_) : std::nan(""));
      }
      StatusOr<perception::Detection> d = detector.DetectFit(scan);
      EXPECT_TRUE(d.ok()) << d.status().ToString();
      if (d.ok()) RefitNearPlace(detector, scan, place_xy_m, radius_m, options_, &*d);
      if (d.ok()) looks.push_back(*d);
    }
    return looks;
  }
  // One look with the cylinder's axis at `at` (arm frame).
  perception::Detection LookAt(const Eigen::Vector2d& at) {
    perception::PlanarScene s = WithWall();
    s.cylinders.push_back(
        {.center_x_m = Lx(at.x()), .center_y_m = Ly(at.y()), .radius_m = kRadiusM});
    std::vector<perception::Detection> one = Looks(s, place_, kRadiusM, 0, 1);
    return one.empty() ? perception::Detection{} : one.front();
  }
  // The grab's loop (CheckPlacement): a look each scan_time (25 ms) with the axis at where(t),
  // until EnoughLooks; judged at rest. *first_looks: the first placement.scans looks, all that
  // the grab took before the wait.
  PlacementVerdict WatchUntilAtRest(const std::function<Eigen::Vector2d(double)>& where,
                                    std::vector<perception::Detection>* first_looks,
                                    std::size_t* taken) {
    std::vector<perception::Detection> looks;
    std::vector<double> stamps_s;
    do {
      const double t_s = 0.025 * static_cast<double>(looks.size());
      looks.push_back(LookAt(where(t_s)));
      stamps_s.push_back(t_s);
    } while (!EnoughLooks(looks, stamps_s, place_, kRadiusM, lidar_xy_, options_));
    const std::size_t n = std::min(static_cast<std::size_t>(options_.scans), looks.size());
    first_looks->assign(looks.begin(), looks.begin() + static_cast<std::ptrdiff_t>(n));
    *taken = looks.size();
    return JudgePlacementAtRest(looks, stamps_s, place_, kRadiusM, lidar_xy_, options_);
  }
  // n placements of a cylinder of true_radius_m at `place`, judged with the radius estimate_m:
  // at the place point, 12 mm off and 34 mm off (the offsets' directions go round).
  struct SweepResult {
    int placed = 0, near_placed = 0, far_off = 0;  // of n at the place, 12 mm off, 34 mm off
    int not_fitted = 0;  // verdicts at the place point whose message has no fitted radius
    double along_mean_m = 0, worst_m = 0, worst_radius_error_m = 0;  // at the place point
  };
  SweepResult Sweep(const Eigen::Vector2d& place, double true_radius_m, double estimate_m, int n) {
    SweepResult r;
    const Eigen::Vector2d ray = (place - lidar_xy_).normalized();
    double along_sum_m = 0;
    for (int trial = 0; trial < n; ++trial) {
      const double a = 0.7 * trial;
      const Eigen::Vector2d dir(std::cos(a), std::sin(a));
      for (const double off_m : {0.0, 0.012, 0.034}) {
        const Eigen::Vector2d at = place + off_m * dir;
        perception::PlanarScene s = WithWall();
        s.cylinders.push_back(
            {.center_x_m = Lx(at.x()), .center_y_m = Ly(at.y()), .radius_m = true_radius_m});
        const PlacementVerdict v =
            JudgePlacement(Looks(s, place, estimate_m), place, estimate_m, lidar_xy_, options_);
        if (off_m == 0.0) {
          r.placed += v.kind == PlacementKind::kPlaced;
          along_sum_m += (v.seen_xy_m - at).dot(ray);
          r.worst_m = std::max(r.worst_m, (v.seen_xy_m - at).norm());
          r.worst_radius_error_m =
              std::max(r.worst_radius_error_m, std::abs(v.fitted_radius_m - true_radius_m));
          r.not_fitted += v.message.find("radius fitted") == std::string::npos;
        } else if (off_m < options_.place_tolerance_m) {
          r.near_placed += v.kind == PlacementKind::kPlaced;
        } else {
          r.far_off += v.kind == PlacementKind::kOffTarget;
        }
      }
    }
    r.along_mean_m = along_sum_m / n;
    return r;
  }
  // Across the LIDAR's ray to the place point (the axis is seen sharpest that way).
  Eigen::Vector2d Across() const {
    const Eigen::Vector2d u = (place_ - lidar_xy_).normalized();
    return {-u.y(), u.x()};
  }
  perception::PlanarScene WithWall() const {
    perception::PlanarScene s;
    s.walls.push_back({2.0, -3.0, 2.0, 3.0});  // the room behind, as in the twin's scenes
    return s;
  }

  ArmModel model_;
  Eigen::Vector2d lidar_xy_;
  std::mt19937 rng_{20261224};
  const Eigen::Vector2d place_{0.20, 0.10};
  PlacementCheckOptions options_{};
};

TEST_F(PlacementCheck, UprightAtThePlacePointIsPlaced) {
  for (int trial = 0; trial < 10; ++trial) {
    perception::PlanarScene s = WithWall();
    s.cylinders.push_back(
        {.center_x_m = Lx(place_.x()), .center_y_m = Ly(place_.y()), .radius_m = kRadiusM});
    const PlacementVerdict v = JudgePlacement(Looks(s), place_, kRadiusM, lidar_xy_, options_);
    EXPECT_EQ(v.kind, PlacementKind::kPlaced) << v.message;
    EXPECT_LT(v.error_m, 0.01) << v.message;
    EXPECT_NE(v.message.find("from the place point"), std::string::npos) << v.message;
  }
}

TEST_F(PlacementCheck, ThirtyMillimetresOffIsOffTargetWithTheNumbers) {
  for (int trial = 0; trial < 10; ++trial) {
    perception::PlanarScene s = WithWall();
    // 30 mm off across the ray (the noise is along it) and 30 mm along it.
    const Eigen::Vector2d at =
        trial % 2 ? place_ + Eigen::Vector2d(0, 0.03) : place_ + Eigen::Vector2d(0.03, 0);
    s.cylinders.push_back(
        {.center_x_m = Lx(at.x()), .center_y_m = Ly(at.y()), .radius_m = kRadiusM});
    const PlacementVerdict v = JudgePlacement(Looks(s), place_, kRadiusM, lidar_xy_, options_);
    EXPECT_EQ(v.kind, PlacementKind::kOffTarget) << v.message;
    EXPECT_NEAR(v.error_m, 0.03, 0.01) << v.message;
    EXPECT_NEAR((v.seen_xy_m - at).norm(), 0.0, 0.01) << v.message;
  }
}

TEST_F(PlacementCheck, NothingThereIsDropped) {
  const PlacementVerdict v =
      JudgePlacement(Looks(WithWall()), place_, kRadiusM, lidar_xy_, options_);
  EXPECT_EQ(v.kind, PlacementKind::kDropped) << v.message;
  EXPECT_EQ(v.empty, options_.scans) << v.message;
  EXPECT_NE(v.message.find("nothing upright"), std::string::npos) << v.message;
}

TEST_F(PlacementCheck, ATippedCylinderLyingInThePlaneIsDropped) {
  // The LIDAR's ray to the place point runs at 0.32 rad; lying across it (1.89), at 45 degrees
  // to it (1.10) and between (2.40). Lying along the ray, only its 30 mm end shows: that one
  // passes for upright (docs/GRAB.md says so), so it is not among these.
  for (double yaw : {1.89, 1.10, 2.40}) {
    perception::PlanarScene s = WithWall();
    // 80 mm long, 30 mm thick, lying at the place point.
    s.boxes.push_back({.center_x_m = Lx(place_.x()),
                       .center_y_m = Ly(place_.y()),
                       .size_x_m = 0.08,
                       .size_y_m = 2 * kRadiusM,
                       .yaw_rad = yaw});
    const PlacementVerdict v = JudgePlacement(Looks(s), place_, kRadiusM, lidar_xy_, options_);
    EXPECT_EQ(v.kind, PlacementKind::kDropped) << "yaw " << yaw << ": " << v.message;
    EXPECT_GT(v.lying, 0) << v.message;
  }
}

TEST_F(PlacementCheck, ArmSegmentsAreNotTheObject) {
  perception::PlanarScene s = WithWall();
  s.cylinders.push_back(
      {.center_x_m = Lx(place_.x()), .center_y_m = Ly(place_.y()), .radius_m = kRadiusM});
  std::vector<perception::Detection> looks = Looks(s);
  for (perception::Detection& d : looks) {
    for (perception::Target& t : d.targets) t.verdict = perception::TargetVerdict::kArm;
  }
  EXPECT_EQ(JudgePlacement(looks, place_, kRadiusM, lidar_xy_, options_).kind,
            PlacementKind::kDropped);
}

// Every radius the jaws span (10-33 mm), at three places across the reach, 40 placements each:
// the axis seen is unbiased along the LIDAR's ray (a free circle fit sat 5 mm toward the sensor
// at 15 mm) and within a few millimetres, and the 25 mm tolerance is a sharp edge: 12 mm off is
// placed, 34 mm off is off target, in every trial.
TEST_F(PlacementCheck, TheSeenAxisIsUnbiasedAndTheToleranceSharpForEveryRadius) {
  options_.range_bias_bound_m = 0;  // these scans have no range bias
  const std::vector<Eigen::Vector2d> places{{0.20, 0.10}, {0.28, -0.12}, {0.15, 0.22}};
  for (const double radius_m : {0.010, 0.015, 0.025, 0.033}) {
    for (const Eigen::Vector2d& place : places) {
      const int n = 40;
      const SweepResult r = Sweep(place, radius_m, radius_m, n);
      const std::string where = "radius " + std::to_string(radius_m) + " at (" +
                                std::to_string(place.x()) + ", " + std::to_string(place.y()) + ")";
      EXPECT_EQ(r.placed, n) << where;
      EXPECT_LT(std::abs(r.along_mean_m), 0.0015) << where;
      EXPECT_LT(r.worst_m, 0.008) << where;
      EXPECT_EQ(r.near_placed, n) << where;
      EXPECT_EQ(r.far_off, n) << where;
    }
  }
}

// The campaign's succeeded_not_placed: a scene's range bias (within +-10 mm) moves the seen axis
// along the LIDAR's ray, and the same bias misled the grasp, so an object standing 25 mm off
// along the ray was seen 14 mm off and judged placed. Placed now means within the tolerance
// (25 mm) for every bias in the bound (10 mm): off by 30 mm along the ray is never placed
// whatever the bias (seen as near as 20 mm), nor 19 mm off along the ray with no bias; 4 mm off
// seen within 6 mm (the bias toward the place point) is placed, and 12 mm across the ray is
// placed (the bias does not move it across).
TEST_F(PlacementCheck, TheRangeBiasBoundCountsAlongTheRay) {
  // The bound at 10 mm with the 25 mm tolerance (off as shipped: docs/GRAB.md).
  options_.range_bias_bound_m = 0.01;
  options_.place_tolerance_m = 0.025;
  const Eigen::Vector2d ray = (place_ - lidar_xy_).normalized(), across(-ray.y(), ray.x());
  struct Case {
    Eigen::Vector2d at;
    double bias_m;
    PlacementKind expected;
  };
  const std::vector<Case> cases{
      {place_ + 0.030 * ray, -0.01, PlacementKind::kOffTarget},
      {place_ + 0.030 * ray, 0.01, PlacementKind::kOffTarget},
      {place_ - 0.030 * ray, 0.01, PlacementKind::kOffTarget},
      {place_ + 0.019 * ray, 0.0, PlacementKind::kOffTarget},
      {place_ - 0.004 * ray, 0.01, PlacementKind::kPlaced},
      {place_ + 0.004 * ray, -0.01, PlacementKind::kPlaced},
      {place_ + 0.012 * across, 0.0, PlacementKind::kPlaced},
  };
  for (const Case& c : cases) {
    for (int trial = 0; trial < 10; ++trial) {
      perception::PlanarScene s = WithWall();
      s.cylinders.push_back(
          {.center_x_m = Lx(c.at.x()), .center_y_m = Ly(c.at.y()), .radius_m = kRadiusM});
      const PlacementVerdict v =
          JudgePlacement(Looks(s, place_, kRadiusM, c.bias_m), place_, kRadiusM, lidar_xy_,
                         options_);
      EXPECT_EQ(v.kind, c.expected) << "at (" << c.at.x() << ", " << c.at.y() << "), bias "
                                    << c.bias_m << ": " << v.message;
      EXPECT_NE(v.message.find("range bias bound 10.0 mm"), std::string::npos) << v.message;
    }
  }
}

// Issue 15: the pick's radius estimate can be wrong (the campaign's wide #0: 18 mm estimated for
// a 24.8 mm cylinder). The known-radius refit then did not match the segment's silhouette and the
// segment kept its free fit, which sat 3-6 mm toward the LIDAR (worst 8-13 mm over 60 looks, 12 mm
// off placed in 57-58 of 60 for 15 and 20 mm cylinders): the radius is now fitted at the place
// point within PlacementCheckOptions::radius_fit_bound_m of the estimate. With the estimate 3-7 mm
// off either way: the axis seen is unbiased along the ray, the radius within 1 mm, and standing at
// the place point or 12 mm off is placed, 34 mm off is off target, every time.
TEST_F(PlacementCheck, AWrongRadiusEstimateIsFittedAtThePlacePoint) {
  options_.range_bias_bound_m = 0;  // these scans have no range bias
  struct Case {
    double true_radius_m, estimate_m;
  };
  const std::vector<Case> cases{{0.0248, 0.018}, {0.015, 0.021}, {0.030, 0.024}, {0.020, 0.013}};
  const std::vector<Eigen::Vector2d> places{{0.20, 0.10}, {0.28, -0.12}, {0.15, 0.22}};
  for (const Case& c : cases) {
    for (const Eigen::Vector2d& place : places) {
      const int n = 20;
      const SweepResult r = Sweep(place, c.true_radius_m, c.estimate_m, n);
      const std::string where = "radius " + std::to_string(c.true_radius_m) + " estimated " +
                                std::to_string(c.estimate_m) + " at (" + std::to_string(place.x()) +
                                ", " + std::to_string(place.y()) + ")";
      EXPECT_EQ(r.placed, n) << where;
      EXPECT_EQ(r.near_placed, n) << where;
      EXPECT_EQ(r.far_off, n) << where;
      EXPECT_EQ(r.not_fitted, 0) << where;
      EXPECT_LT(std::abs(r.along_mean_m), 0.0015) << where;
      EXPECT_LT(r.worst_m, 0.008) << where;
      EXPECT_LT(r.worst_radius_error_m, 0.001) << where;
    }
  }
}

// Beyond the bound the radius is not fitted: a 25 mm cylinder judged with a 15 mm estimate and a
// 5 mm bound keeps its free fit (its silhouette matches no radius within 10-20 mm), which is
// still placed at the place point.
TEST_F(PlacementCheck, BeyondTheRadiusBoundTheFreeFitStands) {
  options_.radius_fit_bound_m = 0.005;
  perception::PlanarScene s = WithWall();
  s.cylinders.push_back(
      {.center_x_m = Lx(place_.x()), .center_y_m = Ly(place_.y()), .radius_m = 0.025});
  const PlacementVerdict v =
      JudgePlacement(Looks(s, place_, kRadiusM), place_, kRadiusM, lidar_xy_, options_);
  EXPECT_EQ(v.kind, PlacementKind::kPlaced) << v.message;
  EXPECT_EQ(v.fitted_radius_m, 0.0) << v.message;
  EXPECT_NE(v.message.find("radius not fitted"), std::string::npos) << v.message;
}

// Issue 15: the released cylinder slid and rocked during the looks (the campaign's wide --quick
// #1, #5, #6: 26-38 mm off during the looks, 20-26 mm at rest). A cylinder sliding from 35 mm
// off to rest 10 mm off (decelerating over 0.4 s): the first looks alone judge it off target;
// the looks wait, and the verdict is on the rest position.
TEST_F(PlacementCheck, ACylinderSlidingToRestIsJudgedAtRest) {
  const Eigen::Vector2d rest = place_ + 0.010 * Across();
  const auto where = [&](double t_s) {
    const double f = std::max(0.0, 1 - t_s / 0.4);
    return Eigen::Vector2d(rest + 0.025 * f * f * Across());
  };
  for (int trial = 0; trial < 5; ++trial) {
    std::vector<perception::Detection> first;
    std::size_t taken = 0;
    const PlacementVerdict v = WatchUntilAtRest(where, &first, &taken);
    // Without the wait: the first placement.scans looks, 35-24 mm off.
    const PlacementVerdict early = JudgePlacement(first, place_, kRadiusM, lidar_xy_, options_);
    EXPECT_EQ(early.kind, PlacementKind::kOffTarget) << early.message;
    EXPECT_EQ(v.kind, PlacementKind::kPlaced) << v.message;
    EXPECT_TRUE(v.at_rest) << v.message;
    EXPECT_LT((v.seen_xy_m - rest).norm(), 0.006) << v.message;
    EXPECT_LT(v.waited_s, options_.settle_timeout_s) << v.message;
    EXPECT_GE(v.waited_s, 0.3) << v.message;  // it waited for the slide
    EXPECT_NE(v.message.find("at rest after"), std::string::npos) << v.message;
    EXPECT_GT(taken, static_cast<std::size_t>(2 * options_.scans));
  }
}

// At rest from the first look: two groups of looks and settle_hold_s (10 looks) more, about.
TEST_F(PlacementCheck, ACylinderAtRestNeedsTwoGroupsOfLooks) {
  for (int trial = 0; trial < 5; ++trial) {
    std::vector<perception::Detection> first;
    std::size_t taken = 0;
    const PlacementVerdict v = WatchUntilAtRest([&](double) { return place_; }, &first, &taken);
    EXPECT_EQ(v.kind, PlacementKind::kPlaced) << v.message;
    EXPECT_TRUE(v.at_rest) << v.message;
    EXPECT_LE(taken, static_cast<std::size_t>(2 * options_.scans + 10 + 5)) << v.message;
  }
}

// Rocking +-15 mm across the ray every 5 looks (0.125 s) for ever: the wait runs out, and the
// verdict says it had not come to rest, how long it waited and how far it moved.
TEST_F(PlacementCheck, ACylinderThatNeverSettlesSaysSo) {
  const auto where = [&](double t_s) {
    const bool plus = static_cast<int>(std::floor(t_s / 0.125 + 1e-9)) % 2 == 0;
    return Eigen::Vector2d(place_ + (plus ? 0.015 : -0.015) * Across());
  };
  std::vector<perception::Detection> first;
  std::size_t taken = 0;
  const PlacementVerdict v = WatchUntilAtRest(where, &first, &taken);
  EXPECT_FALSE(v.at_rest) << v.message;
  EXPECT_GE(v.waited_s, options_.settle_timeout_s) << v.message;
  EXPECT_GT(v.moved_m, 0.015) << v.message;
  EXPECT_NE(v.message.find("NOT at rest after 1.50 s"), std::string::npos) << v.message;
  EXPECT_NE(v.message.find("mm from the 5 before"), std::string::npos) << v.message;
}

// settle_timeout_s 0: placement.scans looks, no waiting (the check as it was).
TEST_F(PlacementCheck, NoSettleTimeoutTakesTheScansOnly) {
  options_.settle_timeout_s = 0;
  std::vector<perception::Detection> first;
  std::size_t taken = 0;
  const PlacementVerdict v = WatchUntilAtRest([&](double) { return place_; }, &first, &taken);
  EXPECT_EQ(taken, static_cast<std::size_t>(options_.scans));
  EXPECT_EQ(v.kind, PlacementKind::kPlaced) << v.message;
  EXPECT_EQ(v.message.find("rest"), std::string::npos) << v.message;
}

}  // namespace
}  // namespace armplan::grab
