// Twin internals shared by twin.cc (the world) and twin_events.cc (what its contacts mean).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <string>

#include "drivers/twin/twin.h"

namespace armplan::twin {
namespace internal {

// Row i of a MuJoCo array of N-vectors (body_pos, xpos, xquat, site_xmat, ...), indexed in
// ptrdiff_t so the offset never overflows int.
template <std::ptrdiff_t N, typename T>
T* RowOf(T* array, int i) {
  return array + N * i;
}

// What a geom is, for contacts and events.
enum Role : int { kNone = 0, kArmLink = 1, kFingerRight = 2, kFingerLeft = 3, kWorld = 4 };
constexpr int kObjectRoleBase = 10;  // role of free object i is kObjectRoleBase + i

}  // namespace internal

struct Twin::Object {
  std::string name;
  bool is_static = false;
  int body = -1;
  int qpos = -1, dof = -1;                                 // free joint addresses (-1 when static)
  double rest_z_m = 0;                                     // height of the centre when standing
  Eigen::Vector2d reference_xy = Eigen::Vector2d::Zero();  // where it last came to rest
  bool reference_valid = true;
  bool push_reported = false;
  bool grasped = false;          // debounced: see TwinOptions::grasp_end_s
  bool fingers_on_both = false;  // this step: both fingers touch it (pushes are judged by this)
  // Since when (simulated [s]) both fingers have not touched it while grasped (< 0: they do),
  // and whether it was in the air then.
  double grasp_lost_s = -1;
  bool grasp_lost_in_air = false;
  double grasp_lost_height_m = 0;
  bool tipped = false;
  // Carried at this velocity (world frame) until the arm first touches it ("conveyor").
  Eigen::Vector2d carry_m_per_s = Eigen::Vector2d::Zero();
  bool carried = false;
  std::array<double, 4> carry_quat{1, 0, 0, 0};  // held while carried
};

}  // namespace armplan::twin
