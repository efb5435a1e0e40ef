// The held tube's section (planner/calibration/tube_section.h) against a ray-cast of the tilted
// 3-D cylinder: the ellipse's ranges and silhouette are the cylinder's, its fit finds the axis'
// crossing from noisy scans without bias, and a circle of the tube's radius (what the fit was
// before) does not.
#include "planner/calibration/tube_section.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <optional>
#include <random>

#include "tests/planner/test_model.h"

namespace armplan {
namespace {

using calibration::FitTubeSection;
using calibration::SectionRange;
using calibration::SectionSilhouette;
using calibration::TubeArc;
using calibration::TubeSection;

// A circular cylinder of radius r through (center, 0), its axis tilt_rad from the vertical
// towards heading_rad, cut by rays in the plane z = 0 from the origin.
struct Cylinder {
  Eigen::Vector2d center_m;
  double radius_m, tilt_rad, heading_rad;

  Eigen::Vector3d Axis() const {
    return {std::sin(tilt_rad) * std::cos(heading_rad), std::sin(tilt_rad) * std::sin(heading_rad),
            std::cos(tilt_rad)};
  }
  // Distance along the ray to the cylinder's surface, or nullopt: |(p - c) x w| = r.
  std::optional<double> Cast(double angle_rad) const {
    const Eigen::Vector3d w = Axis();
    const Eigen::Vector3d m(-center_m.x(), -center_m.y(), 0);
    const Eigen::Vector3d d(std::cos(angle_rad), std::sin(angle_rad), 0);
    const Eigen::Vector3d v = m - m.dot(w) * w, u = d - d.dot(w) * w;
    const double a = u.squaredNorm(), b = 2 * u.dot(v), c = v.squaredNorm() - radius_m * radius_m;
    const double disc = b * b - 4 * a * c;
    if (disc < 0) return std::nullopt;
    const double t = (-b - std::sqrt(disc)) / (2 * a);
    if (t <= 0) return std::nullopt;
    return t;
  }
  TubeSection Section() const {
    TubeSection t;
    t.center_m = center_m;
    t.radius_m = radius_m;
    t.cos_tilt = std::cos(tilt_rad);
    t.heading_rad = heading_rad;
    return t;
  }
};

// One scan of the cylinder: UTM-30LX spacing (0.25 deg), the first ray at phase_rad past a
// multiple of the spacing, additive Gaussian range noise.
TubeArc Scan(const Cylinder& cyl, double phase_rad, double noise_m, std::mt19937* rng) {
  constexpr double kInc = 0.25 * std::numbers::pi / 180;
  const double bearing = std::atan2(cyl.center_m.y(), cyl.center_m.x());
  std::normal_distribution<double> noise(0, noise_m);
  TubeArc arc;
  arc.angle_increment_rad = kInc;
  double a = std::floor((bearing - 0.2) / kInc) * kInc + phase_rad;
  bool started = false;
  for (; a < bearing + 0.2; a += kInc) {
    const std::optional<double> r = cyl.Cast(a);
    if (!r) {
      if (started) break;
      continue;
    }
    if (!started) arc.first_angle_rad = a;
    started = true;
    arc.ranges_m.push_back(*r + (noise_m > 0 ? noise(*rng) : 0.0));
  }
  return arc;
}

TEST(TubeSection, RangesAreTheTiltedCylindersRayCast) {
  for (const double tilt : {0.0, 0.3, -0.56, 0.7}) {
    for (const double heading : {0.0, 0.8, 2.0}) {
      const Cylinder cyl{{0.31, -0.12}, 0.015, tilt, heading};
      const TubeSection t = cyl.Section();
      const double bearing = std::atan2(cyl.center_m.y(), cyl.center_m.x());
      int hits = 0;
      for (double a = bearing - 0.1; a < bearing + 0.1; a += 1e-3) {
        const std::optional<double> cast = cyl.Cast(a), range = SectionRange(t, a);
        ASSERT_EQ(cast.has_value(), range.has_value()) << "tilt " << tilt << " angle " << a;
        if (!cast) continue;
        ++hits;
        EXPECT_NEAR(*range, *cast, 1e-9) << "tilt " << tilt << " heading " << heading;
      }
      EXPECT_GT(hits, 50);
    }
  }
}

TEST(TubeSection, SilhouetteRaysTouchTheCylinder) {
  const Cylinder cyl{{0.25, 0.2}, 0.015, 0.56, 2.25};  // the long axis across the line of sight
  const auto sil = SectionSilhouette(cyl.Section());
  ASSERT_TRUE(sil.has_value());
  EXPECT_TRUE(cyl.Cast(sil->first + 1e-6).has_value());
  EXPECT_FALSE(cyl.Cast(sil->first - 1e-6).has_value());
  EXPECT_TRUE(cyl.Cast(sil->second - 1e-6).has_value());
  EXPECT_FALSE(cyl.Cast(sil->second + 1e-6).has_value());
  // Wider than the upright tube's silhouette: the long axis is partly across the line of sight.
  const double upright = 2 * std::asin(0.015 / cyl.center_m.norm());
  EXPECT_GT(sil->second - sil->first, upright * 1.05);
}

constexpr double kNoiseM = 0.005;  // the twin's range noise (config/scenes/sim_default.yaml)

// The mean fitted centre over many noisy scans (random ray phase) minus the truth [m].
Eigen::Vector2d MeanFitError(const Cylinder& cyl, const TubeSection& model, int scans,
                             int* fitted) {
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> phase(0, 0.25 * std::numbers::pi / 180);
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  *fitted = 0;
  for (int k = 0; k < scans; ++k) {
    TubeSection start = model;
    start.center_m = cyl.center_m + Eigen::Vector2d(0.004, -0.003);  // the circle fit's guess
    const std::optional<Eigen::Vector2d> c = FitTubeSection(start, Scan(cyl, phase(rng), kNoiseM, &rng));
    if (!c) continue;
    ++*fitted;
    sum += *c - cyl.center_m;
  }
  return *fitted > 0 ? Eigen::Vector2d(sum / static_cast<double>(*fitted)) : Eigen::Vector2d::Constant(1.0);
}

TEST(TubeSection, FitFindsTheAxisCrossingWithoutBias) {
  // The long axis along the line of sight: a circle of radius r sits (a - r) short of the axis.
  const Eigen::Vector2d center(0.28, 0.10);
  const double along = std::atan2(center.y(), center.x());
  for (const double tilt : {0.0, 0.35, -0.56}) {
    const Cylinder cyl{center, 0.015, tilt, along};
    int fitted = 0;
    const Eigen::Vector2d err = MeanFitError(cyl, cyl.Section(), 400, &fitted);
    EXPECT_GT(fitted, 380) << "tilt " << tilt;
    EXPECT_LT(err.norm(), 3e-4) << "tilt " << tilt << ": mean error (" << err.transpose() << ")";
  }
}

TEST(TubeSection, CircleOfTheRadiusIsBiasedOnATiltedTube) {
  const Eigen::Vector2d center(0.28, 0.10);
  const Cylinder cyl{center, 0.015, -0.56, std::atan2(center.y(), center.x())};
  TubeSection circle = cyl.Section();
  circle.cos_tilt = 1;
  int fitted = 0;
  const Eigen::Vector2d err = MeanFitError(cyl, circle, 400, &fitted);
  ASSERT_GT(fitted, 200);
  // Toward the LIDAR by about a - r = r (1 / cos 0.56 - 1) = 2.7 mm.
  EXPECT_LT(err.dot(center.normalized()), -0.0015) << err.transpose();
}

TEST(TubeSection, FitAcrossTheLineOfSight) {
  // The long axis across the line of sight: the silhouette is wider, the ranges barely change.
  const Eigen::Vector2d center(0.22, -0.18);
  const double across = std::atan2(center.y(), center.x()) + 0.5 * std::numbers::pi;
  const Cylinder cyl{center, 0.015, 0.5, across};
  int fitted = 0;
  const Eigen::Vector2d err = MeanFitError(cyl, cyl.Section(), 400, &fitted);
  EXPECT_GT(fitted, 380);
  EXPECT_LT(err.norm(), 3e-4) << err.transpose();
}

TEST(TubeSection, HeldTubeSectionFromTheJoints) {
  ArmModel m = testing::ReferenceModel();
  m.lidar_mount.yaw_rad = 0.05;
  const double level = 0.5 * std::numbers::pi;
  const calibration::TubeSection upright =
      calibration::HeldTubeSection(m, {0.3, 0.4, level - 0.4, 0}, 0.0, 0.015, {0.2, 0.1});
  EXPECT_NEAR(upright.cos_tilt, 1.0, 1e-12);
  EXPECT_NEAR(upright.heading_rad, 0.25, 1e-12);
  EXPECT_NEAR(upright.semi_major_m(), 0.015, 1e-12);
  const calibration::TubeSection tilted =
      calibration::HeldTubeSection(m, {0.3, 0.4, level - 0.4 + 0.5, 0}, 0.06, 0.015, {0.2, 0.1});
  EXPECT_NEAR(tilted.cos_tilt, std::cos(0.56), 1e-12);
  EXPECT_EQ(tilted.center_m, Eigen::Vector2d(0.2, 0.1));
}

TEST(TubeSection, RefusesAnArcWithTooFewRays) {
  const Cylinder cyl{{0.3, 0.0}, 0.015, 0.3, 0.0};
  TubeArc arc;
  arc.angle_increment_rad = 0.25 * std::numbers::pi / 180;
  arc.first_angle_rad = -arc.angle_increment_rad;
  arc.ranges_m = {0.286, 0.285};
  EXPECT_FALSE(FitTubeSection(cyl.Section(), arc).has_value());
}

}  // namespace
}  // namespace armplan
