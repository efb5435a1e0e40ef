// The placement check's judgement (placement_check.h).
#include "server/grab/placement_check.h"

#include <algorithm>
#include <cmath>

#include "common/str_format.h"

namespace armplan::grab {
namespace {

// Where the segment says the object's axis is, and how long the segment is [m].
struct Seen {
  Eigen::Vector2d axis_m = Eigen::Vector2d::Zero();
  double extent_m = 0;
};

Seen AxisOf(const perception::Target& t, double radius_m, const Eigen::Vector2d& lidar_xy_m) {
  Seen s;
  if (t.shape == perception::TargetShape::kCircle) {
    s.axis_m = t.center_arm_m;
    s.extent_m = t.width_m;
    return s;
  }
  // A line (or too few points for a fit): the centre is on the visible face; the axis lies one
  // radius behind it along the ray. radius_m is half the face's length for a line.
  const Eigen::Vector2d ray = t.center_arm_m - lidar_xy_m;
  const double n = ray.norm();
  s.axis_m = n > 0 ? Eigen::Vector2d(t.center_arm_m + ray / n * radius_m) : t.center_arm_m;
  s.extent_m = std::max(t.width_m, 2 * t.radius_m);
  return s;
}

}  // namespace

const char* PlacementKindName(PlacementKind kind) {
  switch (kind) {
    case PlacementKind::kPlaced:
      return "placed";
    case PlacementKind::kOffTarget:
      return "placed_off_target";
    case PlacementKind::kDropped:
      return "dropped";
  }
  return "unknown";
}

PlacementVerdict JudgePlacement(const std::vector<perception::Detection>& looks,
                                const Eigen::Vector2d& place_xy_m, double radius_m,
                                const Eigen::Vector2d& lidar_xy_m,
                                const PlacementCheckOptions& options) {
  PlacementVerdict v;
  v.looks = static_cast<int>(looks.size());
  const double max_extent_m = 2 * radius_m + options.upright_extent_margin_m;
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  double nearest_other_m = -1;  // the nearest segment beyond the search radius, for the message
  for (const perception::Detection& d : looks) {
    // The segment nearest the place point within the search radius.
    const perception::Target* best = nullptr;
    Seen best_seen;
    double best_d = 0;
    for (const perception::Target& t : d.targets) {
      if (t.verdict == perception::TargetVerdict::kArm) continue;
      const Seen s = AxisOf(t, radius_m, lidar_xy_m);
      const double dist = (s.axis_m - place_xy_m).norm();
      if (dist > options.search_radius_m) {
        if (nearest_other_m < 0 || dist < nearest_other_m) nearest_other_m = dist;
        continue;
      }
      if (!best || dist < best_d) {
        best = &t;
        best_seen = s;
        best_d = dist;
      }
    }
    if (!best) {
      ++v.empty;
    } else if (best_seen.extent_m > max_extent_m) {
      ++v.lying;
      v.longest_extent_m = std::max(v.longest_extent_m, best_seen.extent_m);
    } else {
      ++v.upright;
      sum += best_seen.axis_m;
    }
  }
  const std::string counts =
      StrFormat("%d look(s): %d upright, %d lying, %d empty", v.looks, v.upright, v.lying, v.empty);
  const std::string place = StrFormat("place point (%.3f, %.3f) m", place_xy_m.x(), place_xy_m.y());
  if (v.looks > 0 && v.upright >= std::max(1.0, options.min_upright_fraction * v.looks)) {
    v.seen_xy_m = sum / v.upright;
    v.error_m = (v.seen_xy_m - place_xy_m).norm();
    v.kind =
        v.error_m <= options.place_tolerance_m ? PlacementKind::kPlaced : PlacementKind::kOffTarget;
    v.message = StrFormat(
                    "object seen upright at (%.3f, %.3f) m, %.1f mm from the %s "
                    "(tolerance %.1f mm); ",
                    v.seen_xy_m.x(), v.seen_xy_m.y(), 1000 * v.error_m, place.c_str(),
                    1000 * options.place_tolerance_m) +
                counts;
    return v;
  }
  v.kind = PlacementKind::kDropped;
  v.message = "nothing upright within " +
              StrFormat("%.0f mm of the ", 1000 * options.search_radius_m) + place + "; " + counts;
  if (v.lying > 0) {
    v.message += StrFormat(
        "; a segment %.0f mm long (an upright one spans at most %.0f mm): "
        "lying",
        1000 * v.longest_extent_m, 1000 * max_extent_m);
  }
  if (nearest_other_m >= 0) {
    v.message += StrFormat("; the nearest segment is %.0f mm away", 1000 * nearest_other_m);
  }
  return v;
}

}  // namespace armplan::grab
