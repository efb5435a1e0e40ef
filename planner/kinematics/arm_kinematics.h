// Forward kinematics, Jacobian and the analytic inverse kinematics of the seed's three- and
// four-vector models (seed §3.2, Fig. 4-8), corrected and proved by forward kinematics in
// tests/planner/kinematics_test.cc. docs/KINEMATICS.md derives every formula.
//
//   ArmKinematics kin(model);
//   IkResult ik = kin.SolveFourVector({0.25, 0.05}, {.jaw_opening_m = 0.06});
//   for (const IkSolution& s : ik.solutions()) { ... kin.GripperCenter(s.joints_rad, reach) ... }
//
// Nothing here allocates on the success path: one solve is a few trigonometric calls.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <limits>
#include <span>
#include <string>

#include "planner/model/arm_model.h"

namespace armplan::kinematics {

//! Which of the (up to) four inverse-kinematics solutions a configuration is.
//! Front: the arm faces the target (base yaw = atan2(y, x)); back: it faces away and reaches
//! over its own base (yaw + pi). Elbow up: in the arm's (r, z) plane the elbow lies on the
//! counter-clockwise side of the line from shoulder to gripper centre (above it for a target in
//! front); for the four-vector model, the elbow is above the shoulder axis.
enum class IkBranch : std::uint8_t {
  kFrontElbowUp = 0,
  kFrontElbowDown = 1,
  kBackElbowUp = 2,
  kBackElbowDown = 3,
};
inline constexpr int kNumIkBranches = 4;
const char* IkBranchName(IkBranch branch);

//! Why the analytic solver gave no solution (or dropped a branch).
enum class IkStatus : std::uint8_t {
  kSolved = 0,
  kInvalidInput,          //!< NaN/Inf target or option; value = offending number.
  kTooFar,                //!< Target beyond reach; value = distance, limit = reach [m].
  kTooClose,              //!< Target inside the inner reach; value = distance, limit [m].
  kJawOutOfRange,         //!< Requested jaw opening outside the gripper's range [m].
  kOutsideHeightWindow,   //!< Four-vector grasp height outside the window; value = height [m].
  kJointLimits,           //!< A joint outside its limits; joint, value [rad], limit [rad].
};
const char* IkStatusName(IkStatus status);

//! One rejected candidate: what failed, by how much.
struct IkRejection {
  IkStatus status;
  IkBranch branch;
  Joint joint;    //!< For kJointLimits.
  double value;   //!< What was found (m or rad, see IkStatus).
  double limit;   //!< The bound it broke (m or rad).
  //! Four-vector reach: value is the horizontal span the upper arm would need, limit is |B|.
  bool level_gripper = false;
};

// Members are left uninitialised by default so that an IkResult costs nothing to create.
struct IkSolution {
  ArmJoints joints_rad;
  IkBranch branch;
  Eigen::Vector3d gripper_center_m;  //!< Arm base frame [m].
};

//! All solutions of one solve, at most one per branch, in branch order. No heap allocation.
class IkResult {
 public:
  bool ok() const { return num_solutions_ > 0; }
  //! kSolved when there is a solution, else the reason of the most telling rejection.
  IkStatus status() const;
  std::span<const IkSolution> solutions() const { return {solutions_.data(), num_solutions_}; }
  std::span<const IkRejection> rejections() const { return {rejections_.data(), num_rejected_}; }
  //! "target 0.612 m from the shoulder; the arm reaches 0.455 m" - built on demand.
  std::string Message() const;

  void AddSolution(const IkSolution& s) { solutions_[num_solutions_++] = s; }
  void AddRejection(const IkRejection& r) {
    if (num_rejected_ < rejections_.size()) rejections_[num_rejected_++] = r;
  }

 private:
  std::array<IkSolution, kNumIkBranches> solutions_;
  std::array<IkRejection, kNumIkBranches> rejections_;
  std::size_t num_solutions_ = 0;
  std::size_t num_rejected_ = 0;
};

struct ThreeVectorOptions {
  double jaw_opening_m = 0.05;   //!< Sets |D| and so |C| (seed §3.2: C varies with the jaws).
  double wrist_roll_rad = 0;     //!< Copied into every solution.
  bool allow_back = true;        //!< Also try the over-the-back branches.
};

struct FourVectorOptions {
  double jaw_opening_m = 0.05;   //!< Sets |D| (seed Fig. 6).
  double wrist_roll_rad = 0;
  bool allow_back = true;
  double min_height_m = -std::numeric_limits<double>::infinity();  //!< Grasp height window [m].
  double max_height_m = std::numeric_limits<double>::infinity();
};

//! Frames of the moving links in the arm base frame. Each link runs along its frame's +z from
//! the frame origin: upper arm from the shoulder axis (length |B|), forearm from the elbow axis
//! (|C_new|), gripper from the wrist centre (|D|); tool is at the gripper centre with z the
//! approach direction and x across the jaws (the wrist roll turns it about z).
struct LinkFrames {
  Eigen::Isometry3d turntable;   //!< Origin of the base frame, turned by base yaw.
  Eigen::Isometry3d upper_arm;   //!< At the shoulder axis.
  Eigen::Isometry3d forearm;     //!< At the elbow axis.
  Eigen::Isometry3d gripper;     //!< At the wrist centre.
  Eigen::Isometry3d tool;        //!< At the gripper centre (between the finger centres).
};

class ArmKinematics {
 public:
  explicit ArmKinematics(const ArmModel& model);

  const ArmModel& model() const { return model_; }

  //! Gripper centre in the arm base frame [m]; gripper_reach_m is |D| for the jaw opening.
  Eigen::Vector3d GripperCenter(const ArmJoints& q, double gripper_reach_m) const;
  //! Angle of the gripper axis D above the horizontal [rad]; 0 is level (four-vector model).
  static double GripperTilt(const ArmJoints& q);
  LinkFrames Frames(const ArmJoints& q, double gripper_reach_m) const;
  //! d(gripper centre)/dq, 3x4 [m/rad]; the wrist-roll column is zero.
  Eigen::Matrix<double, 3, 4> PositionJacobian(const ArmJoints& q, double gripper_reach_m) const;

  //! Position-only IK (seed Fig. 4-5, corrected): every branch inside the joint limits.
  IkResult SolveThreeVector(const Eigen::Vector3d& target_m, const ThreeVectorOptions& opt) const;
  //! Level-gripper IK (seed Fig. 7-8, corrected) for a target at (x, y) in the base frame: the
  //! grasp height is an output, kept when inside the options' height window.
  IkResult SolveFourVector(const Eigen::Vector2d& target_xy_m, const FourVectorOptions& opt) const;

  //! Inner and outer reach of the three-vector model from the shoulder axis [m].
  double MinReachFromShoulder(double gripper_reach_m) const;
  double MaxReachFromShoulder(double gripper_reach_m) const;

 private:
  // Checks the arm joints against the limits; on failure fills the rejection.
  bool WithinLimits(const ArmJoints& q, IkBranch branch, IkResult* result) const;
  bool JawOk(double jaw_opening_m, IkResult* result) const;

  ArmModel model_;
  double a_r_m_, a_z_m_;    // shoulder axis in the (r, z) plane: |A| (cos alpha, sin alpha)
  double b_m_, c_new_m_;    // |B|, |C_new|
  std::array<double, kNumArmJoints> min_rad_, max_rad_;
  std::array<double, 2> jaw_range_m_;
};

}  // namespace armplan::kinematics
