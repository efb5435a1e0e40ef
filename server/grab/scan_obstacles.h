// What the LIDAR sees, as the planner's obstacles (docs/GRAB.md "Obstacles"): a circle is a
// vertical cylinder padded by its centre's uncertainty, a flat face (a line segment: a box side, a
// wall) a box behind the visible face, extended by its uncertainty along and across the face.
// Pure geometry: the grab's BuildScene calls it for every segment that is not the target.
//
//   ScanObstacleOptions o{...};
//   collision::BoxObstacle box = FaceBox(face, lidar_xy_m, o);
#pragma once

#include <Eigen/Core>

#include "planner/collision/collision_world.h"
#include "planner/perception/target_detector.h"

namespace armplan::grab {

struct ScanObstacleOptions {
  double padding_sigmas = 2.0;     //!< A circle's radius grows by this many centre sigmas ...
  double max_padding_m = 0.02;     //!< ... but by no more than this [m].
  double range_sigma_m = 0.01;     //!< The sensor's range noise: a face's sigma at least [m].
  //! The scan shows a face's front only: the box reaches this far behind it, the face's length
  //! within [min_depth_m, max_depth_m] (a footprint as deep as it is wide, docs/GRAB.md) [m].
  double min_depth_m = 0.05;
  double max_depth_m = 0.15;
  double z_min_m = 0, z_max_m = 0.5;  //!< The scan sees one plane: ground to this height [m].
};

//! The box of a flat face (shape kLine) seen from the LIDAR at lidar_xy_m (arm base frame): from
//! padding_sigmas x max(range sigma, fit rms) in front of the face to the depth behind it (away
//! from the LIDAR), as long as the face plus, at either end, the ray spacing there (the face may
//! go on unseen to the next ray) and padding_sigmas x the range sigma.
collision::BoxObstacle FaceBox(const perception::Target& face, const Eigen::Vector2d& lidar_xy_m,
                               const ScanObstacleOptions& o);

//! A circle's cylinder: its fitted radius plus padding_sigmas x its centre's sigma (capped).
collision::CylinderObstacle CircleCylinder(const perception::Target& circle,
                                           const ScanObstacleOptions& o);

}  // namespace armplan::grab
