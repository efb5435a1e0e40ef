// The collision world of one arm (docs/MOTION.md, "Collision model"): upper arm and forearm
// capsules from the config, the palm box and the paddle boxes of GripperBodiesOf (the gripper's
// one description, which the twin's MJCF also uses), the paddles following the jaw opening, the
// vehicle (chassis, LIDAR housing) and the ground, world obstacles (vertical cylinders, boxes) and
// an object held in the gripper.
//
//   StatusOr<CollisionWorld> world = CollisionWorld::Create(model);
//   world->SetScene(scene, /*jaw_opening_m=*/0.06);
//   if (!world->IsValid(q)) std::cout << world->Check(q).Describe(world->scene());
//
// Checks run cheap bounds first (segment AABBs, a 2-D bound for vertical cylinders, analytic
// capsule tests against the ground and between links), decide pairs with a box in closed form,
// and call FCL only for the cylinder pairs that may touch. FCL stays behind this header: users
// need neither its headers nor its library.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/status.h"
#include "planner/kinematics/arm_kinematics.h"
#include "planner/model/arm_model.h"

namespace armplan::collision {

//! A vertical cylinder standing in the arm base frame (a perception target or an obstacle).
struct CylinderObstacle {
  std::string name;
  double x_m = 0, y_m = 0;          //!< Axis position [m].
  double z_min_m = 0, z_max_m = 0;  //!< Bottom and top [m].
  double radius_m = 0;
  double padding_m = 0;  //!< Added to the radius and both ends when checking [m].
};

//! A box turned by yaw about z, in the arm base frame.
struct BoxObstacle {
  std::string name;
  Eigen::Vector3d center_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();  //!< Full edge lengths [m].
  double yaw_rad = 0;
  double padding_m = 0;
};

//! A cylinder held between the fingers: its axis along the tool frame's y (vertical when the
//! gripper is level and the wrist roll is +-pi/2, the jaws then being horizontal), centred at the
//! gripper centre plus axis_offset_m along that axis (a tall tube held off its middle).
struct AttachedCylinder {
  double radius_m = 0;
  double height_m = 0;
  double padding_m = 0;
  double axis_offset_m = 0;  //!< Its centre from the gripper centre along the tool's y [m].
};

struct Scene {
  std::vector<CylinderObstacle> cylinders;
  std::vector<BoxObstacle> boxes;
  std::optional<AttachedCylinder> attached;
};

//! Every body the world knows. Arm bodies first, in the order LinkCapsules returns them.
enum class BodyKind : std::uint8_t {
  kUpperArm = 0,
  kForearm,
  kPalm,
  kLeftFinger,  //!< The finger on the tool frame's +x side.
  kRightFinger,
  kAttachedObject,
  kGround,
  kChassis,
  kLidarHousing,
  kCylinder,  //!< Scene cylinder; index into Scene::cylinders.
  kBox,       //!< Scene box; index into Scene::boxes.
};
inline constexpr int kNumLinkCapsules = 5;  //!< Upper arm, forearm, palm, two fingers.

struct BodyRef {
  BodyKind kind = BodyKind::kGround;
  int index = -1;  //!< For kCylinder and kBox.
};
//! "forearm", "cylinder 3 'target'", ...
std::string BodyName(BodyRef body, const Scene& scene);

//! A capsule: the points within radius_m of the segment a-b [m], padding included.
struct Capsule {
  Eigen::Vector3d a_m, b_m;
  double radius_m = 0;
};

struct CollisionReport {
  bool in_collision = false;
  BodyRef a, b;
  //! "forearm collides with cylinder 2 'c2'" or "free".
  std::string Describe(const Scene& scene) const;
};

struct ClearanceReport {
  double distance_m =
      0;         //!< Smallest distance between checked pairs, padding included; 0 if touching.
  BodyRef a, b;  //!< The closest pair.
};

//! The obstacles one straight joint-space motion can reach (CollisionWorld::ScopeOfMotion):
//! for each moving body, those whose bounds meet the box the body sweeps.
struct MotionScope {
  //! Obstacle indices, body by body: body k's are [begin[k], begin[k + 1]) (the held object is
  //! body kNumLinkCapsules).
  std::vector<std::uint32_t> obstacles;
  std::array<std::uint32_t, kNumLinkCapsules + 2> begin{};
  //! No obstacle in reach, every body's swept box above the ground and the self pairs farther
  //! apart at the two ends together than the fingers (and palm) can move relative to the upper
  //! arm: every state of the motion is valid, none need be checked.
  bool free = false;
};

class CollisionWorld {
 public:
  //! Fails when the model has no collision section.
  static StatusOr<CollisionWorld> Create(const ArmModel& model);
  CollisionWorld(CollisionWorld&&) noexcept;
  CollisionWorld& operator=(CollisionWorld&&) noexcept;
  ~CollisionWorld();

  //! Replaces the world obstacles and the held object and sets the jaw opening [m] (it shapes
  //! the fingers). Refuses non-finite or non-positive sizes with the offending value.
  Status SetScene(const Scene& scene, double jaw_opening_m);
  const Scene& scene() const;
  double jaw_opening_m() const;
  //! Lets the fingers touch one scene cylinder (the grasp target during the final approach);
  //! -1 checks every pair again.
  void AllowFingerContact(int cylinder_index);

  //! True when no checked pair touches (joint limits are not checked here). The hot path.
  bool IsValid(const ArmJoints& q) const;
  //! The obstacles a straight motion a -> b can reach when no point of the arm (or held object)
  //! moves farther than max_displacement_m along it: a point is then within half of it of
  //! where it is at a or at b, so each body stays inside its bounds at both ends grown by that
  //! half. For a state q on that motion, IsValid(q, scope) == IsValid(q): the same tests, minus
  //! obstacle pairs whose bounds cannot meet. The planner's motion checks (many states, one
  //! motion) use it; in free space (scope.free) no state of the motion needs a check.
  MotionScope ScopeOfMotion(const ArmJoints& a, const ArmJoints& b,
                            double max_displacement_m) const;
  //! IsValid for a state on the motion `scope` was made for.
  bool IsValid(const ArmJoints& q, const MotionScope& scope) const;
  //! The first touching pair found, for messages.
  CollisionReport Check(const ArmJoints& q) const;
  //! Distance between the closest checked pair (0 when a pair touches).
  ClearanceReport Clearance(const ArmJoints& q) const;
  //! As Clearance, but a touching pair gives minus its penetration depth [m] (the deepest pair
  //! found): a distance that keeps its slope inside, for optimisers.
  ClearanceReport SignedClearance(const ArmJoints& q) const;
  //! As SignedClearance with the gripper's boxes (palm, paddles) and the held cylinder taken as
  //! their bounding capsules: never more than SignedClearance where that is positive, and
  //! closed form for every pair (capsules against boxes and vertical cylinders; FCL's GJK on a
  //! box or a cylinder is several times slower). For an optimiser whose result is re-checked
  //! against the exact bodies.
  ClearanceReport SignedClearanceBound(const ArmJoints& q) const;

  //! Padded link capsules for q, in BodyKind order (kNumLinkCapsules entries). The palm and the
  //! paddles are boxes: theirs are the capsules about the box axis that bound the padded boxes.
  std::array<Capsule, kNumLinkCapsules> LinkCapsules(const ArmJoints& q) const;
  //! Largest distance any point of the arm (and held object) can lie from each joint's axis,
  //! [m]; a joint step dq moves no point more than sum_i radius_i |dq_i|.
  std::array<double, kNumArmJoints> JointLeverArms_m() const;
  //! Largest horizontal distance of any point of the arm (and held object) from the base yaw
  //! axis at q [m]: the base yaw's lever arm at q, never more than JointLeverArms_m()[0].
  double YawLeverArm_m(const ArmJoints& q) const;

  const kinematics::ArmKinematics& kinematics() const;
  //! States checked since creation (IsValid, Check and Clearance calls).
  std::uint64_t num_checks() const;

  struct Impl;

 private:
  explicit CollisionWorld(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace armplan::collision
