// CheckJawFit: the grab's too-wide and too-tight refusals, from the gripper's description.
#include "server/grab/jaw_fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <vector>

#include "tests/planner/test_model.h"

namespace armplan::grab {
namespace {

constexpr double kClearanceM = 0.02;

JawFitQuery Query(double radius_m) {
  return JawFitQuery{.target_xy_m = {0.25, 0.0},
                     .radius_m = radius_m,
                     .jaw_clearance_m = kClearanceM,
                     .approach_distance_m = 0.05,
                     .others = {}};
}

TEST(JawFitTest, EveryRadiusUpToTheLevelGraspLimitFitsAndWiderIsOutOfRange) {
  const ArmModel m = armplan::testing::ReferenceModel();
  const double max_r = MaxLevelGraspRadius(m, kClearanceM);
  // The palm's padded front: L cos(phi) - r = palm padding at the limit.
  const double phi = m.GripperAngleFromJawOpening(2 * max_r + kClearanceM);
  EXPECT_NEAR(m.geometry.gripper.finger_length_m * std::cos(phi) - max_r,
              m.collision.palm_padding_m, 1e-9);
  for (double r = 0.005; r < max_r; r += 0.001) EXPECT_TRUE(CheckJawFit(m, Query(r)).ok()) << r;
  const Status wide = CheckJawFit(m, Query(max_r + 0.001));
  EXPECT_EQ(wide.code(), StatusCode::kOutOfRange) << wide.ToString();
  EXPECT_NE(wide.message().find("too wide for the jaws"), std::string::npos) << wide.message();
  char at_most[64];
  std::snprintf(at_most, sizeof at_most, "fits at most %.1f mm radius", 1000 * max_r);
  EXPECT_NE(wide.message().find(at_most), std::string::npos) << wide.message();
  const Status wider = CheckJawFit(m, Query(0.06));  // 140 mm: more than the jaws open
  EXPECT_EQ(wider.code(), StatusCode::kOutOfRange) << wider.ToString();
}

// A cylinder of radius r at D from the LIDAR hides the rays within asin(r / D) of its bearing:
// the silhouette's ray count gives r back within a ray step, whatever the range noise.
TEST(JawFitTest, TheSilhouettesRayCountGivesTheRadiusBack) {
  const double increment_rad = 0.25 * 3.14159265358979 / 180;  // the UTM-30LX
  for (const double d_m : {0.20, 0.28}) {
    for (const double r_m : {0.010, 0.032, 0.041, 0.055}) {
      const double half_rad = std::asin(r_m / d_m);
      // Rays at k * increment from the bearing (offset by a fraction of a step) that hit it.
      for (const double offset : {0.0, 0.3, 0.5}) {
        std::size_t hits = 0;
        for (int k = -400; k <= 400; ++k) {
          if (std::abs((k + offset) * increment_rad) <= half_rad) ++hits;
        }
        EXPECT_NEAR(SilhouetteRadius(d_m, hits, increment_rad), r_m, d_m * increment_rad)
            << "D " << d_m << " r " << r_m << " offset " << offset;
      }
    }
  }
  EXPECT_EQ(SilhouetteRadius(0.25, 0, increment_rad), 0);
  EXPECT_EQ(SilhouetteRadius(0, 10, increment_rad), 0);
}

// Issue 15: at sigma 10 mm a 41 mm cylinder was fitted as 29 mm and grabbed. Its silhouette says
// 41 mm: refused. A graspable one whose silhouette agrees is not.
TEST(JawFitTest, AFitTooSmallIsRefusedWhenTheSilhouetteIsTooWide) {
  const ArmModel m = armplan::testing::ReferenceModel();
  const double max_r = MaxLevelGraspRadius(m, kClearanceM);
  JawFitQuery q = Query(max_r - 0.005);
  q.silhouette_radius_m = max_r + 0.005;
  const Status wide = CheckJawFit(m, q);
  EXPECT_EQ(wide.code(), StatusCode::kOutOfRange) << wide.ToString();
  EXPECT_NE(wide.message().find("from its silhouette in the scan"), std::string::npos)
      << wide.message();
  q.silhouette_radius_m = max_r - 0.002;
  EXPECT_TRUE(CheckJawFit(m, q).ok()) << CheckJawFit(m, q).ToString();
  q.silhouette_radius_m = 0;  // unknown: the fit alone
  EXPECT_TRUE(CheckJawFit(m, q).ok());
}

// The arc of a cylinder (axis at bearing 0, range d_m) in five looks at 10 mm range noise and a
// per-scene bias, the rays past frac of its silhouette hidden at larger angles; the free end's
// angle (the outermost of the looks) in *free_edge_rad.
std::vector<ArcRay> HiddenArc(double d_m, double r_m, double frac, std::mt19937& rng,
                              double* free_edge_rad) {
  constexpr double kIncrement = std::numbers::pi / 720;
  std::normal_distribution<double> noise(0.0, 0.01);
  std::uniform_real_distribution<double> bias(-0.01, 0.01), phase(0.0, 1.0);
  const double b = bias(rng), offset = phase(rng) * kIncrement;
  std::vector<ArcRay> rays;
  *free_edge_rad = 0;
  for (int look = 0; look < 5; ++look) {
    std::vector<ArcRay> arc;
    for (int k = -400; k < 400; ++k) {
      const double a = k * kIncrement + offset, s = d_m * std::sin(a);
      if (std::abs(s) >= r_m) continue;
      arc.push_back({a, d_m * std::cos(a) - std::sqrt(r_m * r_m - s * s)});
    }
    const std::size_t keep = static_cast<std::size_t>(std::lround(frac * arc.size()));
    *free_edge_rad = std::min(*free_edge_rad, arc.front().angle_rad);
    for (std::size_t i = 0; i < keep; ++i) {
      rays.push_back({arc[i].angle_rad, arc[i].range_m + noise(rng) + b});
    }
  }
  return rays;
}

// The too-wide campaign's miss: a 41 mm cylinder seen as 55 of its 95 rays (the arm hid the
// rest), so its fit and silhouette read under the level grasp's limit. Its ranges and its free
// end say how wide it is: refused; a 20 mm one hidden as much is not.
TEST(JawFitTest, APartlyHiddenCylinderIsJudgedByTheRangesOfItsArc) {
  const ArmModel m = armplan::testing::ReferenceModel();
  const double max_r = MaxLevelGraspRadius(m, kClearanceM);
  constexpr double kIncrement = std::numbers::pi / 720;
  std::mt19937 rng(1506);
  std::uniform_real_distribution<double> range(0.18, 0.30);
  constexpr int kTrials = 40;
  for (const double r_m : {0.015, 0.020, 0.025, 0.041}) {
    double sum_m = 0;
    int wider = 0;
    for (int trial = 0; trial < kTrials; ++trial) {
      const double d_m = range(rng);
      double free_edge_rad = 0;
      const std::vector<ArcRay> rays = HiddenArc(d_m, r_m, 0.58, rng, &free_edge_rad);
      const double est_m = OneEdgeRadius(rays, free_edge_rad, +1, kIncrement);
      sum_m += est_m;
      JawFitQuery q = Query(0.028);  // what the fit and the silhouette said
      q.hidden_arc_radius_m = est_m;
      wider += CheckJawFit(m, q).code() == StatusCode::kOutOfRange;
    }
    EXPECT_NEAR(sum_m / kTrials, r_m, 0.003) << "radius " << r_m;
    if (r_m > max_r) {
      EXPECT_GE(wider, kTrials * 9 / 10) << "radius " << r_m << " (limit " << max_r << ")";
    } else if (r_m <= 0.020) {
      EXPECT_EQ(wider, 0) << "radius " << r_m << " (limit " << max_r << ")";
    }
  }
  // Too few rays, or no side: nothing known.
  EXPECT_EQ(OneEdgeRadius({{0.0, 0.2}, {0.001, 0.2}}, 0.0, +1, kIncrement), 0.0);
  double edge = 0;
  std::mt19937 rng2(7);
  EXPECT_EQ(OneEdgeRadius(HiddenArc(0.2, 0.02, 0.6, rng2, &edge), edge, 0, kIncrement), 0.0);
}

TEST(JawFitTest, ACylinderInAFingersStripIsRefusedAndOneClearOfItIsNot) {
  const ArmModel m = armplan::testing::ReferenceModel();
  JawFitQuery q = Query(0.015);
  // Beside the target, across the radial line (y): 10 mm between the surfaces is too tight.
  q.others = {{{0.25, 0.040}, 0.015}};
  const Status tight = CheckJawFit(m, q);
  EXPECT_EQ(tight.code(), StatusCode::kFailedPrecondition) << tight.ToString();
  EXPECT_NE(tight.message().find("no room for a finger"), std::string::npos) << tight.message();
  EXPECT_NE(tight.message().find("10.0 mm from it"), std::string::npos) << tight.message();
  // 40 mm between the surfaces: the finger passes.
  q.others = {{{0.25, 0.070}, 0.015}};
  EXPECT_TRUE(CheckJawFit(m, q).ok());
  // Behind the target on the approach side, but off the fingers' strip laterally: passes; on the
  // strip, 40 mm short of the target, a finger sweeps through it.
  q.others = {{{0.15, 0.10}, 0.015}};
  EXPECT_TRUE(CheckJawFit(m, q).ok());
  q.others = {{{0.21, 0.03}, 0.008}};
  EXPECT_EQ(CheckJawFit(m, q).code(), StatusCode::kFailedPrecondition);
  // Far beyond the target: the fingers never get there.
  q.others = {{{0.32, 0.0}, 0.015}};
  EXPECT_TRUE(CheckJawFit(m, q).ok());
}

}  // namespace
}  // namespace armplan::grab
