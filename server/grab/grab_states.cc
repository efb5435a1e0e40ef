// The grab's states, one method each: what the stage does and which state comes next, with the
// named condition (docs/GRAB.md). GrabController::Grab runs them in a loop.
#include <algorithm>
#include <chrono>

#include "common/str_format.h"
#include "server/grab/grab_controller.h"
#include "server/grab/internal/grab_run.h"

namespace armplan::grab {
namespace {

// The same path backwards in time (backing off a missed grasp along the approach line).
motion::JointTrajectory Reversed(const motion::JointTrajectory& t) {
  motion::JointTrajectory out;
  out.duration_s = t.duration_s;
  for (auto it = t.points.rbegin(); it != t.points.rend(); ++it) {
    motion::TrajectoryPoint p = *it;
    p.time_from_start_s = t.duration_s - it->time_from_start_s;
    for (double& v : p.velocities_rad_per_s) v = -v;
    out.points.push_back(p);
  }
  return out;
}

}  // namespace

// APPROACH: plan from where the arm is to the pre-grasp, the approach and the lift; go to the
// pre-grasp; a target that moved since the plan gets a new one from here (seed §3.5); else the
// straight level approach, then GRIP.
GrabController::Transition GrabController::Approach(Run& run) {
  if (run.rescan) {  // back here after a miss: where is it now?
    run.rescan = false;
    bool lost = false;  // not judged here: the look after the transfer decides, as at first
    if (Status s = UpdateTarget(run, &lost); !s.ok()) {
      return Fault(run, "lidar_unavailable", s.message(), run.joints_rad);
    }
  }
  motion::PlanRequest req = PlanFrom(run.joints_rad, run.jaw_opening_m);
  int grasp_index = -1;
  req.goal = motion::PlanGoal::LevelGrasp(run.target_xy_m, options_.approach_distance_m);
  req.scene = BuildScene(run, &grasp_index);
  req.grasp_cylinder_index = grasp_index;
  req.append_approach = true;
  req.append_lift_retreat = true;
  req.held_object = collision::AttachedCylinder{run.target_radius_m, options_.held_object_height_m,
                                                options_.held_object_padding_m};
  req.lift_height_m = options_.lift_height_m;
  run.plan = planner_->Plan(req);
  if (run.plan.code != motion::PlanCode::kSuccess) {
    const std::string why =
        std::string(motion::PlanCodeName(run.plan.code)) + ": " + run.plan.message;
    return AbortToNeutral(run, "no_plan_to_target", why, GrabOutcome::kAborted,
                          "no plan to the target: " + why);
  }
  if (Ending end = Move(run, run.plan.trajectory, run.gripper_open_rad)) return *end;
  const Eigen::Vector2d planned_xy = run.target_xy_m;
  bool lost = false;
  if (Status s = UpdateTarget(run, &lost); !s.ok()) {
    return Fault(run, "lidar_unavailable", s.message(), run.joints_rad);
  }
  if (lost) {
    return AbortToNeutral(run, "target_lost", "the tracked cylinder is gone from the scan",
                          GrabOutcome::kAborted, "target lost");
  }
  const double moved_m = (run.target_xy_m - planned_xy).norm();
  if (moved_m > options_.replan_threshold_m) {
    const kinematics::IkResult ik = kinematics_.SolveFourVector(
        run.target_xy_m, kinematics::FourVectorOptions{.jaw_opening_m = run.jaw_opening_m});
    if (!ik.ok()) {
      return AbortToNeutral(run, "target_left_reach", ik.Message(), GrabOutcome::kAborted,
                            "target_left_reach: " + ik.Message());
    }
    if (run.result.replans >= options_.max_replans) {
      const std::string msg =
          StrFormat("moved %.3f m after %d re-plans", moved_m, run.result.replans);
      return AbortToNeutral(run, "target_keeps_moving", msg, GrabOutcome::kAborted,
                            "target_keeps_moving: " + msg);
    }
    ++run.result.replans;
    return {GrabState::kApproach, "target_moved",
            StrFormat("moved %.3f m (threshold %.3f m): re-plan %d of at most %d", moved_m,
                      options_.replan_threshold_m, run.result.replans, options_.max_replans)};
  }
  if (Ending end = Move(run, run.plan.approach, run.gripper_open_rad)) return *end;
  ++run.result.grip_attempts;
  return {GrabState::kGrip, "at_grasp_pose",
          StrFormat("closing (attempt %d of %d)", run.result.grip_attempts, run.max_grip_attempts)};
}

// GRIP: close until the load threshold (then LIFT), or closed on nothing: open again, back off
// along the approach line and try again from APPROACH, or give up after the last attempt.
GrabController::Transition GrabController::Grip(Run& run) {
  const GripperCloseResult grip = executor_.CloseGripper(ArmPart(run.joints_rad), run.progress);
  if (grip.execution.code != ExecutionCode::kFinished) return Interrupted(run, grip.execution);
  run.joints_rad = grip.execution.last_feedback.joints_rad;
  const int threshold = options_.executor.gripper_load_threshold;
  if (grip.load_reached) {
    run.grip_rad = grip.hold_rad;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      held_ = HeldObject{run.target_radius_m, run.grip_rad, run.gripper_open_rad};
    }
    return {GrabState::kLift, "load_threshold_reached",
            StrFormat("load %d at gripper %.3f rad (threshold %d)", grip.load, grip.gripper_rad,
                      threshold)};
  }
  const std::string miss = StrFormat("gripper closed to %.3f rad with load %d, below %d",
                                     grip.gripper_rad, grip.load, threshold);
  if (Ending end = MoveGripperTo(run, run.gripper_open_rad)) return *end;
  if (Ending end = Move(run, Reversed(run.plan.approach), run.gripper_open_rad)) return *end;
  const int max_attempts = run.max_grip_attempts;
  if (run.result.grip_attempts >= max_attempts) {
    return AbortToNeutral(
        run, "grip_missed_retries_exhausted", miss + StrFormat(" on all %d attempts", max_attempts),
        GrabOutcome::kMissed,
        StrFormat("missed the target on all %d grip attempts: ", max_attempts) + miss);
  }
  run.rescan = true;
  return {GrabState::kApproach, "grip_missed_retry",
          miss + StrFormat("; backed off, retrying (%d of %d)", run.result.grip_attempts + 1,
                           max_attempts)};
}

// LIFT: straight up, then back along the radial line, holding the object; then PLACE.
GrabController::Transition GrabController::Lift(Run& run) {
  if (Ending end = Move(run, run.plan.lift, run.grip_rad)) return *end;
  if (Ending end = Move(run, run.plan.retreat, run.grip_rad)) return *end;
  if (run.place_m) {
    return {GrabState::kPlace, "lifted",
            StrFormat("to the place position (%.3f, %.3f) m", run.place_m->x(), run.place_m->y())};
  }
  {
    // Before the event: a caller may answer it with Place at once.
    std::lock_guard<std::mutex> lock(mutex_);
    waiting_for_place_ = true;
  }
  return {GrabState::kPlace, "lifted_waiting_for_place", "holding; waiting for Place"};
}

// PLACE without a position: wait for Place() (PLACE again) or Stop.
GrabController::Transition GrabController::WaitForPlace(Run& run) {
  std::unique_lock<std::mutex> lock(mutex_);
  // Real time: Place and Stop come from other threads whatever the clock.
  const auto poll = std::chrono::duration<double>(options_.place_poll_period_s);
  while (!place_given_m_ && !stop_requested_) place_cv_.wait_for(lock, poll);
  waiting_for_place_ = false;
  const bool stopped = stop_requested_;
  run.place_m = place_given_m_;
  lock.unlock();
  if (stopped) {
    ExecutionResult stop;
    stop.code = ExecutionCode::kStopped;
    stop.message = "stopped while waiting for Place: holding position";
    return Interrupted(run, stop);
  }
  return {GrabState::kPlace, "place_received",
          StrFormat("to (%.3f, %.3f) m", run.place_m->x(), run.place_m->y())};
}

// PLACE: to the level pose over the place position, holding the object; then RELEASE.
GrabController::Transition GrabController::PlaceObject(Run& run) {
  if (!run.place_m) return WaitForPlace(run);
  const motion::PlanResult to_place = planner_->Plan(PlaceRequest(run));
  if (to_place.code != motion::PlanCode::kSuccess) {
    return Fault(run, "no_plan_to_place",
                 std::string(motion::PlanCodeName(to_place.code)) + ": " + to_place.message,
                 run.joints_rad);
  }
  if (Ending end = Move(run, to_place.trajectory, run.grip_rad)) return *end;
  return {GrabState::kRelease, "at_place_position", "opening the gripper"};
}

motion::PlanRequest GrabController::PlaceRequest(const Run& run) const {
  const JointSpec& gripper = model_.joints[kGripperJoint];
  motion::PlanRequest req =
      PlanFrom(run.joints_rad, model_.JawOpeningFromGripperAngle(
                                   std::clamp(run.grip_rad, gripper.min_rad, gripper.max_rad)));
  req.goal = motion::PlanGoal::LevelGrasp(run.place_m->head<2>(), 0.0);
  req.scene.attached = collision::AttachedCylinder{
      run.target_radius_m, options_.held_object_height_m, options_.held_object_padding_m};
  return req;
}

// RELEASE: open the jaws to the approach opening; then NEUTRAL.
GrabController::Transition GrabController::Release(Run& run) {
  if (Ending end = MoveGripperTo(run, run.gripper_open_rad)) return *end;
  run.released = true;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    held_.reset();
  }
  return {GrabState::kNeutral, "released", "returning to the neutral pose"};
}

// NEUTRAL (the end of every grab that did not stop or fault): to the neutral pose, after a
// release backing out of the placed cylinder first; the final event says how it went.
GrabController::Transition GrabController::ReturnToNeutral(Run& run) {
  if (!run.released) {  // an abort or a miss: run.result has its outcome already
    if (Ending end = GoNeutral(run)) return *end;
    return {GrabState::kNeutral, "at_neutral", run.result.message, /*final=*/true,
            run.result.outcome};
  }
  // Back out the way the jaws came in, then to neutral around the placed cylinder: a direct
  // path to neutral swept the open jaws sideways through it and knocked it over (the twin).
  collision::Scene placed;
  placed.cylinders.push_back(TargetObstacle("target", run.place_m->head<2>(), run.target_radius_m));
  bool backed_out = false;
  if (Ending end = BackOut(run, placed, &backed_out)) return *end;
  // Without the back-out (the jaws still touch the cylinder in the planner's model, so every
  // plan from here starts in collision) the direct way is all there is.
  if (Ending end = GoNeutral(run, backed_out ? &placed : nullptr)) return *end;
  run.result.outcome = GrabOutcome::kSucceeded;
  run.result.message = StrFormat("grabbed and placed after %d grip attempt(s), %d re-plan(s)",
                                 run.result.grip_attempts, run.result.replans);
  return {GrabState::kNeutral, "at_neutral", run.result.message, /*final=*/true,
          GrabOutcome::kSucceeded};
}

// To the pre-grasp pose short of the placed cylinder; no plan is no failure (*backed_out false).
GrabController::Ending GrabController::BackOut(Run& run, const collision::Scene& placed,
                                               bool* backed_out) {
  motion::PlanRequest req = PlanFrom(run.joints_rad, run.jaw_opening_m);
  req.goal = motion::PlanGoal::LevelGrasp(run.place_m->head<2>(), options_.approach_distance_m);
  // The jaws stand around it, within the place error: the back-out's copy is thinner so that
  // the start (fingers beside the cylinder) is not already a collision in the model.
  req.scene = placed;
  req.scene.cylinders[0].radius_m =
      std::max(options_.placed_min_radius_m, run.target_radius_m - options_.jaw_clearance_m / 2);
  req.grasp_cylinder_index = 0;
  const motion::PlanResult back = planner_->Plan(req);
  if (back.code != motion::PlanCode::kSuccess) {
    if (log_) {
      log_(std::string("grab: no retreat plan from the place pose (") +
           motion::PlanCodeName(back.code) + ": " + back.message + "); straight to neutral");
    }
    return std::nullopt;
  }
  if (Ending end = Move(run, back.trajectory, run.gripper_open_rad)) return end;
  *backed_out = true;
  return std::nullopt;
}

}  // namespace armplan::grab
