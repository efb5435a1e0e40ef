// The placement check's judgement (placement_check.h).
#include "server/grab/placement_check.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>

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

// The longest segment an upright object of estimated radius radius_m makes: its diameter at the
// largest radius the fit may find, plus the margin [m].
double MaxUprightExtent(double radius_m, const PlacementCheckOptions& options) {
  return 2 * (radius_m + std::max(0.0, options.radius_fit_bound_m)) +
         options.upright_extent_margin_m;
}

// The middle value (the mean of the two middle ones for an even count); values non-empty.
double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

// Where a standing cylinder's segment puts its axis, and the radius it has.
struct Fit {
  Eigen::Vector2d axis_m = Eigen::Vector2d::Zero();
  double radius_m = 0;
};

// The distance D of the axis of a cylinder of radius r on the bearing whose rays (angles from
// the bearing) have the mean measured range mean_m: where the mean modelled range equals it. The
// range of ray a on a circle at D is rho(a) = D cos a - sqrt(r^2 - D^2 sin^2 a), increasing in D;
// Newton from d0. Nullopt: no such D beyond r.
std::optional<double> DistanceFromRanges(const std::vector<double>& angles, double mean_m,
                                         double radius_m, double d0) {
  double d = d0;
  for (int iteration = 0; iteration < 20; ++iteration) {
    double f = 0, df = 0;
    for (const double a : angles) {
      const double s = d * std::sin(a);
      const double root = std::sqrt(std::max(1e-12, radius_m * radius_m - s * s));
      f += d * std::cos(a) - root;
      df += std::cos(a) + s * std::sin(a) / root;
    }
    const double step = (f / static_cast<double>(angles.size()) - mean_m) /
                        (df / static_cast<double>(angles.size()));
    d -= step;
    if (!(d > radius_m)) return std::nullopt;
    if (std::abs(step) < 1e-7) return d;
  }
  return std::nullopt;
}

// The axis of a standing cylinder from its segment's rays, its radius fitted within
// +-radius_bound_m of the estimate radius_m (the pick's, which can be wrong: issue 15). The
// bearing is the middle of the segment's rays (they end where the silhouette does); the distance
// D is where the mean modelled range of the central rays equals their mean measured range (range
// noise is additive and zero-mean, so matching means is unbiased in D where a geometric circle
// fit is not: at 10 mm noise on a 15 mm circle the fitted axis sat about 5 mm toward the sensor,
// placement_check_test). Only the central 70 % of the arc's angular width is used: near the
// silhouette rho's slope in a is steep and a bearing error would bias it. The radius is the one
// whose silhouette, 2 asin(r / D), the rays span: the first and last ray that hit lie each up to
// a ray inside it, half a ray on average, so the silhouette is the span plus one ray. D and r
// are fitted in turn (D moves with r by about as much, r with D by r / D of it: a few rounds).
// A wrong radius put the axis off along the ray by its error; the silhouette's width at 10 mm
// range noise gives it within about a millimetre (no range noise in it, only the rays' spacing).
// Nullopt (the segment keeps its fit) when the segment's rays do not span the silhouette of any
// radius within the bound (merged with something beside it, e.g. a finger, or partly hidden).
std::optional<Fit> AxisFromRanges(const perception::TargetDetector& detector,
                                  const perception::LaserScan& scan, const perception::Target& t,
                                  double radius_m, double radius_bound_m) {
  if (t.last_ray >= scan.ranges_m.size() || t.last_ray < t.first_ray) return std::nullopt;
  std::size_t lo = t.last_ray + 1, hi = 0;
  for (std::size_t i = t.first_ray; i <= t.last_ray; ++i) {
    if (!perception::RayValid(scan, i)) continue;
    lo = std::min(lo, i);
    hi = std::max(hi, i);
  }
  if (lo > hi) return std::nullopt;
  const double bearing = 0.5 * (perception::RayAngle(scan, lo) + perception::RayAngle(scan, hi));
  double min_m = std::numeric_limits<double>::infinity();
  for (std::size_t i = lo; i <= hi; ++i) {
    if (perception::RayValid(scan, i)) min_m = std::min(min_m, scan.ranges_m[i]);
  }
  const double span_rad = static_cast<double>(hi - lo) * scan.angle_increment_rad;
  const double r_min_m = std::max(1e-3, radius_m - std::max(0.0, radius_bound_m));
  const double r_max_m = radius_m + std::max(0.0, radius_bound_m);
  double r = radius_m, d = min_m + radius_m;
  std::vector<double> angles;
  for (int round = 0; round < 8; ++round) {
    // The central rays for this radius, their mean range, and the distance that matches it.
    const double d0 = min_m + r;
    const double half_width_rad = 0.7 * std::asin(std::min(1.0, r / d0));
    angles.clear();
    double sum_m = 0;
    for (std::size_t i = lo; i <= hi; ++i) {
      const double a = perception::RayAngle(scan, i) - bearing;
      if (!perception::RayValid(scan, i) || std::abs(a) > half_width_rad) continue;
      angles.push_back(a);
      sum_m += scan.ranges_m[i];
    }
    if (angles.size() < 3) return std::nullopt;
    const std::optional<double> dd =
        DistanceFromRanges(angles, sum_m / static_cast<double>(angles.size()), r, d0);
    if (!dd) return std::nullopt;
    d = *dd;
    // The radius whose silhouette the rays span, within the bound.
    const double r_next = std::clamp(
        d * std::sin(std::min(0.5 * std::numbers::pi, 0.5 * (span_rad + scan.angle_increment_rad))),
        r_min_m, r_max_m);
    const bool converged = std::abs(r_next - r) < 1e-6;
    r = r_next;
    if (converged) break;
  }
  // The rays that hit span the circle's silhouette less up to a ray at each end. A segment much
  // wider or narrower than any radius in the bound has no middle at the axis' bearing.
  const double silhouette_rad = 2 * std::asin(std::min(1.0, r / d));
  if (std::abs(span_rad - silhouette_rad) > 3 * scan.angle_increment_rad) return std::nullopt;
  return Fit{detector.SensorToArm(d * Eigen::Vector2d(std::cos(bearing), std::sin(bearing))), r};
}

}  // namespace

void RefitNearPlace(const perception::TargetDetector& detector, const perception::LaserScan& scan,
                    const Eigen::Vector2d& place_xy_m, double radius_m,
                    const PlacementCheckOptions& options, perception::Detection* d) {
  const Eigen::Vector2d lidar_xy_m = detector.lidar_xy_m();
  for (perception::Target& t : d->targets) {
    // The arm, and a segment with a hidden end (its bearing is not the middle of its rays; it
    // was refitted with the known radius already, RefitHiddenTarget), keep their fit.
    if (t.verdict == perception::TargetVerdict::kArm || t.occluded_ends > 0) continue;
    const Seen s = AxisOf(t, radius_m, lidar_xy_m);
    if ((s.axis_m - place_xy_m).norm() > options.search_radius_m ||
        s.extent_m > MaxUprightExtent(radius_m, options)) {
      continue;
    }
    if (std::optional<Fit> fit =
            AxisFromRanges(detector, scan, t, radius_m, options.radius_fit_bound_m)) {
      t.shape = perception::TargetShape::kCircle;
      t.center_arm_m = fit->axis_m;
      t.radius_m = fit->radius_m;
      t.width_m = 2 * fit->radius_m;
      t.radius_known = true;
    }
  }
}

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
  const double max_extent_m = MaxUprightExtent(radius_m, options);
  std::vector<double> upright_x_m, upright_y_m, fitted_radius_m;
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
      upright_x_m.push_back(best_seen.axis_m.x());
      upright_y_m.push_back(best_seen.axis_m.y());
      if (best->radius_known) fitted_radius_m.push_back(best->radius_m);
    }
  }
  const std::string counts =
      StrFormat("%d look(s): %d upright, %d lying, %d empty", v.looks, v.upright, v.lying, v.empty);
  const std::string place = StrFormat("place point (%.3f, %.3f) m", place_xy_m.x(), place_xy_m.y());
  if (v.looks > 0 && v.upright >= std::max(1.0, options.min_upright_fraction * v.looks)) {
    v.seen_xy_m = {Median(upright_x_m), Median(upright_y_m)};
    if (!fitted_radius_m.empty()) v.fitted_radius_m = Median(fitted_radius_m);
    const Eigen::Vector2d off = v.seen_xy_m - place_xy_m;
    v.error_m = off.norm();
    // The range bias moves what is seen along the LIDAR's ray to the place point only.
    const Eigen::Vector2d ray = place_xy_m - lidar_xy_m;
    const Eigen::Vector2d u = ray.norm() > 0 ? Eigen::Vector2d(ray.normalized())
                                             : Eigen::Vector2d(1, 0);
    const double along_m = off.dot(u);
    const double across_m = (off - along_m * u).norm();
    v.worst_error_m = std::hypot(across_m, std::abs(along_m) + options.range_bias_bound_m);
    v.kind = v.worst_error_m <= options.place_tolerance_m ? PlacementKind::kPlaced
                                                          : PlacementKind::kOffTarget;
    v.message =
        StrFormat(
            "object seen upright at (%.3f, %.3f) m, %.1f mm from the %s (%.1f mm along "
            "the LIDAR's ray, %.1f mm across); with the range bias bound %.1f mm at most "
            "%.1f mm off (tolerance %.1f mm); radius %s (estimate %.1f mm); ",
            v.seen_xy_m.x(), v.seen_xy_m.y(), 1000 * v.error_m, place.c_str(), 1000 * along_m,
            1000 * across_m, 1000 * options.range_bias_bound_m, 1000 * v.worst_error_m,
            1000 * options.place_tolerance_m,
            v.fitted_radius_m > 0 ? StrFormat("fitted %.1f mm", 1000 * v.fitted_radius_m).c_str()
                                  : "not fitted",
            1000 * radius_m) +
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

namespace {

// The axis of the upright segment nearest the place point in look d, as JudgePlacement picks it.
std::optional<Eigen::Vector2d> UprightAxis(const perception::Detection& d,
                                           const Eigen::Vector2d& place_xy_m, double radius_m,
                                           const Eigen::Vector2d& lidar_xy_m,
                                           const PlacementCheckOptions& options) {
  std::optional<Seen> best;
  double best_d = 0;
  for (const perception::Target& t : d.targets) {
    if (t.verdict == perception::TargetVerdict::kArm) continue;
    const Seen s = AxisOf(t, radius_m, lidar_xy_m);
    const double dist = (s.axis_m - place_xy_m).norm();
    if (dist > options.search_radius_m) continue;
    if (!best || dist < best_d) {
      best = s;
      best_d = dist;
    }
  }
  if (!best || best->extent_m > MaxUprightExtent(radius_m, options)) return std::nullopt;
  return best->axis_m;
}

// CheckSettled on the first `end` looks.
SettleCheck CheckSettledAt(const std::vector<perception::Detection>& all_looks, std::size_t end,
                           const Eigen::Vector2d& place_xy_m, double radius_m,
                           const Eigen::Vector2d& lidar_xy_m,
                           const PlacementCheckOptions& options) {
  SettleCheck c;
  const std::size_t n = static_cast<std::size_t>(std::max(1, options.scans));
  if (end < 2 * n || end > all_looks.size()) return c;
  const auto first = all_looks.begin() + static_cast<std::ptrdiff_t>(end - 2 * n);
  const std::vector<perception::Detection> looks(first, first + static_cast<std::ptrdiff_t>(2 * n));
  // In the LIDAR's ray frame at the place point: the range noise is along the ray, the bearing
  // (from the segment's ends) is sharper across it.
  const Eigen::Vector2d ray = place_xy_m - lidar_xy_m;
  const Eigen::Vector2d u =
      ray.norm() > 0 ? Eigen::Vector2d(ray.normalized()) : Eigen::Vector2d(1, 0);
  const Eigen::Vector2d w(-u.y(), u.x());
  std::array<std::vector<double>, 2> along, across;
  std::vector<Eigen::Vector2d> all;
  all.reserve(2 * n);
  for (std::size_t i = looks.size() - 2 * n; i < looks.size(); ++i) {
    const std::optional<Eigen::Vector2d> a =
        UprightAxis(looks[i], place_xy_m, radius_m, lidar_xy_m, options);
    if (!a) continue;
    const std::size_t g = i < looks.size() - n ? 0 : 1;
    along[g].push_back(a->dot(u));
    across[g].push_back(a->dot(w));
    all.push_back(*a);
  }
  if (along[0].empty() && along[1].empty()) {
    c.settled = true;
    return c;
  }
  if (along[0].empty() || along[1].empty()) return c;
  c.moved_along_m = Median(along[1]) - Median(along[0]);
  c.moved_across_m = Median(across[1]) - Median(across[0]);
  c.moved_m = std::hypot(c.moved_along_m, c.moved_across_m);
  // The per-look scatter from the successive differences' MAD (a steady slide adds only its
  // step per look, a jump in one difference is outvoted).
  std::vector<double> d_along, d_across;
  d_along.reserve(all.size());
  d_across.reserve(all.size());
  for (std::size_t i = 1; i < all.size(); ++i) {
    d_along.push_back(std::abs((all[i] - all[i - 1]).dot(u)));
    d_across.push_back(std::abs((all[i] - all[i - 1]).dot(w)));
  }
  const double mad_to_sigma = 1.4826 / std::sqrt(2.0);
  c.look_sigma_along_m = d_along.empty() ? 0 : mad_to_sigma * Median(d_along);
  c.look_sigma_across_m = d_across.empty() ? 0 : mad_to_sigma * Median(d_across);
  // A median of k looks scatters ~1.25 sigma / sqrt k; the difference of two by the root sum.
  const double spread = 1.25 * std::sqrt(1.0 / static_cast<double>(along[0].size()) +
                                         1.0 / static_cast<double>(along[1].size()));
  c.threshold_along_m =
      std::max(options.settle_min_motion_m, options.settle_sigmas * spread * c.look_sigma_along_m);
  c.threshold_across_m =
      std::max(options.settle_min_motion_m, options.settle_sigmas * spread * c.look_sigma_across_m);
  c.settled = std::abs(c.moved_along_m) <= c.threshold_along_m &&
              std::abs(c.moved_across_m) <= c.threshold_across_m;
  return c;
}

}  // namespace

SettleCheck CheckSettled(const std::vector<perception::Detection>& looks,
                         const std::vector<double>& stamps_s, const Eigen::Vector2d& place_xy_m,
                         double radius_m, const Eigen::Vector2d& lidar_xy_m,
                         const PlacementCheckOptions& options) {
  SettleCheck c = CheckSettledAt(looks, looks.size(), place_xy_m, radius_m, lidar_xy_m, options);
  if (!c.settled || !(options.settle_hold_s > 0) || stamps_s.size() != looks.size()) return c;
  // Held: the check true at every look of the last settle_hold_s (a rocking cylinder's two
  // groups agree for a moment at its turning point: the campaign's wide --quick #5).
  const std::size_t n = static_cast<std::size_t>(std::max(1, options.scans));
  c.held_s = 0;
  for (std::size_t end = looks.size(); end >= 2 * n; --end) {
    if (!CheckSettledAt(looks, end, place_xy_m, radius_m, lidar_xy_m, options).settled) break;
    c.held_s = stamps_s.back() - stamps_s[end - 1];
    if (c.held_s >= options.settle_hold_s) break;
  }
  c.settled = c.held_s >= options.settle_hold_s;
  return c;
}

bool EnoughLooks(const std::vector<perception::Detection>& looks,
                 const std::vector<double>& stamps_s, const Eigen::Vector2d& place_xy_m,
                 double radius_m, const Eigen::Vector2d& lidar_xy_m,
                 const PlacementCheckOptions& options) {
  const std::size_t n = static_cast<std::size_t>(std::max(1, options.scans));
  if (looks.size() < n) return false;
  if (!(options.settle_timeout_s > 0)) return true;
  if (!stamps_s.empty() && stamps_s.back() - stamps_s.front() >= options.settle_timeout_s) {
    return true;
  }
  // A scan source without stamps (a fake clock) still ends: no LIDAR scans faster than 100 Hz.
  if (static_cast<double>(looks.size()) >=
      static_cast<double>(n) + std::ceil(100 * options.settle_timeout_s)) {
    return true;
  }
  return CheckSettled(looks, stamps_s, place_xy_m, radius_m, lidar_xy_m, options).settled;
}

PlacementVerdict JudgePlacementAtRest(const std::vector<perception::Detection>& looks,
                                      const std::vector<double>& stamps_s,
                                      const Eigen::Vector2d& place_xy_m, double radius_m,
                                      const Eigen::Vector2d& lidar_xy_m,
                                      const PlacementCheckOptions& options) {
  const std::size_t n =
      std::min(looks.size(), static_cast<std::size_t>(std::max(1, options.scans)));
  const std::vector<perception::Detection> last(looks.end() - static_cast<std::ptrdiff_t>(n),
                                                looks.end());
  PlacementVerdict v = JudgePlacement(last, place_xy_m, radius_m, lidar_xy_m, options);
  if (!(options.settle_timeout_s > 0)) return v;
  v.waited_s = stamps_s.size() >= 2 ? stamps_s.back() - stamps_s.front() : 0;
  const SettleCheck c = CheckSettled(looks, stamps_s, place_xy_m, radius_m, lidar_xy_m, options);
  v.at_rest = c.settled;
  v.moved_m = c.moved_m;
  const std::size_t taken = looks.size();
  const std::string moved = StrFormat(
      "the last %zu looks' axis moved %.1f mm from the %zu before (%.1f mm along the LIDAR's "
      "ray, %.1f mm across; at rest within %.1f and %.1f mm: %.1f sigma of %.1f and %.1f mm "
      "per look)",
      n, 1000 * c.moved_m, n, 1000 * c.moved_along_m, 1000 * c.moved_across_m,
      1000 * c.threshold_along_m, 1000 * c.threshold_across_m, options.settle_sigmas,
      1000 * c.look_sigma_along_m, 1000 * c.look_sigma_across_m);
  if (c.settled) {
    v.message +=
        StrFormat("; at rest after %.2f s (%zu looks: %s)", v.waited_s, taken, moved.c_str());
  } else if (taken < 2 * n) {
    v.message += StrFormat(
        "; NOT known at rest: %.2f s (settle_timeout_s %.2f) gave %zu looks, fewer than the %zu "
        "to compare",
        v.waited_s, options.settle_timeout_s, taken, 2 * n);
  } else {
    v.message += StrFormat(
        "; NOT at rest after %.2f s (settle_timeout_s %.2f, %zu looks; held %.2f s of the %.2f "
        "s at rest needs): %s; judged on the last %zu looks",
        v.waited_s, options.settle_timeout_s, taken, c.held_s, options.settle_hold_s, moved.c_str(),
        n);
  }
  return v;
}

}  // namespace armplan::grab
