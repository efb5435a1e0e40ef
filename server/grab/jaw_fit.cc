// CheckJawFit: the too-wide and too-tight refusals of a grab (docs/GRAB.md).
#include "server/grab/jaw_fit.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "common/str_format.h"

namespace armplan::grab {

double SilhouetteRadius(double range_m, std::size_t rays_spanned, double increment_rad) {
  if (rays_spanned == 0 || !(range_m > 0) || !(increment_rad > 0)) return 0;
  const double half_rad = 0.5 * static_cast<double>(rays_spanned) * increment_rad;
  return range_m * std::sin(std::min(half_rad, 0.5 * std::numbers::pi));
}

double OneEdgeRadius(const std::vector<ArcRay>& rays, double free_edge_rad, int toward,
                     double increment_rad) {
  if (rays.size() < 6 || !(increment_rad > 0) || (toward != 1 && toward != -1)) return 0;
  double span_rad = 0;
  for (const ArcRay& r : rays) span_rad = std::max(span_rad, std::abs(r.angle_rad - free_edge_rad));
  const double dir = static_cast<double>(toward);
  double best_sse = std::numeric_limits<double>::infinity(), best_r = 0;
  for (double theta = std::max(0.5 * span_rad, increment_rad); theta < 1.2;
       theta += 0.25 * increment_rad) {
    const double b0 = free_edge_rad + dir * (theta - 0.5 * increment_rad);
    const double s_theta = std::sin(theta);
    double sgg = 0, srg = 0, srr = 0;
    bool inside = true;
    for (const ArcRay& r : rays) {
      const double a = r.angle_rad - b0;
      if (std::abs(a) > theta) {
        inside = false;
        break;
      }
      const double g =
          std::cos(a) - std::sqrt(std::max(0.0, s_theta * s_theta - std::sin(a) * std::sin(a)));
      sgg += g * g;
      srg += r.range_m * g;
      srr += r.range_m * r.range_m;
    }
    if (!inside || !(sgg > 0)) continue;
    const double d_m = srg / sgg;
    const double sse = srr - srg * d_m;
    if (sse < best_sse) {
      best_sse = sse;
      best_r = d_m * s_theta;
    }
  }
  return best_r;
}

Status CheckJawFit(const ArmModel& model, const JawFitQuery& q) {
  const std::array<double, 2> range = model.JawOpeningRange();
  const double wide_r = std::max({q.radius_m, q.silhouette_radius_m, q.hidden_arc_radius_m});
  const double wide_jaw_m = 2 * wide_r + q.jaw_clearance_m;
  const double max_r = MaxLevelGraspRadius(model, q.jaw_clearance_m);
  if (wide_jaw_m > range[1] || wide_r > max_r) {
    return OutOfRangeError(StrFormat(
        "target at (%.3f, %.3f) m is too wide for the jaws: radius %.1f mm (fitted %.1f mm, "
        "from its silhouette in the scan %.1f mm%s) needs a jaw opening of %.1f mm (diameter + "
        "%.1f mm clearance); a level grasp fits at most %.1f mm radius (jaws open to %.1f mm, "
        "the palm's padded front stays %.1f mm clear of the cylinder)",
        q.target_xy_m.x(), q.target_xy_m.y(), 1000 * wide_r, 1000 * q.radius_m,
        1000 * q.silhouette_radius_m,
        q.hidden_arc_radius_m > 0
            ? StrFormat(", from the ranges of its arc with one end hidden %.1f mm",
                        1000 * q.hidden_arc_radius_m)
                  .c_str()
            : "",
        1000 * wide_jaw_m, 1000 * q.jaw_clearance_m, 1000 * max_r, 1000 * range[1],
        1000 * model.collision.palm_padding_m));
  }
  const double jaw_m = 2 * q.radius_m + q.jaw_clearance_m;
  // The strip a finger sweeps: along the radial line from the pre-grasp to the grasp, and
  // laterally out to the finger's farthest point (its tip, the paddle's outer face, padding).
  const GripperGeometry& g = model.geometry.gripper;
  const GripperBodies bodies = GripperBodiesOf(g);
  const double phi = model.GripperAngleFromJawOpening(jaw_m);
  const double pad = model.collision.finger_padding_m;
  const double outer_m = g.pivot_offset_m + bodies.finger_reach_m * std::sin(phi) +
                         bodies.finger.half_m[0] * std::cos(phi) + pad;
  const double ahead_m = bodies.finger_reach_m * std::cos(phi) -
                         (model.GripperReachFromJawOpening(jaw_m) - g.palm_reach_m) + pad;
  const double behind_m =
      model.GripperReachFromJawOpening(jaw_m) - g.palm_reach_m + q.approach_distance_m + pad;
  const double r = q.target_xy_m.norm();
  if (!(r > 0)) return OkStatus();
  const Eigen::Vector2d u = q.target_xy_m / r, n(-u.y(), u.x());
  for (const NearbyCylinder& o : q.others) {
    const Eigen::Vector2d d = o.xy_m - q.target_xy_m;
    const double along = u.dot(d), lateral = n.dot(d);
    // Distance from the other cylinder's axis to the strip's rectangle (the target's side too).
    const double da = std::max({-behind_m - along, along - ahead_m, 0.0});
    const double dl = std::max(std::abs(lateral) - outer_m, 0.0);
    if (std::hypot(da, dl) >= o.radius_m) continue;
    const double gap_m = d.norm() - q.radius_m - o.radius_m;
    return FailedPreconditionError(StrFormat(
        "no room for a finger beside the target at (%.3f, %.3f) m: the cylinder at (%.3f, %.3f) "
        "m (radius %.1f mm) stands %.1f mm from it, %.1f mm to the side of the approach line; a "
        "finger at jaw opening %.1f mm sweeps out to %.1f mm from the target's axis (%.1f mm "
        "beyond its surface) from %.1f mm short of it to %.1f mm past it",
        q.target_xy_m.x(), q.target_xy_m.y(), o.xy_m.x(), o.xy_m.y(), 1000 * o.radius_m,
        1000 * gap_m, 1000 * std::abs(lateral), 1000 * jaw_m, 1000 * outer_m,
        1000 * (outer_m - q.radius_m), 1000 * behind_m, 1000 * ahead_m));
  }
  return OkStatus();
}

}  // namespace armplan::grab
