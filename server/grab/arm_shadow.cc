#include "server/grab/arm_shadow.h"

#include <algorithm>
#include <cmath>

namespace armplan::grab {
namespace {

// xy_m (arm base frame) in the LIDAR frame's plane coordinates.
Eigen::Vector2d InLidarFrame(const Eigen::Vector2d& xy_m, const ArmModel& model) {
  const Eigen::Vector2d d = xy_m - Eigen::Vector2d(model.lidar_mount.x_m, model.lidar_mount.y_m);
  const double c = std::cos(model.lidar_mount.yaw_rad), s = std::sin(model.lidar_mount.yaw_rad);
  return {c * d.x() + s * d.y(), -s * d.x() + c * d.y()};
}

}  // namespace

std::vector<ShadowSector> ArmShadow(
    const std::array<collision::Capsule, collision::kNumLinkCapsules>& capsules,
    const ArmModel& model) {
  const double z0 = model.lidar_mount.z_m;
  std::vector<ShadowSector> raw;
  constexpr int kSamples = 64;  // along each axis: < 5 mm apart on the 0.22 m upper arm
  raw.reserve(capsules.size() * (kSamples + 1));
  for (const collision::Capsule& c : capsules) {
    for (int k = 0; k <= kSamples; ++k) {
      const Eigen::Vector3d p = c.a_m + (c.b_m - c.a_m) * (static_cast<double>(k) / kSamples);
      const double dz = p.z() - z0;
      if (std::abs(dz) >= c.radius_m) continue;
      const double rho = std::sqrt(c.radius_m * c.radius_m - dz * dz);
      const Eigen::Vector2d q = InLidarFrame(p.head<2>(), model);
      const double d = q.norm();
      if (d <= rho) continue;  // around the LIDAR's own head: not a sector
      const double bearing = std::atan2(q.y(), q.x()), half = std::asin(rho / d);
      raw.push_back({bearing - half, bearing + half, d - rho});
    }
  }
  std::sort(raw.begin(), raw.end(), [](const ShadowSector& a, const ShadowSector& b) {
    return a.bearing_min_rad < b.bearing_min_rad;
  });
  std::vector<ShadowSector> merged;
  merged.reserve(raw.size());
  for (const ShadowSector& s : raw) {
    if (!merged.empty() && s.bearing_min_rad <= merged.back().bearing_max_rad) {
      merged.back().bearing_max_rad = std::max(merged.back().bearing_max_rad, s.bearing_max_rad);
      merged.back().range_m = std::min(merged.back().range_m, s.range_m);
    } else {
      merged.push_back(s);
    }
  }
  return merged;
}

bool InShadow(const std::vector<ShadowSector>& sectors, const Eigen::Vector2d& xy_m,
              double radius_m, const ArmModel& model) {
  const Eigen::Vector2d q = InLidarFrame(xy_m, model);
  const double d = q.norm();
  if (d <= radius_m) return false;
  const double bearing = std::atan2(q.y(), q.x()), half = std::asin(radius_m / d);
  return std::any_of(sectors.begin(), sectors.end(), [&](const ShadowSector& s) {
    return bearing - half >= s.bearing_min_rad && bearing + half <= s.bearing_max_rad &&
           d - radius_m >= s.range_m;
  });
}

}  // namespace armplan::grab
