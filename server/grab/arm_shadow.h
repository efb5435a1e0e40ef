// The arm's own shadow in the scan (docs/GRAB.md "The shadow move"): the sectors of the LIDAR's
// view that the arm's links hide where they cross the scan plane (at neutral the upper arm stands
// 0.11 m in front of the LIDAR and hides some +-14 degrees straight ahead, where targets are).
// Pure geometry from the collision model's padded link capsules and the LIDAR mount.
//
//   std::vector<ShadowSector> s = ArmShadow(world.LinkCapsules(q), model);
//   if (InShadow(s, xy_m, model)) ...  // the scan cannot see a target there
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

#include "planner/collision/collision_world.h"
#include "planner/model/arm_model.h"

namespace armplan::grab {

//! Bearings in the LIDAR frame (CCW from its +x) [rad] hidden beyond range_m from the LIDAR [m].
struct ShadowSector {
  double bearing_min_rad = 0, bearing_max_rad = 0;
  double range_m = 0;
};

//! The sectors the capsules hide where they cross the LIDAR's scan plane (lidar_mount.z_m), each
//! cross-section a disc; overlapping sectors merged (the nearer range kept).
std::vector<ShadowSector> ArmShadow(
    const std::array<collision::Capsule, collision::kNumLinkCapsules>& capsules,
    const ArmModel& model);

//! Whether a cylinder of radius_m standing at xy_m (arm base frame) is wholly hidden: its whole
//! silhouette within one sector, and it beyond that sector's range.
bool InShadow(const std::vector<ShadowSector>& sectors, const Eigen::Vector2d& xy_m,
              double radius_m, const ArmModel& model);

}  // namespace armplan::grab
