// CollisionWorld: analytic bounds first, FCL narrow phase for the pairs that may touch.
#include "planner/collision/collision_world.h"

#include <fcl/broadphase/broadphase_dynamic_AABB_tree.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/geometry/shape/cylinder.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/distance.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

#include "common/str_format.h"

namespace armplan {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

// Above this many obstacles the world is queried through FCL's DynamicAABBTree; below, a
// linear scan of cached boxes is cheaper than walking a tree (about 10 ns per pair).
constexpr std::size_t kTreeMinObstacles = 24;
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

}  // namespace

std::string BodyName(BodyRef body, const Scene& scene) {
  switch (body.kind) {
    case BodyKind::kUpperArm:
      return "upper arm";
    case BodyKind::kForearm:
      return "forearm";
    case BodyKind::kPalm:
      return "palm";
    case BodyKind::kLeftFinger:
      return "left finger";
    case BodyKind::kRightFinger:
      return "right finger";
    case BodyKind::kAttachedObject:
      return "held object";
    case BodyKind::kGround:
      return "ground";
    case BodyKind::kChassis:
      return "chassis";
    case BodyKind::kLidarHousing:
      return "LIDAR housing";
    case BodyKind::kCylinder: {
      std::string s = "cylinder " + std::to_string(body.index);
      if (body.index >= 0 && body.index < static_cast<int>(scene.cylinders.size())) {
        const CylinderObstacle& c = scene.cylinders[body.index];
        if (!c.name.empty()) s += " '" + c.name + "'";
        s += " at (" + StrFormat("%.4g", c.x_m) + ", " + StrFormat("%.4g", c.y_m) + ") m, radius " +
             StrFormat("%.4g", c.radius_m) + " m";
      }
      return s;
    }
    case BodyKind::kBox: {
      std::string s = "box " + std::to_string(body.index);
      if (body.index >= 0 && body.index < static_cast<int>(scene.boxes.size()) &&
          !scene.boxes[body.index].name.empty()) {
        s += " '" + scene.boxes[body.index].name + "'";
      }
      return s;
    }
  }
  return "unknown body";
}

std::string CollisionReport::Describe(const Scene& scene) const {
  if (!in_collision) return "free";
  return BodyName(a, scene) + " collides with " + BodyName(b, scene);
}

// One obstacle with what the cheap tests need (all sizes padded).
struct Obstacle {
  BodyRef ref;
  std::shared_ptr<fcl::CollisionGeometryd> geometry;
  fcl::Transform3d tf;
  Vector3d lo, hi;  // axis-aligned bounds in the arm base frame
  bool vertical_cylinder = false;
  double cx = 0, cy = 0, radius = 0, z_min = 0, z_max = 0;  // vertical cylinder
  Matrix3d rot_t = Matrix3d::Identity();                    // box: base frame -> box frame
  Vector3d center = Vector3d::Zero(), half = Vector3d::Zero();
  std::unique_ptr<fcl::CollisionObjectd> object;  // member of the broadphase tree
};

// Where every moving body is for one state.
struct ArmPose {
  std::array<Capsule, kNumLinkCapsules> capsules;
  std::array<Matrix3d, kNumLinkCapsules> rotations;  // z along each segment
  bool has_attached = false;
  fcl::Transform3d attached_tf;
  Vector3d attached_lo, attached_hi;
};

struct CollisionWorld::Impl {
  ArmModel model;
  ArmKinematics kin;
  Scene scene;
  double jaw_m = 0, gripper_reach_m = 0, finger_angle_rad = 0;
  double finger_reach_m = 0;  // pivot to finger tip
  int finger_contact_cylinder = -1;
  std::array<double, kNumLinkCapsules> radius{};
  std::array<double, kNumLinkCapsules> length{};
  std::array<std::shared_ptr<fcl::Capsuled>, kNumLinkCapsules> link_geometry;
  std::array<std::unique_ptr<fcl::CollisionObjectd>, kNumLinkCapsules + 1> link_objects;
  std::shared_ptr<fcl::Cylinderd> attached_geometry;
  std::vector<Obstacle> obstacles;  // chassis, LIDAR housing, then the scene
  fcl::DynamicAABBTreeCollisionManagerd tree;
  mutable std::uint64_t checks = 0;

  explicit Impl(const ArmModel& m) : model(m), kin(m) {
    const CollisionGeometry& c = m.collision;
    radius = {c.upper_arm.radius_m + c.upper_arm.padding_m,
              c.forearm.radius_m + c.forearm.padding_m, c.palm.radius_m + c.palm.padding_m,
              0.5 * m.geometry.gripper.finger_width_m + c.finger_padding_m,
              0.5 * m.geometry.gripper.finger_width_m + c.finger_padding_m};
    finger_reach_m = m.geometry.gripper.finger_length_m + c.finger_tip_beyond_center_m;
    length = {m.geometry.upper_arm_m, m.geometry.forearm_m, m.geometry.gripper.palm_reach_m,
              finger_reach_m, finger_reach_m};
    for (int i = 0; i < kNumLinkCapsules; ++i) {
      link_geometry[i] = std::make_shared<fcl::Capsuled>(radius[i], length[i]);
      link_objects[i] = std::make_unique<fcl::CollisionObjectd>(link_geometry[i]);
    }
    AddVehicleBox(c.chassis, BodyKind::kChassis);
    AddVehicleBox(c.lidar_housing, BodyKind::kLidarHousing);
  }

  void AddVehicleBox(const AlignedBoxSpec& b, BodyKind kind) {
    BoxObstacle box;
    box.center_m = {0.5 * (b.x_min_m + b.x_max_m), 0.5 * (b.y_min_m + b.y_max_m),
                    0.5 * (b.z_min_m + b.z_max_m)};
    box.size_m = {b.x_max_m - b.x_min_m, b.y_max_m - b.y_min_m, b.z_max_m - b.z_min_m};
    box.padding_m = b.padding_m;
    obstacles.push_back(MakeBox(box, {kind, -1}));
  }

  static Obstacle MakeBox(const BoxObstacle& b, BodyRef ref) {
    Obstacle o;
    o.ref = ref;
    o.half = 0.5 * b.size_m + Vector3d::Constant(b.padding_m);
    o.center = b.center_m;
    const Matrix3d rot = Eigen::AngleAxisd(b.yaw_rad, Vector3d::UnitZ()).toRotationMatrix();
    o.rot_t = rot.transpose();
    o.geometry = std::make_shared<fcl::Boxd>(2.0 * o.half);
    o.tf = fcl::Transform3d::Identity();
    o.tf.linear() = rot;
    o.tf.translation() = b.center_m;
    const Vector3d extent = rot.cwiseAbs() * o.half;
    o.lo = b.center_m - extent;
    o.hi = b.center_m + extent;
    return o;
  }

  static Obstacle MakeCylinder(const CylinderObstacle& c, BodyRef ref) {
    Obstacle o;
    o.ref = ref;
    o.vertical_cylinder = true;
    o.cx = c.x_m;
    o.cy = c.y_m;
    o.radius = c.radius_m + c.padding_m;
    o.z_min = c.z_min_m - c.padding_m;
    o.z_max = c.z_max_m + c.padding_m;
    o.geometry = std::make_shared<fcl::Cylinderd>(o.radius, o.z_max - o.z_min);
    o.tf = fcl::Transform3d::Identity();
    o.tf.translation() = Vector3d(c.x_m, c.y_m, 0.5 * (o.z_min + o.z_max));
    o.lo = Vector3d(c.x_m - o.radius, c.y_m - o.radius, o.z_min);
    o.hi = Vector3d(c.x_m + o.radius, c.y_m + o.radius, o.z_max);
    return o;
  }

  void RebuildTree() {
    tree.clear();
    for (Obstacle& o : obstacles) {
      o.object = std::make_unique<fcl::CollisionObjectd>(o.geometry, o.tf);
      o.object->setUserData(&o);
      o.object->computeAABB();
      tree.registerObject(o.object.get());
    }
    tree.setup();
  }

  ArmPose Pose(const ArmJoints& q) const {
    const LinkFrames f = kin.Frames(q, gripper_reach_m);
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
      const Matrix3d rf =
          rg * Eigen::AngleAxisd(sign * finger_angle_rad, Vector3d::UnitY()).toRotationMatrix();
      const Vector3d pivot = palm_end + sign * g.pivot_offset_m * rg.col(0);
      p.capsules[3 + k] = {pivot, pivot + finger_reach_m * rf.col(2), radius[3 + k]};
      p.rotations[3 + k] = rf;
    }
    if (scene.attached) {
      const AttachedCylinder& a = *scene.attached;
      p.has_attached = true;
      // FCL cylinders run along their z: turn the tool frame so that z is the tool's y.
      p.attached_tf = fcl::Transform3d::Identity();
      p.attached_tf.linear() =
          rg * Eigen::AngleAxisd(-std::numbers::pi / 2, Vector3d::UnitX()).toRotationMatrix();
      p.attached_tf.translation() = f.tool.translation();
      const Vector3d axis = rg.col(1);
      const double r = a.radius_m + a.padding_m, h = 0.5 * a.height_m + a.padding_m;
      Vector3d extent;
      for (int i = 0; i < 3; ++i) {
        extent[i] = std::abs(axis[i]) * h + r * std::sqrt(std::max(0.0, 1 - axis[i] * axis[i]));
      }
      p.attached_lo = f.tool.translation() - extent;
      p.attached_hi = f.tool.translation() + extent;
    }
    return p;
  }

  static void CapsuleBounds(const Capsule& c, Vector3d* lo, Vector3d* hi) {
    *lo = c.a_m.cwiseMin(c.b_m) - Vector3d::Constant(c.radius_m);
    *hi = c.a_m.cwiseMax(c.b_m) + Vector3d::Constant(c.radius_m);
  }

  static bool Overlap(const Vector3d& lo1, const Vector3d& hi1, const Vector3d& lo2,
                      const Vector3d& hi2) {
    return (lo1.array() <= hi2.array()).all() && (lo2.array() <= hi1.array()).all();
  }

  // Capsule vs obstacle. Exact without FCL when a vertical cylinder spans the segment's
  // heights: every segment point's nearest cylinder point is then at its own height.
  bool CapsuleHits(const ArmPose& p, int link, const Obstacle& o) const {
    const Capsule& c = p.capsules[link];
    Vector3d lo, hi;
    CapsuleBounds(c, &lo, &hi);
    if (!Overlap(lo, hi, o.lo, o.hi)) return false;
    if (o.vertical_cylinder) {
      const double d2 = PointSegmentDistance2d(o.cx, o.cy, c.a_m, c.b_m);
      if (d2 >= o.radius + c.radius_m) return false;
      const double z_lo = std::min(c.a_m.z(), c.b_m.z()), z_hi = std::max(c.a_m.z(), c.b_m.z());
      if (z_lo >= o.z_min && z_hi <= o.z_max) return true;
    } else {
      const Vector3d a = o.rot_t * (c.a_m - o.center), b = o.rot_t * (c.b_m - o.center);
      const Vector3d r = Vector3d::Constant(c.radius_m);
      if (!Overlap(a.cwiseMin(b) - r, a.cwiseMax(b) + r, -o.half, o.half)) return false;
    }
    return Narrow(link_geometry[link].get(), SegmentTransform(c.a_m, c.b_m, p.rotations[link]), o);
  }

  bool AttachedHits(const ArmPose& p, const Obstacle& o) const {
    if (!Overlap(p.attached_lo, p.attached_hi, o.lo, o.hi)) return false;
    return Narrow(attached_geometry.get(), p.attached_tf, o);
  }

  static bool Narrow(const fcl::CollisionGeometryd* g, const fcl::Transform3d& tf,
                     const Obstacle& o) {
    fcl::CollisionRequestd request;
    fcl::CollisionResultd result;
    return fcl::collide(g, tf, o.geometry.get(), o.tf, request, result) > 0;
  }

  bool SkipPair(int link, const Obstacle& o) const {
    return (link == 3 || link == 4) && o.ref.kind == BodyKind::kCylinder &&
           o.ref.index == finger_contact_cylinder;
  }

  // Self pairs that can touch: the upper arm against the fingers and the held object. The
  // forearm and wrist U-brackets straddle the upper arm (the home pose folds the forearm down
  // beside it), so the palm may pass beside the upper arm; forearm, palm and fingers are
  // adjacent or rigidly apart. kFirstSelfLink is the first link checked against the upper arm.
  bool SelfHit(const ArmPose& p, CollisionReport* report) const {
    const Capsule& ua = p.capsules[0];
    for (int k = kFirstSelfLink; k < kNumLinkCapsules; ++k) {
      const Capsule& c = p.capsules[k];
      if (SegmentSegmentDistance(ua.a_m, ua.b_m, c.a_m, c.b_m) < ua.radius_m + c.radius_m) {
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

  bool GroundHit(const ArmPose& p, CollisionReport* report) const {
    const double ground = model.collision.ground_z_m;
    for (int k = 0; k < kNumLinkCapsules; ++k) {
      const Capsule& c = p.capsules[k];
      if (std::min(c.a_m.z(), c.b_m.z()) - c.radius_m < ground) {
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

  // Obstacles through the DynamicAABBTree: one tree query per moving body.
  struct TreeQuery {
    const Impl* impl;
    const ArmPose* pose;
    int link;  // kNumLinkCapsules for the held object
    const Obstacle* hit = nullptr;
  };
  static bool TreeCallback(fcl::CollisionObjectd* a, fcl::CollisionObjectd* b, void* data) {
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

  bool ObstacleHit(const ArmPose& p, CollisionReport* report) const {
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
        const_cast<fcl::DynamicAABBTreeCollisionManagerd&>(tree).collide(obj, &query,
                                                                         &Impl::TreeCallback);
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

  bool Collides(const ArmJoints& q, CollisionReport* report) const {
    ++checks;
    const ArmPose p = Pose(q);
    return GroundHit(p, report) || SelfHit(p, report) || ObstacleHit(p, report);
  }

  // Distance from one moving body to an obstacle (0 when touching).
  double BodyObstacleDistance(const ArmPose& p, int body, const Obstacle& o, double best) const {
    Vector3d lo, hi;
    const fcl::CollisionGeometryd* g;
    fcl::Transform3d tf;
    if (body < kNumLinkCapsules) {
      const Capsule& c = p.capsules[body];
      CapsuleBounds(c, &lo, &hi);
      if (BoxDistance(lo, hi, o.lo, o.hi) >= best) return best;
      if (o.vertical_cylinder) {
        const double z_lo = std::min(c.a_m.z(), c.b_m.z()), z_hi = std::max(c.a_m.z(), c.b_m.z());
        if (z_lo >= o.z_min && z_hi <= o.z_max) {
          return std::max(0.0,
                          PointSegmentDistance2d(o.cx, o.cy, c.a_m, c.b_m) - o.radius - c.radius_m);
        }
      }
      g = link_geometry[body].get();
      tf = SegmentTransform(c.a_m, c.b_m, p.rotations[body]);
    } else {
      if (BoxDistance(p.attached_lo, p.attached_hi, o.lo, o.hi) >= best) return best;
      g = attached_geometry.get();
      tf = p.attached_tf;
    }
    fcl::DistanceRequestd request;
    fcl::DistanceResultd result;
    const double d = fcl::distance(g, tf, o.geometry.get(), o.tf, request, result);
    return std::max(0.0, d);
  }

  ClearanceReport Clearance(const ArmJoints& q) const {
    ++checks;
    const ArmPose p = Pose(q);
    ClearanceReport best{std::numeric_limits<double>::infinity(), {}, {}};
    auto consider = [&](double d, BodyRef a, BodyRef b) {
      if (d < best.distance_m) best = {std::max(0.0, d), a, b};
    };
    const double ground = model.collision.ground_z_m;
    for (int k = 0; k < kNumLinkCapsules; ++k) {
      const Capsule& c = p.capsules[k];
      consider(std::min(c.a_m.z(), c.b_m.z()) - c.radius_m - ground, {static_cast<BodyKind>(k)},
               {BodyKind::kGround});
    }
    if (p.has_attached) {
      consider(p.attached_lo.z() - ground, {BodyKind::kAttachedObject}, {BodyKind::kGround});
    }
    const Capsule& ua = p.capsules[0];
    for (int k = kFirstSelfLink; k < kNumLinkCapsules; ++k) {
      const Capsule& c = p.capsules[k];
      consider(SegmentSegmentDistance(ua.a_m, ua.b_m, c.a_m, c.b_m) - ua.radius_m - c.radius_m,
               {BodyKind::kUpperArm}, {static_cast<BodyKind>(k)});
    }
    const int bodies = p.has_attached ? kNumLinkCapsules + 1 : kNumLinkCapsules;
    for (const Obstacle& o : obstacles) {
      for (int k = 0; k < bodies; ++k) {
        if (k < kNumLinkCapsules && SkipPair(k, o)) continue;
        consider(BodyObstacleDistance(p, k, o, best.distance_m), {static_cast<BodyKind>(k)}, o.ref);
      }
    }
    return best;
  }
};

StatusOr<CollisionWorld> CollisionWorld::Create(const ArmModel& model) {
  if (!model.collision.configured) {
    return FailedPreconditionError(
        "arm config '" + model.name +
        "' has no collision section; expected collision.links, ground_z_m, chassis, "
        "lidar_housing and workspace_resolution_m (see config/crustcrawler_ax18a.yaml)");
  }
  Status valid = model.Validate();
  if (!valid.ok()) return valid;
  CollisionWorld world(std::make_unique<Impl>(model));
  Status s = world.SetScene(Scene{}, model.JawOpeningFromGripperAngle(
                                         model.neutral_rad[static_cast<int>(Joint::kGripper)]));
  if (!s.ok()) return s;
  return world;
}

CollisionWorld::CollisionWorld(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
CollisionWorld::CollisionWorld(CollisionWorld&&) noexcept = default;
CollisionWorld& CollisionWorld::operator=(CollisionWorld&&) noexcept = default;
CollisionWorld::~CollisionWorld() = default;

Status CollisionWorld::SetScene(const Scene& scene, double jaw_opening_m) {
  const std::array<double, 2> range = impl_->model.JawOpeningRange();
  if (!std::isfinite(jaw_opening_m) || jaw_opening_m < range[0] - 1e-12 ||
      jaw_opening_m > range[1] + 1e-12) {
    return InvalidArgumentError("jaw opening: expected a value in [" + StrFormat("%.4g", range[0]) +
                                ", " + StrFormat("%.4g", range[1]) + "] m, got " +
                                StrFormat("%.4g", jaw_opening_m));
  }
  auto bad_size = [](const std::string& what, double v) {
    return std::isfinite(v) && v > 0 ? OkStatus()
                                     : InvalidArgumentError(what +
                                                            ": expected a positive finite "
                                                            "size in m, got " +
                                                            StrFormat("%.4g", v));
  };
  auto bad_pad = [](const std::string& what, double v) {
    return std::isfinite(v) && v >= 0 ? OkStatus()
                                      : InvalidArgumentError(what +
                                                             ": expected a padding >= 0 m, "
                                                             "got " +
                                                             StrFormat("%.4g", v));
  };
  for (std::size_t i = 0; i < scene.cylinders.size(); ++i) {
    const CylinderObstacle& c = scene.cylinders[i];
    const std::string key = "cylinders[" + std::to_string(i) + "]";
    for (double v : {c.x_m, c.y_m, c.z_min_m, c.z_max_m}) {
      if (!std::isfinite(v))
        return InvalidArgumentError(key + ": expected finite numbers, got " + StrFormat("%.4g", v));
    }
    if (Status s = bad_size(key + ".radius_m", c.radius_m); !s.ok()) return s;
    if (Status s = bad_size(key + " height (z_max_m - z_min_m)", c.z_max_m - c.z_min_m); !s.ok())
      return s;
    if (Status s = bad_pad(key + ".padding_m", c.padding_m); !s.ok()) return s;
  }
  for (std::size_t i = 0; i < scene.boxes.size(); ++i) {
    const BoxObstacle& b = scene.boxes[i];
    const std::string key = "boxes[" + std::to_string(i) + "]";
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(b.center_m[k]))
        return InvalidArgumentError(key + ".center_m: expected finite numbers, got " +
                                    StrFormat("%.4g", b.center_m[k]));
      if (Status s = bad_size(key + ".size_m", b.size_m[k]); !s.ok()) return s;
    }
    if (!std::isfinite(b.yaw_rad))
      return InvalidArgumentError(key + ".yaw_rad: expected a finite angle, got " +
                                  StrFormat("%.4g", b.yaw_rad));
    if (Status s = bad_pad(key + ".padding_m", b.padding_m); !s.ok()) return s;
  }
  if (scene.attached) {
    if (Status s = bad_size("attached.radius_m", scene.attached->radius_m); !s.ok()) return s;
    if (Status s = bad_size("attached.height_m", scene.attached->height_m); !s.ok()) return s;
    if (Status s = bad_pad("attached.padding_m", scene.attached->padding_m); !s.ok()) return s;
  }

  Impl& m = *impl_;
  m.scene = scene;
  m.jaw_m = jaw_opening_m;
  m.gripper_reach_m = m.model.GripperReachFromJawOpening(jaw_opening_m);
  m.finger_angle_rad = m.model.GripperAngleFromJawOpening(jaw_opening_m);
  m.finger_contact_cylinder = -1;
  m.obstacles.resize(2);  // keep the vehicle
  for (std::size_t i = 0; i < scene.cylinders.size(); ++i) {
    m.obstacles.push_back(
        Impl::MakeCylinder(scene.cylinders[i], {BodyKind::kCylinder, static_cast<int>(i)}));
  }
  for (std::size_t i = 0; i < scene.boxes.size(); ++i) {
    m.obstacles.push_back(Impl::MakeBox(scene.boxes[i], {BodyKind::kBox, static_cast<int>(i)}));
  }
  if (scene.attached) {
    m.attached_geometry =
        std::make_shared<fcl::Cylinderd>(scene.attached->radius_m + scene.attached->padding_m,
                                         scene.attached->height_m + 2 * scene.attached->padding_m);
    m.link_objects[kNumLinkCapsules] = std::make_unique<fcl::CollisionObjectd>(m.attached_geometry);
  }
  m.RebuildTree();
  return OkStatus();
}

const Scene& CollisionWorld::scene() const { return impl_->scene; }
double CollisionWorld::jaw_opening_m() const { return impl_->jaw_m; }
void CollisionWorld::AllowFingerContact(int cylinder_index) {
  impl_->finger_contact_cylinder = cylinder_index;
}

bool CollisionWorld::IsValid(const ArmJoints& q) const { return !impl_->Collides(q, nullptr); }

CollisionReport CollisionWorld::Check(const ArmJoints& q) const {
  CollisionReport report;
  impl_->Collides(q, &report);
  return report;
}

ClearanceReport CollisionWorld::Clearance(const ArmJoints& q) const { return impl_->Clearance(q); }

std::array<Capsule, kNumLinkCapsules> CollisionWorld::LinkCapsules(const ArmJoints& q) const {
  return impl_->Pose(q).capsules;
}

std::array<double, kNumArmJoints> CollisionWorld::JointLeverArms_m() const {
  const Impl& m = *impl_;
  const ArmGeometry& g = m.model.geometry;
  const double r_max = *std::max_element(m.radius.begin(), m.radius.end());
  double held = 0;  // farthest point of the held object from the gripper centre
  if (m.scene.attached) {
    const AttachedCylinder& a = *m.scene.attached;
    held = std::hypot(0.5 * a.height_m + a.padding_m, a.radius_m + a.padding_m);
  }
  // Farthest point of the gripper from the wrist centre, and from the gripper's own axis.
  const double finger_tip =
      g.gripper.palm_reach_m + m.finger_reach_m + g.gripper.pivot_offset_m + m.radius[3];
  const double from_wrist = std::max(finger_tip, m.gripper_reach_m + held) + r_max;
  const double from_axis =
      std::max({m.radius[2], g.gripper.pivot_offset_m + m.finger_reach_m + m.radius[3], held});
  const double from_elbow = g.forearm_m + from_wrist;
  const double from_shoulder = g.upper_arm_m + from_elbow;
  const double from_yaw = g.shoulder_offset_m + from_shoulder;
  return {from_yaw, from_shoulder, from_elbow, from_axis};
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

const ArmKinematics& CollisionWorld::kinematics() const { return impl_->kin; }
std::uint64_t CollisionWorld::num_checks() const { return impl_->checks; }

}  // namespace armplan
