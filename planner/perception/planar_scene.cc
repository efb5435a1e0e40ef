// Ray casts from the LIDAR origin against circles and segments.
#include "planner/perception/planar_scene.h"

#include <cmath>
#include <limits>

namespace armplan::perception {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Ray o = 0, direction (dx, dy) (unit) against the segment a-b: the hit distance or +inf.
double RaySegment(double dx, double dy, double ax, double ay, double bx, double by) {
  const double ex = bx - ax, ey = by - ay;
  const double denom = dx * ey - dy * ex;  // cross(d, e)
  if (std::abs(denom) < 1e-15) return kInf;
  const double t = (ax * ey - ay * ex) / denom;  // cross(a, e) / cross(d, e)
  const double u = (ax * dy - ay * dx) / denom;  // cross(a, d) / cross(d, e)
  if (t <= 0 || u < 0 || u > 1) return kInf;
  return t;
}

}  // namespace

double PlanarScene::CastRay(double angle_rad) const {
  const double dx = std::cos(angle_rad), dy = std::sin(angle_rad);
  double best = kInf;
  for (const SceneCylinder& c : cylinders) {
    // |t d - c|^2 = R^2  ->  t^2 - 2 t (d.c) + |c|^2 - R^2 = 0; the nearer root in front.
    const double b = dx * c.center_x_m + dy * c.center_y_m;
    const double cc =
        c.center_x_m * c.center_x_m + c.center_y_m * c.center_y_m - c.radius_m * c.radius_m;
    const double disc = b * b - cc;
    if (disc < 0) continue;
    const double s = std::sqrt(disc);
    const double t = (b - s > 0) ? b - s : b + s;
    if (t > 0 && t < best) best = t;
  }
  for (const SceneBox& box : boxes) {
    const double c = std::cos(box.yaw_rad), s = std::sin(box.yaw_rad);
    const double hx = 0.5 * box.size_x_m, hy = 0.5 * box.size_y_m;
    double px[4], py[4];
    const double corners[4][2] = {{hx, hy}, {-hx, hy}, {-hx, -hy}, {hx, -hy}};
    for (int k = 0; k < 4; ++k) {
      px[k] = box.center_x_m + c * corners[k][0] - s * corners[k][1];
      py[k] = box.center_y_m + s * corners[k][0] + c * corners[k][1];
    }
    for (int k = 0; k < 4; ++k) {
      const int j = (k + 1) % 4;
      const double t = RaySegment(dx, dy, px[k], py[k], px[j], py[j]);
      if (t < best) best = t;
    }
  }
  for (const SceneWall& w : walls) {
    const double t = RaySegment(dx, dy, w.x1_m, w.y1_m, w.x2_m, w.y2_m);
    if (t < best) best = t;
  }
  return best;
}

}  // namespace armplan::perception
