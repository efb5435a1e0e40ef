// CollisionWorld construction: the link capsules and fingers from the config, the vehicle
// boxes, the scene's obstacles and the broadphase tree (queries: collision_queries.cc).
#include "planner/collision/collision_world.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "common/str_format.h"
#include "planner/collision/internal/collision_world_impl.h"

namespace armplan::collision {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

// Every size positive and finite, every padding >= 0, every position finite; the jaw opening
// within the model's range.
Status ValidateScene(const ArmModel& model, const Scene& scene, double jaw_opening_m) {
  const std::array<double, 2> range = model.JawOpeningRange();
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
    const double off = scene.attached->axis_offset_m;
    if (!(std::abs(off) <= 0.5 * scene.attached->height_m)) {
      return InvalidArgumentError(StrFormat(
          "attached.axis_offset_m: expected within half the height (%.4g m), got %.4g",
          0.5 * scene.attached->height_m, off));
    }
  }
  return OkStatus();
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

CollisionWorld::Impl::Impl(const ArmModel& m) : model(m), kin(m) {
  const CollisionGeometry& c = m.collision;
  const GripperBodies bodies = GripperBodiesOf(m.geometry.gripper);
  radius[0] = c.upper_arm.radius_m + c.upper_arm.padding_m;
  radius[1] = c.forearm.radius_m + c.forearm.padding_m;
  finger_reach_m = bodies.finger_reach_m;
  length = {m.geometry.upper_arm_m, m.geometry.forearm_m, m.geometry.gripper.palm_reach_m,
            finger_reach_m, finger_reach_m};
  for (int i = 0; i < 2; ++i)
    link_geometry[i] = std::make_shared<fcl::Capsuled>(radius[i], length[i]);
  // The palm and the paddles: the boxes of GripperBodiesOf, padded on every face. Each box's
  // centre is the midpoint of its link segment (the palm's from the wrist centre to the pivot
  // line, a paddle's from its pivot to its tip), so one transform serves capsule and box.
  auto set_box = [&](int k, const BodyBox& b, double pad) {
    is_box[k] = true;
    box_half[k] = Vector3d(b.half_m[0] + pad, b.half_m[1] + pad, b.half_m[2] + pad);
    radius[k] = std::sqrt(box_half[k].x() * box_half[k].x() + box_half[k].y() * box_half[k].y() +
                          pad * pad);
    inner_radius[k] = box_half[k].minCoeff();
    inner_inset[k] = std::max(0.0, inner_radius[k] - pad);
    link_geometry[k] = std::make_shared<fcl::Boxd>(2.0 * box_half[k]);
    bounding_capsule[k] = std::make_shared<fcl::Capsuled>(radius[k], length[k]);
  };
  set_box(2, bodies.palm, c.palm_padding_m);
  set_box(3, bodies.finger, c.finger_padding_m);
  set_box(4, bodies.finger, c.finger_padding_m);
  for (int i = 0; i < kNumLinkCapsules; ++i) {
    link_objects[i] = std::make_unique<fcl::CollisionObjectd>(link_geometry[i]);
  }
  AddVehicleBox(c.chassis, BodyKind::kChassis);
  AddVehicleBox(c.lidar_housing, BodyKind::kLidarHousing);
}

void CollisionWorld::Impl::AddVehicleBox(const AlignedBoxSpec& b, BodyKind kind) {
  BoxObstacle box;
  box.center_m = {0.5 * (b.x_min_m + b.x_max_m), 0.5 * (b.y_min_m + b.y_max_m),
                  0.5 * (b.z_min_m + b.z_max_m)};
  box.size_m = {b.x_max_m - b.x_min_m, b.y_max_m - b.y_min_m, b.z_max_m - b.z_min_m};
  box.padding_m = b.padding_m;
  obstacles.push_back(MakeBox(box, {kind, -1}));
}

Obstacle CollisionWorld::Impl::MakeBox(const BoxObstacle& b, BodyRef ref) {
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

Obstacle CollisionWorld::Impl::MakeCylinder(const CylinderObstacle& c, BodyRef ref) {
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

void CollisionWorld::Impl::RebuildTree() {
  tree.clear();
  for (Obstacle& o : obstacles) {
    o.object = std::make_unique<fcl::CollisionObjectd>(o.geometry, o.tf);
    o.object->setUserData(&o);
    o.object->computeAABB();
    tree.registerObject(o.object.get());
  }
  tree.setup();
}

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
  if (Status s = ValidateScene(impl_->model, scene, jaw_opening_m); !s.ok()) return s;
  Impl& m = *impl_;
  m.scene = scene;
  m.jaw_m = jaw_opening_m;
  m.gripper_reach_m = m.model.GripperReachFromJawOpening(jaw_opening_m);
  m.finger_angle_rad = m.model.GripperAngleFromJawOpening(jaw_opening_m);
  for (int k = 0; k < 2; ++k) {
    m.finger_turn[k] = Eigen::AngleAxisd((k == 0 ? 1.0 : -1.0) * m.finger_angle_rad,
                                         Vector3d::UnitY())
                           .toRotationMatrix();
  }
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

std::array<double, kNumArmJoints> CollisionWorld::JointLeverArms_m() const {
  const Impl& m = *impl_;
  const ArmGeometry& g = m.model.geometry;
  const double r_max = *std::max_element(m.radius.begin(), m.radius.end());
  double held = 0;  // farthest point of the held object from the gripper centre
  if (m.scene.attached) {
    const AttachedCylinder& a = *m.scene.attached;
    held = std::hypot(0.5 * a.height_m + std::abs(a.axis_offset_m) + a.padding_m,
                      a.radius_m + a.padding_m);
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

const kinematics::ArmKinematics& CollisionWorld::kinematics() const { return impl_->kin; }
std::uint64_t CollisionWorld::num_checks() const { return impl_->checks; }

}  // namespace armplan::collision
