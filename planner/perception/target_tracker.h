// Tracking detected cylinders across scans (constant-velocity Kalman filter per track, gated
// nearest-neighbour association) so the arm can follow a moving target (seed §3.5), and the chase
// gate that refuses to follow a target that starts to recede only once the gripper reaches it:
// the gripper is pushing it, and chasing would be the seed §4 positive-feedback loop.
//
//   TargetTracker tracker;
//   tracker.Update(*detector.DetectFit(scan), scan.stamp_s);
//   const Track* t = tracker.Find(id);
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
  Eigen::Vector2d position_m() const { return state.head<2>(); }
  Eigen::Vector2d velocity_m_per_s() const { return state.tail<2>(); }
};

class TargetTracker {
 public:
  explicit TargetTracker(TrackerOptions options = {});
  //! Predicts every track to stamp_s, associates the detection's circle targets, updates,
  //! starts tracks for the unassociated and drops tracks missed max_misses times. stamp_s must
  //! not go backwards (older detections are ignored).
  void Update(const Detection& detection, double stamp_s);
  const std::vector<Track>& tracks() const { return tracks_; }
  const Track* Find(int id) const;
  //! The track nearest a point (arm frame), or null when there is none.
  const Track* Nearest(const Eigen::Vector2d& p_m) const;

 private:
  void Predict(Track* t, double stamp_s) const;
  TrackerOptions options_;
  std::vector<Track> tracks_;
  int next_id_ = 1;
  double last_stamp_s_ = -1e300;
};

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
