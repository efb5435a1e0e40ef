// GrabController's private working state, shared by its three .cc files (not for callers).
#pragma once

#include <Eigen/Core>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "server/grab/grab_controller.h"

namespace armplan::grab {

inline constexpr std::size_t kGripperJoint = static_cast<std::size_t>(Joint::kGripper);

inline ArmJoints ArmPart(const JointVector& q) { return {q[0], q[1], q[2], q[3]}; }

//! What a state hands the loop in Grab: the state to enter, the named condition that leads
//! there (docs/GRAB.md lists them) and the numbers behind it. final: the run ends with this
//! event, run.result holds the outcome.
struct GrabController::Transition {
  GrabState next = GrabState::kNeutral;
  std::string condition;
  std::string message;
  bool final = false;
  GrabOutcome outcome = GrabOutcome::kSucceeded;
};

struct GrabController::Run {
  GrabState state = GrabState::kNeutral;
  EventSink sink;
  std::function<void(const dynamixel::ArmFeedback&)> progress;  // every read-back, to Observe
  // The request: where to put it (given, or from Place() in PLACE) and how often to try.
  std::optional<Eigen::Vector3d> place_m;
  //! Home's put-down: PLACE goes to these joints (the grip's pose on the arm's bearing now)
  //! rather than to a level grasp at place_m.
  std::optional<ArmJoints> place_joints_rad;
  //! The grab's own place, where the level pose would press the object into the ground
  //! (UprightPlacePose): PLACE goes to these joints; and the place asked for, when they set it
  //! down nearer on its bearing (place_m is then where they do; the outcome is judged on this).
  std::optional<ArmJoints> set_down_rad;
  std::optional<Eigen::Vector2d> asked_place_xy_m;
  int max_grip_attempts = 0;
  // The target.
  perception::TargetTracker tracker;
  int track_id = -1;
  bool has_target = false;
  Eigen::Vector2d target_xy_m = Eigen::Vector2d::Zero();
  double target_radius_m = 0;
  // The centre's 1-sigma: the track's fused estimate (range bias included), else the one fit's;
  // what the padding and GrabEvent.target_sigma_m use.
  double target_sigma_m = 0;
  // The covariance of target_xy_m without the range bias (common to every estimate from the one
  // LIDAR, it cancels in a difference): APPROACH's move test. Zero: unknown (no scan saw it).
  Eigen::Matrix2d target_noise_covariance_m2 = Eigen::Matrix2d::Zero();
  double jaw_opening_m = 0;  // for the approach
  double grasp_z_m = 0;      // the grasp's height (GraspIk at the target) [m]
  std::string grasp_ik;      // how GraspIk reached it, for grab_accepted (IkPathText)
  double gripper_open_rad = 0;
  perception::Detection detection;  // the latest, for the scene
  // The detection the target was chosen from (at neutral, the widest view) and where the target
  // was then: its obstacles stay in the scene (the arm hides others from later looks).
  perception::Detection chosen_from;
  Eigen::Vector2d chosen_target_xy_m = Eigen::Vector2d::Zero();
  bool shadow_moved = false;  // the shadow move took the arm away from neutral to look
  double scan_increment_rad = 0;    // the latest scan's angle between rays (SilhouetteRadius)
  perception::LaserScan last_scan;  // the latest scan (LookOnce) ...
  // ... and LookFused's looks, each scan with its detection (the arm's segments dropped): the
  // too-wide refusal pools a partly hidden target's rays over them (OneEdgeRadius).
  std::vector<std::pair<perception::LaserScan, perception::Detection>> fused_looks;
  double last_seen_s = -1;          // controller clock when the target was last in a scan
  Eigen::Vector2d seen_xy_m = Eigen::Vector2d::Zero();              // ... where, and
  Eigen::Vector2d seen_velocity_m_per_s = Eigen::Vector2d::Zero();  // how fast it moved
  // The lead: the estimate the latest plan was made from (where, how sure, when) and the
  // velocity the look at the pre-grasp found since (none: not moving significantly).
  Eigen::Vector2d observed_xy_m = Eigen::Vector2d::Zero();
  Eigen::Matrix2d observed_covariance_m2 = Eigen::Matrix2d::Zero();
  double observed_s = -1;
  std::optional<Eigen::Vector2d> lead_velocity_m_per_s;
  std::string lead_note;  // the latest plan's lead, for the events
  // The motion.
  JointVector joints_rad{};  // the last read-back
  motion::PlanResult plan;   // APPROACH's plan: transfer, approach, lift, retreat
  double grip_rad = 0;       // the gripper goal held from GRIP to RELEASE
  // The last arm goal Move sent, and that goal when the grip held the object (the approach's or
  // the centring's end: the pose it was picked at without the servos' sag, which the set-down
  // pose sags by as much).
  std::optional<ArmJoints> last_goal_rad;
  std::optional<ArmJoints> grip_goal_rad;
  bool rescan = false;       // APPROACH after a miss: look again before planning
  bool released = false;     // NEUTRAL after RELEASE (back out first), not after an abort
  // The closed loop: chase-gate holds so far, centring back-offs so far, and the correction a
  // contact taught (the palm's front at the pushed target, from FK: what the range bias hid),
  // added to every later estimate of the target's centre [m].
  int chase_events = 0;
  int centring_backoffs = 0;
  // The centring moved the jaws along the approach line off the planned grasp (LIFT starts
  // from there, not the planned lift); reset by each approach's plan.
  bool centring_moved = false;
  Eigen::Vector2d contact_correction_m = Eigen::Vector2d::Zero();
  GrabResult result;
};

}  // namespace armplan::grab
