// Kasa algebraic circle fit, geometric Levenberg-Marquardt refinement, TLS line fit.
#include "planner/perception/circle_fit.h"

#include <Eigen/Dense>
#include <cmath>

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
  double cost = 0;      // points and tangents, weighted
  double rss_points = 0;
};

// Normal equations of the geometric problem at (c, r).
Normal Accumulate(std::span<const Eigen::Vector2d> points, std::span<const TangentRay> tangents,
                  const Eigen::Vector2d& c, double r, double point_sigma_m) {
  Normal n;
  for (const auto& p : points) {
    const Eigen::Vector2d d = p - c;
    const double dist = d.norm();
    if (dist < 1e-12) continue;
    const double e = dist - r;
    const Eigen::Vector3d j(-d.x() / dist, -d.y() / dist, -1.0);
    n.jtj.noalias() += j * j.transpose();
    n.jte.noalias() += j * e;
    n.cost += e * e;
    n.rss_points += e * e;
  }
  for (const TangentRay& t : tangents) {
    // Signed distance of c from the ray's line through the origin; it must equal r.
    const double s = c.x() * std::sin(t.angle_rad) - c.y() * std::cos(t.angle_rad);
    const double sign = s >= 0 ? 1.0 : -1.0;
    const double w = point_sigma_m / t.sigma_m;  // in units of a point's noise
    const double e = w * (sign * s - r);
    const Eigen::Vector3d j(w * sign * std::sin(t.angle_rad), -w * sign * std::cos(t.angle_rad), -w);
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
      c = c_new;
      r = r_new;
      n = n_new;
      lambda = std::max(lambda * 0.1, 1e-9);
      if (step.norm() < options.tolerance_m) break;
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
  const CircleFit start = FitCircleAlgebraic(points);
  Solution best;
  if (start.ok && start.radius_m < 10 * chord + 1 && convex(start.center_m)) {
    best = Refine(points, tangents, options, start.center_m, start.radius_m);
  }
  if (!best.ok || !convex(best.c)) {
    // Behind the points along the line of sight, radius half the chord.
    const double r0 = std::max(0.5 * chord, 1e-3);
    const Solution behind = Refine(points, tangents, options, mean + r0 * mean.normalized(), r0);
    if (behind.ok && convex(behind.c) && (!best.ok || !convex(best.c) || behind.n.cost < best.n.cost)) {
      best = behind;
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
  const double s2 = std::max(dof > 0 ? n.rss_points / dof : 0.0,
                             options.point_sigma_m * options.point_sigma_m);
  const Eigen::Matrix3d inv = n.jtj.inverse();
  fit.covariance_m2 = inv.allFinite() ? Eigen::Matrix3d(s2 * inv)
                                      : Eigen::Matrix3d(Eigen::Matrix3d::Identity() * 1e6);
  return fit;
}

LineFit FitLine(std::span<const Eigen::Vector2d> points) {
  LineFit fit;
  if (points.size() < 2) return fit;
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
  fit.ok = true;
  fit.centroid_m = m + 0.5 * (lo + hi) * dir;
  fit.direction = dir;
  fit.length_m = hi - lo;
  fit.rss_m2 = rss;
  fit.rms_residual_m = std::sqrt(rss / static_cast<double>(points.size()));
  return fit;
}

}  // namespace armplan::perception
