// Before any motion: do the jaws span the target, and is there room for a finger beside it?
// Pure geometry from the arm config's gripper description (docs/GRAB.md "Refused before any
// motion"): the grab asks this as soon as it knows its target, and refuses with the numbers.
//
//   JawFitQuery q{.target_xy_m = xy, .radius_m = r, .jaw_clearance_m = 0.02,
//                 .approach_distance_m = 0.05, .others = {...}};
//   if (Status s = CheckJawFit(model, q); !s.ok()) return s;  // OUT_OF_RANGE / FAILED_PRECONDITION
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "common/status.h"
#include "planner/model/arm_model.h"

namespace armplan::grab {

//! Another cylinder standing near the target (arm base frame).
struct NearbyCylinder {
  Eigen::Vector2d xy_m = Eigen::Vector2d::Zero();
  double radius_m = 0;
};

struct JawFitQuery {
  Eigen::Vector2d target_xy_m = Eigen::Vector2d::Zero();  //!< The target's axis [m].
  double radius_m = 0;             //!< The target's radius [m].
  double jaw_clearance_m = 0;      //!< The jaws open to the target's diameter + this [m].
  double approach_distance_m = 0;  //!< The level approach starts this far short [m].
  //! The radius the target's silhouette in the scan implies (SilhouetteRadius), 0 if unknown
  //! [m]. The too-wide refusal takes the larger of it and radius_m: at sigma 10 mm a free circle
  //! fit of a 41 mm cylinder can come out at 29 mm, while the rays' angular extent barely moves.
  double silhouette_radius_m = 0;
  //! With one end of its arc hidden the silhouette is a lower bound: the radius its ranges and
  //! its free end imply (OneEdgeRadius over the fused looks), 0 if not hidden [m]. The too-wide
  //! refusal takes the largest of the three.
  double hidden_arc_radius_m = 0;
  std::vector<NearbyCylinder> others;  //!< Every other cylinder seen (not the target).
};

//! The radius of a cylinder whose silhouette spans rays_spanned rays (last - first + 1) at
//! increment_rad apart, its axis range_m from the LIDAR: r = D sin(half the span), the span
//! counted as rays_spanned steps (each edge ray lies within a step of its tangent, half a step on
//! average). Independent of the range noise but for D's; 0 for no rays or no range.
double SilhouetteRadius(double range_m, std::size_t rays_spanned, double increment_rad);

//! One ray of a target's arc: its angle in the LIDAR frame and its measured range [rad, m].
struct ArcRay {
  double angle_rad = 0;
  double range_m = 0;
};

//! The radius of a standing cylinder from an arc whose one end is hidden (a nearer surface, e.g.
//! the arm, covers it), so that its ray count says only how wide it is at least: the free end's
//! ray is within a step of one tangent, so the axis bearing is b0 = free_edge + toward (theta -
//! step / 2) for the silhouette's half angle theta, and every ray's range is D g(a, theta) with
//! g = cos a - sqrt(sin^2 theta - sin^2 a) (a from b0), linear in D. Over theta (quarter-step
//! grid, every ray inside the silhouette) the least squares D; the best theta's r = D sin theta.
//! Unbiased under zero-mean range noise; one 10 mm-noise scan scatters it by 5-8 mm for 15-41 mm
//! radii, so the grab pools the rays of its fused looks (jaw_fit_test). toward: +1 when the hidden
//! end (and the axis) lies at larger angles than the free end, -1 else. 0 with fewer than 6 rays.
double OneEdgeRadius(const std::vector<ArcRay>& rays, double free_edge_rad, int toward,
                     double increment_rad);

//! OUT_OF_RANGE when 2 r + clearance is wider than the jaws open or the level grasp would put
//! the target into the palm (MaxLevelGraspRadius); FAILED_PRECONDITION when another cylinder
//! stands in the strip a finger sweeps beside the target along the radial approach. OK else.
Status CheckJawFit(const ArmModel& model, const JawFitQuery& query);

}  // namespace armplan::grab
