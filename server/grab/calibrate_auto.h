// Self-calibration from the arm's own LIDAR (issue 17, docs/CALIBRATION.md "calibrate auto"):
// with a tall tube in the jaws, the arm carries it through a pose set chosen by the calibration's
// own condition number, scans it at each pose, and fits the model (planner/calibration/).
//
//   CalibrateAutoRequest req;  // 24 fitted poses, 4 held out, 3 scans each
//   StatusOr<CalibrateAutoResult> r = controller->CalibrateAuto(req, [](const auto& e) { ... });
//   if (r.ok() && r->report) SaveArmModel(r->report->model, "calibrated.yaml");
#pragma once

#include <Eigen/Core>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "planner/calibration/calibration.h"
#include "planner/collision/collision_world.h"
#include "planner/model/servo_map.h"

namespace armplan::grab {

struct CalibrateAutoRequest {
  //! Poses whose samples are fitted. 24: with 12 on the twin the held-out poses found parameter
  //! directions the fitted ones had left to the priors (seed 8: 2.7 mm held-out residual, 0.9 mm
  //! with 24).
  int num_poses = 24;
  int held_out_poses = 4;   //!< More poses, measured but not fitted: the held-out residual.
  int scans_per_pose = 3;   //!< Circle centres averaged per pose.
  //! Largest gripper tilt from level among the candidate poses [rad]. 0: level poses only, which
  //! cannot tell |C_new| from the elbow's zero offset (both are then held).
  double max_tilt_rad = 0.35;
  int load_threshold = 0;  //!< The grip close's threshold (0: the configured one).
  //! The held tube: how far it reaches below and above the gripper centre, and its radius [m].
  //! Defaults: the twin's scene tube (0.45 m, grasped 0.29 m up, 15 mm).
  double tube_below_m = 0.29;
  double tube_above_m = 0.16;
  double tube_radius_m = 0.015;
  bool keep_holding = false;  //!< false: back at the start pose, the jaws open again.
  //! The moves between poses at this share of the configured acceleration (and its square root
  //! of the velocity). Every move's accelerations slide the held tube a little in the jaws,
  //! along the gripper's axis, and the samples then see it further out or in than the model's
  //! gripper centre, by how many moves came before: on the twin 3.2 mm over the 28 poses at the
  //! configured limits, the held-out poses (measured last) off the fit by 1.3 mm RMS; 1.6 mm
  //! and 0.9 mm at 0.25 (seed 3; the simulated duration 46 s to about 56 s).
  double acceleration_scaling = 0.25;
  collision::Scene scene;     //!< What to keep clear of (no live scan obstacles: the tube is one).
};

enum class CalibratePhase : std::uint8_t {
  kGripped = 0,  //!< The jaws closed on the tube (message: the grip's).
  kPoseSet,      //!< The poses chosen; condition number of the predicted set.
  kSample,       //!< One pose measured.
  kSkipped,      //!< A pose that could not be reached or where the tube was not seen.
  kDone,         //!< Final: the fit (report) or why there is none (message).
};
const char* CalibratePhaseName(CalibratePhase phase);

struct CalibrateAutoEvent {
  CalibratePhase phase = CalibratePhase::kGripped;
  int pose_index = 0;  //!< 0-based, fitted poses first, then the held-out ones.
  int num_poses = 0;   //!< Fitted plus held out.
  bool held_out = false;
  JointVector joints_rad{};                                       //!< Read back at the pose [rad].
  Eigen::Vector2d observed_lidar_m = Eigen::Vector2d::Zero();   //!< Averaged circle centre [m].
  Eigen::Vector2d predicted_lidar_m = Eigen::Vector2d::Zero();  //!< By the config [m].
  int scans_used = 0;
  double condition_number = 0;  //!< kPoseSet.
  std::string message;
  bool final = false;
  //! kDone after a fit: the report, and the held-out residual RMS before and after [m].
  const calibration::CalibrationReport* report = nullptr;
  double held_out_rms_before_m = 0;
  double held_out_rms_after_m = 0;
  int held_out_samples = 0;
  double duration_s = 0;  //!< Controller clock since the start [s].
};
using CalibrateSink = std::function<void(const CalibrateAutoEvent&)>;

struct CalibrateAutoResult {
  bool stopped = false;  //!< Stop ended it (holding where it was).
  std::string message;
  std::optional<calibration::CalibrationReport> report;
  std::vector<calibration::CalibrationSample> samples;  //!< Fitted, then held out.
  int num_fitted_samples = 0;
};

//! The calibration options for held-tube LIDAR samples: what they cannot identify is held (|A|:
//! the fit sees mostly |A| cos(alpha), carried by alpha; base_yaw's zero: the mount's yaw turns
//! the scan the same way; |C_new|: it runs along the tube; D0 as always), and with max_tilt_rad
//! 0 also the elbow zero and the tube's lean.
calibration::CalibrationOptions LidarOnlyOptions(bool level_only);

//! LidarOnlyOptions with priors on what is fitted (CalibrationOptions::prior_sigma): how far the
//! config's values may be off on an arm built to its drawing (links 5 mm, zero offsets 3 deg:
//! the horn's spline, LIDAR bracket 10 mm and 3 deg), and a broad 0.3 rad on the tube's lean.
//! The samples alone tell the elbow zero from the lean only through the palm reach's share of
//! a radial shift (condition numbers of 100-200 on the twin), so without the priors the two and
//! |B| came out tenths of a radian and centimetres off together.
calibration::CalibrationOptions LidarOnlyFitOptions(bool level_only);

}  // namespace armplan::grab
