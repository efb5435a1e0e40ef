// The gripper on its own (GrabController::OperateGripper): open, close until the load threshold,
// or close to measure (grip tuning), the arm held at its present joints; a sample per cycle.
#include <algorithm>
#include <cmath>

#include "common/str_format.h"
#include "server/grab/grab_controller.h"
#include "server/grab/internal/grab_run.h"

namespace armplan::grab {
namespace {

constexpr int kMaxLoad = 1023;  // AX-18A present load magnitude (10 bits)

int GripperLoad(const dynamixel::ArmFeedback& fb, int id) {
  for (const dynamixel::ServoFeedback& s : fb.servos) {
    if (s.id == id) return s.load;
  }
  return 0;
}

const char* ActionName(GripAction a) {
  switch (a) {
    case GripAction::kOpen:
      return "a grip open";
    case GripAction::kClose:
      return "a grip close";
    case GripAction::kMeasure:
      return "a grip measurement";
  }
  return "a grip";
}

// A threshold in [0, 1023] (0: the configured one) and an opening within the gripper's limits.
Status CheckGripRequest(const ArmModel& model, const ExecutorOptions& options,
                        const GripRequest& request) {
  const JointSpec& gripper = model.joints[kGripperJoint];
  if (request.load_threshold < 0 || request.load_threshold > kMaxLoad) {
    return InvalidArgumentError(
        StrFormat("load_threshold: expected 1..%d (0: the configured %d), got %d", kMaxLoad,
                  options.gripper_load_threshold, request.load_threshold));
  }
  if (request.open_gripper_rad && !(*request.open_gripper_rad >= gripper.min_rad &&
                                    *request.open_gripper_rad <= gripper.max_rad)) {
    return InvalidArgumentError(
        StrFormat("gripper: expected an angle in [%.4f, %.4f] rad, got %.6g", gripper.min_rad,
                  gripper.max_rad, *request.open_gripper_rad));
  }
  return OkStatus();
}

// Open at the gripper's full speed; close (to the threshold) and measure (to a stall) toward the
// closed limit at the grip's closing speed, as GRIP does.
GripperMotion MotionFor(const ArmModel& model, const ExecutorOptions& options,
                        const GripRequest& request, int threshold) {
  const JointSpec& gripper = model.joints[kGripperJoint];
  GripperMotion motion;
  motion.goal_rad = gripper.min_rad;
  motion.moving_speed_units = options.gripper_moving_speed_units;
  switch (request.action) {
    case GripAction::kOpen:
      motion.goal_rad = request.open_gripper_rad.value_or(model.neutral_rad[kGripperJoint]);
      motion.moving_speed_units = motion::MovingSpeedUnits(gripper.max_velocity_rad_per_s);
      break;
    case GripAction::kClose:
      motion.stop_load = threshold;
      break;
    case GripAction::kMeasure:
      motion.stop_on_stall = true;
      break;
  }
  return motion;
}

// The outcome and message of a motion that finished (neither stopped nor faulted).
void DescribeFinished(const ArmModel& model, const GripRequest& request,
                      const GripperMotion& motion, const GripperCloseResult& r, int threshold,
                      GripResult* out) {
  const JointSpec& gripper = model.joints[kGripperJoint];
  const double opening_mm = 1e3 * model.JawOpeningFromGripperAngle(
                                      std::clamp(r.gripper_rad, gripper.min_rad, gripper.max_rad));
  if (r.load_reached) {
    out->outcome = GripOutcome::kHolding;
    out->hold_rad = r.hold_rad;
    out->message = StrFormat(
        "holding: load %d passed the threshold %d at gripper %.3f rad (jaw opening %.1f mm); "
        "squeezing to %.3f rad",
        out->load_toward_goal, threshold, r.gripper_rad, opening_mm, r.hold_rad);
  } else if (r.stalled) {
    out->outcome = GripOutcome::kContact;
    out->hold_rad = r.hold_rad;
    out->message = StrFormat(
        "contact: the jaws stopped at %.3f rad (jaw opening %.1f mm) with load %d (peak %d); "
        "holding there",
        r.gripper_rad, opening_mm, out->load_toward_goal, r.peak_load);
  } else if (request.action == GripAction::kOpen) {
    out->outcome = GripOutcome::kOpened;
    out->hold_rad = motion.goal_rad;
    out->message = StrFormat("open at %.3f rad (jaw opening %.1f mm)", r.gripper_rad, opening_mm);
  } else {
    out->outcome = GripOutcome::kClosedOnAir;
    out->hold_rad = motion.goal_rad;
    out->message =
        request.action == GripAction::kClose
            ? StrFormat(
                  "closed on air: at the closed limit (%.3f rad) with peak load %d, below "
                  "the threshold %d",
                  r.gripper_rad, r.peak_load, threshold)
            : StrFormat("closed on air: at the closed limit (%.3f rad), peak load %d",
                        r.gripper_rad, r.peak_load);
  }
}

}  // namespace

const char* GripOutcomeName(GripOutcome outcome) {
  switch (outcome) {
    case GripOutcome::kHolding:
      return "HOLDING";
    case GripOutcome::kClosedOnAir:
      return "CLOSED_ON_AIR";
    case GripOutcome::kOpened:
      return "OPENED";
    case GripOutcome::kContact:
      return "CONTACT";
    case GripOutcome::kStopped:
      return "STOPPED";
    case GripOutcome::kFaulted:
      return "FAULTED";
  }
  return "UNKNOWN";
}

StatusOr<GripResult> GrabController::OperateGripper(const GripRequest& request,
                                                    const GripSampleSink& sink) {
  RETURN_IF_ERROR(CheckGripRequest(model_, options_.executor, request));
  std::string why;
  if (!TryBegin(&why, /*need_homed=*/false, ActionName(request.action))) {
    return FailedPreconditionError(why);
  }
  MotionGuard guard{this};
  return OperateGripperClaimed(request, sink);
}

StatusOr<GripResult> GrabController::OperateGripperClaimed(const GripRequest& request,
                                                           const GripSampleSink& sink) {
  RETURN_IF_ERROR(CheckGripRequest(model_, options_.executor, request));
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (torque_off_) {
      return FailedPreconditionError(
          "the servos' torque is off (a Stop disabled it): expected Home first, which turns it on");
    }
  }
  StatusOr<dynamixel::ArmFeedback> start = ReadNow();
  if (!start.ok()) return UnavailableError("servos: " + start.status().message());
  // Hold the arm where it is (a read-back may sit a tick outside a limit: clamp it in).
  ArmJoints arm = ArmPart(start->joints_rad);
  for (std::size_t j = 0; j < kNumArmJoints; ++j) {
    arm[j] = std::clamp(arm[j], model_.joints[j].min_rad, model_.joints[j].max_rad);
  }
  const int threshold = request.load_threshold > 0 ? request.load_threshold
                                                   : options_.executor.gripper_load_threshold;
  const GripperMotion motion = MotionFor(model_, options_.executor, request, threshold);
  // The load counts toward the goal, as the executor judges it.
  const JointSpec& gripper = model_.joints[kGripperJoint];
  const int pushing_sign = (motion.goal_rad < start->joints_rad[kGripperJoint] ? -1 : 1) *
                           gripper.servos.front().direction;
  const int id = gripper.servos.front().id;
  const double t0_s = clock_.NowS();
  const GripperCloseResult r =
      executor_.MoveGripperUntil(arm, motion, [&](const dynamixel::ArmFeedback& fb) {
        Observe(fb);
        if (!sink) return;
        const int load = GripperLoad(fb, id);
        sink({clock_.NowS() - t0_s, fb.joints_rad[kGripperJoint], load, load * pushing_sign});
      });
  GripResult out;
  out.gripper_rad = r.gripper_rad;
  out.load_toward_goal = r.load * pushing_sign;
  out.peak_load = r.peak_load;
  out.load_threshold = request.action == GripAction::kClose ? threshold : 0;
  const ExecutionResult& exec = r.execution;
  if (exec.code == ExecutionCode::kStopped) {
    std::lock_guard<std::mutex> lock(mutex_);
    homed_ = false;
    out.outcome = GripOutcome::kStopped;
    out.message = exec.message;
    out.hold_rad = exec.has_feedback ? exec.last_feedback.joints_rad[kGripperJoint] : r.gripper_rad;
    return out;
  }
  if (exec.code != ExecutionCode::kFinished) {
    // As a grab's FAULT: hold where the arm is, Home next.
    const JointVector hold =
        exec.has_feedback ? exec.last_feedback.joints_rad : exec.last_command_rad;
    const Status held = executor_.HoldAt(hold);
    out.outcome = GripOutcome::kFaulted;
    out.message =
        std::string(ExecutionCodeName(exec.code)) + ": " + exec.message +
        (held.ok() ? "; holding position" : "; the hold command failed: " + held.message());
    out.hold_rad = hold[kGripperJoint];
    std::lock_guard<std::mutex> lock(mutex_);
    homed_ = false;
    snapshot_.state = GrabState::kFault;
    snapshot_.fault_reason = "grip: " + out.message;
    return out;
  }
  DescribeFinished(model_, request, motion, r, threshold, &out);
  {
    // Jaws that stopped on something hold it (Home puts it down); jaws that opened or closed on
    // air hold nothing.
    std::lock_guard<std::mutex> lock(mutex_);
    if (out.outcome == GripOutcome::kHolding || out.outcome == GripOutcome::kContact) {
      const double opening_m = model_.JawOpeningFromGripperAngle(
          std::clamp(r.gripper_rad, gripper.min_rad, gripper.max_rad));
      const double open_rad =
          std::clamp(model_.GripperAngleFromJawOpening(opening_m + options_.jaw_clearance_m),
                     gripper.min_rad, gripper.max_rad);
      held_ = HeldObject{opening_m / 2, out.hold_rad, open_rad, std::nullopt};
    } else {
      held_.reset();
    }
  }
  if (log_) log_(std::string("grip: ") + GripOutcomeName(out.outcome) + ": " + out.message);
  return out;
}

}  // namespace armplan::grab
