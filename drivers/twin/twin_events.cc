// The twin's events: collisions, grasps, releases, drops, tips and pushes, from MuJoCo's contacts.
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>

#include "common/str_format.h"
#include "drivers/twin/internal/twin_object.h"
#include "drivers/twin/twin.h"

namespace armplan::twin {

using internal::kArmLink;
using internal::kFingerLeft;
using internal::kFingerRight;
using internal::kObjectRoleBase;
using internal::kWorld;
using internal::RowOf;

const char* EventKindName(EventKind kind) {
  switch (kind) {
    case EventKind::kTipped:
      return "tipped";
    case EventKind::kPushed:
      return "pushed";
    case EventKind::kGrasped:
      return "grasped";
    case EventKind::kReleased:
      return "released";
    case EventKind::kDropped:
      return "dropped";
    case EventKind::kCollision:
      return "collision";
    case EventKind::kUnsafeCommand:
      return "unsafe_command";
  }
  return "unknown";
}

// What this step's contacts say: per object, which fingers touch it and whether something
// holds it up; and the arm's (geom, geom) pairs touching anything but an object.
struct Twin::Contacts {
  std::vector<char> right, left, supported;
  std::vector<std::pair<int, int>> touching;
};

Twin::Contacts Twin::ScanContactsLocked() {
  Contacts c{std::vector<char>(objects_.size(), 0),
             std::vector<char>(objects_.size(), 0),
             std::vector<char>(objects_.size(), 0),
             {}};
  for (int i = 0; i < d_->ncon; ++i) {
    const mjContact& con = d_->contact[i];
    int g1 = con.geom1, g2 = con.geom2;
    int r1 = geom_role_[static_cast<std::size_t>(g1)],
        r2 = geom_role_[static_cast<std::size_t>(g2)];
    if (r1 > r2) std::swap(r1, r2), std::swap(g1, g2);
    if (r2 >= kObjectRoleBase) {
      const std::size_t obj = static_cast<std::size_t>(r2 - kObjectRoleBase);
      if (r1 == kFingerRight) c.right[obj] = 1;
      if (r1 == kFingerLeft) c.left[obj] = 1;
      if (r1 == kWorld || r1 >= kObjectRoleBase) c.supported[obj] = 1;
      if (r1 >= kObjectRoleBase) c.supported[static_cast<std::size_t>(r1 - kObjectRoleBase)] = 1;
      if (r1 == kArmLink) c.touching.emplace_back(g1, g2);
      // The arm's first touch takes a carried object off its conveyor.
      if (r1 == kArmLink || r1 == kFingerRight || r1 == kFingerLeft) objects_[obj].carried = false;
    } else if ((r1 == kArmLink || r1 == kFingerRight || r1 == kFingerLeft) && r2 == kWorld) {
      c.touching.emplace_back(g1, g2);
    }
  }
  return c;
}

void Twin::ReportCollisionsLocked(const std::vector<std::pair<int, int>>& touching) {
  const double now = d_->time;
  // A contact that flickers (a finger resting on the ground) is one collision: a pair is
  // reported again only after it has been apart for kCollisionGapS.
  constexpr double kCollisionGapS = 0.2;
  for (const auto& p : touching) {
    auto it = std::find_if(touching_.begin(), touching_.end(),
                           [&](const auto& seen) { return seen.first == p; });
    if (it == touching_.end() || now - it->second > kCollisionGapS) {
      const char* a = mj_id2name(m_, mjOBJ_GEOM, p.first);
      const char* b = mj_id2name(m_, mjOBJ_GEOM, p.second);
      events_.push_back({now, EventKind::kCollision, a ? a : "?",
                         std::string(a ? a : "?") + " - " + (b ? b : "?")});
    }
    if (it == touching_.end()) {
      touching_.emplace_back(p, now);
    } else {
      it->second = now;
    }
  }
}

void Twin::ReportGraspLocked(Object& o, bool grasped, bool supported, double height_m) {
  const double now = d_->time;
  o.fingers_on_both = grasped;
  if (grasped) {
    if (!o.grasped) events_.push_back({now, EventKind::kGrasped, o.name, ""});
    o.grasped = true;
    o.grasp_lost_s = -1;
    return;
  }
  if (!o.grasped) return;
  if (o.grasp_lost_s < 0) {  // where it was when the fingers let go: what the end is judged by
    o.grasp_lost_s = now;
    o.grasp_lost_height_m = height_m - o.rest_z_m;
    o.grasp_lost_in_air = !supported && o.grasp_lost_height_m > options_.drop_height_m;
  }
  if (now - o.grasp_lost_s < options_.grasp_end_s) return;  // a flicker of the contacts, so far
  events_.push_back({o.grasp_lost_s,
                     o.grasp_lost_in_air ? EventKind::kDropped : EventKind::kReleased, o.name,
                     StrFormat("centre %.3f m above its standing height", o.grasp_lost_height_m)});
  o.grasped = false;
  o.grasp_lost_s = -1;
}

void Twin::ReportTipLocked(Object& o, double tilt_rad) {
  if (!o.tipped && tilt_rad > options_.tip_threshold_rad) {
    o.tipped = true;
    events_.push_back({d_->time, EventKind::kTipped, o.name, StrFormat("tilt %.3f rad", tilt_rad)});
  }
}

void Twin::ReportPushLocked(Object& o, const Eigen::Vector2d& xy, double speed_m_per_s) {
  // A push is a displacement from where the object last came to rest, while not held.
  // On its conveyor (until the arm first touches it) an object's own motion is no push: the
  // reference follows it, so a push is measured from where the arm met it.
  const bool at_rest = speed_m_per_s < options_.rest_speed_m_per_s || o.carried;
  if (o.fingers_on_both) {
    o.reference_valid = false;
  } else if ((!o.reference_valid || o.push_reported || o.carried) && at_rest) {
    o.reference_xy = xy;
    o.reference_valid = true;
    o.push_reported = false;
  } else if (o.reference_valid && !o.push_reported &&
             (xy - o.reference_xy).norm() > options_.push_threshold_m) {
    o.push_reported = true;
    events_.push_back({d_->time, EventKind::kPushed, o.name,
                       StrFormat("moved %.3f m", (xy - o.reference_xy).norm())});
  }
}

void Twin::UpdateEventsLocked() {
  const Contacts c = ScanContactsLocked();
  ReportCollisionsLocked(c.touching);
  for (std::size_t i = 0; i < objects_.size(); ++i) {
    Object& o = objects_[i];
    if (o.is_static) continue;
    const double* p = RowOf<3>(d_->xpos, o.body);
    const double tilt = std::acos(std::clamp(RowOf<9>(d_->xmat, o.body)[8], -1.0, 1.0));
    const double speed =
        std::sqrt(d_->qvel[o.dof] * d_->qvel[o.dof] + d_->qvel[o.dof + 1] * d_->qvel[o.dof + 1] +
                  d_->qvel[o.dof + 2] * d_->qvel[o.dof + 2]);
    ReportGraspLocked(o, c.right[i] && c.left[i], c.supported[i], p[2]);
    ReportTipLocked(o, tilt);
    ReportPushLocked(o, Eigen::Vector2d(p[0], p[1]), speed);
  }
}

std::vector<TwinEvent> Twin::DrainEvents() {
  std::lock_guard lock(mutex_);
  std::vector<TwinEvent> out;
  out.swap(events_);
  return out;
}

}  // namespace armplan::twin
