// Streams a time-parameterised joint trajectory to the servos at the control rate: every cycle
// one SYNC_WRITE of goals and moving speeds, then a read-back of every servo. Aborts on a
// tracking error, servo alarm bits or a servo that stops answering; refuses any command outside
// the joint limits before it leaves. Stop (from any thread) preempts within one cycle.
//
//   TrajectoryExecutor exec(model, io, clock, ExecutorOptions{});
//   ExecutionResult r = exec.Execute(plan.trajectory, /*gripper_rad=*/0.4);
//   if (r.code != ExecutionCode::kFinished) ... r.message
//   exec.RequestStop();   // another thread: the running Execute returns kStopped
#pragma once

#include <array>
#include <atomic>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include "common/status.h"
#include "drivers/dynamixel/arm_servos.h"
#include "planner/model/arm_model.h"
#include "planner/motion/time_parameterization.h"
#include "server/grab/clock.h"
#include "server/grab/servo_io.h"

namespace armplan::grab {

enum class StopMode { kHoldPosition, kDisableTorque };

struct ExecutorOptions {
  double control_period_s = 0.02;  //!< One SYNC_WRITE + read-back per period [s].
  //! Largest |present - commanded one cycle earlier| of any arm joint before aborting [rad].
  //! The servo lags its goal by about one period plus its time constant.
  double max_tracking_error_rad = 0.25;
  //! After the last point: every joint within this of its goal ... [rad]. Under load a servo
  //! rests inside its compliance slope: the shoulder pair holding a 0.15 kg cylinder at reach
  //! sags ~0.035 rad in the twin, so 0.03 faulted every lift there.
  double settle_tolerance_rad = 0.06;
  double settle_timeout_s = 1.0;  //!< ... within this long, else a tracking error [s].
  //! Floor on every commanded moving speed [rad/s]: the trajectory's own speed near its ends is
  //! nearly zero (1 unit = 0.012 rad/s), and a servo a little behind would then creep to its goal
  //! for seconds. The goals still follow the trajectory; the floor only lets a lagging servo
  //! catch up. The settle phase re-sends the last goal at settle_speed_rad_per_s.
  double min_moving_speed_rad_per_s = 0.2;
  double settle_speed_rad_per_s = 0.5;
  StopMode stop_mode = StopMode::kHoldPosition;
  //! Between cycles the executor sleeps in slices this long, checking for Stop after each, so a
  //! Stop lands within this (plus the hold's bus time), well inside one control period [s].
  double stop_poll_period_s = 0.002;
  //! Gripper close: present-load magnitude that counts as holding the object (0.1 % units).
  int gripper_load_threshold = 300;
  int gripper_moving_speed_units = 100;  //!< Closing speed (0.111 rpm per unit).
  double gripper_close_timeout_s = 4.0;  //!< [s]
  //! The gripper is "closed on nothing" within this of its closed limit [rad].
  double gripper_closed_tolerance_rad = 0.03;
  //! Held past the contact after the load threshold: a goal at the contact itself leaves the
  //! servo inside its compliance margin, pressing with almost nothing, and the object slips out
  //! on the lift (seen in the twin). The load can trip the threshold a little before the
  //! paddles press (a start-up spike), so the margin is generous: 0.1 rad is ~20 AX-18A ticks,
  //! about half the stall torque at the default compliance slope once pressing [rad].
  double gripper_squeeze_rad = 0.1;
};

enum class ExecutionCode {
  kFinished = 0,
  kStopped,         //!< RequestStop(): held or torque off as configured.
  kTrackingError,   //!< A joint lagged its command beyond the bound, or did not settle.
  kServoAlarm,      //!< A servo reported overload, overheating or input voltage bits.
  kServoLost,       //!< A servo did not answer (after the bus's retries).
  kLimitViolation,  //!< A command outside the joint limits: refused, nothing sent.
  kIoError,         //!< Any other bus failure.
  kInvalidInput,    //!< Empty trajectory, NaN.
};
//! "FINISHED", "STOPPED", "TRACKING_ERROR", ...
const char* ExecutionCodeName(ExecutionCode code);

struct ExecutionResult {
  ExecutionCode code = ExecutionCode::kFinished;
  std::string message;  //!< Empty when finished; what broke, with numbers, otherwise.
  int cycles = 0;       //!< Control cycles run (writes sent).
  dynamixel::ArmFeedback last_feedback;  //!< The last successful read-back.
  bool has_feedback = false;
  JointVector last_command_rad{};  //!< The last goal sent (or the start when none was).
  double settle_s = 0;  //!< Of the motion: the wait for the joints to settle after the last point [s].
};

//! Outcome of CloseGripper.
struct GripperCloseResult {
  ExecutionResult execution;  //!< kFinished when it stopped on load or on the closed limit.
  bool load_reached = false;  //!< False: closed on nothing (a miss).
  double gripper_rad = 0;     //!< Where it stopped [rad].
  //! The gripper goal it holds after load: gripper_squeeze_rad past the contact, toward closed,
  //! so the motor keeps pressing [rad]. Later motions should keep this goal.
  double hold_rad = 0;
  int load = 0;          //!< Signed present load of the gripper servo there.
  bool stalled = false;  //!< GripperMotion::stop_on_stall ended it: the jaws met something.
  int peak_load = 0;     //!< Largest load toward the goal over the motion.
};

//! A gripper motion for MoveGripperUntil: where to, how fast, and what ends it short of there.
struct GripperMotion {
  double goal_rad = 0;         //!< [rad]
  int moving_speed_units = 0;  //!< AX-18A units (0.111 rpm).
  //! > 0: stop once the load toward the goal reaches this, then hold gripper_squeeze_rad past.
  int stop_load = 0;
  //! Stop once the jaws moved less than stall_rad over the last stall_window_s while short of
  //! the goal, holding where they are (grip tuning: the jaws met the object, whatever the load).
  bool stop_on_stall = false;
  //! 3 cycles at 20 ms: a close at 100 units covers 0.07 rad in that time, 7x stall_rad [s].
  double stall_window_s = 0.06;
  double stall_rad = 0.01;  //!< ~2 ticks: read-back noise is one [rad].
};

class TrajectoryExecutor {
 public:
  //! model, io and clock must outlive the executor.
  TrajectoryExecutor(const ArmModel& model, ServoIo& io, Clock& clock, ExecutorOptions options);

  //! Follows the trajectory's points at their times, the gripper held at gripper_rad; then waits
  //! for the joints to settle on the last point. on_cycle (optional) sees every read-back.
  //! settle false: done once the last point is sent and read back, for a motion the next one
  //! continues from (the next Execute's start check still bounds the lag).
  ExecutionResult Execute(const motion::JointTrajectory& trajectory, double gripper_rad,
                          const std::function<void(const dynamixel::ArmFeedback&)>& on_cycle = {},
                          bool settle = true);
  //! Moves the gripper to gripper_rad at moving_speed_units with the arm held at arm_rad, until
  //! it is within tolerance (or, with stop_on_load, until its load passes the threshold in the
  //! closing direction: it then holds where it is).
  GripperCloseResult MoveGripper(
      const ArmJoints& arm_rad, double gripper_rad, int moving_speed_units, bool stop_on_load,
      const std::function<void(const dynamixel::ArmFeedback&)>& on_cycle = {});
  //! The general form of MoveGripper: the goal, speed and stop conditions of motion.
  GripperCloseResult MoveGripperUntil(
      const ArmJoints& arm_rad, const GripperMotion& motion,
      const std::function<void(const dynamixel::ArmFeedback&)>& on_cycle = {});
  //! Closes the gripper toward its closed limit until the load threshold (seed §3.1).
  GripperCloseResult CloseGripper(
      const ArmJoints& arm_rad,
      const std::function<void(const dynamixel::ArmFeedback&)>& on_cycle = {});

  //! Any thread: the running (or next) motion stops within one control cycle. Sticky until
  //! ClearStop().
  void RequestStop(StopMode mode);
  void RequestStop() { RequestStop(options_.stop_mode); }
  void ClearStop() { stop_requested_.store(false); }
  bool stop_requested() const { return stop_requested_.load(); }

  //! Holds every joint where the read-back says it is (a SYNC_WRITE; best effort: no reply is
  //! needed, so it reaches every servo still listening); clamps q into the limits first.
  Status HoldAt(const JointVector& q_rad);
  //! Checks q against the joint limits: "shoulder: expected [-1.9, 1.9] rad, got 2.1 rad".
  Status CheckLimits(const JointVector& q_rad) const;

  const ExecutorOptions& options() const { return options_; }
  Clock& clock() { return clock_; }

 private:
  using FeedbackSink = std::function<void(const dynamixel::ArmFeedback&)>;
  // Execute's steps; each returns false when it has filled result with the end of the motion.
  // Not empty, and every point within the limits (before anything is sent).
  bool CheckTrajectory(const motion::JointTrajectory& trajectory, double gripper_rad,
                       ExecutionResult* result) const;
  // The read-back within max_tracking_error_rad of the first point.
  bool CheckStart(const motion::JointTrajectory& trajectory, ExecutionResult* result) const;
  // One write + read-back per segment at its time, each joint within the tracking bound.
  bool FollowSegments(const motion::JointTrajectory& trajectory,
                      const std::vector<motion::ServoSegment>& segments, double gripper_rad,
                      const FeedbackSink& on_cycle, ExecutionResult* result);
  // The last goal re-sent, then every arm joint within settle_tolerance_rad in settle_timeout_s.
  bool Settle(const JointVector& final_goal, bool single_point, const FeedbackSink& on_cycle,
              ExecutionResult* result);
  // One cycle's command, checked; then the read-back, checked. Empty result.message: go on.
  bool SendChecked(const JointVector& goal_rad, const std::array<int, kNumJoints>& speeds,
                   ExecutionResult* result);
  bool ReadChecked(ExecutionResult* result);
  // Applies the stop mode; fills result as kStopped.
  void StopNow(ExecutionResult* result);
  // Sleeps until t_s in stop_poll_period_s slices; false (early) when a stop was requested.
  bool SleepUntilOrStop(double t_s);

  const ArmModel& model_;
  ServoIo& io_;
  Clock& clock_;
  ExecutorOptions options_;
  std::atomic<bool> stop_requested_{false};
  std::atomic<StopMode> stop_mode_{StopMode::kHoldPosition};
};

}  // namespace armplan::grab
