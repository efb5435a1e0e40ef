// Kinematic calibration (issue 3): fit link lengths, alpha, the joint zero offsets and the LIDAR
// mount to observed gripper positions by nonlinear least squares (NLopt LD_LBFGS, then
// Gauss-Newton steps for the last digits and the covariance). docs/CALIBRATION.md has the
// procedure on the real arm and the CSV format.
//
//   StatusOr<std::vector<CalibrationSample>> samples = ReadCalibrationCsv("s.csv", nominal);
//   StatusOr<CalibrationReport> report = Calibrate(nominal, *samples);
//   if (report.ok()) { std::cout << report->Summary(); SaveArmModel(report->model, "cal.yaml"); }
#pragma once

#include <Eigen/Core>
#include <array>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"
#include "planner/kinematics/arm_kinematics.h"
#include "planner/model/arm_model.h"

namespace armplan::calibration {

//! Where an observation was measured.
enum class SampleFrame : int {
  kArmBase = 0,  //!< Gripper centre (x, y, z) in the arm base frame (e.g. a tape measure, a jig).
  kLidar =
      1,  //!< Centre (x, y) of a target held by the gripper, in the LIDAR scan frame; z unused.
};

struct CalibrationSample {
  ArmJoints joints_rad{};       //!< Commanded joints as the nominal model maps ticks [rad].
  double jaw_opening_m = 0.05;  //!< Jaw opening at the sample (sets |D|) [m].
  SampleFrame frame = SampleFrame::kArmBase;
  Eigen::Vector3d observed_m = Eigen::Vector3d::Zero();  //!< In `frame` [m].
  //! kLidar only: the target is a tube held in the jaws, seen where it crosses the scan plane
  //! (z = lidar_mount.z_m), not at the gripper centre: the tube turns with the gripper's pitch,
  //! plus a fixed tilt in the jaws (CalibrationParam::kHeldTubeTilt).
  bool held_tube = false;
};

//! The fitted parameters, in this order in CalibrationReport::parameters.
enum class CalibrationParam : int {
  kShoulderOffset = 0,  //!< |A| [m]
  kShoulderElevation,   //!< alpha [rad]
  kUpperArm,            //!< |B| [m]
  kForearm,             //!< |C_new| [m]
  kPalmReach,           //!< D0 [m]
  kBaseYawZero,         //!< base_yaw zero offset [rad] (true angle = commanded + offset)
  kShoulderZero,        //!< shoulder zero offset [rad]
  kElbowZero,           //!< elbow zero offset [rad]
  kLidarX,              //!< lidar_mount.x_m [m]
  kLidarY,              //!< lidar_mount.y_m [m]
  kLidarYaw,            //!< lidar_mount.yaw_rad [rad]
  //! How far a held tube's axis leans from the gripper's (pad-line) normal, in the arm plane,
  //! outward positive [rad]; only with held_tube samples (not a config value).
  kHeldTubeTilt,
};
inline constexpr int kNumCalibrationParams = 12;
//! Config-style name, e.g. "geometry.upper_arm_m" or "joints.shoulder.zero_offset_rad".
const char* CalibrationParamName(CalibrationParam p);

struct CalibrationOptions {
  bool fit_link_lengths = true;  //!< |A|, |B|, |C_new|.
  //! D0 (wrist centre to finger pivots). Off by default: D0, |C_new| and the elbow zero offset
  //! describe one 2-D vector (elbow to gripper centre), told apart only by how |D| changes with
  //! the jaw opening (about 3 cm over the range). Measure D0 with calipers instead.
  bool fit_palm_reach = false;
  bool fit_shoulder_elevation = true;  //!< alpha.
  bool fit_joint_offsets = true;       //!< base_yaw, shoulder, elbow zero offsets.
  bool fit_lidar_mount = true;         //!< x, y, yaw; only when there are LIDAR samples.
  bool fit_held_tube_tilt = true;      //!< Only when there are held_tube samples.
  //! Single parameters held at the config's value on top of the groups above, indexed by
  //! CalibrationParam (e.g. LIDAR-only samples: alpha, and base_yaw's zero, which the mount's yaw
  //! cannot be told from; CalibrateAuto holds what its samples cannot identify).
  std::array<bool, kNumCalibrationParams> hold{};
  //! A prior on single parameters, indexed by CalibrationParam: the 1-sigma uncertainty of the
  //! config's value [m or rad] (0: none, the default). A parameter with a prior gets one more
  //! residual row, prior_noise_m * (estimate - config value) / sigma, so the fit is the maximum
  //! a posteriori one for samples of noise prior_noise_m: what the samples cannot tell apart
  //! stays near the config instead of wandering (CalibrateAuto: the elbow zero and the tube's
  //! lean). The report's residual RMS and num_residuals count the samples' rows only; the
  //! condition number is the regularised problem's.
  std::array<double, kNumCalibrationParams> prior_sigma{};
  double prior_noise_m = 0.002;  //!< The samples' noise the priors are weighed against [m].
  //! Refuse when the column-normalised Jacobian's condition number exceeds this.
  double max_condition_number = 1e4;
  int max_evaluations = 2000;  //!< NLopt budget.
};

struct CalibrationParameterEstimate {
  CalibrationParam param = CalibrationParam::kShoulderOffset;
  bool fitted = false;  //!< false: held at the nominal value (option off or no data).
  double nominal = 0;   //!< Value in the input model (offsets: 0) [m or rad].
  double estimate = 0;  //!< Fitted value [m or rad].
  double sigma = 0;     //!< 1-sigma uncertainty, sigma^2 (J^T J)^-1 at the optimum.
};

//! A servo whose zero_offset_ticks the calibration changed.
struct ServoOffsetChange {
  int id = 0;
  int before_ticks = 0;
  int after_ticks = 0;
};

struct CalibrationReport {
  ArmModel model;  //!< The calibrated model (zero offsets rounded to ticks); Validate()d.
  std::array<CalibrationParameterEstimate, kNumCalibrationParams> parameters{};
  std::vector<ServoOffsetChange> servo_offsets;
  double rms_before_m = 0;          //!< Residual RMS with the nominal model [m].
  double rms_after_m = 0;           //!< At the optimum (continuous offsets) [m].
  double rms_after_rounding_m = 0;  //!< With the offsets rounded to whole ticks [m].
  double max_after_m = 0;           //!< Largest residual norm of one sample at the optimum [m].
  double condition_number = 0;      //!< Of the column-normalised Jacobian at the optimum.
  int num_samples = 0;
  int num_residuals = 0;
  int num_fitted = 0;
  int evaluations = 0;
  //! What the calibration changed beyond the fit, e.g. a joint limit narrowed so that it still
  //! maps to ticks the servo can reach after the zero offset moved.
  std::vector<std::string> notes;

  //! A readable table: parameter, nominal, estimate, +- sigma; RMS before/after; condition.
  std::string Summary() const;
};

//! Fits the model to the samples. Refuses (INVALID_ARGUMENT / FAILED_PRECONDITION) too few
//! samples, samples all in one pose, and sets that leave a parameter unidentifiable; the message
//! says which samples would help.
StatusOr<CalibrationReport> Calibrate(const ArmModel& nominal,
                                      std::span<const CalibrationSample> samples,
                                      const CalibrationOptions& options = {});

//! Where the model puts a sample's observation (arm base frame or LIDAR frame) [m]; the LIDAR
//! prediction has z = 0. Uses the model's zero offsets as they are (no extra offset); a held
//! tube leans held_tube_tilt_rad from the gripper's normal.
Eigen::Vector3d PredictObservation(const ArmModel& model, const CalibrationSample& sample,
                                   double held_tube_tilt_rad = 0);

//! Narrows each joint limit that maps past the ticks a servo of the joint reaches (a zero offset
//! the calibration moved) to the last angle every servo reaches; *notes gets one line per limit
//! changed. Calibrate does it for its model; a limit with nothing left is left to Validate.
void NarrowJointLimitsToTicks(ArmModel* model, std::vector<std::string>* notes);

//! CSV samples (docs/CALIBRATION.md): a header row naming the columns, '#' comments. Joint
//! columns in radians (`*_rad`) or in ticks of the joint's first servo (`*_ticks`, converted
//! with `nominal`).
StatusOr<std::vector<CalibrationSample>> ParseCalibrationCsv(std::string_view text,
                                                             std::string_view source_name,
                                                             const ArmModel& nominal);
StatusOr<std::vector<CalibrationSample>> ReadCalibrationCsv(const std::string& path,
                                                            const ArmModel& nominal);

}  // namespace armplan::calibration
