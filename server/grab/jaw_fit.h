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
  std::vector<NearbyCylinder> others;  //!< Every other cylinder seen (not the target).
};

//! The radius of a cylinder whose silhouette spans rays_spanned rays (last - first + 1) at
//! increment_rad apart, its axis range_m from the LIDAR: r = D sin(half the span), the span
//! counted as rays_spanned steps (each edge ray lies within a step of its tangent, half a step on
//! average). Independent of the range noise but for D's; 0 for no rays or no range.
double SilhouetteRadius(double range_m, std::size_t rays_spanned, double increment_rad);

//! OUT_OF_RANGE when 2 r + clearance is wider than the jaws open or the level grasp would put
//! the target into the palm (MaxLevelGraspRadius); FAILED_PRECONDITION when another cylinder
//! stands in the strip a finger sweeps beside the target along the radial approach. OK else.
Status CheckJawFit(const ArmModel& model, const JawFitQuery& query);

}  // namespace armplan::grab
