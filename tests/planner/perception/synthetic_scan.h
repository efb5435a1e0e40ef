// Seeded synthetic UTM-30LX scans of a PlanarScene: Gaussian range noise, 1 mm quantisation like
// the sensor, NaN (no object) where a ray hits nothing. Shared by the tests and the benchmark.
#pragma once

#include <cmath>
#include <numbers>
#include <random>

#include "planner/perception/laser_scan.h"
#include "planner/perception/planar_scene.h"

namespace armplan::perception::testing {

struct SyntheticScanOptions {
  double sigma_m = 0.01;  //!< Range noise [m].
  double bias_m = 0;      //!< Range bias [m].
  std::size_t num_rays = 1081;
  double angle_min_rad = -0.75 * std::numbers::pi;
  double angle_increment_rad = 2 * std::numbers::pi / 1440;
  double range_min_m = 0.023, range_max_m = 30.0;
};

inline LaserScan SyntheticScan(const PlanarScene& scene, const SyntheticScanOptions& o,
                               std::mt19937_64& rng) {
  LaserScan scan;
  scan.angle_min_rad = o.angle_min_rad;
  scan.angle_increment_rad = o.angle_increment_rad;
  scan.angle_max_rad = o.angle_min_rad + (o.num_rays - 1) * o.angle_increment_rad;
  scan.range_min_m = o.range_min_m;
  scan.range_max_m = o.range_max_m;
  scan.scan_time_s = 0.025;
  scan.time_increment_s = 0.025 / 1440;
  scan.ranges_m.resize(o.num_rays);
  std::normal_distribution<double> gauss(0.0, 1.0);
  for (std::size_t i = 0; i < o.num_rays; ++i) {
    const double truth = scene.CastRay(RayAngle(scan, i));
    if (!std::isfinite(truth) || truth > o.range_max_m) {
      scan.ranges_m[i] = std::numeric_limits<double>::quiet_NaN();
      continue;
    }
    const double r = std::round((truth + o.bias_m + o.sigma_m * gauss(rng)) * 1000.0) / 1000.0;
    scan.ranges_m[i] = r < o.range_min_m ? std::numeric_limits<double>::quiet_NaN() : r;
  }
  return scan;
}

//! A cylinder of radius 20-60 mm whose centre is 0.15-0.5 m from the LIDAR within +-40 degrees
//! of the front: the benchmark's target set (docs/PERFORMANCE.md).
inline SceneCylinder RandomCylinder(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> radius(0.02, 0.06), range(0.15, 0.5),
      bearing(-40 * std::numbers::pi / 180, 40 * std::numbers::pi / 180);
  const double r = radius(rng), d = std::max(range(rng), r + 0.05), a = bearing(rng);
  return {d * std::cos(a), d * std::sin(a), r};
}

}  // namespace armplan::perception::testing
