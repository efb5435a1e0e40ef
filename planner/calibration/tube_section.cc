// The tilted tube's section (tube_section.h): ray and silhouette of an ellipse from the scan
// origin in closed form, the centre by Newton steps on two equations (bearing, mean range).
#include "planner/calibration/tube_section.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace armplan::calibration {
namespace {

// The scan origin in the section's own axes (long axis first), and the semi-axes.
struct Local {
  Eigen::Vector2d e, n;  // long and short axis directions, scan frame
  double ox = 0, oy = 0, a = 0, b = 0;
};
Local ToLocal(const TubeSection& t) {
  Local l;
  l.e = Eigen::Vector2d(std::cos(t.heading_rad), std::sin(t.heading_rad));
  l.n = Eigen::Vector2d(-l.e.y(), l.e.x());
  const Eigen::Vector2d o = -t.center_m;
  l.ox = o.dot(l.e);
  l.oy = o.dot(l.n);
  l.a = t.semi_major_m();
  l.b = t.radius_m;
  return l;
}

}  // namespace

std::optional<double> SectionRange(const TubeSection& t, double angle_rad) {
  const Local l = ToLocal(t);
  const Eigen::Vector2d d(std::cos(angle_rad), std::sin(angle_rad));
  const double dx = d.dot(l.e), dy = d.dot(l.n);
  const double a2 = l.a * l.a, b2 = l.b * l.b;
  const double qa = dx * dx / a2 + dy * dy / b2;
  const double qb = 2 * (l.ox * dx / a2 + l.oy * dy / b2);
  const double qc = l.ox * l.ox / a2 + l.oy * l.oy / b2 - 1;
  if (qc <= 0) return std::nullopt;  // the origin is inside
  const double disc = qb * qb - 4 * qa * qc;
  if (disc < 0) return std::nullopt;
  const double range = (-qb - std::sqrt(disc)) / (2 * qa);
  if (!(range > 0)) return std::nullopt;
  return range;
}

std::optional<std::pair<double, double>> SectionSilhouette(const TubeSection& t) {
  const Local l = ToLocal(t);
  // Scaled by the semi-axes the ellipse is the unit circle: the tangent points from the origin
  // are at psi +- acos(1 / rho) there.
  const double px = l.ox / l.a, py = l.oy / l.b, rho = std::hypot(px, py);
  if (!(rho > 1)) return std::nullopt;
  const double psi = std::atan2(py, px), beta = std::acos(1 / rho);
  const double to_center = std::atan2(t.center_m.y(), t.center_m.x());
  double bearing[2];
  for (int k = 0; k < 2; ++k) {
    const double phi = psi + (k == 0 ? -beta : beta);
    const Eigen::Vector2d v =
        (l.a * std::cos(phi) - l.ox) * l.e + (l.b * std::sin(phi) - l.oy) * l.n;
    bearing[k] = to_center +
                 std::remainder(std::atan2(v.y(), v.x()) - to_center, 2 * std::numbers::pi);
  }
  return std::make_pair(std::min(bearing[0], bearing[1]), std::max(bearing[0], bearing[1]));
}

std::optional<Eigen::Vector2d> FitTubeSection(const TubeSection& t, const TubeArc& arc) {
  const std::size_t n = arc.ranges_m.size();
  std::size_t lo = n, hi = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(arc.ranges_m[i])) continue;
    lo = std::min(lo, i);
    hi = std::max(hi, i);
  }
  if (lo > hi || !(t.radius_m > 0) || !(t.cos_tilt > 0) || !(arc.angle_increment_rad > 0)) {
    return std::nullopt;
  }
  auto angle = [&](std::size_t i) {
    return arc.first_angle_rad + static_cast<double>(i) * arc.angle_increment_rad;
  };
  const double mid_rad = 0.5 * (angle(lo) + angle(hi));
  // The central rays, chosen once from the start (their ranges vary slowly there; the grazing
  // rays at the silhouette would weigh the centre's position across the ray far too much).
  double min_m = std::numeric_limits<double>::infinity();
  for (std::size_t i = lo; i <= hi; ++i) {
    if (std::isfinite(arc.ranges_m[i])) min_m = std::min(min_m, arc.ranges_m[i]);
  }
  const double half_width_rad =
      0.7 * std::asin(std::min(1.0, t.radius_m / (min_m + t.radius_m)));
  std::vector<double> angles;
  double sum_m = 0;
  for (std::size_t i = lo; i <= hi; ++i) {
    if (!std::isfinite(arc.ranges_m[i]) || std::abs(angle(i) - mid_rad) > half_width_rad) continue;
    angles.push_back(angle(i));
    sum_m += arc.ranges_m[i];
  }
  if (angles.size() < 3) return std::nullopt;
  const double mean_m = sum_m / static_cast<double>(angles.size());
  // F(c) = (range * (silhouette midpoint - arc midpoint), mean model range - mean range) [m].
  auto residual = [&](const Eigen::Vector2d& c) -> std::optional<Eigen::Vector2d> {
    TubeSection s = t;
    s.center_m = c;
    const std::optional<std::pair<double, double>> sil = SectionSilhouette(s);
    if (!sil) return std::nullopt;
    double sum = 0;
    for (const double a : angles) {
      const std::optional<double> r = SectionRange(s, a);
      if (!r) return std::nullopt;
      sum += *r;
    }
    return Eigen::Vector2d(c.norm() * (0.5 * (sil->first + sil->second) - mid_rad),
                           sum / static_cast<double>(angles.size()) - mean_m);
  };
  // From the start's distance on the arc's middle bearing: a start off to the side would have
  // the outer central rays miss the model.
  Eigen::Vector2d c = t.center_m.norm() * Eigen::Vector2d(std::cos(mid_rad), std::sin(mid_rad));
  constexpr double kStepM = 1e-6;
  for (int iteration = 0; iteration < 30; ++iteration) {
    const std::optional<Eigen::Vector2d> f = residual(c);
    if (!f) return std::nullopt;
    Eigen::Matrix2d jac;
    for (int k = 0; k < 2; ++k) {
      Eigen::Vector2d cp = c, cm = c;
      cp[k] += kStepM;
      cm[k] -= kStepM;
      const std::optional<Eigen::Vector2d> fp = residual(cp), fm = residual(cm);
      if (!fp || !fm) return std::nullopt;
      jac.col(k) = (*fp - *fm) / (2 * kStepM);
    }
    if (!(std::abs(jac.determinant()) > 1e-12)) return std::nullopt;
    const Eigen::Vector2d step = jac.partialPivLu().solve(*f);
    c -= step;
    if (step.norm() < 1e-8) {
      TubeSection s = t;
      s.center_m = c;
      const std::optional<std::pair<double, double>> sil = SectionSilhouette(s);
      if (!sil) return std::nullopt;
      // The rays that hit span the silhouette less up to a ray at each end.
      const double span_rad = angle(hi) - angle(lo);
      if (std::abs(span_rad - (sil->second - sil->first)) > 3 * arc.angle_increment_rad) {
        return std::nullopt;
      }
      return c;
    }
  }
  return std::nullopt;
}

TubeSection HeldTubeSection(const ArmModel& model, const ArmJoints& q, double lean_rad,
                            double radius_m, const Eigen::Vector2d& center_sensor_m) {
  // The axis in the arm plane is (-cos u, sin u) in (reach, z), u = q1 + q2 + lean
  // (calibration_model.cc): its angle from the vertical has cosine |sin u|, its horizontal part
  // lies along the arm plane's heading q0.
  TubeSection t;
  t.center_m = center_sensor_m;
  t.radius_m = radius_m;
  t.cos_tilt = std::max(1e-3, std::abs(std::sin(q[1] + q[2] + lean_rad)));
  t.heading_rad = q[0] - model.lidar_mount.yaw_rad;
  return t;
}

}  // namespace armplan::calibration
