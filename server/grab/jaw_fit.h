// Before any motion: do the jaws span the target, and is there room for a finger beside it?
// Pure geometry from the arm config's gripper description (docs/GRAB.md "Refused before any
// motion"): the grab asks this as soon as it knows its target, and refuses with the numbers.
//
//   JawFitQuery q{.target_xy_m = xy, .radius_m = r, .jaw_clearance_m = 0.02,
//                 .approach_distance_m = 0.05, .others = {...}};
//   if (Status s = CheckJawFit(model, q); !s.ok()) return s;  // OUT_OF_RANGE / FAILED_PRECONDITION
#pragma once

#include <Eigen/Core>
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
  std::vector<NearbyCylinder> others;  //!< Every other cylinder seen (not the target).
};

//! OUT_OF_RANGE when 2 r + clearance is wider than the jaws open or the level grasp would put
//! the target into the palm (MaxLevelGraspRadius); FAILED_PRECONDITION when another cylinder
//! stands in the strip a finger sweeps beside the target along the radial approach. OK else.
Status CheckJawFit(const ArmModel& model, const JawFitQuery& query);

}  // namespace armplan::grab
