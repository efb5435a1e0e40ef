// Perception on seeded synthetic scans with known cylinders: our centre error against the seed
// method's error and bias, occlusion, two cylinders close together, flat faces, every rejection
// reason, the mount transform, the nearest graspable choice and malformed scans.
#include "planner/perception/target_detector.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <random>

#include "planner/perception/circle_fit.h"
#include "tests/planner/perception/synthetic_scan.h"
#include "tests/planner/test_model.h"

namespace armplan::perception {
namespace {

using testing::RandomCylinder;
using testing::SyntheticScan;
using testing::SyntheticScanOptions;

constexpr double kPi = std::numbers::pi;

class TargetDetectorTest : public ::testing::Test {
 protected:
  TargetDetectorTest() : model_(armplan::testing::ReferenceModel()), detector_(model_) {}

  // The circle target whose centre is nearest the truth.
  static const Target* Nearest(const Detection& d, const Eigen::Vector2d& truth) {
    const Target* best = nullptr;
    for (const Target& t : d.targets) {
      if (!best || (t.center_sensor_m - truth).norm() < (best->center_sensor_m - truth).norm()) {
        best = &t;
      }
    }
    return best;
  }
  LaserScan Scan(const PlanarScene& scene, double sigma_m) {
    SyntheticScanOptions o;
    o.sigma_m = sigma_m;
    return SyntheticScan(scene, o, rng_);
  }

  ArmModel model_;
  TargetDetector detector_;
  std::mt19937_64 rng_{20261213};
};

TEST_F(TargetDetectorTest, CircleFitRecoversAnExactArc) {
  std::vector<Eigen::Vector2d> pts;
  for (int k = -20; k <= 20; ++k) {
    const double a = kPi + k * 0.04;  // the near side of a circle at (0.4, 0.1), r = 0.05
    pts.emplace_back(0.4 + 0.05 * std::cos(a), 0.1 + 0.05 * std::sin(a));
  }
  const CircleFit kasa = FitCircleAlgebraic(pts);
  ASSERT_TRUE(kasa.ok);
  EXPECT_NEAR(kasa.center_m.x(), 0.4, 1e-9);
  EXPECT_NEAR(kasa.radius_m, 0.05, 1e-9);
  const CircleFit geo = FitCircle(pts, {}, CircleFitOptions{});
  ASSERT_TRUE(geo.ok);
  EXPECT_NEAR((geo.center_m - Eigen::Vector2d(0.4, 0.1)).norm(), 0, 1e-9);
  EXPECT_NEAR(geo.radius_m, 0.05, 1e-9);
  EXPECT_LT(geo.rms_residual_m, 1e-9);
  const LineFit line = FitLine(pts);
  EXPECT_GT(line.rms_residual_m, 1e-3);  // an arc is no line
}

TEST_F(TargetDetectorTest, NoiseFreeCylinderIsExactToTheQuantisation) {
  PlanarScene scene;
  scene.cylinders.push_back({0.30, 0.05, 0.03});
  const StatusOr<Detection> d = detector_.DetectFit(Scan(scene, 0.0));
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  ASSERT_EQ(d->targets.size(), 1u);
  const Target& t = d->targets[0];
  EXPECT_EQ(t.shape, TargetShape::kCircle);
  EXPECT_LT((t.center_sensor_m - Eigen::Vector2d(0.30, 0.05)).norm(), 0.001);
  EXPECT_NEAR(t.radius_m, 0.03, 0.001);
  EXPECT_TRUE(t.graspable()) << VerdictMessage(t);
  ASSERT_NE(d->chosen(), nullptr);
  // LIDAR frame -> arm frame: the mount is 0.10 m behind the yaw axis, no yaw.
  EXPECT_NEAR(t.center_arm_m.x(), t.center_sensor_m.x() - 0.10, 1e-12);
  EXPECT_NEAR(t.center_arm_m.y(), t.center_sensor_m.y(), 1e-12);
}

// The acceptance figure of docs/PERFORMANCE.md on the benchmark's target set: sigma = 10 mm,
// r = 20-60 mm at 0.15-0.5 m. Ours <= 5 mm RMS; the seed's error is dominated by its bias (the
// midpoint of the extremes lies on the near side, short of the axis).
TEST_F(TargetDetectorTest, CentreErrorOursWithinFiveMillimetresAndSeedBiased) {
  DetectorOptions seed_gate;
  seed_gate.seed_min_range_m = 0.05;
  seed_gate.seed_max_range_m = 0.7;  // every test cylinder inside the seed's gate
  const TargetDetector detector(model_, seed_gate);
  double sum2_fit = 0, sum2_seed = 0, bias_seed = 0, mahalanobis2 = 0;
  int circles = 0;
  const int kCases = 2000;
  for (int i = 0; i < kCases; ++i) {
    PlanarScene scene;
    const SceneCylinder cyl = RandomCylinder(rng_);
    scene.cylinders.push_back(cyl);
    const Eigen::Vector2d truth(cyl.center_x_m, cyl.center_y_m);
    const LaserScan scan = Scan(scene, 0.01);
    const StatusOr<Detection> fit = detector.DetectFit(scan);
    const StatusOr<Detection> seed = detector.DetectSeed(scan);
    ASSERT_TRUE(fit.ok() && seed.ok());
    const Target* f = Nearest(*fit, truth);
    ASSERT_NE(f, nullptr);
    circles += f->shape == TargetShape::kCircle;
    ASSERT_EQ(seed->targets.size(), 1u);
    const Eigen::Vector2d ef = f->center_sensor_m - truth;
    const Eigen::Vector2d es = seed->targets[0].center_sensor_m - truth;
    sum2_fit += ef.squaredNorm();
    sum2_seed += es.squaredNorm();
    bias_seed += es.dot(truth.normalized());  // along the line of sight; negative = short
    // Covariance is in the arm frame; the mount has no yaw, so it applies to ef as is.
    if (f->shape == TargetShape::kCircle) {
      mahalanobis2 += ef.dot(f->center_covariance_m2.inverse() * ef);
    }
  }
  const double rms_fit = std::sqrt(sum2_fit / kCases), rms_seed = std::sqrt(sum2_seed / kCases);
  bias_seed /= kCases;
  RecordProperty("center_rms_mm", std::to_string(rms_fit * 1000));
  RecordProperty("seed_center_rms_mm", std::to_string(rms_seed * 1000));
  RecordProperty("seed_bias_mm", std::to_string(bias_seed * 1000));
  EXPECT_LE(rms_fit, 0.005);
  EXPECT_LT(rms_fit * 3, rms_seed);
  EXPECT_LT(bias_seed, -0.01);  // the seed stops short by more than a centimetre on average
  // The reported uncertainty is honest: E[e' S^-1 e] is 2 for a 2-D Gaussian error.
  // Every target is scored above, circle or not; nearly all are seen as circles.
  EXPECT_GE(circles, kCases * 98 / 100);
  EXPECT_GT(mahalanobis2 / circles, 0.5);
  EXPECT_LT(mahalanobis2 / circles, 6.0);
  std::printf("ours %.2f mm rms, seed %.2f mm rms, seed bias %.2f mm, mean mahalanobis^2 %.2f\n",
              rms_fit * 1000, rms_seed * 1000, bias_seed * 1000, mahalanobis2 / circles);
}

// Issue 15: at sigma = 10 mm a 10-16 mm cylinder's sagitta is about the noise, so the F test
// alone called it a flat face in about two scans of three and the grab found nothing. Scenes as
// the campaign draws them: sigma = 10 mm, a per-scene range bias within +-10 mm, the cylinder
// 0.2 m from the yaw axis at a bearing across the front, a back wall. The old decision (no
// evidence needed for a flat face: flat_face_chi2_1 = -inf) is measured beside the new one.
TEST_F(TargetDetectorTest, ThinCylinderUnderTenMillimetreNoiseIsNotAFlatFace) {
  DetectorOptions old_rule;
  old_rule.flat_face_chi2_1 = -std::numeric_limits<double>::infinity();
  const TargetDetector old_detector(model_, old_rule);
  std::uniform_real_distribution<double> radius(0.010, 0.016), bias(-0.01, 0.01),
      bearing(-60 * kPi / 180, 60 * kPi / 180);
  const int kScenes = 300;
  int found_new = 0, found_old = 0;
  double sum2 = 0;
  for (int i = 0; i < kScenes; ++i) {
    const double r = radius(rng_), a = bearing(rng_);
    PlanarScene scene;
    // Arm frame (0.2 cos a, 0.2 sin a); the LIDAR is 0.10 m behind the yaw axis.
    const Eigen::Vector2d truth(0.2 * std::cos(a) + 0.10, 0.2 * std::sin(a));
    scene.cylinders.push_back({truth.x(), truth.y(), r});
    scene.walls.push_back({2.0, -3.0, 2.0, 3.0});
    SyntheticScanOptions o;
    o.sigma_m = 0.01;
    o.bias_m = bias(rng_);
    const LaserScan scan = SyntheticScan(scene, o, rng_);
    auto found = [&](const Detection& d) {
      return d.chosen() != nullptr && (d.chosen()->center_sensor_m - truth).norm() < r + 0.01;
    };
    const StatusOr<Detection> d_new = detector_.DetectFit(scan);
    const StatusOr<Detection> d_old = old_detector.DetectFit(scan);
    ASSERT_TRUE(d_new.ok() && d_old.ok());
    found_old += found(*d_old);
    if (found(*d_new)) {
      ++found_new;
      sum2 += (d_new->chosen()->center_sensor_m - truth).squaredNorm();
    }
  }
  const double rate_new = static_cast<double>(found_new) / kScenes;
  const double rate_old = static_cast<double>(found_old) / kScenes;
  std::printf("thin cylinders at 0.2 m, sigma 10 mm, bias +-10 mm: found %.3f (F test alone %.3f), "
              "centre rms %.1f mm\n",
              rate_new, rate_old, 1000 * std::sqrt(sum2 / std::max(found_new, 1)));
  RecordProperty("thin_detect_rate", std::to_string(rate_new));
  RecordProperty("thin_detect_rate_f_test_alone", std::to_string(rate_old));
  EXPECT_LT(rate_old, 0.8);  // the defect, reproduced
  EXPECT_GE(rate_new, 0.97);
}

// A face longer than any cylinder the jaws span shows stays a flat face at sigma = 10 mm, and so
// does a short one that the line explains better than the circle its silhouettes imply.
TEST_F(TargetDetectorTest, FlatFacesStayFlatUnderTenMillimetreNoise) {
  int flat = 0;
  const int kScenes = 100;
  for (int i = 0; i < kScenes; ++i) {
    PlanarScene scene;
    scene.boxes.push_back({0.36, 0.0, 0.06, 0.14, 0.0});  // a 0.14 m face towards the LIDAR
    scene.walls.push_back({2.0, -3.0, 2.0, 3.0});
    const StatusOr<Detection> d = detector_.DetectFit(Scan(scene, 0.01));
    ASSERT_TRUE(d.ok());
    const Target* face = Nearest(*d, {0.33, 0.0});
    ASSERT_NE(face, nullptr);
    flat += face->verdict == TargetVerdict::kFlatFace;
  }
  EXPECT_EQ(flat, kScenes);
}

TEST_F(TargetDetectorTest, ChiSquareQuantileMatchesTables) {
  EXPECT_NEAR(ChiSquareQuantile(10, 3.09), 29.59, 0.3);   // chi^2_10(0.999)
  EXPECT_NEAR(ChiSquareQuantile(30, 3.09), 59.70, 0.4);   // chi^2_30(0.999)
  EXPECT_NEAR(ChiSquareQuantile(100, 1.645), 124.34, 0.3);  // chi^2_100(0.95)
}

TEST_F(TargetDetectorTest, TwoCylindersCloseTogetherAreTwoTargets) {
  PlanarScene scene;
  scene.cylinders.push_back({0.35, 0.035, 0.03});
  scene.cylinders.push_back({0.35, -0.035, 0.03});  // 10 mm gap between the surfaces
  for (int trial = 0; trial < 50; ++trial) {
    const StatusOr<Detection> d = detector_.DetectFit(Scan(scene, 0.005));
    ASSERT_TRUE(d.ok());
    int circles = 0;
    for (const SceneCylinder& c : scene.cylinders) {
      const Target* t = Nearest(*d, {c.center_x_m, c.center_y_m});
      ASSERT_NE(t, nullptr);
      EXPECT_EQ(t->shape, TargetShape::kCircle);
      EXPECT_LT((t->center_sensor_m - Eigen::Vector2d(c.center_x_m, c.center_y_m)).norm(), 0.006)
          << "trial " << trial;
      circles += t->shape == TargetShape::kCircle;
    }
    EXPECT_EQ(circles, 2);
  }
}

// 40 % of the far cylinder hidden behind the near one: no silhouette on the hidden side, so the
// centre is looser, and the fit says so through its uncertainty.
TEST_F(TargetDetectorTest, PartlyOccludedCylinderIsStillCentred) {
  PlanarScene scene, alone;
  scene.cylinders.push_back({0.25, 0.0, 0.02});
  scene.cylinders.push_back({0.45, 0.045, 0.04});
  alone.cylinders.push_back(scene.cylinders[1]);
  double sum2 = 0, sigma_occluded = 0, sigma_alone = 0;
  int circles = 0;
  const int kTrials = 200;
  const Eigen::Vector2d truth(0.45, 0.045);
  for (int trial = 0; trial < kTrials; ++trial) {
    const StatusOr<Detection> d = detector_.DetectFit(Scan(scene, 0.005));
    const StatusOr<Detection> a = detector_.DetectFit(Scan(alone, 0.005));
    ASSERT_TRUE(d.ok() && a.ok());
    const Target* t = Nearest(*d, truth);
    const Target* u = Nearest(*a, truth);
    ASSERT_NE(t, nullptr);
    ASSERT_NE(u, nullptr);
    // The occluder is not the target: the far cylinder's segment starts after it.
    EXPECT_GT(t->center_sensor_m.x(), 0.35);
    if (t->shape != TargetShape::kCircle || u->shape != TargetShape::kCircle) continue;
    ++circles;
    sum2 += (t->center_sensor_m - truth).squaredNorm();
    sigma_occluded += t->center_sigma_m;
    sigma_alone += u->center_sigma_m;
  }
  EXPECT_GE(circles, kTrials * 95 / 100);
  EXPECT_LT(std::sqrt(sum2 / circles), 0.012);
  EXPECT_GT(sigma_occluded, 1.5 * sigma_alone);
}

// The grab's pre-grasp pose in the twin: the forearm crosses the scan plane in front of the
// 15 mm target and hides a third of it (13 of 20 rays). The free fit of what is left scatters by
// centimetres in radius and over 10 mm in centre; with the radius known (the fused scans' from
// before the arm came in) the centre is back to a few millimetres, and its sigma says so.
TEST_F(TargetDetectorTest, AHalfHiddenThinCylinderIsCentredWithItsKnownRadius) {
  PlanarScene scene, alone;
  scene.cylinders.push_back({0.169, 0.037, 0.022});  // the forearm, nearer
  scene.cylinders.push_back({0.32, 0.12, 0.015});
  alone.cylinders.push_back(scene.cylinders[1]);
  const Eigen::Vector2d truth(0.32, 0.12);
  double free2 = 0, known2 = 0, chi2 = 0;
  int hidden = 0, refits = 0;
  const int kTrials = 200;
  for (int trial = 0; trial < kTrials; ++trial) {
    const LaserScan scan = Scan(scene, 0.005);
    const StatusOr<Detection> d = detector_.DetectFit(scan);
    const StatusOr<Detection> a = detector_.DetectFit(Scan(alone, 0.005));
    ASSERT_TRUE(d.ok() && a.ok());
    const Target* t = Nearest(*d, truth);
    const Target* u = Nearest(*a, truth);
    ASSERT_NE(t, nullptr);
    ASSERT_NE(u, nullptr);
    EXPECT_EQ(u->occluded_ends, 0);  // in plain view both ends are silhouettes
    if (t->occluded_ends == 0) continue;
    ++hidden;
    free2 += (t->center_sensor_m - truth).squaredNorm();
    const std::optional<Target> k = detector_.FitKnownRadius(scan, *t, 0.015, 0.002);
    if (!k) continue;
    ++refits;
    EXPECT_TRUE(k->radius_known);
    EXPECT_EQ(k->shape, TargetShape::kCircle);
    EXPECT_DOUBLE_EQ(k->radius_m, 0.015);
    const Eigen::Vector2d e = k->center_sensor_m - truth;
    known2 += e.squaredNorm();
    // Mahalanobis in the sensor frame (the reference mount has no yaw: the same axes).
    chi2 += e.dot(k->center_covariance_m2.ldlt().solve(e));
  }
  EXPECT_GE(hidden, kTrials * 95 / 100);
  EXPECT_GE(refits, hidden * 95 / 100);
  const double free_rms = std::sqrt(free2 / hidden), known_rms = std::sqrt(known2 / refits);
  EXPECT_GT(free_rms, 0.006);  // the failure this guards against is real
  EXPECT_LT(known_rms, 0.004);
  EXPECT_LT(known_rms, 0.5 * free_rms);
  // The covariance is honest: the mean squared Mahalanobis distance is about 2 (2 dof).
  EXPECT_LT(chi2 / refits, 4.0);
  EXPECT_GT(chi2 / refits, 0.5);
}

// A flat face seen past an occluder is no circle of a thin cylinder's radius: refused.
TEST_F(TargetDetectorTest, AKnownRadiusIsRefusedWhereTheRangesSayOtherwise) {
  PlanarScene scene;
  scene.cylinders.push_back({0.25, 0.0, 0.02});        // nearer, hides the face's left end
  scene.boxes.push_back({0.40, -0.04, 0.02, 0.10, 0.0});  // a 100 mm face, 60 mm of it seen
  int refused = 0, seen = 0;
  for (int trial = 0; trial < 50; ++trial) {
    const LaserScan scan = Scan(scene, 0.005);
    const StatusOr<Detection> d = detector_.DetectFit(scan);
    ASSERT_TRUE(d.ok());
    const Target* face = Nearest(*d, {0.39, -0.04});
    ASSERT_NE(face, nullptr);
    if (face->occluded_ends == 0) continue;
    ++seen;
    if (!detector_.FitKnownRadius(scan, *face, 0.015, 0.002)) ++refused;
  }
  EXPECT_GE(seen, 40);
  EXPECT_GE(refused, seen * 95 / 100);
}

TEST_F(TargetDetectorTest, FlatFacesAreLinesNotTargets) {
  PlanarScene scene;
  scene.boxes.push_back({0.40, 0.0, 0.10, 0.20, 0.0});  // a 0.2 m face towards the LIDAR
  scene.walls.push_back({2.0, -3.0, 2.0, 3.0});
  const StatusOr<Detection> d = detector_.DetectFit(Scan(scene, 0.01));
  ASSERT_TRUE(d.ok());
  const Target* face = Nearest(*d, {0.35, 0.0});
  ASSERT_NE(face, nullptr);
  EXPECT_EQ(face->shape, TargetShape::kLine);
  EXPECT_EQ(face->verdict, TargetVerdict::kFlatFace);
  EXPECT_NEAR(face->width_m, 0.20, 0.02);
  EXPECT_NE(VerdictMessage(*face).find("flat face"), std::string::npos);
  EXPECT_EQ(d->chosen(), nullptr);
  const Target* wall = Nearest(*d, {2.0, 0.0});
  ASSERT_NE(wall, nullptr);
  EXPECT_EQ(wall->shape, TargetShape::kLine);
}

TEST_F(TargetDetectorTest, RejectionsSayWhy) {
  const auto jaws = model_.JawOpeningRange();
  PlanarScene wide, far, tiny;
  wide.cylinders.push_back({0.35, 0.0, 0.5 * jaws[1] + 0.01});
  far.cylinders.push_back({0.90, 0.0, 0.03});
  tiny.cylinders.push_back({1.5, 0.0, 0.004});
  const StatusOr<Detection> dw = detector_.DetectFit(Scan(wide, 0.0));
  ASSERT_TRUE(dw.ok());
  ASSERT_EQ(dw->targets.size(), 1u);
  EXPECT_EQ(dw->targets[0].verdict, TargetVerdict::kTooWide);
  EXPECT_NE(VerdictMessage(dw->targets[0]).find("the jaws open to 0.117 m"), std::string::npos)
      << VerdictMessage(dw->targets[0]);
  const StatusOr<Detection> df = detector_.DetectFit(Scan(far, 0.0));
  ASSERT_TRUE(df.ok());
  ASSERT_EQ(df->targets.size(), 1u);
  EXPECT_EQ(df->targets[0].verdict, TargetVerdict::kOutOfReach) << VerdictMessage(df->targets[0]);
  EXPECT_NEAR(df->targets[0].verdict_value, 0.80, 0.002);
  const StatusOr<Detection> dt = detector_.DetectFit(Scan(tiny, 0.0));
  ASSERT_TRUE(dt.ok());
  ASSERT_EQ(dt->targets.size(), 1u);
  EXPECT_EQ(dt->targets[0].verdict, TargetVerdict::kTooFewPoints);
  EXPECT_NE(VerdictMessage(dt->targets[0]).find("a target needs 5"), std::string::npos);
  for (const auto* d : {&dw, &df, &dt}) EXPECT_EQ((*d)->chosen(), nullptr);
}

TEST_F(TargetDetectorTest, ChoosesTheNearestGraspableTarget) {
  PlanarScene scene;
  scene.cylinders.push_back({0.22, 0.12, 0.07});    // nearest, too wide for the jaws
  scene.cylinders.push_back({0.38, -0.10, 0.025});  // graspable
  scene.cylinders.push_back({0.30, 0.00, 0.03});    // graspable and nearer: the one
  const StatusOr<Detection> d = detector_.DetectFit(Scan(scene, 0.005));
  ASSERT_TRUE(d.ok());
  ASSERT_NE(d->chosen(), nullptr);
  EXPECT_LT((d->chosen()->center_sensor_m - Eigen::Vector2d(0.30, 0.0)).norm(), 0.006);
  const Target* wide = Nearest(*d, {0.22, 0.12});
  EXPECT_EQ(wide->verdict, TargetVerdict::kTooWide);
}

TEST_F(TargetDetectorTest, MountTransformRotatesAndTranslates) {
  ArmModel turned = model_;
  turned.lidar_mount = {0.05, -0.02, 0.25, kPi / 2};  // LIDAR x points along the arm's +y
  const TargetDetector detector(turned);
  PlanarScene scene;
  scene.cylinders.push_back({0.30, 0.0, 0.03});
  const StatusOr<Detection> d = detector.DetectFit(Scan(scene, 0.0));
  ASSERT_TRUE(d.ok());
  ASSERT_EQ(d->targets.size(), 1u);
  const Target& t = d->targets[0];
  EXPECT_NEAR(t.center_arm_m.x(), 0.05 - t.center_sensor_m.y(), 1e-12);
  EXPECT_NEAR(t.center_arm_m.y(), -0.02 + t.center_sensor_m.x(), 1e-12);
  EXPECT_NEAR(t.reach_m, std::hypot(0.05, 0.28), 0.002);
}

TEST_F(TargetDetectorTest, SeedMethodFindsTheNearestObjectAndItsWidth) {
  PlanarScene scene;
  scene.cylinders.push_back({0.30, 0.0, 0.03});
  scene.cylinders.push_back({0.40, 0.15, 0.03});
  const StatusOr<Detection> d = detector_.DetectSeed(Scan(scene, 0.0));
  ASSERT_TRUE(d.ok());
  ASSERT_EQ(d->targets.size(), 1u);
  const Target& t = d->targets[0];
  EXPECT_EQ(t.shape, TargetShape::kEdges);
  EXPECT_EQ(d->method, DetectionMethod::kSeed);
  // The extremes are the silhouette points: width close to the diameter, centre short of the
  // axis by about r (the midpoint of the extremes lies near the chord of the visible arc).
  EXPECT_NEAR(t.width_m, 0.06, 0.006);
  EXPECT_LT(std::abs(t.center_sensor_m.y()), 0.002);
  EXPECT_LT(t.center_sensor_m.x(), 0.30 - 0.01);
  EXPECT_GT(t.center_sensor_m.x(), 0.27);
  EXPECT_TRUE(t.graspable()) << VerdictMessage(t);
  // Behind the arm's reach, the seed ignores it.
  PlanarScene far;
  far.cylinders.push_back({2.0, 0.0, 0.03});
  const StatusOr<Detection> none = detector_.DetectSeed(Scan(far, 0.0));
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->targets.empty());
}

TEST_F(TargetDetectorTest, MalformedScansAreInvalidArgumentWithAMessage) {
  PlanarScene scene;
  scene.cylinders.push_back({0.30, 0.0, 0.03});
  const LaserScan good = Scan(scene, 0.0);
  struct Case {
    const char* name;
    LaserScan scan;
    const char* message;
  };
  std::vector<Case> cases;
  LaserScan s = good;
  s.ranges_m.clear();
  cases.push_back({"empty", s, "expected at least 1 ray, got 0"});
  s = good;
  s.ranges_m.pop_back();  // angle_max_rad still says 1081 rays
  cases.push_back({"wrong length", s, "expected 1081 rays"});
  s = good;
  for (double& r : s.ranges_m) r = std::numeric_limits<double>::quiet_NaN();
  cases.push_back({"all NaN", s, "expected at least 1 valid ray"});
  s = good;
  for (double& r : s.ranges_m) r = 100.0;  // all beyond range_max_m
  cases.push_back({"all out of range", s, "got 0 of 1081"});
  s = good;
  s.ranges_m[540] = -0.3;
  cases.push_back({"negative", s, "ranges_m[540]: expected >= 0 m or NaN, got -0.3"});
  s = good;
  s.ranges_m[10] = -std::numeric_limits<double>::infinity();
  cases.push_back({"-inf", s, "ranges_m[10]: expected >= 0 m or NaN"});
  s = good;
  s.ray_status.assign(s.ranges_m.size(), RayStatus::kNoObject);
  s.ray_status[540] = RayStatus::kValid;
  s.ranges_m[540] = std::numeric_limits<double>::quiet_NaN();
  cases.push_back(
      {"NaN marked valid", s, "ranges_m[540]: expected a range for a ray marked valid"});
  s = good;
  s.ray_status.resize(3);
  cases.push_back({"status length", s, "ray_status: expected 0 or 1081 entries, got 3"});
  s = good;
  s.angle_increment_rad = std::numeric_limits<double>::quiet_NaN();
  cases.push_back({"NaN increment", s, "angle_increment_rad: expected a finite value > 0"});
  s = good;
  s.angle_max_rad = std::numeric_limits<double>::quiet_NaN();
  s.angle_increment_rad = 0.01;  // 1081 rays x 0.01 rad > 2 pi
  cases.push_back({"span", s, "expected rays spanning <= 2 pi"});
  s = good;
  s.range_max_m = 0;
  cases.push_back({"limits", s, "expected 0 <= range_min_m < range_max_m"});
  for (const Case& c : cases) {
    for (DetectionMethod m : {DetectionMethod::kFit, DetectionMethod::kSeed}) {
      const StatusOr<Detection> d = detector_.Detect(c.scan, m);
      ASSERT_FALSE(d.ok()) << c.name;
      EXPECT_EQ(d.status().code(), StatusCode::kInvalidArgument) << c.name;
      EXPECT_NE(d.status().message().find(c.message), std::string::npos)
          << c.name << ": " << d.status().message();
    }
  }
  // A NaN alone is an invalid ray, not an error (the JSON scan format).
  s = good;
  s.ranges_m[0] = std::numeric_limits<double>::quiet_NaN();
  s.angle_max_rad = std::numeric_limits<double>::quiet_NaN();  // derived from the count
  EXPECT_TRUE(detector_.DetectFit(s).ok());
}

}  // namespace
}  // namespace armplan::perception
