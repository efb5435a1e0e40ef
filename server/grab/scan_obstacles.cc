#include "server/grab/scan_obstacles.h"

#include <algorithm>
#include <cmath>

namespace armplan::grab {

collision::BoxObstacle FaceBox(const perception::Target& face, const Eigen::Vector2d& lidar_xy_m,
                               const ScanObstacleOptions& o) {
  const Eigen::Vector2d a = face.face_ends_arm_m[0], b = face.face_ends_arm_m[1];
  const double length_m = (b - a).norm();
  const Eigen::Vector2d along = length_m > 1e-9 ? Eigen::Vector2d((b - a) / length_m)
                                                : Eigen::Vector2d::UnitX();
  const Eigen::Vector2d mid = 0.5 * (a + b);
  Eigen::Vector2d away(-along.y(), along.x());  // the face's normal, turned away from the LIDAR
  if (away.dot(mid - lidar_xy_m) < 0) away = -away;
  const double front_m = o.padding_sigmas * std::max(o.range_sigma_m, face.fit_rms_m);
  const double end_m = face.face_end_gap_m + o.padding_sigmas * o.range_sigma_m;
  const double depth_m = std::clamp(length_m, o.min_depth_m, o.max_depth_m);
  collision::BoxObstacle box;
  box.name = "face";
  const Eigen::Vector2d c = mid + away * (0.5 * (depth_m - front_m));
  box.center_m = Eigen::Vector3d(c.x(), c.y(), 0.5 * (o.z_min_m + o.z_max_m));
  box.size_m = Eigen::Vector3d(length_m + 2 * end_m, depth_m + front_m, o.z_max_m - o.z_min_m);
  box.yaw_rad = std::atan2(along.y(), along.x());
  return box;
}

collision::CylinderObstacle CircleCylinder(const perception::Target& circle,
                                           const ScanObstacleOptions& o) {
  collision::CylinderObstacle c;
  c.name = "cylinder";
  c.x_m = circle.center_arm_m.x();
  c.y_m = circle.center_arm_m.y();
  c.z_min_m = o.z_min_m;
  c.z_max_m = o.z_max_m;
  c.radius_m =
      circle.radius_m + std::min(o.max_padding_m, o.padding_sigmas * circle.center_sigma_m);
  return c;
}

}  // namespace armplan::grab
