// CollisionWorld queries, the planner's hot path: the arm's pose for a state, then cheap bounds
// (segment AABBs, a 2-D bound for vertical cylinders, analytic capsule tests against the ground
// and between links), closed-form tests against boxes, and FCL's narrow phase only for the
// cylinder pairs that may touch; and clearance.
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/distance.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "planner/collision/internal/analytic_distance.h"
#include "planner/collision/internal/collision_world_impl.h"

namespace armplan::collision {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

constexpr int kFirstSelfLink = static_cast<int>(BodyKind::kLeftFinger);

double PointSegmentDistance2d(double px, double py, const Vector3d& a, const Vector3d& b) {
  const double dx = b.x() - a.x(), dy = b.y() - a.y();
  const double len_sq = dx * dx + dy * dy;
  double t = len_sq > 0 ? ((px - a.x()) * dx + (py - a.y()) * dy) / len_sq : 0;
  t = std::clamp(t, 0.0, 1.0);
  return std::hypot(a.x() + t * dx - px, a.y() + t * dy - py);
}

// Closest distance between segments p1-q1 and p2-q2 (Ericson, Real-Time Collision Detection
// 5.1.9).
double SegmentSegmentDistance(const Vector3d& p1, const Vector3d& q1, const Vector3d& p2,
                              const Vector3d& q2) {
  const Vector3d d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  constexpr double kEps = 1e-12;
  double s = 0, t = 0;
  if (a <= kEps && e <= kEps) return r.norm();
  if (a <= kEps) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= kEps) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > kEps ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0) {
        t = 0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1) {
        t = 1;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return (p1 + d1 * s - (p2 + d2 * t)).norm();
}

// Distance between two axis-aligned boxes (0 when they overlap).
double BoxDistance(const Vector3d& lo1, const Vector3d& hi1, const Vector3d& lo2,
                   const Vector3d& hi2) {
  const Vector3d gap = (lo2 - hi1).cwiseMax(lo1 - hi2).cwiseMax(0.0);
  return gap.norm();
}

fcl::Transform3d SegmentTransform(const Vector3d& a, const Vector3d& b, const Matrix3d& rot) {
  fcl::Transform3d tf = fcl::Transform3d::Identity();
  tf.linear() = rot;
  tf.translation() = 0.5 * (a + b);
  return tf;
}

void CapsuleBounds(const Capsule& c, Vector3d* lo, Vector3d* hi) {
  *lo = c.a_m.cwiseMin(c.b_m) - Vector3d::Constant(c.radius_m);
  *hi = c.a_m.cwiseMax(c.b_m) + Vector3d::Constant(c.radius_m);
}

bool Overlap(const Vector3d& lo1, const Vector3d& hi1, const Vector3d& lo2, const Vector3d& hi2) {
  return (lo1.array() <= hi2.array()).all() && (lo2.array() <= hi1.array()).all();
}

analytic::OrientedBox ObstacleBox(const Obstacle& o) {
  return {o.center, o.rot_t.transpose(), o.half};
}

bool Narrow(const fcl::CollisionGeometryd* g, const fcl::Transform3d& tf, const Obstacle& o) {
  fcl::CollisionRequestd request;
  fcl::CollisionResultd result;
  return fcl::collide(g, tf, o.geometry.get(), o.tf, request, result) > 0;
}

// Obstacles through the DynamicAABBTree: one tree query per moving body.
struct TreeQuery {
  const CollisionWorld::Impl* impl;
  const ArmPose* pose;
  int link;  // kNumLinkCapsules for the held object
  const Obstacle* hit = nullptr;
};

bool TreeCallback(fcl::CollisionObjectd* a, fcl::CollisionObjectd* b, void* data) {
  auto* q = static_cast<TreeQuery*>(data);
  auto* o = static_cast<const Obstacle*>(a->getUserData());
  if (o == nullptr) o = static_cast<const Obstacle*>(b->getUserData());
  if (o == nullptr) return false;
  const bool hit = q->link == kNumLinkCapsules ? q->impl->AttachedHits(*q->pose, *o)
                                               : !q->impl->SkipPair(q->link, *o) &&
                                                     q->impl->CapsuleHits(*q->pose, q->link, *o);
  if (hit) q->hit = o;
  return hit;
}

}  // namespace

inline ArmPose CollisionWorld::Impl::Pose(const ArmJoints& q) const {
  const kinematics::LinkFrames f = kin.Frames(q, gripper_reach_m);
  const GripperGeometry& g = model.geometry.gripper;
  ArmPose p;
  const Vector3d shoulder = f.upper_arm.translation(), elbow = f.forearm.translation(),
                 wrist = f.gripper.translation();
  const Matrix3d rg = f.gripper.linear();
  const Vector3d palm_end = wrist + g.palm_reach_m * rg.col(2);
  p.capsules[0] = {shoulder, elbow, radius[0]};
  p.rotations[0] = f.upper_arm.linear();
  p.capsules[1] = {elbow, wrist, radius[1]};
  p.rotations[1] = f.forearm.linear();
  p.capsules[2] = {wrist, palm_end, radius[2]};
  p.rotations[2] = rg;
  for (int k = 0; k < 2; ++k) {
    const double sign = k == 0 ? 1.0 : -1.0;
    const Matrix3d rf = rg * finger_turn[k];
    const Vector3d pivot = palm_end + sign * g.pivot_offset_m * rg.col(0);
    p.capsules[3 + k] = {pivot, pivot + finger_reach_m * rf.col(2), radius[3 + k]};
    p.rotations[3 + k] = rf;
  }
  if (scene.attached) {
    const AttachedCylinder& a = *scene.attached;
    p.has_attached = true;
    // FCL cylinders run along their z: turn the tool frame so that z is the tool's y.
    p.attached_tf = fcl::Transform3d::Identity();
    static const Matrix3d kToolYUp =
        Eigen::AngleAxisd(-std::numbers::pi / 2, Vector3d::UnitX()).toRotationMatrix();
    p.attached_tf.linear() = rg * kToolYUp;
    const Vector3d axis = rg.col(1);
    const Vector3d centre = f.tool.translation() + a.axis_offset_m * axis;
    p.attached_tf.translation() = centre;
    const double r = a.radius_m + a.padding_m, h = 0.5 * a.height_m + a.padding_m;
    Vector3d extent;
    for (int i = 0; i < 3; ++i) {
      extent[i] = std::abs(axis[i]) * h + r * std::sqrt(std::max(0.0, 1 - axis[i] * axis[i]));
    }
    p.attached_lo = centre - extent;
    p.attached_hi = centre + extent;
  }
  return p;
}

inline void CollisionWorld::Impl::InnerSegment(const ArmPose& p, int k, Vector3d* a,
                                               Vector3d* b) const {
  const Vector3d step = inner_inset[k] * p.rotations[k].col(2);
  *a = p.capsules[k].a_m + step;
  *b = p.capsules[k].b_m - step;
}

inline analytic::OrientedBox CollisionWorld::Impl::LinkBox(const ArmPose& p, int k) const {
  return {0.5 * (p.capsules[k].a_m + p.capsules[k].b_m), p.rotations[k], box_half[k]};
}

inline std::array<Vector3d, 8> CollisionWorld::Impl::BoxCorners(const ArmPose& p, int k) const {
  const Vector3d c = 0.5 * (p.capsules[k].a_m + p.capsules[k].b_m);
  const Matrix3d& rot = p.rotations[k];
  std::array<Vector3d, 8> out;
  for (int i = 0; i < 8; ++i) {
    const Vector3d s((i & 1) ? 1.0 : -1.0, (i & 2) ? 1.0 : -1.0, (i & 4) ? 1.0 : -1.0);
    out[i] = c + rot * s.cwiseProduct(box_half[k]);
  }
  return out;
}

inline double CollisionWorld::Impl::LowestZ(const ArmPose& p, int k) const {
  const Capsule& c = p.capsules[k];
  if (!is_box[k]) return std::min(c.a_m.z(), c.b_m.z()) - c.radius_m;
  const Matrix3d& rot = p.rotations[k];
  return 0.5 * (c.a_m.z() + c.b_m.z()) - std::abs(rot(2, 0)) * box_half[k].x() -
         std::abs(rot(2, 1)) * box_half[k].y() - std::abs(rot(2, 2)) * box_half[k].z();
}

// Link vs obstacle (a capsule, or a box inside its bounding capsule). Exact without FCL for a
// capsule when a vertical cylinder spans the segment's heights (every segment point's nearest
// cylinder point is then at its own height), and against boxes (analytic_distance.h); FCL's
// GJK decides a box link or the held object against a cylinder.
inline bool CollisionWorld::Impl::CapsuleHits(const ArmPose& p, int link, const Obstacle& o) const {
  const Capsule& c = p.capsules[link];
  Vector3d lo, hi;
  CapsuleBounds(c, &lo, &hi);
  if (!Overlap(lo, hi, o.lo, o.hi)) return false;
  if (o.vertical_cylinder) {
    const double d2 = PointSegmentDistance2d(o.cx, o.cy, c.a_m, c.b_m);
    if (d2 >= o.radius + c.radius_m) return false;
    // Exact for a capsule; for a box, its inner capsule touching is enough.
    Vector3d a = c.a_m, b = c.b_m;
    double r = c.radius_m;
    if (is_box[link]) {
      InnerSegment(p, link, &a, &b);
      r = inner_radius[link];
    }
    const double z_lo = std::min(a.z(), b.z()), z_hi = std::max(a.z(), b.z());
    if (z_lo >= o.z_min && z_hi <= o.z_max &&
        (!is_box[link] || PointSegmentDistance2d(o.cx, o.cy, a, b) < o.radius + r))
      return true;
  } else {
    const Vector3d a = o.rot_t * (c.a_m - o.center), b = o.rot_t * (c.b_m - o.center);
    const Vector3d r = Vector3d::Constant(c.radius_m);
    if (!Overlap(a.cwiseMin(b) - r, a.cwiseMax(b) + r, -o.half, o.half)) return false;
    // Closed form against a box: a capsule's segment-to-box distance, a box's separating axes.
    if (!is_box[link]) {
      return analytic::SegmentBoxSquaredDistanceLocal(a, b - a, o.half) <
             c.radius_m * c.radius_m;
    }
    return analytic::BoxesOverlap(LinkBox(p, link), ObstacleBox(o));
  }
  return Narrow(link_geometry[link].get(), SegmentTransform(c.a_m, c.b_m, p.rotations[link]), o);
}

inline bool CollisionWorld::Impl::AttachedHits(const ArmPose& p, const Obstacle& o) const {
  if (!Overlap(p.attached_lo, p.attached_hi, o.lo, o.hi)) return false;
  return Narrow(attached_geometry.get(), p.attached_tf, o);
}

inline bool CollisionWorld::Impl::SkipPair(int link, const Obstacle& o) const {
  return (link == 3 || link == 4) && o.ref.kind == BodyKind::kCylinder &&
         o.ref.index == finger_contact_cylinder;
}

// Self pairs that can touch: the upper arm against the fingers and the held object. The
// forearm and wrist U-brackets straddle the upper arm (the home pose folds the forearm down
// beside it), so the palm may pass beside the upper arm; forearm, palm and fingers are
// adjacent or rigidly apart. kFirstSelfLink is the first link checked against the upper arm.
inline bool CollisionWorld::Impl::SelfHit(const ArmPose& p, CollisionReport* report) const {
  const Capsule& ua = p.capsules[0];
  for (int k = kFirstSelfLink; k < kNumLinkCapsules; ++k) {
    const Capsule& c = p.capsules[k];
    if (SegmentSegmentDistance(ua.a_m, ua.b_m, c.a_m, c.b_m) >= ua.radius_m + c.radius_m) continue;
    bool hit = true;
    if (is_box[k]) {  // the bounding capsule touches: the inner one, or the exact distance
      Vector3d a, b;
      InnerSegment(p, k, &a, &b);
      if (SegmentSegmentDistance(ua.a_m, ua.b_m, a, b) >= ua.radius_m + inner_radius[k]) {
        hit = analytic::SegmentBoxDistance(ua.a_m, ua.b_m, LinkBox(p, k)) < ua.radius_m;
      }
    }
    if (hit) {
      if (report) *report = {true, {BodyKind::kUpperArm}, {static_cast<BodyKind>(k)}};
      return true;
    }
  }
  if (p.has_attached) {
    Vector3d lo, hi;
    CapsuleBounds(ua, &lo, &hi);
    if (Overlap(lo, hi, p.attached_lo, p.attached_hi)) {
      fcl::CollisionRequestd request;
      fcl::CollisionResultd result;
      if (fcl::collide(link_geometry[0].get(), SegmentTransform(ua.a_m, ua.b_m, p.rotations[0]),
                       attached_geometry.get(), p.attached_tf, request, result) > 0) {
        if (report) *report = {true, {BodyKind::kUpperArm}, {BodyKind::kAttachedObject}};
        return true;
      }
    }
  }
  return false;
}

// The smallest gap between the upper arm and the capsules SelfHit tests against it [m]
// (negative when they overlap); the held object's pair is not included.
inline double CollisionWorld::Impl::SelfMargin(const ArmPose& p) const {
  const Capsule& ua = p.capsules[0];
  double margin = std::numeric_limits<double>::infinity();
  for (int k = kFirstSelfLink; k < kNumLinkCapsules; ++k) {
    const Capsule& c = p.capsules[k];
    margin = std::min(
        margin, SegmentSegmentDistance(ua.a_m, ua.b_m, c.a_m, c.b_m) - ua.radius_m - c.radius_m);
  }
  return margin;
}

inline bool CollisionWorld::Impl::GroundHit(const ArmPose& p, CollisionReport* report) const {
  const double ground = model.collision.ground_z_m;
  for (int k = 0; k < kNumLinkCapsules; ++k) {
    if (LowestZ(p, k) < ground) {
      if (report) *report = {true, {static_cast<BodyKind>(k)}, {BodyKind::kGround}};
      return true;
    }
  }
  if (p.has_attached && p.attached_lo.z() < ground) {
    if (report) *report = {true, {BodyKind::kAttachedObject}, {BodyKind::kGround}};
    return true;
  }
  return false;
}

inline bool CollisionWorld::Impl::ObstacleHit(const ArmPose& p, CollisionReport* report) const {
  const int bodies = p.has_attached ? kNumLinkCapsules + 1 : kNumLinkCapsules;
  if (obstacles.size() >= kTreeMinObstacles) {
    for (int k = 0; k < bodies; ++k) {
      fcl::CollisionObjectd* obj = link_objects[k].get();
      if (k < kNumLinkCapsules) {
        obj->setTransform(SegmentTransform(p.capsules[k].a_m, p.capsules[k].b_m, p.rotations[k]));
      } else {
        obj->setTransform(p.attached_tf);
      }
      obj->computeAABB();
      TreeQuery query{this, &p, k};
      const_cast<fcl::DynamicAABBTreeCollisionManagerd&>(tree).collide(obj, &query, &TreeCallback);
      if (query.hit) {
        if (report) *report = {true, {static_cast<BodyKind>(k)}, query.hit->ref};
        return true;
      }
    }
    return false;
  }
  for (const Obstacle& o : obstacles) {
    for (int k = 0; k < kNumLinkCapsules; ++k) {
      if (!SkipPair(k, o) && CapsuleHits(p, k, o)) {
        if (report) *report = {true, {static_cast<BodyKind>(k)}, o.ref};
        return true;
      }
    }
    if (p.has_attached && AttachedHits(p, o)) {
      if (report) *report = {true, {BodyKind::kAttachedObject}, o.ref};
      return true;
    }
  }
  return false;
}

inline bool CollisionWorld::Impl::Collides(const ArmJoints& q, CollisionReport* report) const {
  ++checks;
  const ArmPose p = Pose(q);
  return GroundHit(p, report) || SelfHit(p, report) || ObstacleHit(p, report);
}

namespace {

// FCL's distance with its own GJK (GST_INDEP) to 1e-8 m. The default, libccd's GJK stopping at
// 1e-6, can stop millimetres short of the minimum: a palm capsule over the chassis' top face
// came out 30.7 mm against an exact 28.7 mm (collision_world_test, "ClearanceIsExact...").
double FclDistance(const fcl::CollisionGeometryd* g1, const fcl::Transform3d& tf1,
                   const fcl::CollisionGeometryd* g2, const fcl::Transform3d& tf2) {
  static const fcl::DistanceRequestd request = [] {
    fcl::DistanceRequestd r;
    r.gjk_solver_type = fcl::GST_INDEP;
    r.distance_tolerance = 1e-8;
    return r;
  }();
  fcl::DistanceResultd result;
  return fcl::distance(g1, tf1, g2, tf2, request, result);
}

// Signed distance from a point to an obstacle (negative inside: minus the depth) [m].
double SignedPointDistance(const Vector3d& p, const Obstacle& o) {
  if (o.vertical_cylinder) {
    const double dr = std::hypot(p.x() - o.cx, p.y() - o.cy) - o.radius;
    const double dz = std::max(o.z_min - p.z(), p.z() - o.z_max);
    return std::hypot(std::max(dr, 0.0), std::max(dz, 0.0)) + std::min(std::max(dr, dz), 0.0);
  }
  const Vector3d q = (o.rot_t * (p - o.center)).cwiseAbs() - o.half;
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

// The deepest point of segment a-b in an obstacle: min over the segment of the signed point
// distance, which is convex along it, by golden-section search [m]. Used once FCL reports a
// touch (FCL's own signed distance asserts on some capsule-box contacts, FCL #244 / 0.7.0).
double SignedSegmentDistance(const Vector3d& a, const Vector3d& b, const Obstacle& o) {
  constexpr double kInvPhi = 0.6180339887498949;
  auto f = [&](double t) { return SignedPointDistance(a + t * (b - a), o); };
  double lo = 0, hi = 1, x1 = hi - kInvPhi, x2 = kInvPhi, f1 = f(x1), f2 = f(x2);
  for (int i = 0; i < 48; ++i) {  // 0.618^48 < 1e-9 of the segment
    if (f1 < f2) {
      hi = x2, x2 = x1, f2 = f1, x1 = hi - kInvPhi * (hi - lo), f1 = f(x1);
    } else {
      lo = x1, x1 = x2, f1 = f2, x2 = lo + kInvPhi * (hi - lo), f2 = f(x2);
    }
  }
  return std::min({f(0), f(1), f1, f2});
}

// A touching box whose inner capsule and corners all stay outside: its depth is below what they
// resolve, and it still reads below zero.
constexpr double kTouchingDepthM = 1e-6;

double PointSegmentDistance(const Vector3d& p, const Vector3d& a, const Vector3d& b) {
  const Vector3d ab = b - a;
  const double len_sq = ab.squaredNorm();
  const double t = len_sq > 0 ? std::clamp((p - a).dot(ab) / len_sq, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

// The held cylinder's axis end points and radius, padding included: when it touches, its
// signed distance is taken as that of the capsule around its axis (which contains it).
void HeldAxis(const ArmPose& p, const fcl::Cylinderd& g, Vector3d* a, Vector3d* b) {
  const Vector3d axis = p.attached_tf.linear().col(2), c = p.attached_tf.translation();
  *a = c - 0.5 * g.lz * axis;
  *b = c + 0.5 * g.lz * axis;
}

}  // namespace

// Distance from one moving body to an obstacle: 0 when touching, or with signed_distance minus
// the depth of the body's deepest axis point less its radius (the true distance outside).
// Pairs whose bounds lie at least `best` apart are skipped.
inline double CollisionWorld::Impl::BodyObstacleDistance(const ArmPose& p, int body,
                                                         const Obstacle& o, double best,
                                                         bool signed_distance,
                                                         bool bounding) const {
  Vector3d lo, hi, axis_a, axis_b;
  double radius;
  const fcl::CollisionGeometryd* g;
  fcl::Transform3d tf;
  const bool box = body < kNumLinkCapsules && is_box[body] && !bounding;
  if (body < kNumLinkCapsules) {
    const Capsule& c = p.capsules[body];
    CapsuleBounds(c, &lo, &hi);
    axis_a = c.a_m, axis_b = c.b_m, radius = c.radius_m;
    // A box's depth is taken as that of its inner capsule (inside the box).
    if (box) InnerSegment(p, body, &axis_a, &axis_b), radius = inner_radius[body];
    g = is_box[body] && bounding ? bounding_capsule[body].get() : link_geometry[body].get();
    tf = SegmentTransform(c.a_m, c.b_m, p.rotations[body]);
  } else {
    lo = p.attached_lo, hi = p.attached_hi;
    HeldAxis(p, *attached_geometry, &axis_a, &axis_b);
    radius = attached_geometry->radius;
    if (bounding) CapsuleBounds({axis_a, axis_b, radius}, &lo, &hi);  // its bounding capsule's
    g = attached_geometry.get();
    tf = p.attached_tf;
  }
  // A bound of 0 says nothing of the depth, so a signed query skips only bounds apart.
  const double bound = BoxDistance(lo, hi, o.lo, o.hi);
  if (bound >= best && (!signed_distance || bound > 0)) return best;
  double d;
  const double z_lo = std::min(axis_a.z(), axis_b.z()), z_hi = std::max(axis_a.z(), axis_b.z());
  // A capsule: a link's, a box's bounding one, or with `bounding` the held cylinder's (the
  // capsule of its radius about its whole axis contains it).
  const bool capsule = body < kNumLinkCapsules ? !box : bounding;
  if (capsule && o.vertical_cylinder && z_lo >= o.z_min && z_hi <= o.z_max) {
    // Exact without FCL: every axis point's nearest cylinder point is at its own height.
    d = PointSegmentDistance2d(o.cx, o.cy, axis_a, axis_b) - o.radius - radius;
  } else if (capsule && o.vertical_cylinder) {
    // The larger of the horizontal and the vertical gap bounds the distance from below (a far
    // pair is skipped on it); else the least signed distance along the segment (convex).
    const double horizontal = PointSegmentDistance2d(o.cx, o.cy, axis_a, axis_b) - o.radius;
    const double vertical = std::max(o.z_min - z_hi, z_lo - o.z_max);
    const double lower = std::max(horizontal, vertical) - radius;
    if (lower >= best && lower > 0) return best;
    d = SignedSegmentDistance(axis_a, axis_b, o) - radius;
  } else if (capsule) {
    // Closed form: the segment's distance to a box, less the radius.
    d = analytic::SegmentBoxDistance(axis_a, axis_b, ObstacleBox(o)) - radius;
  } else if (box && !o.vertical_cylinder) {
    d = analytic::BoxBoxDistance(LinkBox(p, body), ObstacleBox(o));
  } else {
    d = FclDistance(g, tf, o.geometry.get(), o.tf);
  }
  if (d > 0) return d;
  if (!signed_distance) return 0.0;
  double depth = std::min(0.0, SignedSegmentDistance(axis_a, axis_b, o) - radius);
  if (box) {  // a corner may reach deeper than the inner capsule; touching is below zero
    for (const Vector3d& corner : BoxCorners(p, body)) {
      depth = std::min(depth, SignedPointDistance(corner, o));
    }
    depth = std::min(depth, -kTouchingDepthM);
  }
  return depth;
}

inline ClearanceReport CollisionWorld::Impl::Clearance(const ArmJoints& q, bool signed_distance,
                                                       bool bounding) const {
  ++checks;
  const ArmPose p = Pose(q);
  ClearanceReport best{std::numeric_limits<double>::infinity(), {}, {}};
  auto consider = [&](double d, BodyRef a, BodyRef b) {
    if (d < best.distance_m) best = {signed_distance ? d : std::max(0.0, d), a, b};
  };
  const double ground = model.collision.ground_z_m;
  for (int k = 0; k < kNumLinkCapsules; ++k) {
    consider(LowestZ(p, k) - ground, {static_cast<BodyKind>(k)}, {BodyKind::kGround});
  }
  if (p.has_attached) {
    consider(p.attached_lo.z() - ground, {BodyKind::kAttachedObject}, {BodyKind::kGround});
  }
  const Capsule& ua = p.capsules[0];
  for (int k = kFirstSelfLink; k < kNumLinkCapsules; ++k) {
    const Capsule& c = p.capsules[k];
    // For a box a lower bound (its bounding capsule); the exact segment-to-box distance when that
    // bound could be the closest.
    double d = SegmentSegmentDistance(ua.a_m, ua.b_m, c.a_m, c.b_m) - ua.radius_m - c.radius_m;
    if (is_box[k] && !bounding && (d < best.distance_m || signed_distance)) {
      d = analytic::SegmentBoxDistance(ua.a_m, ua.b_m, LinkBox(p, k)) - ua.radius_m;
      if (d <= 0) {
        Vector3d a, b;
        InnerSegment(p, k, &a, &b);
        d = std::min(0.0,
                     SegmentSegmentDistance(ua.a_m, ua.b_m, a, b) - ua.radius_m - inner_radius[k]);
        for (const Vector3d& corner : BoxCorners(p, k)) {
          d = std::min(d, PointSegmentDistance(corner, ua.a_m, ua.b_m) - ua.radius_m);
        }
        d = signed_distance ? std::min(d, -kTouchingDepthM) : 0.0;
      }
    }
    consider(d, {BodyKind::kUpperArm}, {static_cast<BodyKind>(k)});
  }
  if (p.has_attached) {  // the held object against the upper arm, as Collides checks it
    Vector3d lo, hi;
    CapsuleBounds(ua, &lo, &hi);
    if (bounding) {  // the held cylinder's bounding capsule
      Vector3d a, b;
      HeldAxis(p, *attached_geometry, &a, &b);
      consider(SegmentSegmentDistance(ua.a_m, ua.b_m, a, b) - ua.radius_m -
                   attached_geometry->radius,
               {BodyKind::kUpperArm}, {BodyKind::kAttachedObject});
    } else if (BoxDistance(lo, hi, p.attached_lo, p.attached_hi) < best.distance_m ||
               signed_distance) {
      double d =
          FclDistance(link_geometry[0].get(), SegmentTransform(ua.a_m, ua.b_m, p.rotations[0]),
                      attached_geometry.get(), p.attached_tf);
      if (d <= 0 && signed_distance) {
        Vector3d a, b;
        HeldAxis(p, *attached_geometry, &a, &b);
        d = std::min(0.0, SegmentSegmentDistance(ua.a_m, ua.b_m, a, b) - ua.radius_m -
                              attached_geometry->radius);
      }
      consider(d, {BodyKind::kUpperArm}, {BodyKind::kAttachedObject});
    }
  }
  const int bodies = p.has_attached ? kNumLinkCapsules + 1 : kNumLinkCapsules;
  for (const Obstacle& o : obstacles) {
    for (int k = 0; k < bodies; ++k) {
      if (k < kNumLinkCapsules && SkipPair(k, o)) continue;
      consider(BodyObstacleDistance(p, k, o, best.distance_m, signed_distance, bounding),
               {static_cast<BodyKind>(k)}, o.ref);
    }
  }
  return best;
}

bool CollisionWorld::IsValid(const ArmJoints& q) const { return !impl_->Collides(q, nullptr); }

// The same pair tests as ObstacleHit's linear scan, over the scope's obstacles only: a pair
// left out has bounds that cannot meet the body's, which CapsuleHits and AttachedHits would
// refute first anyway.
inline bool CollisionWorld::Impl::ObstacleHitIn(const ArmPose& p, const MotionScope& scope) const {
  for (int k = 0; k < kNumLinkCapsules; ++k) {
    for (std::uint32_t i = scope.begin[k]; i < scope.begin[k + 1]; ++i) {
      const Obstacle& o = obstacles[scope.obstacles[i]];
      if (!SkipPair(k, o) && CapsuleHits(p, k, o)) return true;
    }
  }
  if (!p.has_attached) return false;
  for (std::uint32_t i = scope.begin[kNumLinkCapsules]; i < scope.begin[kNumLinkCapsules + 1];
       ++i) {
    if (AttachedHits(p, obstacles[scope.obstacles[i]])) return true;
  }
  return false;
}

MotionScope CollisionWorld::ScopeOfMotion(const ArmJoints& a, const ArmJoints& b,
                                          double max_displacement_m) const {
  const Impl& m = *impl_;
  const ArmPose pa = m.Pose(a), pb = m.Pose(b);
  const Vector3d grow = Vector3d::Constant(0.5 * max_displacement_m + 1e-9);
  MotionScope scope;
  scope.obstacles.reserve(8);
  for (int k = 0; k <= kNumLinkCapsules; ++k) {
    scope.begin[k] = static_cast<std::uint32_t>(scope.obstacles.size());
    Vector3d lo, hi;
    if (k < kNumLinkCapsules) {
      Vector3d lo_b, hi_b;
      CapsuleBounds(pa.capsules[k], &lo, &hi);
      CapsuleBounds(pb.capsules[k], &lo_b, &hi_b);
      lo = lo.cwiseMin(lo_b);
      hi = hi.cwiseMax(hi_b);
    } else if (pa.has_attached) {
      lo = pa.attached_lo.cwiseMin(pb.attached_lo);
      hi = pa.attached_hi.cwiseMax(pb.attached_hi);
    } else {
      continue;
    }
    lo -= grow;
    hi += grow;
    for (std::size_t i = 0; i < m.obstacles.size(); ++i) {
      if (Overlap(lo, hi, m.obstacles[i].lo, m.obstacles[i].hi)) {
        scope.obstacles.push_back(static_cast<std::uint32_t>(i));
      }
    }
  }
  scope.begin[kNumLinkCapsules + 1] = static_cast<std::uint32_t>(scope.obstacles.size());
  // Free space: nothing in reach, the swept boxes above the ground, no held object (its pair
  // with the upper arm is FCL's), and the self pairs clear: relative to the upper arm only the
  // elbow and the wrist roll move the other capsules, by at most `relative` along the motion,
  // so a pair's gap, at least its value at either end less what moved since or until then,
  // stays positive when the two ends' gaps add up to more than `relative`.
  if (!scope.obstacles.empty() || pa.has_attached) return scope;
  const double ground = m.model.collision.ground_z_m;
  for (int k = 0; k < kNumLinkCapsules; ++k) {
    const double z_lo = std::min({pa.capsules[k].a_m.z(), pa.capsules[k].b_m.z(),
                                  pb.capsules[k].a_m.z(), pb.capsules[k].b_m.z()}) -
                        pa.capsules[k].radius_m - grow.z();
    if (z_lo <= ground) return scope;
  }
  const std::array<double, kNumArmJoints> lever = JointLeverArms_m();
  const double relative = lever[2] * std::abs(b[2] - a[2]) + lever[3] * std::abs(b[3] - a[3]);
  const double gap_a = m.SelfMargin(pa), gap_b = m.SelfMargin(pb);
  scope.free = gap_a > 0 && gap_b > 0 && gap_a + gap_b > relative;
  return scope;
}

bool CollisionWorld::IsValid(const ArmJoints& q, const MotionScope& scope) const {
  if (scope.free) return true;
  const Impl& m = *impl_;
  ++m.checks;
  const ArmPose p = m.Pose(q);
  return !m.GroundHit(p, nullptr) && !m.SelfHit(p, nullptr) && !m.ObstacleHitIn(p, scope);
}

CollisionReport CollisionWorld::Check(const ArmJoints& q) const {
  CollisionReport report;
  impl_->Collides(q, &report);
  return report;
}

ClearanceReport CollisionWorld::Clearance(const ArmJoints& q) const {
  return impl_->Clearance(q, /*signed_distance=*/false);
}

ClearanceReport CollisionWorld::SignedClearance(const ArmJoints& q) const {
  return impl_->Clearance(q, /*signed_distance=*/true);
}

ClearanceReport CollisionWorld::SignedClearanceBound(const ArmJoints& q) const {
  return impl_->Clearance(q, /*signed_distance=*/true, /*bounding=*/true);
}

std::array<Capsule, kNumLinkCapsules> CollisionWorld::LinkCapsules(const ArmJoints& q) const {
  return impl_->Pose(q).capsules;
}

double CollisionWorld::YawLeverArm_m(const ArmJoints& q) const {
  // The horizontal distance is convex, so a capsule's largest is at a segment end plus radius.
  const ArmPose p = impl_->Pose(q);
  double r = 0;
  for (const Capsule& c : p.capsules) {
    r = std::max({r, c.a_m.head<2>().norm() + c.radius_m, c.b_m.head<2>().norm() + c.radius_m});
  }
  if (p.has_attached) {  // the farthest corner of its bounding box
    const Eigen::Vector3d far = p.attached_lo.cwiseAbs().cwiseMax(p.attached_hi.cwiseAbs());
    r = std::max(r, far.head<2>().norm());
  }
  return r;
}

}  // namespace armplan::collision
