// The seed's detector exactly as described in §3.3, kept as the reference method.
//
// Steps (seed §3.3): keep the front 180 degrees; ignore ranges outside the arm's reach; smooth the
// distance array with a moving average; take the nearest point; walk to its neighbours until the
// range jumps by more than a limit (the extremes); centre = midpoint of the extremes; width = the
// vector between the extremes projected across the line of sight. The seed does not say how
// ignored rays enter the filter: here the average runs over the kept rays inside the window.
#include <cmath>
#include <limits>

#include "planner/perception/target_detector.h"

namespace armplan::perception {

StatusOr<Detection> TargetDetector::DetectSeed(const LaserScan& scan) const {
  if (Status s = ValidateLaserScan(scan); !s.ok()) return s;
  const std::size_t n = scan.ranges_m.size();
  const DetectorOptions& o = options_;
  const double nan = std::numeric_limits<double>::quiet_NaN();

  // Gate: front arc and the arm's reach.
  std::vector<double> gated(n, nan);
  for (std::size_t i = 0; i < n; ++i) {
    if (std::abs(RayAngle(scan, i)) > 0.5 * o.seed_field_of_view_rad) continue;
    if (ClassifyRay(scan, i) != RayStatus::kValid) continue;
    const double r = scan.ranges_m[i];
    if (r < seed_min_range_m_ || r > seed_max_range_m_) continue;
    gated[i] = r;
  }
  // Moving average over the window's kept rays.
  const long half = std::max(o.seed_moving_average_rays, 1) / 2;
  std::vector<double> filtered(n, nan);
  for (std::size_t i = 0; i < n; ++i) {
    if (std::isnan(gated[i])) continue;
    double sum = 0;
    int count = 0;
    for (long j = static_cast<long>(i) - half; j <= static_cast<long>(i) + half; ++j) {
      if (j < 0 || j >= static_cast<long>(n) || std::isnan(gated[static_cast<std::size_t>(j)])) {
        continue;
      }
      sum += gated[static_cast<std::size_t>(j)];
      ++count;
    }
    filtered[i] = sum / count;
  }
  Detection out;
  out.method = DetectionMethod::kSeed;
  std::size_t nearest = n;
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isnan(filtered[i]) && (nearest == n || filtered[i] < filtered[nearest])) nearest = i;
  }
  if (nearest == n) return out;  // nothing within reach in front

  // Neighbour-jump edges.
  std::size_t first = nearest, last = nearest;
  while (first > 0 && !std::isnan(filtered[first - 1]) &&
         std::abs(filtered[first - 1] - filtered[first]) <= o.seed_edge_jump_m) {
    --first;
  }
  while (last + 1 < n && !std::isnan(filtered[last + 1]) &&
         std::abs(filtered[last + 1] - filtered[last]) <= o.seed_edge_jump_m) {
    ++last;
  }
  auto point = [&](std::size_t i) {
    const double a = RayAngle(scan, i);
    return Eigen::Vector2d(filtered[i] * std::cos(a), filtered[i] * std::sin(a));
  };
  const Eigen::Vector2d p_first = point(first), p_last = point(last);
  Target t;
  t.shape = TargetShape::kEdges;
  t.first_ray = first;
  t.last_ray = last;
  t.num_points = last - first + 1;
  t.center_sensor_m = 0.5 * (p_first + p_last);
  // Width: the extremes' separation across the line of sight (vector projection).
  const Eigen::Vector2d sight = t.center_sensor_m.normalized();
  const Eigen::Vector2d across(-sight.y(), sight.x());
  t.width_m = std::abs((p_last - p_first).dot(across));
  t.radius_m = 0.5 * t.width_m;
  if (t.num_points < 2) {
    t.center_arm_m = SensorToArm(t.center_sensor_m);
    t.range_m = t.center_sensor_m.norm();
    t.reach_m = t.center_arm_m.norm();
    t.verdict = TargetVerdict::kTooFewPoints;
    t.verdict_value = static_cast<double>(t.num_points);
    t.verdict_limit = 2;
  } else {
    Judge(&t);
  }
  out.targets.push_back(t);
  ChooseNearest(&out);
  return out;
}

}  // namespace armplan::perception
