// NLopt refinement behind the analytic IK (issue 3): SLSQP with the analytic Jacobian and the
// joint limits as bounds, for targets the analytic models cannot answer as asked (a joint limit,
// a height the level-gripper model cannot hit exactly, a tilt tolerance, an objective).
//
//   IkRefiner refiner(model);                       // once per ArmModel; not thread-safe
//   IkRequest req{.target_m = {0.25, 0.05, 0.12}, .max_tilt_rad = 0.05};
//   IkSolveResult r = refiner.SolveIk(req);         // analytic first, refinement as fallback
//   if (r.ok()) Command(r.joints_rad); else Log(r.Message());
//
// Every returned configuration (including a TIMEOUT's best-so-far) lies within the closed joint
// limits of the model. A solve never runs longer than its wall-time cap plus one SLSQP iteration.
// For the same request and model the answer is the same unless the wall-time cap cut the search
// (result.cut_short); IkRequest::max_evaluations is the deterministic budget.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>

#include "planner/kinematics/arm_kinematics.h"
#include "planner/model/arm_model.h"

namespace armplan::kinematics {

//! What the target is.
enum class IkTargetKind : std::uint8_t {
  kPoint = 0,   //!< Put the gripper centre on target_m (x, y, z).
  kColumn = 1,  //!< Put it on the vertical line through target_m's (x, y), at any height inside
                //!< the height window (a tall upright cylinder); target_m.z() only seeds.
};

//! What to prefer among the configurations that meet the request's constraints.
enum class IkObjective : std::uint8_t {
  kNone = 0,            //!< First feasible answer (fastest); the analytic path answers if it can.
  kNearestSeed = 1,     //!< Least sum of squared joint differences to IkRequest::seed_rad.
  kMaxLimitMargin = 2,  //!< Least sum of ((q - mid) / half_range)^2: far from every limit.
  kLeastTilt = 3,       //!< Gripper closest to level.
};
const char* IkObjectiveName(IkObjective objective);

struct IkRequest {
  Eigen::Vector3d target_m = Eigen::Vector3d::Zero();  //!< Gripper centre, arm base frame [m].
  IkTargetKind kind = IkTargetKind::kPoint;
  double jaw_opening_m = 0.05;         //!< Sets |D| (seed Fig. 6) [m].
  double wrist_roll_rad = 0;           //!< Copied into the answer; must be within its limits.
  double position_tolerance_m = 1e-5;  //!< Solved when |gripper centre - target| <= this [m]
                                       //!< (horizontal distance for kColumn); > 0.
  double max_tilt_rad = std::numeric_limits<double>::infinity();   //!< |GripperTilt| bound [rad].
  double min_height_m = -std::numeric_limits<double>::infinity();  //!< Gripper-centre z window
  double max_height_m = std::numeric_limits<double>::infinity();   //!< [m].
  IkObjective objective = IkObjective::kNone;
  std::optional<ArmJoints> seed_rad{};  //!< For kNearestSeed and as the first start; default:
                                        //!< the model's neutral pose.
  bool allow_back = true;               //!< Allow over-the-back configurations.
  bool allow_approximate = false;       //!< Out of reach: return the closest configuration ...
  double max_deviation_m = 0;           //!< ... if it is at most this far from the target [m].
  //! Also return the best whole-tick configuration next to the answer (the servos hold ticks,
  //! 0.29 deg: up to ~1 mm at full reach): the best of the floor/ceil tick combinations.
  bool quantize_to_ticks = false;
  double time_cap_s = 1e-3;    //!< Hard wall-time cap of one solve [s]; > 0.
  int max_evaluations = 2000;  //!< Deterministic budget: objective evaluations, all starts.
};

//! Which path produced the answer.
enum class IkPath : std::uint8_t {
  kNone = 0,         //!< No answer (see IkFailure).
  kAnalytic = 1,     //!< A branch of the three- or four-vector model met every constraint.
  kRefined = 2,      //!< NLopt found a configuration within the position tolerance.
  kApproximate = 3,  //!< Out of reach; the closest configuration, within max_deviation_m.
};
const char* IkPathName(IkPath path);

enum class IkFailure : std::uint8_t {
  kNone = 0,
  kInvalidInput = 1,  //!< NaN, a bad tolerance or cap, jaw opening out of range.
  kUnreachable = 2,   //!< No configuration within the constraints reaches; see distance_m.
  kJointLimits = 3,   //!< Reachable but for a joint limit: limiting_joint at limit_rad (also a
                      //!< requested wrist roll outside its limits).
  kTimeout = 4,       //!< Time cap or evaluation budget reached before any start met the
                      //!< tolerance; joints_rad = best so far (when has_joints).
};
const char* IkFailureName(IkFailure failure);

struct IkSolveResult {
  bool ok() const { return path != IkPath::kNone; }

  IkPath path = IkPath::kNone;
  IkFailure failure = IkFailure::kNone;
  //! The answer; on UNREACHABLE / JOINT_LIMITS / TIMEOUT the closest configuration found (within
  //! the joint limits and the tilt / height constraints) when has_joints.
  ArmJoints joints_rad{};
  bool has_joints = false;
  IkBranch branch = IkBranch::kFrontElbowUp;  //!< Branch (analytic) or side/elbow of the answer.
  Eigen::Vector3d gripper_center_m = Eigen::Vector3d::Zero();         //!< FK of joints_rad [m].
  double position_error_m = std::numeric_limits<double>::infinity();  //!< To the target [m].
  double tilt_rad = 0;  //!< GripperTilt(joints_rad) [rad], 0 = level.
  //! IkRequest::quantize_to_ticks: joints_rad moved to whole ticks of each joint's first servo
  //! (within the limits and the tilt / height constraints), and its position error [m].
  bool has_tick_joints = false;
  ArmJoints tick_joints_rad{};
  double tick_position_error_m = std::numeric_limits<double>::infinity();
  double objective_value = 0;  //!< The request's objective at joints_rad (0 for kNone).
  //! Failures and APPROXIMATE: distance from the target to the closest configuration found [m].
  double distance_m = 0;
  Joint limiting_joint = Joint::kBaseYaw;  //!< JOINT_LIMITS (and invalid wrist roll).
  double limit_rad = 0;                    //!< The bound that joint sits on [rad].
  int iterations = 0;      //!< Objective evaluations (SLSQP evaluates value and gradient together).
  int starts = 0;          //!< Refinement starts run.
  double time_s = 0;       //!< Wall time of the solve [s].
  bool cut_short = false;  //!< The wall-time cap or the evaluation budget cut the search.
  double invalid_value = 0;             //!< INVALID_INPUT: the offending number.
  const char* invalid_field = "";       //!< INVALID_INPUT: the request field, e.g. "target_m".
  const char* invalid_expected = "";    //!< INVALID_INPUT: what the field must be.
  double valid_min = 0, valid_max = 0;  //!< INVALID_INPUT: the accepted range [m], if any.

  //! E.g. "shoulder at its limit 1.7500 rad keeps the gripper centre 0.1887 m from the target
  //! (tilt -1.6561 rad there)". Built on demand (allocates).
  std::string Message() const;
};

//! The refinement solver for one arm model. Holds its NLopt problems, so construct it once and
//! reuse it; one instance must not be used from two threads at once.
class IkRefiner {
 public:
  explicit IkRefiner(const ArmModel& model);
  ~IkRefiner();
  IkRefiner(const IkRefiner&) = delete;
  IkRefiner& operator=(const IkRefiner&) = delete;

  const ArmKinematics& kinematics() const { return kin_; }

  //! The full path: the analytic three- and four-vector models first; NLopt refinement when no
  //! analytic branch meets the request (or the request asks for an objective).
  IkSolveResult SolveIk(const IkRequest& request);
  //! Refinement alone, seeded only from the request's seed, the neutral pose and deterministic
  //! restarts (no analytic seeds): the benchmark's "analytic path disabled". (The three-vector
  //! reach check still runs, only to tell UNREACHABLE from JOINT_LIMITS on failure.)
  IkSolveResult Refine(const IkRequest& request);

 private:
  struct Problem;  // internal/ik_problem.h
  IkSolveResult Run(const IkRequest& request, bool use_analytic);

  ArmKinematics kin_;
  std::unique_ptr<Problem> problem_;
};

}  // namespace armplan::kinematics
