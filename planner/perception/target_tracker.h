// Tracking detected cylinders across scans (constant-velocity Kalman filter per track, gated
// nearest-neighbour association) so the arm can follow a moving target (seed §3.5), and the chase
// gate that refuses to follow a target that starts to recede only once the gripper reaches it:
// the gripper is pushing it, and chasing would be the seed §4 positive-feedback loop.
//
//   TargetTracker tracker;
//   tracker.Update(*detector.DetectFit(scan), scan.stamp_s);
//   const Track* t = tracker.Find(id);        // t->fused_center_m, t->fused_sigma_m: last scans
//   ChaseGate gate;
//   if (gate.Evaluate(*t, gripper_xy_m, now_s).decision == ChaseDecision::kHold) { ... }
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "planner/perception/target_detector.h"

namespace armplan::perception {

struct TrackerOptions {
  double accel_sigma_m_per_s2 = 0.5;       //!< White-noise acceleration of a target [m/s^2].
  double min_measurement_sigma_m = 0.002;  //!< Floor on a detection's centre sigma [m].
  double gate_chi2 = 9.21;                 //!< Association gate (99 % for 2 dof).
  double max_radius_change_m = 0.015;  //!< A detection this much wider/narrower is another object.
  int max_misses = 5;                  //!< Scans without a detection before a track is dropped.
  double initial_speed_sigma_m_per_s = 0.5;  //!< Velocity uncertainty of a new track [m/s].
  //! The fused estimate (Track::fused_*) combines a track's detections over this many scans
  //! (0.2 s at 40 Hz), inverse-covariance weighted, as a standing target.
  int fuse_window_scans = 8;
  //! 1-sigma of the sensor's range bias [m], which no number of scans averages out; added along
  //! the line of sight to the fused covariance. Default: a bias uniform within +-10 mm (10/sqrt 3).
  double range_bias_sigma_m = 0.0058;
};

//! One detection as the tracker keeps it for the fused estimate (arm frame).
struct TrackMeasurement {
  Eigen::Vector2d center_m = Eigen::Vector2d::Zero();
  Eigen::Matrix2d covariance_m2 = Eigen::Matrix2d::Identity();
  double radius_m = 0;
  double stamp_s = 0;
  long scan_index = 0;  //!< The tracker's count of updates when it was taken.
};

//! One tracked cylinder in the arm base frame.
struct Track {
  int id = 0;
  Eigen::Vector4d state = Eigen::Vector4d::Zero();  //!< x, y [m], vx, vy [m/s].
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Identity();
  double radius_m = 0;  //!< Running mean of the detections' radii [m].
  int hits = 0;         //!< Detections associated.
  int misses = 0;       //!< Consecutive scans without one.
  double stamp_s = 0;   //!< Time of the state [s].
  //! The detections of the last fuse_window_scans scans, oldest first.
  std::vector<TrackMeasurement> window;
  //! Fused estimate of a standing target over the window: centre, its covariance (with the range
  //! bias along the line of sight), 1-sigma (largest axis), mean radius.
  Eigen::Vector2d fused_center_m = Eigen::Vector2d::Zero();
  Eigen::Matrix2d fused_covariance_m2 = Eigen::Matrix2d::Zero();
  //! The same without the range bias: what the scans' noise leaves (the bias is common to two
  //! estimates from one sensor, so it cancels in their difference: a move test uses this).
  Eigen::Matrix2d fused_noise_covariance_m2 = Eigen::Matrix2d::Zero();
  double fused_sigma_m = 0;
  double fused_radius_m = 0;
  //! The latest associated detection as the detector gave it (its verdict and extent), and its
  //! index in that scan's Detection::targets (-1 when this scan missed the track).
  Target last_target;
  int last_target_index = -1;
  Eigen::Vector2d position_m() const { return state.head<2>(); }
  Eigen::Vector2d velocity_m_per_s() const { return state.tail<2>(); }
};

class TargetTracker {
 public:
  //! lidar_xy_m: the LIDAR's origin in the arm frame (ArmModel::lidar_mount), for the line of
  //! sight along which the range bias moves a centre.
  explicit TargetTracker(TrackerOptions options = {},
                         const Eigen::Vector2d& lidar_xy_m = Eigen::Vector2d::Zero());
  //! Predicts every track to stamp_s, associates the detection's circle targets, updates,
  //! starts tracks for the unassociated and drops tracks missed max_misses times. stamp_s must
  //! not go backwards (older detections are ignored).
  void Update(const Detection& detection, double stamp_s);
  const std::vector<Track>& tracks() const { return tracks_; }
  const Track* Find(int id) const;
  //! The track nearest a point (arm frame), or null when there is none.
  const Track* Nearest(const Eigen::Vector2d& p_m) const;
  const TrackerOptions& options() const { return options_; }

 private:
  void Predict(Track* t, double stamp_s) const;
  // Appends a detection to t's window (or only ages it when m is null) and fuses the estimate again.
  void Fuse(Track* t, const TrackMeasurement* m) const;
  TrackerOptions options_;
  std::vector<Track> tracks_;
  int next_id_ = 1;
  double last_stamp_s_ = -1e300;
  Eigen::Vector2d lidar_xy_m_ = Eigen::Vector2d::Zero();
  long scans_ = 0;  // Update calls that were not ignored
};

//! A target chosen from the tracker's fused estimates (the grab, DetectTargets, the benchmark).
struct FusedChoice {
  const Track* track = nullptr;  //!< Null: none.
  Target target;  //!< The track's latest detection judged again at its fused centre and radius.
};
//! Among the tracks seen in at least min_seen scans of their window: with near_m null, the one
//! whose fused estimate is graspable and nearest the yaw axis; else the one whose fused centre
//! is nearest near_m within within_m, graspable or not. require_last_scan: only tracks seen in
//! the tracker's latest scan.
FusedChoice ChooseFusedTarget(const TargetTracker& tracker, const TargetDetector& detector,
                              std::size_t min_seen, const Eigen::Vector2d* near_m = nullptr,
                              double within_m = 0, bool require_last_scan = false);

struct ChaseGateOptions {
  //! The gripper "reaches" the target when its centre is within radius + this [m].
  double engage_margin_m = 0.02;
  //! Recession beyond what the target's own motion explains, after engagement [m].
  double max_push_m = 0.008;
};

enum class ChaseDecision { kFollow, kHold };

struct ChaseVerdict {
  ChaseDecision decision = ChaseDecision::kFollow;
  bool engaged = false;  //!< The gripper is at the target.
  double pushed_m = 0;   //!< Recession away from the arm beyond the target's own motion [m].
  std::string reason;    //!< Why kHold; empty for kFollow.
};

//! Stateful per approach: call every control cycle with the tracked target and the gripper.
class ChaseGate {
 public:
  explicit ChaseGate(ChaseGateOptions options = {}) : options_(options) {}
  //! gripper_xy_m: gripper centre in the arm base frame (horizontal) [m]; now_s [s].
  ChaseVerdict Evaluate(const Track& target, const Eigen::Vector2d& gripper_xy_m, double now_s);
  void Reset() { engaged_ = holding_ = false; }

 private:
  ChaseGateOptions options_;
  bool engaged_ = false, holding_ = false;
  Eigen::Vector2d engage_position_m_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d engage_velocity_m_per_s_ = Eigen::Vector2d::Zero();
  double engage_s_ = 0;
};

}  // namespace armplan::perception
