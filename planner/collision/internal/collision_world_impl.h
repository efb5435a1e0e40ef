// CollisionWorld::Impl, shared by collision_world.cc (construction: links, vehicle, scene
// obstacles, the broadphase tree) and collision_queries.cc (poses, collision and clearance).
#pragma once

#include <fcl/broadphase/broadphase_dynamic_AABB_tree.h>
#include <fcl/geometry/shape/box.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/geometry/shape/cylinder.h>

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "planner/collision/collision_world.h"
#include "planner/collision/internal/analytic_distance.h"

namespace armplan::collision {

// Above this many obstacles the world is queried through FCL's DynamicAABBTree; below, a
// linear scan of cached boxes is cheaper than walking a tree (about 10 ns per pair).
inline constexpr std::size_t kTreeMinObstacles = 24;

// One obstacle with what the cheap tests need (all sizes padded).
struct Obstacle {
  BodyRef ref;
  std::shared_ptr<fcl::CollisionGeometryd> geometry;
  fcl::Transform3d tf;
  Eigen::Vector3d lo, hi;  // axis-aligned bounds in the arm base frame
  bool vertical_cylinder = false;
  double cx = 0, cy = 0, radius = 0, z_min = 0, z_max = 0;  // vertical cylinder
  Eigen::Matrix3d rot_t = Eigen::Matrix3d::Identity();      // box: base frame -> box frame
  Eigen::Vector3d center = Eigen::Vector3d::Zero(), half = Eigen::Vector3d::Zero();
  std::unique_ptr<fcl::CollisionObjectd> object;  // member of the broadphase tree
};

// Where every moving body is for one state.
struct ArmPose {
  std::array<Capsule, kNumLinkCapsules> capsules;
  std::array<Eigen::Matrix3d, kNumLinkCapsules> rotations;  // z along each segment
  bool has_attached = false;
  fcl::Transform3d attached_tf;
  Eigen::Vector3d attached_lo, attached_hi;
};

struct CollisionWorld::Impl {
  ArmModel model;
  kinematics::ArmKinematics kin;
  Scene scene;
  double jaw_m = 0, gripper_reach_m = 0, finger_angle_rad = 0;
  double finger_reach_m = 0;  // pivot to finger tip
  int finger_contact_cylinder = -1;
  // Each paddle's rotation in the gripper frame (about its y by +-finger_angle_rad).
  std::array<Eigen::Matrix3d, 2> finger_turn{};
  // Per link: the capsule's radius (upper arm, forearm) or, for the boxes of the palm and the
  // paddles, the radius of the capsule about the box's axis that bounds it; padding included.
  std::array<double, kNumLinkCapsules> radius{};
  std::array<double, kNumLinkCapsules> length{};
  // The palm and the paddles are boxes (GripperBodiesOf): padded half extents along the link
  // frame (z along the segment), and a capsule inside each box for cheap "certainly touching"
  // tests: radius inner_radius about the segment shortened by inner_inset at both ends.
  std::array<bool, kNumLinkCapsules> is_box{};
  // A box body's bounding capsule as FCL geometry, for the conservative clearance.
  std::array<std::shared_ptr<fcl::Capsuled>, kNumLinkCapsules> bounding_capsule;
  std::array<Eigen::Vector3d, kNumLinkCapsules> box_half{};
  std::array<double, kNumLinkCapsules> inner_radius{};
  std::array<double, kNumLinkCapsules> inner_inset{};
  std::array<std::shared_ptr<fcl::CollisionGeometryd>, kNumLinkCapsules> link_geometry;
  std::array<std::unique_ptr<fcl::CollisionObjectd>, kNumLinkCapsules + 1> link_objects;
  std::shared_ptr<fcl::Cylinderd> attached_geometry;
  std::vector<Obstacle> obstacles;  // chassis, LIDAR housing, then the scene
  fcl::DynamicAABBTreeCollisionManagerd tree;
  mutable std::uint64_t checks = 0;

  // collision_world.cc: construction.
  explicit Impl(const ArmModel& m);
  void AddVehicleBox(const AlignedBoxSpec& b, BodyKind kind);
  static Obstacle MakeBox(const BoxObstacle& b, BodyRef ref);
  static Obstacle MakeCylinder(const CylinderObstacle& c, BodyRef ref);
  void RebuildTree();

  // collision_queries.cc: queries (the hot path).
  ArmPose Pose(const ArmJoints& q) const;
  //! The inner capsule's segment of box link k.
  void InnerSegment(const ArmPose& p, int k, Eigen::Vector3d* a, Eigen::Vector3d* b) const;
  //! Box link k as an oriented box, padding included.
  analytic::OrientedBox LinkBox(const ArmPose& p, int k) const;
  //! The 8 corners of box link k, padding included.
  std::array<Eigen::Vector3d, 8> BoxCorners(const ArmPose& p, int k) const;
  //! Lowest point of link k (capsule or box), padding included.
  double LowestZ(const ArmPose& p, int k) const;
  bool CapsuleHits(const ArmPose& p, int link, const Obstacle& o) const;
  bool AttachedHits(const ArmPose& p, const Obstacle& o) const;
  bool SkipPair(int link, const Obstacle& o) const;
  bool SelfHit(const ArmPose& p, CollisionReport* report) const;
  double SelfMargin(const ArmPose& p) const;
  bool GroundHit(const ArmPose& p, CollisionReport* report) const;
  bool ObstacleHit(const ArmPose& p, CollisionReport* report) const;
  bool ObstacleHitIn(const ArmPose& p, const MotionScope& scope) const;
  bool Collides(const ArmJoints& q, CollisionReport* report) const;
  double BodyObstacleDistance(const ArmPose& p, int body, const Obstacle& o, double best,
                              bool signed_distance, bool bounding = false) const;
  ClearanceReport Clearance(const ArmJoints& q, bool signed_distance, bool bounding = false) const;
};

}  // namespace armplan::collision
