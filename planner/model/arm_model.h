// The arm as data: the seed's vectors, the gripper's finger geometry, joint limits, the servo map
// and the LIDAR mount. Every number comes from a YAML file in config/ (see arm_config.h); nothing
// here is a default a caller can forget to set.
//
// Conventions (docs/KINEMATICS.md has the derivation and figures):
//   * Arm base frame: origin on the turntable's yaw axis at its top, x forward, y left, z up
//     (REP-103). After the base yaw every link moves in one vertical plane with coordinates
//     (r, z): r horizontal distance from the yaw axis along the arm's heading, z height.
//   * Zero pose: upper arm (B) straight up, forearm (C_new) pointing forward along +r, gripper
//     (D) pointing up, jaws parallel. Pitch joints turn about the arm's local +y (left) axis, so a
//     positive shoulder angle leans the arm forward and down (right-hand rule).
//   * The gripper is level when shoulder + elbow = pi/2: C_new then points straight down and D
//     straight forward (seed Fig. 7).
//   * The wrist roll turns the jaws about D, the gripper's own axis: it never moves the gripper
//     centre.
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"

namespace armplan {

//! The arm's actuated joints, in the order every joint vector in armplan uses.
enum class Joint : int { kBaseYaw = 0, kShoulder = 1, kElbow = 2, kWristRoll = 3, kGripper = 4 };
//! Joints that move the gripper centre or its orientation (the gripper's jaw is separate).
inline constexpr std::size_t kNumArmJoints = 4;
//! Arm joint angles [rad] in Joint order: base_yaw, shoulder, elbow, wrist_roll.
using ArmJoints = std::array<double, kNumArmJoints>;
inline constexpr std::size_t kNumJoints = 5;

//! Config key of a joint, e.g. "shoulder".
std::string_view JointName(Joint joint);
inline std::string_view JointName(std::size_t index) { return JointName(static_cast<Joint>(index)); }

//! The gripper of seed Fig. 6: two fingers, each turning about a pivot at lateral offset
//! pivot_offset_m from the gripper axis; the finger centre lies finger_length_m from its pivot.
//! With gripper angle phi (0 = fingers parallel to the axis, positive opens):
//!   jaw opening w = 2 (pivot_offset + finger_length sin phi)
//!   |D| = palm_reach + finger_length cos phi  (= palm_reach + sqrt(L^2 - (w/2 - e)^2))
//!
//! The same struct holds the gripper's solid extents (docs/KINEMATICS.md "The gripper's
//! bodies"): the palm is a box from the wrist centre to the pivot line, each finger a paddle box
//! from its pivot to its tip. GripperBodiesOf() turns them into boxes; the planner's collision
//! model, the twin's MJCF and the URDF all take their gripper shapes from there.
struct GripperGeometry {
  double palm_reach_m = 0;      //!< D0: wrist centre to the finger pivot line, along D, [m].
  double finger_length_m = 0;   //!< L: pivot to finger-centre distance, [m].
  double pivot_offset_m = 0;    //!< e: lateral offset of each pivot from the gripper axis, [m].
  double finger_width_m = 0;    //!< Paddle thickness, across the jaws (tool x), [m].
  double paddle_depth_m = 0;    //!< Paddle extent along the pivot axes (tool y), [m].
  double finger_tip_beyond_center_m = 0;  //!< Paddle beyond its centre, along the finger, [m].
  double palm_half_width_m = 0;  //!< Palm box half extent across the jaws (tool x), [m].
  double palm_half_depth_m = 0;  //!< Palm box half extent along the pivot axes (tool y), [m].
};

//! A box in one gripper body's frame, unpadded, [m].
struct BodyBox {
  std::array<double, 3> center_m{};  //!< Centre in the body frame.
  std::array<double, 3> half_m{};    //!< Half extents along the body frame's x, y, z.
};

//! The gripper's solid bodies, from GripperGeometry alone.
//!   palm: in the gripper frame (wrist centre at the origin, z along D, x across the jaws),
//!         from z = 0 to the pivot line z = D0.
//!   finger: in a finger's frame (its pivot at the origin, z along the finger, y the pivot
//!         axis), from the pivot to the tip, finger_length + finger_tip_beyond_center long.
struct GripperBodies {
  BodyBox palm;
  BodyBox finger;
  double finger_reach_m = 0;  //!< Pivot to finger tip, [m].
};
GripperBodies GripperBodiesOf(const GripperGeometry& g);


//! Lengths of the seed's vectors (Fig. 3, 4, 7).
struct ArmGeometry {
  double shoulder_offset_m = 0;       //!< |A|: turntable centre to shoulder axis, [m].
  double shoulder_elevation_rad = 0;  //!< alpha: elevation of A above the horizontal, [rad].
  double upper_arm_m = 0;             //!< |B|: shoulder axis to elbow axis, [m].
  double forearm_m = 0;               //!< |C_new|: elbow axis to wrist centre, [m].
  GripperGeometry gripper;
};

//! One Dynamixel servo driving a joint. A mirrored pair is two servos with opposite directions.
struct ServoSpec {
  int id = 0;                  //!< Dynamixel ID, 0-253.
  int direction = 1;           //!< +1 or -1: sign between joint angle and tick count.
  int zero_offset_ticks = 0;   //!< Ticks added at the joint's zero (calibration), [ticks].
};

struct JointSpec {
  double min_rad = 0;                       //!< Lower joint limit, [rad].
  double max_rad = 0;                       //!< Upper joint limit, [rad].
  double max_velocity_rad_per_s = 0;        //!< Velocity limit used for timing, [rad/s].
  double max_acceleration_rad_per_s2 = 0;   //!< Acceleration limit used for timing, [rad/s^2].
  std::vector<ServoSpec> servos;            //!< One servo, or a mirrored pair.
};

//! How a servo's position register maps to angle (AX-18A: 0-1023 over 300 degrees).
struct ServoModel {
  std::string model_name;     //!< e.g. "AX-18A".
  int min_ticks = 0;          //!< Lowest position register value.
  int max_ticks = 0;          //!< Highest position register value.
  int center_ticks = 0;       //!< Register value at the servo's mechanical centre.
  double range_rad = 0;       //!< Angle spanned from min_ticks to max_ticks, [rad].
  //! Angle of one tick, [rad].
  double rad_per_tick() const { return range_rad / (max_ticks - min_ticks); }
};

//! Pose of the LIDAR frame in the arm base frame (the seed's §3.4 offset vector).
struct MountTransform {
  double x_m = 0, y_m = 0, z_m = 0;  //!< Translation, [m].
  double yaw_rad = 0;                //!< Rotation about z, [rad] (the scan plane is horizontal).
};

//! One arm link's collision capsule: radius about the link's axis and a safety padding added to
//! it when checking, [m].
struct LinkShape {
  double radius_m = 0;
  double padding_m = 0;
};

//! A box aligned with the arm base frame, [m]; padding inflates it when checking.
struct AlignedBoxSpec {
  double x_min_m = 0, x_max_m = 0;
  double y_min_m = 0, y_max_m = 0;
  double z_min_m = 0, z_max_m = 0;
  double padding_m = 0;
};

//! The collision model (docs/MOTION.md): upper arm and forearm as capsules, the palm and the
//! paddles as the boxes of GripperBodiesOf(geometry.gripper), the vehicle as boxes, the ground
//! as a plane. Optional in the config: `configured` is false when the file has no
//! `collision` section, and the collision world then refuses to build.
struct CollisionGeometry {
  bool configured = false;
  LinkShape upper_arm;             //!< Shoulder axis to elbow axis.
  LinkShape forearm;               //!< Elbow axis to wrist centre.
  double palm_padding_m = 0;       //!< Added to every face of the palm box (GripperBodies).
  double finger_padding_m = 0;     //!< Added to every face of each paddle box.
  double ground_z_m = 0;           //!< Ground plane height in the arm base frame, [m] (< 0).
  AlignedBoxSpec chassis;          //!< Vehicle body under the arm.
  AlignedBoxSpec lidar_housing;    //!< The LIDAR and its housing.
  //! Motion validity: no point of the arm moves more than this between two checked states, [m].
  double workspace_resolution_m = 0;
};

struct ArmModel {
  std::string name;
  ArmGeometry geometry;
  std::array<JointSpec, kNumJoints> joints;
  ServoModel servo;
  MountTransform lidar_mount;
  CollisionGeometry collision;
  std::array<double, kNumJoints> neutral_rad{};  //!< Neutral (home) pose, [rad].

  const JointSpec& joint(Joint j) const { return joints[static_cast<int>(j)]; }
  JointSpec& joint(Joint j) { return joints[static_cast<int>(j)]; }

  //! Jaw opening (distance between finger centres) for a gripper angle, [m].
  double JawOpeningFromGripperAngle(double gripper_rad) const;
  //! Gripper angle that gives a jaw opening; the opening must be within JawOpeningRange().
  double GripperAngleFromJawOpening(double jaw_opening_m) const;
  //! |D| for a gripper angle: wrist centre to gripper centre, [m].
  double GripperReachFromGripperAngle(double gripper_rad) const;
  //! |D| for a jaw opening, [m] (seed Fig. 6: D plus D_delta).
  double GripperReachFromJawOpening(double jaw_opening_m) const;
  //! Smallest and largest jaw opening the gripper joint limits allow, [m].
  std::array<double, 2> JawOpeningRange() const;

  //! Checks every field; the message names the key, what was expected and what was found.
  Status Validate() const;
};

//! The widest standing cylinder a level grasp fits, as a radius [m]: the jaws open to its
//! diameter + jaw_clearance_m within the gripper's range (finger centres then on its axis, seed
//! Fig. 6), and its face toward the palm stays clear of the palm box's front (the pivot line)
//! by the palm's padding: finger_length cos(phi) - r >= collision.palm_padding_m. 0 when none
//! fits. docs/KINEMATICS.md "The gripper's bodies".
double MaxLevelGraspRadius(const ArmModel& model, double jaw_clearance_m);

}  // namespace armplan
