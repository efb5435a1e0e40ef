// Where a held tube's axis crosses the LIDAR's scan plane, from the rays that hit it (calibrate
// auto, server/grab/calibrate_auto.cc). A tube whose axis leans phi from the plane's normal cuts
// the plane in an ellipse, not a circle: semi-axis r / cos(phi) along the axis' horizontal
// heading, r across it, centred on the axis' crossing. At the calibration's tilted poses (phi up
// to 0.6 rad) the long semi-axis is 3 mm longer than r, and a circle of radius r fitted to the arc
// sat up to 3 mm off the axis along the line of sight.
//
//   TubeSection t = HeldTubeSection(model, joints, lean_rad, 0.015, scan_xy_of_the_tube);
//   std::optional<Eigen::Vector2d> axis = FitTubeSection(t, arc);  // arc: the segment's rays
#pragma once

#include <Eigen/Core>
#include <optional>
#include <utility>
#include <vector>

#include "planner/model/arm_model.h"

namespace armplan::calibration {

//! A tilted cylinder's section by a horizontal plane, in that plane's frame (the scan frame).
struct TubeSection {
  Eigen::Vector2d center_m = Eigen::Vector2d::Zero();  //!< Where the axis crosses the plane [m].
  double radius_m = 0;                                 //!< The cylinder's radius [m].
  //! |cos| of the axis' angle from the plane's normal, in (0, 1] (1: upright, a circle).
  double cos_tilt = 1;
  //! The heading of the axis' projection into the plane, scan frame [rad]; the long semi-axis
  //! lies along it.
  double heading_rad = 0;
  double semi_major_m() const { return radius_m / cos_tilt; }
};

//! Range from the scan origin along the ray at angle_rad to the section's near side [m], or
//! nullopt when the ray misses it (or the origin is inside).
std::optional<double> SectionRange(const TubeSection& t, double angle_rad);

//! The bearings of the two rays from the scan origin that touch the section (smaller first) [rad],
//! or nullopt when the origin is inside it.
std::optional<std::pair<double, double>> SectionSilhouette(const TubeSection& t);

//! The rays of one scan that hit the tube: consecutive rays first..last of the scan.
struct TubeArc {
  double first_angle_rad = 0;      //!< Angle of the first ray of the segment [rad].
  double angle_increment_rad = 0;  //!< Between rays [rad], > 0.
  std::vector<double> ranges_m;    //!< One per ray from the first; NaN where a ray has no range.
};

//! The centre of t's shape that fits the arc, starting from t.center_m: the bearing midway
//! between the model's silhouette rays matches the one midway between the arc's end rays, and the
//! mean modelled range of the arc's central rays (within 0.7 of the half silhouette of the
//! bearing) matches their mean measured range, which is unbiased under additive range noise (as
//! grab's RefitNearPlace does for an upright cylinder; with cos_tilt = 1 it is the same fit).
//! nullopt when fewer than 3 central rays have a range, when it does not converge, or when the
//! arc is more than 3 rays wider or narrower than the fitted silhouette (merged with something
//! beside it, or partly hidden).
std::optional<Eigen::Vector2d> FitTubeSection(const TubeSection& t, const TubeArc& arc);

//! The section of a tube held in the jaws at joints q (as `model` maps them), its axis the
//! gripper's normal in the arm plane leaning lean_rad further (CalibrationParam::kHeldTubeTilt),
//! crossing the scan plane near center_sensor_m (the scan frame; it is only the starting point of
//! a fit). The tilt and heading come from `model`'s forward kinematics and LIDAR mount yaw.
TubeSection HeldTubeSection(const ArmModel& model, const ArmJoints& q, double lean_rad,
                            double radius_m, const Eigen::Vector2d& center_sensor_m);

}  // namespace armplan::calibration
