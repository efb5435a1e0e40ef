// The hard scene generator's invariants (issue 19): valid start and goal by the planner's world
// and by the independent point-sampled model, the straight joint-space line failing on >= 80 %
// of each family's problems, each family's geometry as documented, and the same seed giving
// the same problems. No timing here (that is tests/perf/plan_hard_bench.cc).
#include "tests/planner/motion/hard_scenes.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "planner/motion/motion_planner.h"
#include "tests/planner/motion/reference_geometry.h"
#include "tests/planner/motion/trajectory_checks.h"
#include "tests/planner/test_model.h"

namespace armplan {
namespace {

constexpr int kPerFamily = 15;

class HardScenesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    StatusOr<std::unique_ptr<testing::OmplReference>> ref =
        testing::OmplReference::Create(testing::ReferenceModel());
    ASSERT_TRUE(ref.ok()) << ref.status().ToString();
    ref_ = std::move(*ref);
  }
  std::unique_ptr<testing::OmplReference> ref_;
};

TEST_F(HardScenesTest, StartAndGoalValidAndStraightLineMostlyBlocked) {
  const ArmModel model = testing::ReferenceModel();
  testing::HardSceneGenerator gen(ref_.get(), 1919, {.oracle_budget_s = 2.0});
  for (const std::string& family : testing::HardFamilies()) {
    int straight_failed = 0;
    for (int k = 0; k < kPerFamily; ++k) {
      const testing::HardProblem p = gen.Make(family);
      const motion::PlanRequest& r = p.request;
      ASSERT_EQ(r.goal.kind, motion::PlanGoal::Kind::kJoints);
      // The independent model, padded as the planner checks: both ends clear.
      const testing::ReferenceGeometry padded(model, r.scene, r.jaw_opening_m, /*padded=*/true);
      EXPECT_GT(padded.Margin(r.start_rad), 0) << family << " #" << k << " start";
      EXPECT_GT(padded.Margin(r.goal.joints_rad), 0) << family << " #" << k << " goal";
      ASSERT_TRUE(ref_->SetScene(r.scene, r.jaw_opening_m).ok());
      EXPECT_TRUE(ref_->StateValid(r.start_rad)) << family << " #" << k;
      EXPECT_TRUE(ref_->StateValid(r.goal.joints_rad)) << family << " #" << k;
      // The recorded flag is the line as the planner checks it; the line really is blocked
      // when the flag says so (some state on it touches by the independent model).
      EXPECT_EQ(p.straight_line_valid, ref_->StraightLineValid(r.start_rad, r.goal.joints_rad));
      if (!p.straight_line_valid) {
        ++straight_failed;
        // Coarse to fine over 401 states; one touching state is the evidence.
        double worst = 1e9;
        for (int stride = 256; stride >= 1 && worst >= 0.002; stride /= 2) {
          for (int i = stride % 256 == 0 ? 0 : stride; i <= 400 && worst >= 0.002;
               i += stride == 256 ? 256 : 2 * stride) {
            ArmJoints q;
            for (std::size_t j = 0; j < kNumArmJoints; ++j)
              q[j] = r.start_rad[j] + (r.goal.joints_rad[j] - r.start_rad[j]) * i / 400.0;
            worst = std::min(worst, padded.Margin(q));
          }
        }
        EXPECT_LT(worst, 0.002) << family << " #" << k << ": the line was called blocked";
      }
      EXPECT_GT(p.oracle_solve_s, 0);
    }
    const double fraction = static_cast<double>(straight_failed) / kPerFamily;
    std::printf(
        "%s: straight line fails on %.2f of %d problems; %d candidates, %d invalid, "
        "%d unsolved by RRT*\n",
        family.c_str(), fraction, kPerFamily, gen.counts().at(family).candidates,
        gen.counts().at(family).invalid_start_or_goal, gen.counts().at(family).oracle_failed);
    EXPECT_GE(fraction, 0.8) << family;
  }
}

TEST_F(HardScenesTest, FamiliesHaveTheirGeometry) {
  const ArmModel model = testing::ReferenceModel();
  const double forearm_width_m =
      2 * (model.collision.forearm.radius_m + model.collision.forearm.padding_m);
  testing::HardSceneGenerator gen(ref_.get(), 7);
  for (int k = 0; k < 3; ++k) {
    const collision::Scene forest = gen.Make("forest").request.scene;
    EXPECT_GE(forest.cylinders.size(), 10u);
    EXPECT_LE(forest.cylinders.size(), 30u);
    for (const collision::CylinderObstacle& c : forest.cylinders) {
      EXPECT_GE(c.radius_m, 0.015);
      EXPECT_LE(c.radius_m, 0.06);
      EXPECT_EQ(c.z_min_m, model.collision.ground_z_m);
    }
    const collision::Scene gap = gen.Make("gap").request.scene;
    ASSERT_EQ(gap.cylinders.size(), 2u);
    const collision::CylinderObstacle &a = gap.cylinders[0], &b = gap.cylinders[1];
    const double surfaces_m = std::hypot(a.x_m - b.x_m, a.y_m - b.y_m) - a.radius_m - a.padding_m -
                              b.radius_m - b.padding_m;
    EXPECT_GE(surfaces_m, 1.2 * forearm_width_m - 1e-9);
    EXPECT_LE(surfaces_m, 2.0 * forearm_width_m + 1e-9);
    const collision::Scene carry = gen.Make("carry").request.scene;
    ASSERT_TRUE(carry.attached.has_value());
    EXPECT_GE(carry.cylinders.size(), 1u);
    const collision::Scene shelf = gen.Make("shelf").request.scene;
    EXPECT_EQ(shelf.boxes.size(), 3u);
  }
}

TEST_F(HardScenesTest, SameSeedSameProblems) {
  testing::HardSceneGenerator a(ref_.get(), 33), b(ref_.get(), 33);
  for (const std::string& family : testing::HardFamilies()) {
    const motion::PlanRequest ra = a.Make(family).request, rb = b.Make(family).request;
    EXPECT_EQ(ra.start_rad, rb.start_rad) << family;
    EXPECT_EQ(ra.goal.joints_rad, rb.goal.joints_rad) << family;
    EXPECT_EQ(ra.scene.cylinders.size(), rb.scene.cylinders.size()) << family;
    EXPECT_EQ(ra.scene.boxes.size(), rb.scene.boxes.size()) << family;
    EXPECT_EQ(ra.seed, rb.seed) << family;
  }
}

// The via-point paths tried before sampling (docs/MOTION.md, "Planning"): on shelf and carry
// problems some plans take one, every returned trajectory is clear of the real arm every 1 mm
// by the independent model, and the same seed gives the same path.
TEST_F(HardScenesTest, ViaPointPathsAreTakenAndDenselyClear) {
  StatusOr<std::unique_ptr<motion::MotionPlanner>> planner =
      motion::MotionPlanner::Create(testing::ReferenceModel());
  ASSERT_TRUE(planner.ok()) << planner.status().ToString();
  testing::HardSceneGenerator gen(ref_.get(), 1920, {.oracle_budget_s = 2.0});
  for (const char* family : {"shelf", "carry"}) {
    int via = 0;
    for (int k = 0; k < 8; ++k) {
      motion::PlanRequest r = gen.Make(family).request;
      r.optimize = false;
      r.time_budget_s = 30;  // validity, not speed
      const std::string what = std::string(family) + " #" + std::to_string(k);
      const motion::PlanResult res = (*planner)->Plan(r);
      ASSERT_EQ(res.code, motion::PlanCode::kSuccess) << what << ": " << res.message;
      EXPECT_FALSE(res.stats.direct_connection && res.stats.via_points > 0) << what;
      via += res.stats.via_points > 0;
      testing::ExpectDenselyClear(**planner, r, res.trajectory, what);
      EXPECT_EQ((*planner)->Plan(r).path_rad, res.path_rad) << what << ": the seed replays";
    }
    std::printf("%s: %d of 8 plans by a via-point path\n", family, via);
    EXPECT_GE(via, 1) << family;
  }
}

}  // namespace
}  // namespace armplan
