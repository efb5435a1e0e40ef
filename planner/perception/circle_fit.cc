// Kasa algebraic circle fit, geometric Levenberg-Marquardt refinement, TLS line fit.
#include "planner/perception/circle_fit.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace armplan::perception {
namespace {

Eigen::Vector2d Centroid(std::span<const Eigen::Vector2d> points) {
  Eigen::Vector2d m = Eigen::Vector2d::Zero();
  for (const auto& p : points) m += p;
  return m / static_cast<double>(points.size());
}

struct Normal {
  Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
  Eigen::Vector3d jte = Eigen::Vector3d::Zero();
  double cost = 0;  // points and tangents, weighted
  double rss_points = 0;
};

// Normal equations of the geometric problem at (c, r), accumulated in scalars (the symmetric
// 3x3 by its six entries): this loop is the detector's hot spot.
Normal Accumulate(std::span<const Eigen::Vector2d> points, std::span<const TangentRay> tangents,
                  const Eigen::Vector2d& c, double r, double point_sigma_m) {
  double a00 = 0, a01 = 0, a02 = 0, a11 = 0, a12 = 0, b0 = 0, b1 = 0, b2 = 0, rss = 0;
  const double cx = c.x(), cy = c.y();
  for (const auto& p : points) {
    const double dx = p.x() - cx, dy = p.y() - cy;
    const double dist = std::sqrt(dx * dx + dy * dy);
    if (dist < 1e-12) continue;
    const double e = dist - r;
    const double jx = -dx / dist, jy = -dy / dist;  // d e / d(cx, cy); d e / dr = -1
    a00 += jx * jx;
    a01 += jx * jy;
    a02 -= jx;
    a11 += jy * jy;
    a12 -= jy;
    b0 += jx * e;
    b1 += jy * e;
    b2 -= e;
    rss += e * e;
  }
  Normal n;
  const double count = static_cast<double>(points.size());
  n.jtj << a00, a01, a02, a01, a11, a12, a02, a12, count;
  n.jte << b0, b1, b2;
  n.cost = rss;
  n.rss_points = rss;
  for (const TangentRay& t : tangents) {
    // Signed distance of c from the ray's line through the origin; it must equal r.
    const double s = c.x() * std::sin(t.angle_rad) - c.y() * std::cos(t.angle_rad);
    const double sign = s >= 0 ? 1.0 : -1.0;
    const double w = point_sigma_m / t.sigma_m;  // in units of a point's noise
    const double e = w * (sign * s - r);
    const Eigen::Vector3d j(w * sign * std::sin(t.angle_rad), -w * sign * std::cos(t.angle_rad),
                            -w);
    n.jtj.noalias() += j * j.transpose();
    n.jte.noalias() += j * e;
    n.cost += e * e;
  }
  return n;
}

}  // namespace

CircleFit FitCircleAlgebraic(std::span<const Eigen::Vector2d> points) {
  CircleFit fit;
  if (points.size() < 3) return fit;
  const Eigen::Vector2d m = Centroid(points);
  // Centred coordinates keep the normal equations well conditioned far from the origin.
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const auto& p : points) {
    const Eigen::Vector2d q = p - m;
    const Eigen::Vector3d row(q.x(), q.y(), 1.0);
    const double z = q.squaredNorm();
    a.noalias() += row * row.transpose();
    b.noalias() -= row * z;
  }
  const Eigen::Vector3d sol = a.ldlt().solve(b);
  if (!sol.allFinite()) return fit;
  const Eigen::Vector2d c(-0.5 * sol[0], -0.5 * sol[1]);
  const double r2 = c.squaredNorm() - sol[2];
  if (!(r2 > 0) || !std::isfinite(r2)) return fit;
  fit.ok = true;
  fit.center_m = c + m;
  fit.radius_m = std::sqrt(r2);
  return fit;
}

namespace {

struct Solution {
  Eigen::Vector2d c;
  double r = 0;
  Normal n;
  int iterations = 0;
  bool ok = false;
};

// Levenberg-Marquardt on the geometric cost from (c, r).
Solution Refine(std::span<const Eigen::Vector2d> points, std::span<const TangentRay> tangents,
                const CircleFitOptions& options, Eigen::Vector2d c, double r) {
  Solution out;
  double lambda = 1e-3;
  Normal n = Accumulate(points, tangents, c, r, options.point_sigma_m);
  int it = 0;
  for (; it < options.max_iterations; ++it) {
    Eigen::Matrix3d h = n.jtj;
    h.diagonal() *= (1 + lambda);
    const Eigen::Vector3d step = h.ldlt().solve(-n.jte);
    if (!step.allFinite()) break;
    const Eigen::Vector2d c_new = c + step.head<2>();
    const double r_new = r + step[2];
    if (r_new <= 0) {
      lambda *= 10;
      if (lambda > 1e8) break;
      continue;
    }
    const Normal n_new = Accumulate(points, tangents, c_new, r_new, options.point_sigma_m);
    if (n_new.cost <= n.cost) {
      lambda = std::max(lambda * 0.1, 1e-9);
      const bool settled = n.cost - n_new.cost <= 1e-6 * n.cost;  // 0.0001 % of the cost
      c = c_new;
      r = r_new;
      n = n_new;
      if (step.norm() < options.tolerance_m || settled) break;
    } else {
      lambda *= 10;
      if (lambda > 1e8) break;
    }
  }
  out.c = c;
  out.r = r;
  out.n = n;
  out.iterations = it;
  out.ok = c.allFinite() && r > 0 && std::isfinite(n.cost);
  return out;
}

}  // namespace

namespace {

// With both silhouettes the circle is one parameter, its centre's distance d along their
// bisector (radius d sin a, a the half-angle between them): the d beyond min_distance_m whose
// circle has the least squared range residuals (a grid, then golden section).
bool SilhouetteDistance(std::span<const Eigen::Vector2d> points,
                        std::span<const TangentRay> tangents, double min_distance_m,
                        double* d_out) {
  if (tangents.size() != 2 || points.empty()) return false;
  const double a1 = tangents[0].angle_rad, a2 = tangents[1].angle_rad;
  const double sin_half = std::sin(0.5 * std::abs(a2 - a1));
  const Eigen::Vector2d dir(std::cos(0.5 * (a1 + a2)), std::sin(0.5 * (a1 + a2)));
  if (!(sin_half > 0 && sin_half < 0.99) || !(min_distance_m > 0)) return false;
  auto cost = [&](double d) { return CircleRangeRss(points, d * dir, d * sin_half); };
  const double lo = min_distance_m * 1.0001, hi = 2 * min_distance_m / (1 - sin_half);
  double best_d = lo, best_cost = cost(lo);
  constexpr int kGrid = 48;
  for (int k = 1; k <= kGrid; ++k) {
    const double d = lo + (hi - lo) * k / kGrid;
    if (const double c = cost(d); c < best_cost) {
      best_cost = c;
      best_d = d;
    }
  }
  const double step = (hi - lo) / kGrid;
  double a = std::max(lo, best_d - step), b = std::min(hi, best_d + step);
  const double g = 0.5 * (std::sqrt(5.0) - 1);
  for (int it = 0; it < 30 && b - a > 1e-6; ++it) {
    const double x1 = b - g * (b - a), x2 = a + g * (b - a);
    if (cost(x1) < cost(x2)) {
      b = x2;
    } else {
      a = x1;
    }
  }
  *d_out = 0.5 * (a + b);
  return std::isfinite(*d_out);
}

}  // namespace

double SilhouetteCircleRangeRss(std::span<const Eigen::Vector2d> points,
                                std::span<const TangentRay> tangents) {
  double d = 0;
  if (!SilhouetteDistance(points, tangents, Centroid(points).norm(), &d)) {
    return std::numeric_limits<double>::infinity();
  }
  const double a1 = tangents[0].angle_rad, a2 = tangents[1].angle_rad;
  return CircleRangeRss(points,
                        d * Eigen::Vector2d(std::cos(0.5 * (a1 + a2)), std::sin(0.5 * (a1 + a2))),
                        d * std::sin(0.5 * std::abs(a2 - a1)));
}

CircleFit FitCircle(std::span<const Eigen::Vector2d> points, std::span<const TangentRay> tangents,
                    const CircleFitOptions& options, bool convex_toward_origin) {
  CircleFit fit;
  if (points.size() < 3) return fit;
  const Eigen::Vector2d mean = Centroid(points);
  const double mean_range = mean.norm();
  const double chord = (points.front() - points.back()).norm();
  // Seen from the sensor, a cylinder's centre lies behind its visible points.
  auto convex = [&](const Eigen::Vector2d& c) {
    return !convex_toward_origin || c.norm() > mean_range;
  };
  Solution best;
  if (tangents.size() == 2) {
    // Two silhouettes give bearing and half-angle a; with the nearest range r_near:
    // d - R = r_near and R = d sin a, a start within noise of the answer.
    const double a1 = tangents[0].angle_rad, a2 = tangents[1].angle_rad;
    const double half = 0.5 * std::abs(a2 - a1), bearing = 0.5 * (a1 + a2);
    double r_near = std::numeric_limits<double>::infinity();
    for (const auto& p : points) r_near = std::min(r_near, p.norm());
    const double d = r_near / (1 - std::sin(half));
    if (half > 0 && half < 1.5 && std::isfinite(d)) {
      best = Refine(points, tangents, options,
                    d * Eigen::Vector2d(std::cos(bearing), std::sin(bearing)), d * std::sin(half));
    }
  }
  if (!best.ok || !convex(best.c)) {
    const CircleFit start = FitCircleAlgebraic(points);
    if (start.ok && start.radius_m < 10 * chord + 1 && convex(start.center_m)) {
      best = Refine(points, tangents, options, start.center_m, start.radius_m);
    }
  }
  if (!best.ok || !convex(best.c)) {
    // Behind the points along the line of sight, radius half the chord.
    const double r0 = std::max(0.5 * chord, 1e-3);
    const Solution behind = Refine(points, tangents, options, mean + r0 * mean.normalized(), r0);
    if (behind.ok && convex(behind.c) &&
        (!best.ok || !convex(best.c) || behind.n.cost < best.n.cost)) {
      best = behind;
    }
  }
  if ((!best.ok || !convex(best.c)) && tangents.size() == 2) {
    // Range noise about the radius (a thin cylinder at sigma = 10 mm) lets the geometric fit
    // shrink the circle in among the points, its far side explaining the farther ranges: no
    // sensor sees the far side. Then the circle between the silhouettes, by range residuals.
    double d = 0;
    if (SilhouetteDistance(points, tangents, mean_range, &d)) {
      const double a1 = tangents[0].angle_rad, a2 = tangents[1].angle_rad;
      best.c = d * Eigen::Vector2d(std::cos(0.5 * (a1 + a2)), std::sin(0.5 * (a1 + a2)));
      best.r = d * std::sin(0.5 * std::abs(a2 - a1));
      best.n = Accumulate(points, tangents, best.c, best.r, options.point_sigma_m);
      best.iterations = 0;
      best.ok = std::isfinite(best.n.cost);
    }
  }
  if (!best.ok || !convex(best.c)) return fit;
  const Normal& n = best.n;
  fit.ok = true;
  fit.center_m = best.c;
  fit.radius_m = best.r;
  fit.iterations = best.iterations;
  fit.rss_m2 = n.rss_points;
  fit.rms_residual_m = std::sqrt(n.rss_points / static_cast<double>(points.size()));
  // A posteriori noise, never below the stated sigma: too-clean residuals on few points would
  // otherwise claim more certainty than the sensor has.
  const double dof = static_cast<double>(points.size()) - 3.0;
  const double s2 =
      std::max(dof > 0 ? n.rss_points / dof : 0.0, options.point_sigma_m * options.point_sigma_m);
  const Eigen::Matrix3d inv = n.jtj.inverse();
  fit.covariance_m2 = inv.allFinite() ? Eigen::Matrix3d(s2 * inv)
                                      : Eigen::Matrix3d(Eigen::Matrix3d::Identity() * 1e6);
  return fit;
}

namespace {

// A line through m along dir whose points span [lo, hi] along it, with their residuals' sum of
// squares rss over n points.
LineFit FinishedLine(const Eigen::Vector2d& m, const Eigen::Vector2d& dir, double lo, double hi,
                     double rss, std::size_t n) {
  LineFit fit;
  fit.ok = true;
  fit.centroid_m = m + 0.5 * (lo + hi) * dir;
  fit.direction = dir;
  fit.length_m = hi - lo;
  fit.rss_m2 = rss;
  fit.rms_residual_m = std::sqrt(rss / static_cast<double>(n));
  return fit;
}

}  // namespace

LineFit FitLine(std::span<const Eigen::Vector2d> points) {
  if (points.size() < 2) return LineFit{};
  const Eigen::Vector2d m = Centroid(points);
  double sxx = 0, sxy = 0, syy = 0;
  for (const auto& p : points) {
    const Eigen::Vector2d q = p - m;
    sxx += q.x() * q.x();
    sxy += q.x() * q.y();
    syy += q.y() * q.y();
  }
  // Principal axis of the 2x2 scatter matrix, in closed form.
  const double theta = 0.5 * std::atan2(2 * sxy, sxx - syy);
  const Eigen::Vector2d dir(std::cos(theta), std::sin(theta));
  const Eigen::Vector2d normal(-dir.y(), dir.x());
  double lo = 0, hi = 0, rss = 0;
  for (const auto& p : points) {
    const Eigen::Vector2d q = p - m;
    const double along = q.dot(dir), across = q.dot(normal);
    lo = std::min(lo, along);
    hi = std::max(hi, along);
    rss += across * across;
  }
  return FinishedLine(m, dir, lo, hi, rss, points.size());
}

namespace {
// |n . u| below this (a line within 3 deg of the ray) is clipped: the range there is undefined.
constexpr double kMinIncidenceCos = 0.05;
}  // namespace

LineFit FitLineAlongRays(std::span<const Eigen::Vector2d> points) {
  if (points.size() < 2) return LineFit{};
  Eigen::Vector2d dir = points.back() - points.front();
  if (dir.norm() < 1e-12) return FitLine(points);
  dir.normalize();
  Eigen::Vector2d m = Centroid(points);
  for (int it = 0; it < 6; ++it) {
    // Weighted TLS with w = 1 / (n . u)^2: sum w (n . (p - m))^2 is the sum of squared range
    // residuals at the previous normal.
    const Eigen::Vector2d normal(-dir.y(), dir.x());
    double sw = 0;
    Eigen::Vector2d swp = Eigen::Vector2d::Zero();
    std::vector<double> w;
    w.reserve(points.size());
    for (const auto& p : points) {
      const double c = std::max(std::abs(normal.dot(p.normalized())), kMinIncidenceCos);
      w.push_back(1.0 / (c * c));
      sw += w.back();
      swp += w.back() * p;
    }
    m = swp / sw;
    double sxx = 0, sxy = 0, syy = 0;
    for (std::size_t i = 0; i < points.size(); ++i) {
      const Eigen::Vector2d q = points[i] - m;
      sxx += w[i] * q.x() * q.x();
      sxy += w[i] * q.x() * q.y();
      syy += w[i] * q.y() * q.y();
    }
    const double theta = 0.5 * std::atan2(2 * sxy, sxx - syy);
    Eigen::Vector2d next(std::cos(theta), std::sin(theta));
    if (next.dot(dir) < 0) next = -next;
    const bool settled = (next - dir).norm() < 1e-9;
    dir = next;
    if (settled) break;
  }
  const Eigen::Vector2d normal(-dir.y(), dir.x());
  const double offset = normal.dot(m);
  double lo = 0, hi = 0, rss = 0;
  for (const auto& p : points) {
    const double r = p.norm();
    const double c = normal.dot(p / r);
    const double e =
        std::abs(c) >= kMinIncidenceCos ? r - offset / c : normal.dot(p - m) / kMinIncidenceCos;
    const double along = (p - m).dot(dir);
    lo = std::min(lo, along);
    hi = std::max(hi, along);
    rss += e * e;
  }
  return FinishedLine(m, dir, lo, hi, rss, points.size());
}

double CircleRangeRss(std::span<const Eigen::Vector2d> points, const Eigen::Vector2d& center_m,
                      double radius_m) {
  double rss = 0;
  for (const auto& p : points) {
    const double r = p.norm();
    const Eigen::Vector2d u = p / r;
    const double along = u.dot(center_m);
    const double miss2 = center_m.squaredNorm() - along * along;  // ray to centre, squared
    const double disc = radius_m * radius_m - miss2;
    const double e = disc >= 0 ? r - (along - std::sqrt(disc)) : (p - center_m).norm() - radius_m;
    rss += e * e;
  }
  return rss;
}

}  // namespace armplan::perception
