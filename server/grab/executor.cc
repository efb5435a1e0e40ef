// Trajectory executor: the control loop between a timed joint path and the servo bus.
#include "server/grab/executor.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "common/str_format.h"
#include "drivers/dynamixel/protocol1.h"

namespace armplan::grab {
namespace {

constexpr std::size_t kGripper = static_cast<std::size_t>(Joint::kGripper);

JointVector WithGripper(const ArmJoints& arm, double gripper_rad) {
  return {arm[0], arm[1], arm[2], arm[3], gripper_rad};
}

}  // namespace

const char* ExecutionCodeName(ExecutionCode code) {
  switch (code) {
    case ExecutionCode::kFinished:
      return "FINISHED";
    case ExecutionCode::kStopped:
      return "STOPPED";
    case ExecutionCode::kTrackingError:
      return "TRACKING_ERROR";
    case ExecutionCode::kServoAlarm:
      return "SERVO_ALARM";
    case ExecutionCode::kServoLost:
      return "SERVO_LOST";
    case ExecutionCode::kLimitViolation:
      return "LIMIT_VIOLATION";
    case ExecutionCode::kIoError:
      return "IO_ERROR";
    case ExecutionCode::kInvalidInput:
      return "INVALID_INPUT";
  }
  return "UNKNOWN";
}

TrajectoryExecutor::TrajectoryExecutor(const ArmModel& model, ServoIo& io, Clock& clock,
                                       ExecutorOptions options)
    : model_(model), io_(io), clock_(clock), options_(options) {
  stop_mode_.store(options_.stop_mode);
}

void TrajectoryExecutor::RequestStop(StopMode mode) {
  stop_mode_.store(mode);
  stop_requested_.store(true);
}

Status TrajectoryExecutor::CheckLimits(const JointVector& q_rad) const {
  for (std::size_t j = 0; j < kNumJoints; ++j) {
    const JointSpec& spec = model_.joints[j];
    // Written so that NaN fails too.
    if (!(q_rad[j] >= spec.min_rad && q_rad[j] <= spec.max_rad)) {
      return OutOfRangeError(StrFormat("%s: expected a command in [%.4f, %.4f] rad, got %.6g rad",
                                       std::string(JointName(j)).c_str(), spec.min_rad,
                                       spec.max_rad, q_rad[j]));
    }
  }
  return OkStatus();
}

Status TrajectoryExecutor::HoldAt(const JointVector& q_rad) {
  JointVector q = q_rad;
  // A read-back can sit a tick outside a limit; the hold must never be refused for that.
  for (std::size_t j = 0; j < kNumJoints; ++j) {
    q[j] = std::clamp(q[j], model_.joints[j].min_rad, model_.joints[j].max_rad);
  }
  std::array<int, kNumJoints> speeds;
  for (std::size_t j = 0; j < kNumJoints; ++j) {
    speeds[j] = motion::MovingSpeedUnits(model_.joints[j].max_velocity_rad_per_s);
  }
  return io_.WriteGoals(q, speeds);
}

bool TrajectoryExecutor::SleepUntilOrStop(double t_s) {
  const double slice_s =
      options_.stop_poll_period_s > 0 ? options_.stop_poll_period_s : options_.control_period_s;
  for (;;) {
    if (stop_requested()) return false;
    const double now_s = clock_.NowS();
    if (now_s >= t_s) return true;
    clock_.SleepUntil(std::min(t_s, now_s + slice_s));
  }
}

void TrajectoryExecutor::StopNow(ExecutionResult* result) {
  const StopMode mode = stop_mode_.load();
  result->code = ExecutionCode::kStopped;
  Status s;
  if (mode == StopMode::kDisableTorque) {
    s = io_.SetTorqueEnabled(false);
    result->message = "stopped: torque disabled";
  } else {
    // Hold where the arm is now, not where it was going.
    StatusOr<dynamixel::ArmFeedback> fb = io_.ReadFeedback();
    if (fb.ok()) {
      result->last_feedback = *fb;
      result->has_feedback = true;
    }
    s = HoldAt(fb.ok() ? fb->joints_rad
                       : (result->has_feedback ? result->last_feedback.joints_rad
                                               : result->last_command_rad));
    result->message = "stopped: holding position";
  }
  if (!s.ok()) result->message += " (the stop command failed: " + s.message() + ")";
}

bool TrajectoryExecutor::SendChecked(const JointVector& goal_rad,
                                     const std::array<int, kNumJoints>& speeds,
                                     ExecutionResult* result) {
  if (Status s = CheckLimits(goal_rad); !s.ok()) {
    result->code = ExecutionCode::kLimitViolation;
    result->message = "refused to send a goal outside the joint limits: " + s.message();
    return false;
  }
  if (Status s = io_.WriteGoals(goal_rad, speeds); !s.ok()) {
    result->code = ExecutionCode::kIoError;
    result->message = "goal write failed: " + s.message();
    return false;
  }
  result->last_command_rad = goal_rad;
  ++result->cycles;
  return true;
}

bool TrajectoryExecutor::ReadChecked(ExecutionResult* result) {
  StatusOr<dynamixel::ArmFeedback> fb = io_.ReadFeedback();
  if (!fb.ok()) {
    result->code = fb.status().code() == StatusCode::kDeadlineExceeded ? ExecutionCode::kServoLost
                                                                       : ExecutionCode::kIoError;
    result->message = "feedback read failed: " + fb.status().message();
    return false;
  }
  result->last_feedback = *fb;
  result->has_feedback = true;
  for (const dynamixel::ServoFeedback& s : fb->servos) {
    if (s.alarm_bits != 0) {
      result->code = ExecutionCode::kServoAlarm;
      result->message = "servo " + std::to_string(s.id) +
                        " reports an alarm: " + dynamixel::DescribeErrorBits(s.alarm_bits);
      return false;
    }
  }
  return true;
}

bool TrajectoryExecutor::CheckTrajectory(const motion::JointTrajectory& trajectory,
                                         double gripper_rad, ExecutionResult* result) const {
  if (trajectory.points.empty()) {
    result->code = ExecutionCode::kInvalidInput;
    result->message = "trajectory: expected at least one point, got none";
    return false;
  }
  // Every goal is checked before the first leaves: a bad trajectory sends nothing at all.
  for (std::size_t i = 0; i < trajectory.points.size(); ++i) {
    const JointVector q = WithGripper(trajectory.points[i].positions_rad, gripper_rad);
    if (Status s = CheckLimits(q); !s.ok()) {
      result->code = ExecutionCode::kLimitViolation;
      result->message = "trajectory point " + std::to_string(i) + " is outside the joint limits, " +
                        "nothing sent: " + s.message();
      return false;
    }
  }
  return true;
}

bool TrajectoryExecutor::CheckStart(const motion::JointTrajectory& trajectory,
                                    ExecutionResult* result) const {
  for (std::size_t j = 0; j < kNumArmJoints; ++j) {
    const double err =
        std::abs(result->last_feedback.joints_rad[j] - trajectory.points.front().positions_rad[j]);
    if (err > options_.max_tracking_error_rad) {
      result->code = ExecutionCode::kTrackingError;
      result->message = StrFormat(
          "%s is at %.4f rad but the trajectory starts at %.4f rad: expected "
          "at most %.3f rad apart",
          std::string(JointName(j)).c_str(), result->last_feedback.joints_rad[j],
          trajectory.points.front().positions_rad[j], options_.max_tracking_error_rad);
      return false;
    }
  }
  return true;
}

bool TrajectoryExecutor::FollowSegments(const motion::JointTrajectory& trajectory,
                                        const std::vector<motion::ServoSegment>& segments,
                                        double gripper_rad, const FeedbackSink& on_cycle,
                                        ExecutionResult* result) {
  const int gripper_speed =
      motion::MovingSpeedUnits(model_.joints[kGripper].max_velocity_rad_per_s);
  const double t0_s = clock_.NowS();
  JointVector previous_goal = result->last_command_rad;
  for (std::size_t i = 0; i < segments.size(); ++i) {
    if (!SleepUntilOrStop(t0_s + trajectory.points[i].time_from_start_s)) {
      StopNow(result);
      return false;
    }
    std::array<int, kNumJoints> speeds;
    const int floor_units = motion::MovingSpeedUnits(options_.min_moving_speed_rad_per_s);
    for (std::size_t j = 0; j < kNumArmJoints; ++j) {
      speeds[j] = std::max(segments[i].moving_speed_units[j], floor_units);
    }
    speeds[kGripper] = gripper_speed;
    const JointVector goal = WithGripper(segments[i].goal_rad, gripper_rad);
    if (!SendChecked(goal, speeds, result)) return false;
    if (!ReadChecked(result)) return false;
    if (on_cycle) on_cycle(result->last_feedback);
    for (std::size_t j = 0; j < kNumArmJoints; ++j) {
      const double err = std::abs(result->last_feedback.joints_rad[j] - previous_goal[j]);
      if (err > options_.max_tracking_error_rad) {
        result->code = ExecutionCode::kTrackingError;
        result->message = StrFormat(
            "%s lags its command by %.4f rad at t = %.3f s: expected at "
            "most %.3f rad",
            std::string(JointName(j)).c_str(), err, trajectory.points[i].time_from_start_s,
            options_.max_tracking_error_rad);
        return false;
      }
    }
    previous_goal = goal;
  }
  return true;
}

bool TrajectoryExecutor::Settle(const JointVector& final_goal, bool single_point,
                                const FeedbackSink& on_cycle, ExecutionResult* result) {
  {
    // A single-point trajectory goes there at the joints' speed limits; a longer one re-sends
    // its last goal at the settle speed.
    std::array<int, kNumJoints> speeds;
    for (std::size_t j = 0; j < kNumJoints; ++j) {
      speeds[j] = motion::MovingSpeedUnits(
          single_point
              ? model_.joints[j].max_velocity_rad_per_s
              : std::min(options_.settle_speed_rad_per_s, model_.joints[j].max_velocity_rad_per_s));
    }
    if (!SendChecked(final_goal, speeds, result)) return false;
  }
  const double settle_start_s = clock_.NowS();
  double next_s = settle_start_s;
  for (;;) {
    next_s += options_.control_period_s;
    if (!SleepUntilOrStop(next_s)) {
      StopNow(result);
      return false;
    }
    if (!ReadChecked(result)) return false;
    if (on_cycle) on_cycle(result->last_feedback);
    double worst = 0;
    std::size_t worst_joint = 0;
    for (std::size_t j = 0; j < kNumArmJoints; ++j) {
      const double err = std::abs(result->last_feedback.joints_rad[j] - final_goal[j]);
      if (err > worst) {
        worst = err;
        worst_joint = j;
      }
    }
    if (worst <= options_.settle_tolerance_rad) return true;
    if (clock_.NowS() - settle_start_s > options_.settle_timeout_s) {
      result->code = ExecutionCode::kTrackingError;
      result->message = StrFormat(
          "%s did not settle: %.4f rad from its goal after %.2f s, expected "
          "at most %.3f rad",
          std::string(JointName(worst_joint)).c_str(), worst, options_.settle_timeout_s,
          options_.settle_tolerance_rad);
      return false;
    }
  }
}

ExecutionResult TrajectoryExecutor::Execute(const motion::JointTrajectory& trajectory,
                                            double gripper_rad, const FeedbackSink& on_cycle,
                                            bool settle) {
  ExecutionResult result;
  if (!CheckTrajectory(trajectory, gripper_rad, &result)) return result;
  result.last_command_rad = WithGripper(trajectory.points.front().positions_rad, gripper_rad);
  if (stop_requested()) {
    StopNow(&result);
    return result;
  }
  if (!ReadChecked(&result)) return result;
  if (on_cycle) on_cycle(result.last_feedback);
  if (!CheckStart(trajectory, &result)) return result;
  const std::vector<motion::ServoSegment> segments = motion::ToServoSegments(trajectory);
  if (!FollowSegments(trajectory, segments, gripper_rad, on_cycle, &result)) return result;
  if (!settle && !segments.empty()) {
    result.code = ExecutionCode::kFinished;
    return result;
  }
  // Settle on the last point (a single-point trajectory is a "go and hold there").
  const JointVector final_goal = WithGripper(trajectory.points.back().positions_rad, gripper_rad);
  const double settle_from_s = clock_.NowS();
  const bool settled = Settle(final_goal, segments.empty(), on_cycle, &result);
  result.settle_s = clock_.NowS() - settle_from_s;
  if (!settled) return result;
  result.code = ExecutionCode::kFinished;
  return result;
}

GripperCloseResult TrajectoryExecutor::MoveGripper(
    const ArmJoints& arm_rad, double gripper_rad, int moving_speed_units, bool stop_on_load,
    const std::function<void(const dynamixel::ArmFeedback&)>& on_cycle) {
  GripperMotion motion;
  motion.goal_rad = gripper_rad;
  motion.moving_speed_units = moving_speed_units;
  motion.stop_load = stop_on_load ? options_.gripper_load_threshold : 0;
  return MoveGripperUntil(arm_rad, motion, on_cycle);
}

GripperCloseResult TrajectoryExecutor::MoveGripperUntil(
    const ArmJoints& arm_rad, const GripperMotion& motion,
    const std::function<void(const dynamixel::ArmFeedback&)>& on_cycle) {
  const double gripper_rad = motion.goal_rad;
  const int moving_speed_units = motion.moving_speed_units;
  GripperCloseResult out;
  ExecutionResult& result = out.execution;
  const JointVector goal = WithGripper(arm_rad, gripper_rad);
  result.last_command_rad = goal;
  if (stop_requested()) {
    StopNow(&result);
    return out;
  }
  if (!ReadChecked(&result)) return out;
  const JointSpec& gripper = model_.joints[kGripper];
  const int gripper_id = gripper.servos.front().id;
  // Load only counts in the direction the motor pushes: toward the goal.
  const double start_rad = result.last_feedback.joints_rad[kGripper];
  const int servo_direction = gripper.servos.front().direction;
  const int pushing_sign = (gripper_rad < start_rad ? -1 : 1) * servo_direction;
  std::array<int, kNumJoints> speeds;
  for (std::size_t j = 0; j < kNumArmJoints; ++j) {
    speeds[j] = motion::MovingSpeedUnits(model_.joints[j].max_velocity_rad_per_s);
  }
  speeds[kGripper] = moving_speed_units;
  if (!SendChecked(goal, speeds, &result)) return out;
  const double start_s = clock_.NowS();
  double next_s = start_s;
  // The stall window's angles, oldest first (stop_on_stall).
  const std::size_t window = static_cast<std::size_t>(
      std::max(1.0, std::ceil(motion.stall_window_s / options_.control_period_s - 1e-9)));
  std::vector<double> recent_rad;
  for (;;) {
    next_s += options_.control_period_s;
    if (!SleepUntilOrStop(next_s)) {
      StopNow(&result);
      return out;
    }
    if (!ReadChecked(&result)) return out;
    if (on_cycle) on_cycle(result.last_feedback);
    const double at_rad = result.last_feedback.joints_rad[kGripper];
    int load = 0;
    for (const dynamixel::ServoFeedback& s : result.last_feedback.servos) {
      if (s.id == gripper_id) load = s.load;
    }
    out.gripper_rad = at_rad;
    out.load = load;
    out.peak_load = std::max(out.peak_load, load * pushing_sign);
    if (motion.stop_load > 0 && load * pushing_sign >= motion.stop_load) {
      // Hold a little past here: enough to keep the grip, not enough to crush or tip it.
      JointVector hold = goal;
      const double closing = gripper_rad < start_rad ? -1.0 : 1.0;
      hold[kGripper] = std::clamp(at_rad + closing * options_.gripper_squeeze_rad, gripper.min_rad,
                                  gripper.max_rad);
      out.hold_rad = hold[kGripper];
      if (!SendChecked(hold, speeds, &result)) return out;
      out.load_reached = true;
      result.code = ExecutionCode::kFinished;
      return out;
    }
    if (std::abs(at_rad - gripper_rad) <= options_.gripper_closed_tolerance_rad) {
      result.code = ExecutionCode::kFinished;
      return out;
    }
    recent_rad.push_back(at_rad);
    if (recent_rad.size() > window + 1) recent_rad.erase(recent_rad.begin());
    if (motion.stop_on_stall && recent_rad.size() == window + 1 &&
        std::abs(recent_rad.back() - recent_rad.front()) < motion.stall_rad) {
      // Stopped on something: hold here, so the motor stops pushing.
      JointVector hold = goal;
      hold[kGripper] = std::clamp(at_rad, gripper.min_rad, gripper.max_rad);
      out.hold_rad = hold[kGripper];
      if (!SendChecked(hold, speeds, &result)) return out;
      out.stalled = true;
      result.code = ExecutionCode::kFinished;
      return out;
    }
    if (clock_.NowS() - start_s > options_.gripper_close_timeout_s) {
      result.code = ExecutionCode::kTrackingError;
      result.message = StrFormat(
          "gripper did not reach %.3f rad within %.1f s: at %.3f rad, load "
          "%d; expected load %d or the goal",
          gripper_rad, options_.gripper_close_timeout_s, at_rad, load,
          motion.stop_load > 0 ? motion.stop_load : options_.gripper_load_threshold);
      return out;
    }
  }
}

GripperCloseResult TrajectoryExecutor::CloseGripper(
    const ArmJoints& arm_rad, const std::function<void(const dynamixel::ArmFeedback&)>& on_cycle) {
  return MoveGripper(arm_rad, model_.joints[kGripper].min_rad, options_.gripper_moving_speed_units,
                     /*stop_on_load=*/true, on_cycle);
}

}  // namespace armplan::grab
