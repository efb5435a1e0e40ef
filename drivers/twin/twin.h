// The MuJoCo digital twin: the arm of the config, the vehicle, the ground, the LIDAR and the
// scene's objects as one physical world, stepped in lockstep by the caller (docs/TWIN.md).
//
//   StatusOr<std::unique_ptr<Twin>> twin = Twin::Create(model, scene, TwinOptions{});
//   (*twin)->CommandJoints(q_rad, /*moving_speed=*/100, /*torque_limit=*/1023);
//   (*twin)->AdvanceTo(2.0);                      // simulated seconds
//   dynamixel::PlantState s = *(*twin)->ServoState(2);
//   (*twin)->CastScan(sensor, &readings);         // like hokuyo::RangeSource::Measure
//   for (const TwinEvent& e : (*twin)->DrainEvents()) ...   // tipped, pushed, grasped, ...
//
// Frames: the MuJoCo world frame is the arm base frame (docs/KINEMATICS.md), and MuJoCo's joint
// angles are armplan's joint angles. Each servo is its own actuator with an AX-18A law computed
// here every physics step; a mirrored pair is two actuators on one joint. Every public method
// takes one mutex, so a runner thread may step while emulator threads read and command.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "common/status.h"
#include "drivers/dynamixel/emulator.h"
#include "drivers/hokuyo/emulator.h"
#include "planner/model/arm_model.h"
#include "planner/model/servo_map.h"

struct mjModel_;
struct mjData_;

namespace armplan::twin {

//! Physical constants of the twin that are not in the arm config (the config holds geometry
//! and limits; these are masses and the servo's motor). Defaults are plausible for the
//! CrustCrawler with AX-18A servos (54.5 g each, brackets, 254:1 gearbox).
struct TwinOptions {
  double timestep_s = 0.001;        //!< Physics step [s].
  double turntable_mass_kg = 0.10;  //!< Base servo horn and turntable plate [kg].
  double upper_arm_mass_kg = 0.17;  //!< Brackets plus the elbow pair's two servos [kg].
  double forearm_mass_kg = 0.08;    //!< Bracket plus the wrist servo [kg].
  double palm_mass_kg = 0.08;       //!< Gripper servo and its frame [kg].
  double finger_mass_kg = 0.01;     //!< Each finger paddle [kg].
  //! Paddle extent along the finger pivot axis (the jaw's depth), [m].
  double finger_paddle_depth_m = 0.03;
  double finger_friction = 1.0;  //!< Rubber-padded paddles.
  //! Stiffness of finger and object contacts (MuJoCo solref time constant) [s]: MuJoCo's
  //! default 0.02 s lets a 6 mm paddle driven through the geared servo sink through a
  //! cylinder's wall; at least two timesteps.
  double contact_time_constant_s = 0.002;
  //! MuJoCo's no-slip post-solver passes: without them a squeezed cylinder creeps out of the
  //! jaws over tens of seconds (soft friction), which a real rubber pad does not do.
  int noslip_iterations = 3;
  //! Rolling friction of free cylinders [m] (MuJoCo: torque per normal force).
  double object_rolling_friction_m = 0.002;
  //! Motor rotor inertia reflected through the gearbox (dominates the link inertia) [kg m^2].
  double armature_kg_m2 = 0.003;
  double gear_damping_n_m_s = 0.01;   //!< Viscous gearbox friction [N m s / rad].
  double gear_friction_n_m = 0.01;    //!< Coulomb gearbox friction [N m].
  double stall_torque_n_m = 1.8;      //!< AX-18A at 12 V.
  double no_load_speed_rpm = 97.0;    //!< AX-18A at 12 V.
  double ambient_temperature_c = 25;  //!< Servos start here [deg C].
  //! Winding temperature rise per watt and its time constant (a first-order thermal model).
  double thermal_resistance_k_per_w = 3.0;
  double thermal_time_constant_s = 300.0;
  double stall_power_w = 26.0;  //!< 12 V x 2.2 A stall current.
  // Events.
  double tip_threshold_rad = 0.52;    //!< Tilt past which an object counts as tipped (30 deg).
  double push_threshold_m = 0.01;     //!< Horizontal displacement that counts as a push [m].
  double rest_speed_m_per_s = 0.005;  //!< Below this an object is at rest [m/s].
  //! A grasp ends only when both fingers have not touched the object for this long: resting
  //! contacts flicker from step to step, and a held object is not dropped at every flicker [s].
  double grasp_end_s = 0.1;
  //! A grasp that ends with the object's centre this far above its standing height (and the
  //! object touching nothing) is a drop; lower, a release [m].
  double drop_height_m = 0.005;
  double wall_thickness_m = 0.02;  //!< Walls are boxes behind their segment [m].
};

enum class EventKind {
  kTipped,         //!< Object tilted past tip_threshold_rad.
  kPushed,         //!< Object displaced past push_threshold_m while not grasped.
  kGrasped,        //!< Both fingers now touch the object.
  kReleased,       //!< The grasp ended (grasp_end_s without both fingers) with the object supported
                   //!< or standing.
  kDropped,        //!< The grasp ended with the object in the air (above drop_height_m).
  kCollision,      //!< An arm geom touched the world (ground, chassis, mast, obstacle) or an object
                   //!< with something other than the fingers.
  kUnsafeCommand,  //!< A servo was given a goal (torque on) outside its joint's limits.
};
const char* EventKindName(EventKind kind);

struct TwinEvent {
  double time_s = 0;  //!< Simulated time [s].
  EventKind kind = EventKind::kTipped;
  std::string object;  //!< Object name (e.g. "cylinder0"), the arm geom for a collision, the joint
                       //!< for an unsafe command.
  std::string detail;  //!< e.g. "tilt 0.61 rad", "forearm - ground".
};

//! Ground truth of one scene object in the arm base frame.
struct ObjectState {
  std::string name;  //!< cylinder<i>, box<i>, wall<i> in scene order.
  bool is_static = false;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  //!< Centre of mass [m].
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
  double tilt_rad = 0;  //!< Angle of the object's axis from vertical.
  double speed_m_per_s = 0;
  bool grasped = false;
  bool tipped = false;
};

//! The generated MJCF for a model and scene (what Twin::Create loads). Fails without a
//! collision section in the config (the twin needs the link radii and the vehicle boxes).
StatusOr<std::string> GenerateMjcf(const ArmModel& model, const hokuyo::SceneFile& scene,
                                   const TwinOptions& options);

class Twin {
 public:
  //! model is the physical truth of the twin's arm (its servos' zero offsets included).
  static StatusOr<std::unique_ptr<Twin>> Create(const ArmModel& model,
                                                const hokuyo::SceneFile& scene,
                                                const TwinOptions& options = {});
  ~Twin();
  Twin(const Twin&) = delete;
  Twin& operator=(const Twin&) = delete;

  double time_s() const;
  //! Steps until the simulated time reaches t_s (whole physics steps).
  void AdvanceTo(double t_s);
  void Step(double dt_s) { AdvanceTo(time_s() + dt_s); }

  //! What a servo's control table asks of its motor. NOT_FOUND for an unknown ID.
  Status SetServoCommand(int id, const dynamixel::PlantCommand& command);
  StatusOr<dynamixel::PlantState> ServoState(int id) const;
  std::vector<int> ServoIds() const;
  //! Lockstep shortcut: every servo's goal from q through the servo map, torque on.
  Status CommandJoints(const JointVector& q_rad, int moving_speed, int torque_limit);
  //! Puts the arm at q at rest (servo goals too), for a test's or a campaign's start.
  Status ResetJoints(const JointVector& q_rad);
  JointVector JointPositions() const;

  //! One scan like hokuyo::RangeSource::Measure: rays in the world from the LIDAR pose, the
  //! scene's noise model, error code 1 for no hit, 2 below DMIN.
  void CastScan(const hokuyo::SensorParameters& sensor, std::vector<std::uint32_t>* readings);
  //! Noise-free distance along the scan ray at angle_rad (LIDAR frame, CCW from +x) [m], +inf
  //! when nothing is hit.
  double TrueRange(double angle_rad) const;

  std::vector<ObjectState> Objects() const;
  //! New goals (torque on) outside the joint limits, counted once per goal, since creation:
  //! whoever sent them, the arm would have been driven past a limit (kUnsafeCommand events).
  std::uint64_t unsafe_commands() const;
  //! Events since the last call, oldest first.
  std::vector<TwinEvent> DrainEvents();

  //! World pose of a MuJoCo body ("upper_arm", "forearm", "gripper", "finger_right", ...) and
  //! a site ("finger_right_center", "finger_left_center", "lidar").
  StatusOr<Eigen::Isometry3d> BodyPose(const std::string& body) const;
  StatusOr<Eigen::Vector3d> SitePosition(const std::string& site) const;
  const std::string& mjcf() const { return mjcf_; }
  const ArmModel& model() const { return model_; }

 private:
  struct Servo;
  struct Object;
  Twin() = default;
  // Create's steps once m_ is loaded.
  Status FindModelAddresses();
  void AddServos();
  //! Objects prefix0..prefix(n-1); physics null for walls (static, wall_h tall).
  void AddObjects(const char* prefix, std::size_t n,
                  const std::vector<hokuyo::ObjectPhysics>* physics, double wall_h);
  void StepLocked();
  void ApplyServoLawLocked();
  // UpdateEventsLocked's steps: the contacts, then one per event kind.
  struct Contacts;
  void UpdateEventsLocked();
  Contacts ScanContactsLocked();
  void ReportCollisionsLocked(const std::vector<std::pair<int, int>>& touching);
  void ReportGraspLocked(Object& o, bool grasped, bool supported, double height_m);
  void ReportTipLocked(Object& o, double tilt_rad);
  void ReportPushLocked(Object& o, const Eigen::Vector2d& xy, double speed_m_per_s);
  double TrueRangeLocked(double angle_rad) const;
  Servo* FindServo(int id);
  const Servo* FindServo(int id) const;
  double ServoTicksLocked(const Servo& s) const;

  mutable std::mutex mutex_;
  ArmModel model_;
  TwinOptions options_;
  hokuyo::NoiseModel noise_;
  std::mt19937_64 rng_;
  std::string mjcf_;
  mjModel_* m_ = nullptr;
  mjData_* d_ = nullptr;
  std::vector<Servo> servos_;
  std::vector<Object> objects_;
  std::vector<TwinEvent> events_;
  std::uint64_t unsafe_commands_ = 0;
  std::array<int, kNumJoints> joint_qpos_{}, joint_dof_{};
  int left_finger_qpos_ = -1, left_finger_dof_ = -1;
  int lidar_site_ = -1, lidar_body_ = -1;
  std::vector<int> geom_role_;  // per geom: see twin.cc
  //! Arm-world geom pairs that have touched, with the last time they did [s].
  std::vector<std::pair<std::pair<int, int>, double>> touching_;
};

}  // namespace armplan::twin
