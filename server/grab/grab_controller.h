// The grab state machine (seed §3: the six stages, plus FAULT) over the executor, perception and
// the motion planner. Plain C++: the gRPC service and the twin's campaign drive it alike.
//
//   StatusOr<std::unique_ptr<GrabController>> c = GrabController::Create(model, io, &scans, clock);
//   (*c)->Home(sink);
//   StatusOr<GrabResult> r = (*c)->Grab({.nearest = true}, [](const GrabEvent& e) { ... });
//   (*c)->Stop(StopMode::kHoldPosition);   // from another thread
//
// NEUTRAL -> APPROACH (track the target, re-plan while it moves) -> GRIP (close until the load
// threshold; a miss backs off to APPROACH) -> LIFT -> PLACE (to the requested position, or wait
// for Place) -> RELEASE -> NEUTRAL; FAULT from anywhere, holding where the arm is. Every
// transition carries a named condition (docs/GRAB.md lists them) and goes to the sink and the log.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "common/status.h"
#include "drivers/dynamixel/arm_servos.h"
#include "planner/kinematics/arm_kinematics.h"
#include "planner/kinematics/ik_refinement.h"
#include "planner/model/arm_model.h"
#include "planner/motion/motion_planner.h"
#include "planner/perception/target_detector.h"
#include "planner/perception/target_tracker.h"
#include "server/grab/arm_moves.h"
#include "server/grab/calibrate_auto.h"
#include "server/grab/clock.h"
#include "server/grab/executor.h"
#include "server/grab/gripper_command.h"
#include "server/grab/placement_check.h"
#include "server/grab/scan_obstacles.h"
#include "server/grab/scan_source.h"
#include "server/grab/servo_io.h"
#include "server/grab/target_lead.h"

namespace armplan::grab {

enum class GrabState { kNeutral = 0, kApproach, kGrip, kLift, kPlace, kRelease, kFault };
//! "NEUTRAL", "APPROACH", ...
const char* GrabStateName(GrabState state);

enum class GrabOutcome {
  kSucceeded = 0,  //!< Placed, released, seen upright at the place point, back at neutral.
  kMissed,         //!< Every grip closed on nothing; the arm went back to neutral.
  kAborted,        //!< No plan, or the target was lost or left the reach; back to neutral.
  kStopped,        //!< Stop: the arm holds (or is limp) where it was.
  kFaulted,        //!< A device fault: FAULT state, holding where the arm is.
  //! Released, but the looks after the release saw it upright farther from the place point than
  //! the placement tolerance; back at neutral.
  kPlacedOffTarget,
  //! Released, but nothing upright at the place point (fell, tipped, gone); back at neutral.
  kDropped,
  //! The chase gate held max_chase_events times: the target receded in step with the arm's
  //! advance (a finger or the palm pushing it); not chased across the ground; back at neutral.
  kTargetEvades,
};
const char* GrabOutcomeName(GrabOutcome outcome);

//! One transition (or a note within a state, e.g. "target_moved").
struct GrabEvent {
  GrabState state = GrabState::kNeutral;  //!< The state entered (or stayed in).
  GrabState previous = GrabState::kNeutral;
  std::string condition;  //!< Named condition, e.g. "load_threshold_reached".
  std::string message;    //!< Numbers behind the condition.
  bool has_target = false;
  Eigen::Vector3d target_m = Eigen::Vector3d::Zero();  //!< Arm base frame [m].
  //! 1-sigma of the target centre: its track's fused estimate (range bias included; the padding
  //! uses it; 0 when no scan saw it) [m].
  double target_sigma_m = 0;
  JointVector joints_rad{};                            //!< Read back at the event.
  double time_s = 0;                                   //!< Controller clock [s].
  bool final = false;                                  //!< The last event of a Grab or Home.
  GrabOutcome outcome = GrabOutcome::kSucceeded;       //!< When final.
};
using EventSink = std::function<void(const GrabEvent&)>;

struct GrabRequest {
  bool nearest = true;  //!< The nearest graspable cylinder of a live scan ...
  //! ... or the cylinder at this point (arm base frame [m]). The level grasp sets the height:
  //! only x and y are used.
  Eigen::Vector3d target_m = Eigen::Vector3d::Zero();
  //! Where to put it (x, y used the same way); empty: wait in PLACE for Place().
  std::optional<Eigen::Vector3d> place_m;
  int max_grip_attempts = 0;  //!< 0: the controller's option.

  // Overloads rather than a std::optional default argument: GCC 12 with ASan warns (falsely)
  // that the optional's Eigen storage may be used uninitialised.
  static GrabRequest Nearest() { return GrabRequest(); }
  static GrabRequest Nearest(const Eigen::Vector3d& place_m) {
    GrabRequest r;
    r.place_m = place_m;
    return r;
  }
  static GrabRequest AtPoint(const Eigen::Vector3d& target_m) {
    GrabRequest r;
    r.nearest = false;
    r.target_m = target_m;
    return r;
  }
  static GrabRequest AtPoint(const Eigen::Vector3d& target_m, const Eigen::Vector3d& place_m) {
    GrabRequest r = AtPoint(target_m);
    r.place_m = place_m;
    return r;
  }
};

//! One timed motion of a grab's cycle (the arm along a trajectory, or the gripper), for the
//! cycle's breakdown against its physical floor (cycle_floor.h).
struct CycleStep {
  GrabState state = GrabState::kNeutral;  //!< The state it ran in.
  bool gripper = false;                   //!< A gripper move (else the arm along a trajectory).
  double time_s = 0;                      //!< Taken, on the controller's clock [s].
  double settle_s = 0;  //!< Of time_s: the wait for the joints to settle after the last point [s].
  double floor_s = 0;   //!< The least time the same motion could take (cycle_floor.h) [s].
};

struct GrabResult {
  GrabOutcome outcome = GrabOutcome::kSucceeded;
  std::string message;
  int grip_attempts = 0;
  int replans = 0;
  std::vector<CycleStep> steps;  //!< Every motion of the grab, in order (the rest is looking).
};

//! The state machine's thresholds and tolerances. The shipped values are the `grab:` section of
//! config/dynamixel_bus*.yaml (grab_config.h reads it); these defaults equal them, for a server
//! without --bus-config and for tests. docs/GRAB.md says why each number is what it is.
struct GrabOptions {
  ExecutorOptions executor;
  double approach_distance_m = 0.05;  //!< Pre-grasp this far short of the target [m] ...
  //! ... or, where every pre-grasp that far short collides (at the inner end of the reach it
  //! folds the upper arm onto the LIDAR housing), shorter in 10 mm steps down to this; the
  //! checker judges each, the fingers against the padded target included [m].
  double min_approach_distance_m = 0.02;
  double jaw_clearance_m = 0.02;      //!< Jaw opening = target width + this [m].
  //! Target moved farther than this, and significantly (replan_chi2): re-plan [m].
  double replan_threshold_m = 0.01;
  //! A move is significant when d^T (C_planned + C_now)^-1 d exceeds this, with the estimates'
  //! covariances without the range bias (common to both, it cancels). 13.82: 99.9 % for 2 dof; a
  //! false re-plan (the grip then misses and may tip the target) costs more than a real 10 mm
  //! move left unfollowed (the jaws open 20 mm wider than the target).
  double replan_chi2 = 13.82;
  //! 1-sigma of the target's radius as known from the fused scans, for FitKnownRadius [m].
  double known_radius_sigma_m = 0.002;
  int max_replans = 5;
  int max_grip_attempts = 2;
  //! A point target takes the detected cylinder within this distance [m]; else it is modelled
  //! as a cylinder of default_target_radius_m.
  double target_association_m = 0.05;
  //! A track farther than this from the target is someone else: the target counts as unseen
  //! (3 x target_association_m) [m].
  double target_reacquire_m = 0.15;
  double default_target_radius_m = 0.015;
  //! Until the jaws are around it the target is an obstacle of its measured radius plus this
  //! many sigmas of its centre's uncertainty (the fused track's) ...
  double target_padding_sigmas = 2.0;
  //! ... but padded by no more than this (a fresh track's sigma is its first fit's) [m].
  double max_target_padding_m = 0.01;
  double target_top_z_m = 0.30;  //!< Detected cylinders are obstacles up to this height [m].
  //! The held cylinder in the planner's model: this tall, padded by held_object_padding_m [m].
  double held_object_height_m = 0.08;
  double held_object_padding_m = 0.002;
  //! The back-out's copy of the placed cylinder is thinner by half the jaw clearance, but never
  //! thinner than this [m].
  double placed_min_radius_m = 0.002;
  //! After the release the placed cylinder is an obstacle of its measured radius plus this for
  //! the way back to neutral (the radial back-out slides the open jaws off it first) [m].
  double placed_obstacle_margin_m = 0.02;
  //! ... and that tall (arm base frame): the scan sees one plane, the object may stand higher
  //! than target_top_z_m (the twin's 0.45 m tubes reach 0.32 m; with 0.30 the forearm on its
  //! way to neutral hit the top of the placed tube) [m].
  double placed_top_z_m = 0.5;
  //! Obstacles from the scan (scan_obstacles.h, docs/GRAB.md "Obstacles"): a cylinder other
  //! than the target grows by target_padding_sigmas of its centre's sigma, up to this [m] ...
  double max_obstacle_padding_m = 0.02;
  //! ... a flat face is a box this deep behind the face: its length, within the two [m] ...
  double face_box_min_depth_m = 0.05;
  double face_box_max_depth_m = 0.15;
  //! ... and both stand this tall (the scan sees one plane; an object of unknown height is not
  //! passed over) [m].
  double obstacle_top_z_m = 0.5;
  //! The shadow move (docs/GRAB.md): a nearest-target grab whose look at neutral may miss a
  //! nearer cylinder wholly hidden by the arm first moves the arm out of that view and looks
  //! again. On the way it keeps clear of what it sees and of every hidden place, each as tall as
  //! the arm at the start lets it be (ShadowMove). On as shipped; a target seen much farther than it
  //! stands (a range bias past its uncertainty) may be pushed by the transfer from the look's
  //! pose (docs/GRAB.md "The shadow move").
  bool shadow_move = true;
  //! The hidden places are sampled this far apart [m].
  double shadow_grid_m = 0.015;
  //! The looks after the release that decide SUCCEEDED (placement_check.h).
  PlacementCheckOptions placement;
  //! Obstacles start here when the arm model has no collision section (no ground) [m].
  double unconfigured_ground_z_m = -0.2;
  double plan_time_budget_s = 1.0;
  double velocity_scaling = 1.0;  //!< Of the configured joint limits, (0, 1].
  double acceleration_scaling = 1.0;
  //! A grasp below half the scan plane's height above the ground holds the object below its
  //! centre of mass: the transfer to the place runs at this fraction of acceleration_scaling
  //! (and its square root of velocity_scaling), so the servos' lag does not tip it in the jaws.
  double low_grasp_carry_scaling = 0.25;
  //! The straight approach, the lift, the retreat and the radial back-out after the release run
  //! at this fraction of velocity_scaling (the planner's approach_velocity_scaling): the fingers
  //! pass within millimetres of the target there.
  double approach_velocity_scaling = 0.5;
  //! Up by this after the grip: the held object's bottom clears the ground (the grasp stands
  //! on it) [m] ...
  double lift_height_m = 0.02;
  //! ... then back along the radial line by this, clear of what stood beside it [m].
  double lift_retreat_m = 0.02;
  //! The set-down never presses the held object into the ground (docs/GRAB.md "Why placed tubes
  //! tip"): where the level pose at the place is lower than the grasp was (a place farther out
  //! than a short-reach grasp), PLACE goes to the pose this far above the grasp's height, the
  //! object dropping that far at the release [m] ...
  double place_drop_m = 0.0;
  //! ... whose gripper pitch is within a tolerance of the grasp's (the clamped object turns with
  //! the jaws: it is released tilted by about 1.1 times the difference); where the place needs
  //! more, the farthest point on its bearing that does not, and the outcome is judged against
  //! the place asked for. The tolerance: this [rad] ...
  double place_pitch_tolerance_rad = 0.03;
  //! ... or, if more, this fraction of the angle past which an object of the held radius and
  //! place_object_height_m tall tips over its rim, atan(2 r / h): a wide tube stands up from a
  //! lean a thin one falls from ...
  double place_tip_fraction = 0.6;
  //! ... for objects up to this tall (the scan sees one plane; a taller one tips sooner) [m].
  double place_object_height_m = 0.5;
  //! The design card's fallback (docs/GRAB.md "Beyond the level grasp"): a grasp or place the
  //! level model cannot reach inside the height window may tilt the gripper by up to this, found
  //! by the NLopt refinement; measured in the twin (tests/drivers/twin/grasp_tilt_test.cc) [rad].
  double grasp_tilt_tolerance_rad = 0.2;
  //! The grasp height window: the gripper centre at least this far above the ground (the 30 mm
  //! paddles clear it) ...
  double grasp_min_above_ground_m = 0.03;
  //! ... and at least this far below the scan plane (a cylinder the LIDAR sees reaches it) [m].
  double grasp_max_below_scan_m = 0.015;
  //! A segment this close to where an arm link crosses the scan plane (beyond both radii) is
  //! the arm itself, not a target [m].
  double self_filter_margin_m = 0.02;
  //! The target is chosen from this many consecutive scans (0.2 s at 40 Hz), the arm masked in
  //! each: the tracker's fused estimate of a track seen in at least half of them.
  int target_fuse_scans = 8;
  //! A tracked target not seen for this long is lost (the arm hides it as it closes in) [s].
  double target_unseen_timeout_s = 1.0;
  //! Waiting in PLACE, Place and Stop are checked this often (real time, whatever the clock) [s].
  double place_poll_period_s = 0.02;
  MoveOptions move;  //!< MoveToJoints, MoveToPoint, ExecuteTrajectory (arm_moves.h).
  // The closed loop (docs/GRAB.md "The closed loop"; issue 16).
  //! The straight approach runs in steps this long (gripper centre), the arm at rest for a look
  //! after each, masked at the joints read back (the pose of that scan's time) [m] ...
  double approach_step_m = 0.01;
  //! ... each look through the chase gate: a target receding beyond its own motion once the jaws
  //! reach it is being pushed. Stop, back off to the pre-grasp, look again and re-approach with
  //! the contact's correction; after this many such events: TARGET_EVADES.
  int max_chase_events = 2;
  perception::ChaseGateOptions chase;
  //! A re-approach after a hold stops this far short of the depth (jaws' centre relative to the
  //! target's estimate) at which the contact began [m].
  double chase_backoff_margin_m = 0.005;
  //! The gate is asked only once the jaws are deep enough for the palm to reach a target seen
  //! up to this much farther than it stands (the range bias; the offcentre family's largest) [m].
  double chase_max_bias_m = 0.02;
  //! After a miss (no contact stopped the approach) the next approach aims this much deeper
  //! along the line: the target stands farther than the scans say (about the paddles' half
  //! length) [m].
  double miss_advance_m = 0.012;
  //! Centring at the grasp pose, before the jaws close: this many looks ...
  int centring_scans = 4;
  //! ... must put the target's centre within this fraction of the room each side of it in the
  //! open jaws, (jaw opening / 2 - radius), of the jaws' centre (0.5: 5 mm with the 20 mm jaw
  //! clearance). Off along the approach line: corrected along it, re-checked ...
  double centring_tolerance_fraction = 0.5;
  //! ... at most this many times; then (or off across the line) back to the pre-grasp, look and
  //! re-approach once; a second time off-centre closes anyway (the message says so).
  int max_centring_corrections = 2;
  //! The lead (target_lead.h): a target that moved significantly between the estimate a plan
  //! was made from and the look at the pre-grasp (as the re-plan judges: beyond
  //! replan_threshold_m and replan_chi2) moves at that displacement over the time between; the
  //! re-plan aims where it will be when the jaws arrive (the transfer, the watched approach's
  //! steps and looks, the centring's looks), and the look at the pre-grasp judges where the jaws
  //! would meet it.
  bool lead = true;
  LeadOptions lead_limits;
  //! ... each look of the approach counted this long (a fresh scan at 40 Hz and the rest) [s].
  double lead_look_s = 0.04;
};

//! What WatchState shows.
struct ArmSnapshot {
  GrabState state = GrabState::kNeutral;
  bool busy = false;  //!< A Grab or Home is running.
  //! Home succeeded and nothing lost the arm since: a finished grab or move keeps it, Stop
  //! and FAULT clear it. Grab and the moves need it.
  bool homed = false;
  bool has_target = false;
  Eigen::Vector3d target_m = Eigen::Vector3d::Zero();
  bool has_feedback = false;
  dynamixel::ArmFeedback feedback;
  double feedback_time_s = 0;
  std::string fault_reason;    //!< In FAULT: why.
  std::string feedback_error;  //!< The last read's failure, when it failed.
};

//! Watchers of what the controller reads, sees, plans and does (the live view and the recorder,
//! server/view/). Each is optional; each is called on the thread that did the work (feedback on
//! the control loop's), without the controller's locks, and must return quickly.
struct GrabObserver {
  std::function<void(const dynamixel::ArmFeedback&)> feedback;  //!< Every servo read.
  std::function<void(const perception::LaserScan&)> scan;       //!< Every scan the grab takes.
  //! Every detection the grab makes (the arm's own segments already dropped).
  std::function<void(const perception::Detection&)> detection;
  //! Every trajectory as it starts, with the gripper angle held along it [rad].
  std::function<void(const motion::JointTrajectory&, double gripper_rad)> trajectory;
  std::function<void(const GrabEvent&)> event;  //!< Every event, Grab's and Home's.
};

class GrabController {
 public:
  //! model, io, scans (may be null: no LIDAR) and clock must outlive the controller.
  static StatusOr<std::unique_ptr<GrabController>> Create(const ArmModel& model, ServoIo& io,
                                                          ScanSource* scans, Clock& clock,
                                                          GrabOptions options = {});
  ~GrabController();

  //! Runs a whole grab on the caller's thread, events to sink. Refused before any motion:
  //! FAILED_PRECONDITION while another motion runs or when not homed, INVALID_ARGUMENT for NaN,
  //! OUT_OF_RANGE for an unreachable target or place, NOT_FOUND without a graspable target,
  //! UNAVAILABLE when the LIDAR or the servos do not answer.
  StatusOr<GrabResult> Grab(const GrabRequest& request, const EventSink& sink);
  //! Moves to the neutral pose (a planned joint motion); the arm is then homed.
  StatusOr<GrabResult> Home(const EventSink& sink);
  //! Moves (arm_moves.cc): one checked motion each, exclusive like Grab and preempted by Stop.
  //! Refused before anything moves: FAILED_PRECONDITION while another motion runs, when not
  //! homed, when the trajectory starts away from the measured joints or collides with the
  //! request's scene plus the live scan's cylinders (checked densely); OUT_OF_RANGE for a point
  //! outside a position, velocity or acceleration limit, or a target that IK cannot reach;
  //! ABORTED when no path was found in the planning budget; INVALID_ARGUMENT for a malformed
  //! request; UNAVAILABLE when the servos or the LIDAR do not answer.
  StatusOr<MoveResult> MoveToJoints(const MoveToJointsRequest& request, const MoveSink& sink);
  //! The gripper centre to a point, level or within a tilt bound: analytic IK, then NLopt
  //! refinement, then a planned (OMPL) motion around the scene.
  StatusOr<MoveResult> MoveToPoint(const MoveToPointRequest& request, const MoveSink& sink);
  StatusOr<MoveResult> ExecuteTrajectory(const ExecuteTrajectoryRequest& request,
                                         const MoveSink& sink);
  //! Gives a grab waiting in PLACE its place position; FAILED_PRECONDITION otherwise.
  Status Place(const Eigen::Vector3d& place_m);
  //! Preempts the running motion within one control cycle; idle, it applies the mode at once.
  Status Stop(StopMode mode);
  //! The gripper alone (grip.cc), the arm held at its present joints; samples to sink every
  //! cycle. Refused before anything moves: FAILED_PRECONDITION while another motion runs or
  //! with the torque off (a Stop that disabled it: Home first), INVALID_ARGUMENT for a threshold
  //! outside [0, 1023] or an opening outside the gripper's limits, UNAVAILABLE when the servos do
  //! not answer. Needs no Home. A device fault ends it kFaulted and leaves the controller in FAULT.
  StatusOr<GripResult> OperateGripper(const GripRequest& request, const GripSampleSink& sink);
  //! Self-calibration (calibrate_auto.cc): closes the jaws on the tube they are around, carries
  //! it through a pose set chosen by the calibration's condition number, scans and detects it at
  //! each pose, fits, goes back to the start pose and opens the jaws (unless keep_holding).
  //! Refused before anything moves: INVALID_ARGUMENT for a malformed request, FAILED_PRECONDITION
  //! without a LIDAR, while another motion runs, when no candidate pose set is identifiable
  //! (the reason), or when the jaws close on nothing. Needs no Home (the hand-off comes first).
  StatusOr<CalibrateAutoResult> CalibrateAuto(const CalibrateAutoRequest& request,
                                              const CalibrateSink& sink);

  //! The latest state; reads the servos itself when no motion is running. Callers at once share
  //! one read: a caller that arrives while another's read runs waits for that read and takes
  //! its result (so N WatchState streams cost the bus one read at a time, not N).
  ArmSnapshot Snapshot();
  //! A Grab or Home is running (no bus traffic, unlike Snapshot).
  bool busy() {
    std::lock_guard<std::mutex> lock(mutex_);
    return busy_;
  }
  void SetLogger(std::function<void(const std::string&)> log) { log_ = std::move(log); }
  //! Before the first Grab, Home or Snapshot (not synchronised with them).
  void SetObserver(GrabObserver observer) { observer_ = std::move(observer); }
  const GrabOptions& options() const { return options_; }

 private:
  GrabController(const ArmModel& model, ServoIo& io, ScanSource* scans, Clock& clock,
                 GrabOptions options, std::unique_ptr<motion::MotionPlanner> planner);
  struct Run;         // one grab's working state (internal/grab_run.h)
  struct Transition;  // a state's result: the next state and its condition (same header)
  //! What the jaws hold, from a grip that passed its threshold (a grab's, or Grip CLOSE's) to the
  //! jaws opening again: Home puts it down where it is rather than open the jaws in the air.
  struct HeldObject {
    double radius_m = 0;
    double grip_rad = 0;          //!< The gripper goal that holds it.
    double gripper_open_rad = 0;  //!< The opening that lets it go.
    //! The arm's joints when a grab's grip closed on it: the pose that sets it down at the
    //! height it stood at, on any bearing. None (the jaws closed by Grip): where the gripper
    //! stands.
    std::optional<ArmJoints> grip_joints_rad;
  };
  //! The jaws around a target they do not hold: from the start of a grab's final approach to
  //! the grip holding it (then HeldObject) or the jaws backing off it. A Stop or fault there
  //! leaves the fingers beside it: Home opens them and backs out along the radial line before
  //! going to neutral; a path straight to neutral swept the target along and over.
  struct AroundTarget {
    Eigen::Vector2d xy_m = Eigen::Vector2d::Zero();
    double radius_m = 0;
    double gripper_open_rad = 0;  //!< The approach's opening.
    double jaw_opening_m = 0;     //!< ... as a jaw opening.
  };
  using Ending = std::optional<Transition>;  // empty: go on; else the run's final transition

  // OperateGripper's work, with the arm already claimed by TryBegin (CalibrateAuto's grip).
  StatusOr<GripResult> OperateGripperClaimed(const GripRequest& request,
                                             const GripSampleSink& sink);
  // grab_controller.cc: bookkeeping, and the helpers every state uses.
  // what: the motion, for the refusal of the next one while it runs.
  bool TryBegin(std::string* why_not, bool need_homed, const char* what = "a grab or home");
  void End();
  // Ends the motion TryBegin claimed when the Grab or Home returns, however it returns.
  struct MotionGuard {
    GrabController* controller;
    ~MotionGuard() { controller->End(); }
  };
  // The arm's joints into run before the motion starts; UNAVAILABLE when the servos do not answer.
  Status ReadStart(Run& run);
  void Emit(Run& run, const Transition& t);
  void Observe(const dynamixel::ArmFeedback& fb);
  StatusOr<dynamixel::ArmFeedback> ReadNow();
  // The state's method for run.state (FAULT never gets here: it is always final).
  Transition Step(Run& run);
  // A plan request from q with the grab's time budget, scalings and control period.
  motion::PlanRequest PlanFrom(const JointVector& q_rad, double jaw_opening_m) const;
  // The planner's answer, seeded from the request (PlanSeed) when it carries no seed: the same
  // grab from the same state plans the same paths, so a campaign trial or a failure replays.
  motion::PlanResult Plan(motion::PlanRequest req) const;
  // A plan whose trajectory, as it will run, stays clear of the request's scene: the planner
  // checks states at the workspace resolution, this every segment of the timed trajectory (a
  // transfer that ends close beside the padded target can clip it between two checked states).
  // Up to three seeds; else kPlanningFailed with the contact.
  motion::PlanResult PlanClear(motion::PlanRequest req) const;
  // Follows a trajectory (gripper held at gripper_rad), or moves only the gripper at full speed.
  // settle false: no wait for the joints to settle on the last point (the next motion continues
  // from there; TrajectoryExecutor::Execute).
  Ending Move(Run& run, const motion::JointTrajectory& trajectory, double gripper_rad,
              bool settle = true);
  Ending MoveGripperTo(Run& run, double gripper_rad);
  // Appends a motion that began at t0_s to run.result.steps (its floor: cycle_floor.h).
  void RecordStep(Run& run, bool gripper, double t0_s, double settle_s, double floor_s);
  // Ends a motion that did not finish: STOPPED or FAULT.
  Transition Interrupted(Run& run, const ExecutionResult& exec);
  Transition Fault(Run& run, const std::string& condition, const std::string& message,
                   const JointVector& hold_rad);
  // Gives up the grab: to NEUTRAL with this condition; NEUTRAL then ends it with outcome.
  Transition AbortToNeutral(Run& run, const std::string& condition, const std::string& message,
                            GrabOutcome outcome, const std::string& result_message);
  // Plans to neutral and goes there (gripper to its neutral angle).
  // scene: what to keep clear of on the way (none: the arm's own envelope only).
  //! carried: the jaws hold it closed on the way (and the planner carries its cylinder).
  Ending GoNeutral(Run& run, const collision::Scene* scene = nullptr,
                   const HeldObject* carried = nullptr);
  // scene with the obstacles the arm at start_rad touches shrunk (cylinders, by 2 mm steps down
  // to placed_min_radius_m) or left out (boxes, and cylinders thinner than that) until the start
  // is clear; without any obstacle when the arm's own envelope touches.
  collision::Scene ClearOfStart(collision::Scene scene, const ArmJoints& start_rad,
                                double jaw_opening_m) const;
  // PLACE's level way round (when the planned path tilts the carried object or there is none):
  // radially to a reach, round the yaw axis at it, radially to the place, every pose level,
  // checked against req's scene; the reach nearest the straight way that is clear.
  StatusOr<motion::JointTrajectory> LevelTransfer(const Run& run,
                                                  const motion::PlanRequest& req) const;
  //! PLACE's plan request: from where the arm is to the level pose over run.place_m, holding.
  motion::PlanRequest PlaceRequest(const Run& run) const;
  //! PLACE's set-down pose when the level one would press the object into the ground
  //! (place_drop_m, place_pitch_tolerance_rad): the joints, and where on the place's bearing it
  //! sets the object down. None: the level pose is at or above the grasp's height, or no grip
  //! pose is known (handed in).
  struct UprightPlace {
    ArmJoints joints_rad{};
    Eigen::Vector2d xy_m = Eigen::Vector2d::Zero();  //!< The gripper centre's [m].
    //! Where the object then stands: its foot, turned out with the jaws' pitch change [m].
    Eigen::Vector2d stand_xy_m = Eigen::Vector2d::Zero();
    double pitch_change_rad = 0;  //!< Its gripper pitch minus the grip's [rad].
    double level_below_m = 0;     //!< How far below the grasp's height the level pose is [m].
  };
  std::optional<UprightPlace> UprightPlacePose(const Run& run) const;
  //! The ground in the arm base frame: the collision section's, else unconfigured_ground_z_m.
  double GroundZM() const {
    return model_.collision.configured ? model_.collision.ground_z_m
                                       : options_.unconfigured_ground_z_m;
  }
  //! The set-down's pitch tolerance for a held object of this radius (place_pitch_tolerance_rad,
  //! place_tip_fraction, place_object_height_m) [rad].
  double PlacePitchToleranceRad(double radius_m) const;
  //! The jaw opening of the gripper goal that holds the object (the planner's model of it).
  double HoldJawOpening(const Run& run) const;
  // PLACE's set-down: the transfer to lift_height_m above the place pose (q_place, the end of a
  // plan of req), then straight down to it at the approach speed. Empty when there is no such
  // pose, the transfer would not come down onto the ground, or either plan fails (the caller
  // then goes straight to q_place).
  std::vector<motion::JointTrajectory> SetDown(const motion::PlanRequest& req,
                                               const ArmJoints& q_place,
                                               double max_tilt_rad) const;
  //! Home with an object in the jaws: PLACE where the gripper stands, RELEASE, NEUTRAL.
  StatusOr<GrabResult> PutDownAndHome(Run& run, const HeldObject& held);
  //! Home with the jaws around a target they do not hold: open, back out, NEUTRAL around it.
  StatusOr<GrabResult> LetGoAndHome(Run& run, const AroundTarget& around);

  // arm_moves.cc: the moves' shared path. prepare turns the measured joints and the scene into
  // the plan to run; RunMove checks it again and runs it.
  using MovePrepare =
      std::function<StatusOr<MovePlan>(const JointVector& measured_rad, const collision::Scene&)>;
  StatusOr<MoveResult> RunMove(const collision::Scene& request_scene, const MovePrepare& prepare,
                               const MoveSink& sink);
  // The request's scene plus every cylinder of a fresh live scan (the arm's own segments
  // dropped); the request's alone without a LIDAR.
  StatusOr<collision::Scene> SceneWithLiveObstacles(const collision::Scene& request,
                                                    const JointVector& q_rad);
  StatusOr<MovePlan> PlanJointMove(const JointVector& measured_rad, const ArmJoints& goal_rad,
                                   double jaw_opening_m, const collision::Scene& scene);
  // The outcome of a move's execution; Stop and faults clear homed, a fault enters FAULT.
  MoveResult FinishMove(const ExecutionResult& exec);

  // grab_states.cc: one method per state, each returning where to go next.
  Transition Approach(Run& run);
  // The closed loop (grab_states.cc). The approach in approach_step_m steps with a look and the
  // chase gate after each; *held: the gate held (the arm already backed off to the pre-grasp).
  Ending WatchedApproach(Run& run, std::optional<perception::ChaseVerdict>* held);
  // Centring at the grasp pose (centring_* options); *back_off: the arm went back to the
  // pre-grasp (off-centre beyond what the corrections fixed). *note: what the looks measured.
  Ending CentreAtGrasp(Run& run, bool* backed_off, std::string* note);
  // The jaws' centre moved by along_m along the level approach line (IK samples on the arm's
  // branch, collision-checked with finger contact on the target). *moved false: no such line.
  Ending MoveAlongApproach(Run& run, double along_m, bool* moved);
  // Back from the grasp (or part way) to the pre-grasp: the approach path up to where the arm
  // is, reversed and timed.
  Ending BackToPreGrasp(Run& run, std::size_t reached_index);
  // The time from the pre-grasp until the jaws close: the watched approach's steps, their
  // looks and the centring's looks (lead_look_s each) [s].
  double ApproachToGripS(const Run& run) const;
  Transition Grip(Run& run);
  Transition Lift(Run& run);
  Transition PlaceObject(Run& run);
  Transition WaitForPlace(Run& run);
  Transition Release(Run& run);
  Transition ReturnToNeutral(Run& run);
  // After the release: back out along the straight level radial line, the open jaws sliding off
  // the placed cylinder (*retreated false when the line has no IK or leaves it: then BackOut).
  Ending RadialRetreat(Run& run, bool* retreated);
  Ending BackOut(Run& run, const collision::Scene& placed, bool* backed_out);
  // The looks after the release (options_.placement.scans), judged by JudgePlacement.
  StatusOr<PlacementVerdict> CheckPlacement(Run& run);

  // grab_target.cc: perception, a fresh scan, detection and tracker update.
  StatusOr<perception::Detection> Look(Run& run);
  //! One scan through perception with the arm's own segments dropped (observers told), as Look
  //! but without the tracker.
  struct Seen {
    perception::Detection detection;
    double stamp_s = 0;
  };
  StatusOr<Seen> LookOnce(Run& run);
  // Removes the segments that are the arm itself crossing the scan plane at joints q (the LIDAR
  // sees the upper arm at neutral as a 22 mm "cylinder"), re-choosing the nearest graspable.
  void DropArmSegments(const JointVector& q, perception::Detection* d) const;
  // Looks options_.target_fuse_scans times into a fresh tracker; the last detection.
  StatusOr<perception::Detection> LookFused(Run& run);
  // The track seen in at least half the fused scans whose fused estimate, judged again, is
  // graspable and nearest the yaw axis; or (near_m set) the one nearest near_m within the
  // association distance, graspable or not. Null for none; *judged gets the fused target.
  const perception::Track* ChooseFused(const Run& run, const Eigen::Vector2d* near_m,
                                       perception::Target* judged) const;
  Status ResolveTarget(const GrabRequest& request, Run& run);
  // FAILED_PRECONDITION when no pre-grasp APPROACH would try can be reached: the one
  // approach_distance_m short collides (the planner's goal check against the scene, the padded
  // target and the robot's own bodies: at the inner end of the reach the upper arm meets the
  // LIDAR housing), and no path is found to any nearer one (in 10 mm steps down to
  // min_approach_distance_m; its fingers stand beside the target, reached only along the
  // approach line). Refused before any motion rather than aborted after the look.
  Status CheckPreGraspClear(const Run& run) const;
  // The shadow move: the places within reach where a cylinder of the default radius, its axis
  // nearer the yaw axis than nearer_than_m, stands wholly hidden by the arm at q (ArmShadow),
  // on a shadow_grid_m grid; then the nearest pose of a candidate grid that is clear of d's
  // obstacles and of every hidden place and from which none of must_see_xy_m (nor
  // keep_visible_m) is hidden even in part, planned to and moved to. *moved false when no
  // candidate has a plan; an error when the move did not finish.
  std::vector<Eigen::Vector2d> HiddenReachable(const JointVector& q_rad,
                                               double nearer_than_m) const;
  Status ShadowMove(Run& run, const perception::Detection& d,
                    const std::vector<Eigen::Vector2d>& hidden_xy_m,
                    const std::vector<Eigen::Vector2d>& must_see_xy_m,
                    const Eigen::Vector2d* keep_visible_m, bool* moved);
  // One look into the run's tracker; then the target is where its track is now.
  Status UpdateTarget(Run& run, bool* lost);
  // A segment within target_association_m of near_xy_m whose end the arm (or anything nearer)
  // hides is a short arc a free fit gets wrong by centimetres under noise: fitted again with the
  // known radius (FitKnownRadius), or left out of d when no such circle explains its ranges.
  void RefitHiddenTarget(const perception::LaserScan& scan, const Eigen::Vector2d& near_xy_m,
                         double radius_m, perception::Detection* d) const;
  // The live scan's cylinders; the target's radius grows by target_padding_m (its uncertainty
  // before the jaws are around it, TargetPadding).
  collision::Scene BuildScene(const Run& run, int* grasp_index, double target_padding_m = 0) const;
  // Every circle (circles true) and flat face of d into scene as obstacles (scan_obstacles.h),
  // but those that are an object near one of skip_xy_m (the target, held or placed: their own
  // cylinders stand for them): a circle within target_association_m, a face no longer than the
  // jaws open whose centre is that near.
  ScanObstacleOptions ObstacleOptions() const;
  void AddScanObstacles(const perception::Detection& d, bool circles,
                        const std::vector<Eigen::Vector2d>& skip_xy_m,
                        collision::Scene* scene) const;
  // The obstacles of the run's two detections (the latest and the one the target was chosen
  // from) but the objects near skip_xy_m (both targets' positions are always skipped).
  void AddRunObstacles(const Run& run, std::vector<Eigen::Vector2d> skip_xy_m,
                       collision::Scene* scene) const;
  // target_padding_sigmas x the target centre's sigma, capped at max_target_padding_m [m].
  double TargetPadding(const Run& run) const;
  //! Replaces the round padding of the target (scene->cylinders[index]) by its centre's
  //! uncertainty as it is: target_padding_sigmas of the largest sigma (the range bias, along the
  //! LIDAR's ray) along, of the scans' noise across (each capped at max_target_padding_m): two
  //! cylinders at the ends of the spread along the ray joined by a box, a stadium in plan view.
  //! A pre-grasp beside the target (a shortened approach) is judged by its clearance across.
  void PadTargetAlongTheRay(const Run& run, int index, collision::Scene* scene) const;
  collision::CylinderObstacle TargetObstacle(const std::string& name, const Eigen::Vector2d& xy_m,
                                             double radius_m) const;
  // The grasp (or place) at xy_m by the design card's chain: the level four-vector model inside
  // the height window, else the NLopt refinement within grasp_tilt_tolerance_rad; OUT_OF_RANGE
  // with the reason and numbers when neither reaches.
  struct GraspIkResult {
    kinematics::IkSolveResult ik;
    bool tilted = false;  //!< The fallback within the tolerance answered, not the level stage.
  };
  StatusOr<GraspIkResult> GraspIk(const Eigen::Vector2d& xy_m, double jaw_opening_m) const;
  // A level-grasp goal at xy_m with the height window and the tilt fallback.
  motion::PlanGoal GraspGoal(const Eigen::Vector2d& xy_m, double approach_distance_m) const;
  // "the level IK ANALYTIC, tilt 0.0000 rad, height 0.152 m" / "the tilted fallback's IK
  // REFINED, tilt 0.0810 rad, height -0.020 m".
  static std::string IkPathText(const GraspIkResult& r);

  const ArmModel& model_;
  ServoIo& io_;
  ScanSource* scans_;
  Clock& clock_;
  GrabOptions options_;
  std::unique_ptr<motion::MotionPlanner> planner_;
  kinematics::ArmKinematics kinematics_;
  std::unique_ptr<kinematics::IkRefiner> refiner_;  // GraspIk's; guarded by the claimed motion
  perception::TargetDetector detector_;
  TrajectoryExecutor executor_;
  std::function<void(const std::string&)> log_;
  GrabObserver observer_;

  // Snapshot's idle read, shared by the callers that arrive while it runs.
  std::mutex idle_read_mutex_;  // guards the next two
  std::condition_variable idle_read_cv_;
  bool idle_reading_ = false;
  std::uint64_t idle_reads_done_ = 0;

  std::mutex mutex_;  // guards everything below
  std::condition_variable place_cv_;
  bool busy_ = false;
  bool homed_ = false;
  bool waiting_for_place_ = false;
  bool stop_requested_ = false;
  const char* running_ = "";  // TryBegin's what, while busy_
  bool torque_off_ = false;   // a Stop disabled it; Home turns it on again
  std::optional<Eigen::Vector3d> place_given_m_;
  double place_jaw_opening_m_ = 0.05;  // the waiting grab's, for Place's reach check
  ArmSnapshot snapshot_;
  std::optional<HeldObject> held_;      // see HeldObject
  std::optional<AroundTarget> around_;  // see AroundTarget
};

}  // namespace armplan::grab
