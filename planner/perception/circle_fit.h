// Circle and line fits to 2-D points: an algebraic (Kasa) start refined by a geometric
// Levenberg-Marquardt fit, optionally constrained by the silhouette rays that graze the circle.
//
//   CircleFit c = FitCircle(points, {});      // centre, radius, covariance, rms residual
//   LineFit l = FitLine(points);              // total least squares
#pragma once

#include <Eigen/Core>
#include <span>
#include <vector>

namespace armplan::perception {

//! A ray from the sensor origin that grazes the circle (a silhouette edge of a convex object):
//! the circle's distance from the ray's line equals its radius, to within sigma_m.
struct TangentRay {
  double angle_rad = 0;  //!< Direction from the sensor origin [rad].
  double sigma_m = 0;    //!< 1-sigma of the tangency, as a distance at the object [m].
};

struct CircleFitOptions {
  double point_sigma_m = 0.01;  //!< Expected radial noise of a point [m]; weighs tangent rays.
  int max_iterations = 15;
  double tolerance_m = 1e-6;  //!< Stop when an update moves the circle less than this [m].
};

struct CircleFit {
  bool ok = false;  //!< False when the points define no circle.
  Eigen::Vector2d center_m = Eigen::Vector2d::Zero();
  double radius_m = 0;
  //! Covariance of (cx, cy, r) [m^2], from the Gauss-Newton normal matrix and the residuals.
  Eigen::Matrix3d covariance_m2 = Eigen::Matrix3d::Zero();
  double rms_residual_m = 0;  //!< RMS geometric residual of the points [m].
  double rss_m2 = 0;          //!< Sum of squared point residuals [m^2].
  int iterations = 0;
};

//! Kasa's algebraic fit (least squares on x^2 + y^2 + D x + E y + F = 0): fast, biased to small
//! radii on short arcs; the start for FitCircle.
CircleFit FitCircleAlgebraic(std::span<const Eigen::Vector2d> points);

//! Geometric fit min sum (|p - c| - r)^2 (+ weighted tangent-ray terms) from the algebraic start;
//! `convex_toward_origin` keeps the centre farther from the sensor than the points (we see the
//! near side of a cylinder), restarting from behind the points if the start is on the wrong side.
CircleFit FitCircle(std::span<const Eigen::Vector2d> points, std::span<const TangentRay> tangents,
                    const CircleFitOptions& options, bool convex_toward_origin = true);

struct LineFit {
  bool ok = false;
  Eigen::Vector2d centroid_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d direction = Eigen::Vector2d::UnitX();  //!< Unit vector along the line.
  double length_m = 0;        //!< Extent of the points along the line [m].
  double rms_residual_m = 0;  //!< RMS perpendicular distance [m].
  double rss_m2 = 0;
};
//! Total least squares line (principal axis of the points).
LineFit FitLine(std::span<const Eigen::Vector2d> points);

//! The line that minimises the squared range residuals (along the rays from the sensor origin,
//! the direction a LIDAR's noise has), by reweighted total least squares from the chord of the
//! first and last point. Where the range noise is larger than the segment's extent across the
//! rays, FitLine's principal axis turns along the rays (a "surface" no sensor could see); this
//! one cannot. rss_m2 and rms_residual_m are range residuals.
LineFit FitLineAlongRays(std::span<const Eigen::Vector2d> points);

//! Sum of squared range residuals of the points to a circle: measured range minus the range at
//! which the point's ray enters the circle (for a ray that misses it, the point's distance to
//! the circle) [m^2].
double CircleRangeRss(std::span<const Eigen::Vector2d> points, const Eigen::Vector2d& center_m,
                      double radius_m);

//! With both silhouettes (two tangents) the circle is one parameter, its distance along their
//! bisector: the least sum of squared range residuals over the circles tangent to both whose
//! centre lies behind the points' centroid [m^2]; +inf without two tangents. FitCircle falls
//! back to that circle when the geometric fit settles in front of the points.
double SilhouetteCircleRangeRss(std::span<const Eigen::Vector2d> points,
                                std::span<const TangentRay> tangents);

}  // namespace armplan::perception
