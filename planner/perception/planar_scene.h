// A planar scene of upright cylinders, boxes and walls in the LIDAR frame, and exact ray casts
// against it: the ground truth behind the emulator's default range source and the synthetic scans
// of the perception tests and benchmark.
//
//   PlanarScene scene;
//   scene.cylinders.push_back({.center_x_m = 0.3, .center_y_m = 0.0, .radius_m = 0.03});
//   double r = scene.CastRay(0.0);   // +inf when the ray hits nothing
#pragma once

#include <vector>

namespace armplan::perception {

struct SceneCylinder {
  double center_x_m = 0, center_y_m = 0;  //!< Axis position in the LIDAR frame [m].
  double radius_m = 0;                    //!< [m], > 0.
};
struct SceneBox {
  double center_x_m = 0, center_y_m = 0;  //!< [m].
  double size_x_m = 0, size_y_m = 0;      //!< Side lengths along the box's own axes [m].
  double yaw_rad = 0;                     //!< Box x axis from the LIDAR's +x, CCW [rad].
};
struct SceneWall {
  double x1_m = 0, y1_m = 0, x2_m = 0, y2_m = 0;  //!< A segment from (x1, y1) to (x2, y2) [m].
};

struct PlanarScene {
  std::vector<SceneCylinder> cylinders;
  std::vector<SceneBox> boxes;
  std::vector<SceneWall> walls;

  //! Distance from the LIDAR origin along the ray at angle_rad to the first surface [m], or +inf.
  double CastRay(double angle_rad) const;
};

}  // namespace armplan::perception
