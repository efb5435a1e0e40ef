// Grab state machine: the public API, the loop over states, and the helpers every state uses
// (plan requests, motions, abort to neutral, STOPPED and FAULT endings). The states themselves
// are in grab_states.cc, the target's perception in grab_target.cc.
#include "server/grab/grab_controller.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "common/str_format.h"
#include "server/grab/cycle_floor.h"
#include "server/grab/internal/grab_run.h"

namespace armplan::grab {
namespace {

// Fault condition names by executor outcome (docs/GRAB.md).
const char* FaultCondition(ExecutionCode code) {
  switch (code) {
    case ExecutionCode::kTrackingError:
      return "tracking_error";
    case ExecutionCode::kServoAlarm:
      return "servo_alarm";
    case ExecutionCode::kServoLost:
      return "servo_not_answering";
    case ExecutionCode::kLimitViolation:
      return "joint_limit_refused";
    case ExecutionCode::kIoError:
      return "bus_error";
    case ExecutionCode::kInvalidInput:
      return "invalid_trajectory";
    default:
      return "executor_failed";
  }
}

}  // namespace

const char* GrabStateName(GrabState state) {
  switch (state) {
    case GrabState::kNeutral:
      return "NEUTRAL";
    case GrabState::kApproach:
      return "APPROACH";
    case GrabState::kGrip:
      return "GRIP";
    case GrabState::kLift:
      return "LIFT";
    case GrabState::kPlace:
      return "PLACE";
    case GrabState::kRelease:
      return "RELEASE";
    case GrabState::kFault:
      return "FAULT";
  }
  return "UNKNOWN";
}

const char* GrabOutcomeName(GrabOutcome outcome) {
  switch (outcome) {
    case GrabOutcome::kSucceeded:
      return "SUCCEEDED";
    case GrabOutcome::kMissed:
      return "MISSED";
    case GrabOutcome::kAborted:
      return "ABORTED";
    case GrabOutcome::kStopped:
      return "STOPPED";
    case GrabOutcome::kFaulted:
      return "FAULTED";
    case GrabOutcome::kPlacedOffTarget:
      return "PLACED_OFF_TARGET";
    case GrabOutcome::kDropped:
      return "DROPPED";
    case GrabOutcome::kTargetEvades:
      return "TARGET_EVADES";
  }
  return "UNKNOWN";
}

StatusOr<std::unique_ptr<GrabController>> GrabController::Create(const ArmModel& model, ServoIo& io,
                                                                 ScanSource* scans, Clock& clock,
                                                                 GrabOptions options) {
  if (!(options.executor.control_period_s > 0 && options.executor.control_period_s <= 0.5)) {
    return InvalidArgumentError(StrFormat("control_period_s: expected (0, 0.5] s, got %g",
                                          options.executor.control_period_s));
  }
  if (options.max_grip_attempts < 1) {
    return InvalidArgumentError(
        StrFormat("max_grip_attempts: expected at least 1, got %d", options.max_grip_attempts));
  }
  StatusOr<std::unique_ptr<motion::MotionPlanner>> planner = motion::MotionPlanner::Create(model);
  if (!planner.ok()) return planner.status();
  return std::unique_ptr<GrabController>(
      new GrabController(model, io, scans, clock, options, std::move(*planner)));
}

GrabController::GrabController(const ArmModel& model, ServoIo& io, ScanSource* scans, Clock& clock,
                               GrabOptions options, std::unique_ptr<motion::MotionPlanner> planner)
    : model_(model),
      io_(io),
      scans_(scans),
      clock_(clock),
      options_(options),
      planner_(std::move(planner)),
      kinematics_(model),
      refiner_(std::make_unique<kinematics::IkRefiner>(model)),
      detector_(model),
      executor_(model, io, clock, options.executor),
      log_([](const std::string& line) { std::fprintf(stderr, "grab: %s\n", line.c_str()); }) {}

GrabController::~GrabController() = default;

bool GrabController::TryBegin(std::string* why_not, bool need_homed, const char* what) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (busy_) {
    *why_not = std::string("a motion is already running (state ") + GrabStateName(snapshot_.state) +
               "): " + running_ +
               "; expected no grab, home or grip in progress; Stop it or wait for its end";
    return false;
  }
  if (need_homed && !homed_) {
    *why_not = std::string("the arm is not homed (state ") + GrabStateName(snapshot_.state) +
               (snapshot_.fault_reason.empty() ? "" : ", " + snapshot_.fault_reason) +
               "): expected Home first";
    return false;
  }
  busy_ = true;
  running_ = what;
  stop_requested_ = false;
  executor_.ClearStop();
  return true;
}

void GrabController::End() {
  std::lock_guard<std::mutex> lock(mutex_);
  busy_ = false;
  waiting_for_place_ = false;
  place_given_m_.reset();
  snapshot_.busy = false;
}

void GrabController::Observe(const dynamixel::ArmFeedback& fb) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    snapshot_.feedback = fb;
    snapshot_.has_feedback = true;
    snapshot_.feedback_time_s = clock_.NowS();
    snapshot_.feedback_error.clear();
  }
  if (observer_.feedback) observer_.feedback(fb);
}

void GrabController::Emit(Run& run, const Transition& t) {
  GrabEvent e;
  e.previous = run.state;
  e.state = t.next;
  e.condition = t.condition;
  e.message = t.message;
  e.has_target = run.has_target;
  if (run.has_target) {
    // The grasp's height (the level model's follows from the reach; GraspIk).
    e.target_m = {run.target_xy_m.x(), run.target_xy_m.y(), run.grasp_z_m};
    e.target_sigma_m = run.target_sigma_m;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (snapshot_.has_feedback) e.joints_rad = snapshot_.feedback.joints_rad;
    snapshot_.state = t.next;
    snapshot_.has_target = e.has_target;
    snapshot_.target_m = e.target_m;
    snapshot_.busy = busy_;
    if (t.next == GrabState::kFault) snapshot_.fault_reason = t.condition + ": " + t.message;
  }
  e.time_s = clock_.NowS();
  e.final = t.final;
  e.outcome = t.outcome;
  run.state = t.next;
  log_(std::string(GrabStateName(e.previous)) + " -> " + GrabStateName(t.next) + " [" +
       t.condition + "] " + t.message +
       (t.final ? std::string(" (") + GrabOutcomeName(t.outcome) + ")" : ""));
  if (observer_.event) observer_.event(e);
  if (run.sink) run.sink(e);
}

StatusOr<dynamixel::ArmFeedback> GrabController::ReadNow() {
  StatusOr<dynamixel::ArmFeedback> fb = io_.ReadFeedback();
  if (fb.ok()) {
    Observe(*fb);
  } else {
    std::lock_guard<std::mutex> lock(mutex_);
    snapshot_.feedback_error = fb.status().message();
  }
  return fb;
}

Status GrabController::ReadStart(Run& run) {
  StatusOr<dynamixel::ArmFeedback> fb = ReadNow();
  if (!fb.ok()) return UnavailableError("servos: " + fb.status().message());
  run.joints_rad = fb->joints_rad;
  return OkStatus();
}

StatusOr<GrabResult> GrabController::Grab(const GrabRequest& request, const EventSink& sink) {
  {
    // The approach opens the jaws: whatever they hold would fall.
    std::lock_guard<std::mutex> lock(mutex_);
    if (held_) {
      return FailedPreconditionError(StrFormat(
          "the jaws hold an object (radius %.3f m): expected them empty (Home puts it down, Grip "
          "OPEN lets it go)",
          held_->radius_m));
    }
  }
  std::string why;
  if (!TryBegin(&why, /*need_homed=*/true)) return FailedPreconditionError(why);
  MotionGuard guard{this};
  Run run;
  run.sink = sink;
  run.progress = [this](const dynamixel::ArmFeedback& f) { Observe(f); };
  run.place_m = request.place_m;
  run.max_grip_attempts =
      request.max_grip_attempts > 0 ? request.max_grip_attempts : options_.max_grip_attempts;
  RETURN_IF_ERROR(ReadStart(run));
  // Refusals happen here, before anything moves.
  if (Status s = ResolveTarget(request, run); !s.ok()) {
    if (run.shadow_moved && s.code() != StatusCode::kAborted) {
      // Refused after the shadow move looked: the arm goes back to where it was.
      collision::Scene scene;
      AddRunObstacles(run, {}, &scene);
      if (GoNeutral(run, &scene)) return Status(s.code(), s.message() + "; " + run.result.message);
    }
    return s;
  }

  // NEUTRAL -> APPROACH -> GRIP -> LIFT -> PLACE -> RELEASE -> NEUTRAL: each state's method
  // runs its stage and names the next state; every transition is an event.
  Transition t{
      GrabState::kApproach, "grab_accepted",
      StrFormat("target (%.3f, %.3f) m +- %.3f m (1 sigma), radius %.3f m; jaws open to %.3f m; "
                "grasp by %s",
                run.target_xy_m.x(), run.target_xy_m.y(), run.target_sigma_m, run.target_radius_m,
                run.jaw_opening_m, run.grasp_ik.c_str())};
  for (;;) {
    Emit(run, t);
    if (t.final) return run.result;
    t = Step(run);
  }
}

GrabController::Transition GrabController::Step(Run& run) {
  switch (run.state) {
    case GrabState::kApproach:
      return Approach(run);
    case GrabState::kGrip:
      return Grip(run);
    case GrabState::kLift:
      return Lift(run);
    case GrabState::kPlace:
      return PlaceObject(run);
    case GrabState::kRelease:
      return Release(run);
    case GrabState::kNeutral:
      return ReturnToNeutral(run);
    case GrabState::kFault:
      break;
  }
  // Every FAULT transition is final; reaching here is a bug in a state method.
  return Fault(run, "executor_failed", "no state method for FAULT", run.joints_rad);
}

motion::PlanRequest GrabController::PlanFrom(const JointVector& q_rad, double jaw_opening_m) const {
  motion::PlanRequest req;
  req.start_rad = ArmPart(q_rad);
  req.jaw_opening_m = jaw_opening_m;
  req.time_budget_s = options_.plan_time_budget_s;
  req.velocity_scaling = options_.velocity_scaling;
  req.approach_velocity_scaling = options_.approach_velocity_scaling;
  req.retreat_distance_m = options_.lift_retreat_m;
  req.acceleration_scaling = options_.acceleration_scaling;
  req.control_period_s = options_.executor.control_period_s;
  return req;
}

motion::PlanResult GrabController::Plan(motion::PlanRequest req) const {
  if (!req.seed) req.seed = motion::PlanSeed(req);
  return planner_->Plan(req);
}

GrabController::Ending GrabController::Move(Run& run, const motion::JointTrajectory& trajectory,
                                            double gripper_rad, bool settle) {
  if (observer_.trajectory) observer_.trajectory(trajectory, gripper_rad);
  const double t0_s = clock_.NowS();
  if (!trajectory.points.empty()) run.last_goal_rad = trajectory.points.back().positions_rad;
  const ExecutionResult exec = executor_.Execute(trajectory, gripper_rad, run.progress, settle);
  RecordStep(run, /*gripper=*/false, t0_s, exec.settle_s, TrajectoryFloorS(model_, trajectory));
  if (exec.code != ExecutionCode::kFinished) return Interrupted(run, exec);
  run.joints_rad = exec.last_feedback.joints_rad;
  return std::nullopt;
}

GrabController::Ending GrabController::MoveGripperTo(Run& run, double gripper_rad) {
  const double t0_s = clock_.NowS(), from_rad = run.joints_rad[kGripperJoint];
  const int speed_units =
      motion::MovingSpeedUnits(model_.joints[kGripperJoint].max_velocity_rad_per_s);
  const GripperCloseResult moved = executor_.MoveGripper(ArmPart(run.joints_rad), gripper_rad,
                                                         speed_units,
                                                         /*stop_on_load=*/false, run.progress);
  RecordStep(run, /*gripper=*/true, t0_s, 0,
             GripperFloorS(model_, from_rad, moved.gripper_rad, speed_units));
  if (moved.execution.code != ExecutionCode::kFinished) return Interrupted(run, moved.execution);
  run.joints_rad = moved.execution.last_feedback.joints_rad;
  return std::nullopt;
}

void GrabController::RecordStep(Run& run, bool gripper, double t0_s, double settle_s,
                                double floor_s) {
  run.result.steps.push_back({run.state, gripper, clock_.NowS() - t0_s, settle_s, floor_s});
}

GrabController::Transition GrabController::Fault(Run& run, const std::string& condition,
                                                 const std::string& message,
                                                 const JointVector& hold_rad) {
  // Hold where the arm is: a limp arm drops what it holds and falls on what is below.
  const Status hold = executor_.HoldAt(hold_rad);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    homed_ = false;
  }
  run.result.outcome = GrabOutcome::kFaulted;
  run.result.message = condition + ": " + message;
  return {
      GrabState::kFault, condition,
      message + (hold.ok() ? "; holding position" : "; the hold command failed: " + hold.message()),
      /*final=*/true, GrabOutcome::kFaulted};
}

GrabController::Transition GrabController::Interrupted(Run& run, const ExecutionResult& exec) {
  if (exec.code == ExecutionCode::kStopped) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      homed_ = false;
    }
    run.result.outcome = GrabOutcome::kStopped;
    run.result.message = exec.message;
    return {run.state, "stop_requested", exec.message, /*final=*/true, GrabOutcome::kStopped};
  }
  const JointVector hold =
      exec.has_feedback ? exec.last_feedback.joints_rad : exec.last_command_rad;
  return Fault(run, FaultCondition(exec.code), exec.message, hold);
}

GrabController::Transition GrabController::AbortToNeutral(Run& run, const std::string& condition,
                                                          const std::string& message,
                                                          GrabOutcome outcome,
                                                          const std::string& result_message) {
  run.result.outcome = outcome;
  run.result.message = result_message;
  return {GrabState::kNeutral, condition, message};
}

GrabController::Ending GrabController::GoNeutral(Run& run, const collision::Scene* scene,
                                                 const HeldObject* carried) {
  const JointSpec& gripper = model_.joints[kGripperJoint];
  const double present_rad =
      std::clamp(run.joints_rad[kGripperJoint], gripper.min_rad, gripper.max_rad);
  const double gripper_rad = carried ? carried->grip_rad : present_rad;
  // The executor takes the gripper to its goal at once: with something to keep clear of, jaws
  // that would open wider than they are (the neutral opening is wider than a grasp's) stay as
  // they are until the arm is at neutral, and the plan's fingers are the fingers that move.
  const double neutral_gripper_rad = model_.neutral_rad[kGripperJoint];
  const bool hold_jaws = carried == nullptr && scene != nullptr &&
                         model_.JawOpeningFromGripperAngle(neutral_gripper_rad) >
                             model_.JawOpeningFromGripperAngle(present_rad);
  motion::PlanRequest req = PlanFrom(
      run.joints_rad,
      model_.JawOpeningFromGripperAngle(std::clamp(gripper_rad, gripper.min_rad, gripper.max_rad)));
  if (scene != nullptr) req.scene = *scene;
  if (carried) {
    req.scene.attached = collision::AttachedCylinder{
        carried->radius_m, options_.held_object_height_m, options_.held_object_padding_m};
  }
  req.goal = motion::PlanGoal::Joints(ArmPart(model_.neutral_rad));
  motion::PlanResult plan = Plan(req);
  if (plan.code == motion::PlanCode::kStartStateInCollision && scene != nullptr) {
    // The arm already touches a padded object (it was pushed, or the padding reaches the arm
    // where it stopped): that object, not the others, is shrunk until the start is clear of it
    // (down to its bare core), and left out only when even that touches.
    const std::string why = plan.message;
    req.scene = ClearOfStart(req.scene, ArmPart(run.joints_rad), req.jaw_opening_m);
    if (log_) log_("to neutral: " + why + "; planning around what the start is clear of");
    plan = Plan(req);
  }
  if (plan.code != motion::PlanCode::kSuccess) {
    return Fault(run, "no_path_to_neutral",
                 std::string(motion::PlanCodeName(plan.code)) + ": " + plan.message,
                 run.joints_rad);
  }
  const double t0_s = clock_.NowS();
  const ExecutionResult exec = executor_.Execute(
      plan.trajectory,
      carried ? carried->grip_rad : (hold_jaws ? present_rad : neutral_gripper_rad),
      [this](const dynamixel::ArmFeedback& fb) { Observe(fb); });
  RecordStep(run, /*gripper=*/false, t0_s, exec.settle_s,
             TrajectoryFloorS(model_, plan.trajectory));
  if (exec.code != ExecutionCode::kFinished) return Interrupted(run, exec);
  run.joints_rad = exec.last_feedback.joints_rad;
  if (hold_jaws) {
    if (Ending end = MoveGripperTo(run, neutral_gripper_rad)) return end;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  homed_ = true;
  snapshot_.fault_reason.clear();
  return std::nullopt;
}

collision::Scene GrabController::ClearOfStart(collision::Scene scene, const ArmJoints& start_rad,
                                              double jaw_opening_m) const {
  StatusOr<collision::CollisionWorld> world = collision::CollisionWorld::Create(model_);
  constexpr double kShrinkStepM = 0.002;
  const auto is_obstacle = [](const collision::BodyRef& r) {
    return r.kind == collision::BodyKind::kCylinder || r.kind == collision::BodyKind::kBox;
  };
  // Whether the arm at the start touches the one obstacle in `alone` (with what it carries).
  const auto touches_alone = [&](collision::Scene alone) {
    alone.attached = scene.attached;
    if (!world->SetScene(alone, jaw_opening_m).ok()) return true;
    const collision::CollisionReport c = world->Check(start_rad);
    return c.in_collision && (is_obstacle(c.a) || is_obstacle(c.b));
  };
  // Each obstacle the start touches is settled alone (shrunk until clear, or left out) before the
  // whole scene is checked again: each pass settles one, however many the start touches.
  const std::size_t obstacles = scene.cylinders.size() + scene.boxes.size();
  for (std::size_t pass = 0; world.ok() && pass <= obstacles; ++pass) {
    if (!world->SetScene(scene, jaw_opening_m).ok()) break;
    const collision::CollisionReport c = world->Check(start_rad);
    if (!c.in_collision) return scene;
    const collision::BodyRef& ob = is_obstacle(c.b) ? c.b : c.a;
    const auto index = static_cast<std::size_t>(std::max(ob.index, 0));
    if (ob.kind == collision::BodyKind::kCylinder && index < scene.cylinders.size()) {
      collision::Scene alone;
      alone.cylinders = {scene.cylinders[index]};
      collision::CylinderObstacle& o = alone.cylinders.front();
      bool touches = touches_alone(alone);
      while (touches && o.radius_m - kShrinkStepM >= options_.placed_min_radius_m) {
        o.radius_m -= kShrinkStepM;
        touches = touches_alone(alone);
      }
      if (touches) {
        scene.cylinders.erase(scene.cylinders.begin() + static_cast<std::ptrdiff_t>(index));
      } else {
        scene.cylinders[index] = o;
      }
    } else if (ob.kind == collision::BodyKind::kBox && index < scene.boxes.size()) {
      scene.boxes.erase(scene.boxes.begin() + static_cast<std::ptrdiff_t>(index));
    } else {
      break;  // the arm's envelope itself (vehicle, ground, self): nothing to take out
    }
  }
  collision::Scene bare;
  bare.attached = scene.attached;  // a carried object stays with the arm
  return bare;
}

StatusOr<GrabResult> GrabController::Home(const EventSink& sink) {
  std::string why;
  if (!TryBegin(&why, /*need_homed=*/false)) return FailedPreconditionError(why);
  MotionGuard guard{this};
  Run run;
  run.sink = sink;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    run.state = snapshot_.state;
  }
  RETURN_IF_ERROR(ReadStart(run));
  // Torque may be off: at power-up, or after a Stop that disabled it.
  if (Status s = io_.SetTorqueEnabled(true); !s.ok()) {
    return UnavailableError("servos: torque enable failed: " + s.message());
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    torque_off_ = false;
  }
  std::optional<HeldObject> held;
  std::optional<AroundTarget> around;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    held = held_;
    around = around_;
  }
  if (held) return PutDownAndHome(run, *held);
  if (around) return LetGoAndHome(run, *around);
  Emit(run, {GrabState::kNeutral, "home_requested", "moving to the neutral pose"});
  Transition end = GoNeutral(run).value_or(Transition{GrabState::kNeutral, "at_neutral", "homed",
                                                      /*final=*/true, GrabOutcome::kSucceeded});
  Emit(run, end);
  return run.result;
}

StatusOr<GrabResult> GrabController::PutDownAndHome(Run& run, const HeldObject& held) {
  // The object's axis between the fingers: where they touch it (a jaw opening of its diameter),
  // not the squeezed hold goal, whose finger centres stand farther out along the gripper.
  const double object_reach_m = model_.GripperReachFromJawOpening(2 * held.radius_m);
  run.progress = [this](const dynamixel::ArmFeedback& f) { Observe(f); };
  // Where it was picked up: the grip's own pose (shoulder, elbow, wrist) turned to the bearing
  // the arm stands at now (a fault in PLACE or RELEASE leaves it over the place point), which
  // sets it down at exactly the height it stood at; a level grasp at the same reach could stand
  // millimetres higher and let it drop. Without that pose (handed in), where the gripper stands.
  ArmJoints down_rad = ArmPart(run.joints_rad);
  if (held.grip_joints_rad) {
    down_rad = *held.grip_joints_rad;
    down_rad[0] = run.joints_rad[0];
    run.place_joints_rad = down_rad;
  }
  const Eigen::Vector2d down_xy_m = kinematics_.GripperCenter(down_rad, object_reach_m).head<2>();
  run.place_m = Eigen::Vector3d(down_xy_m.x(), down_xy_m.y(), 0);
  run.target_radius_m = held.radius_m;
  run.grip_rad = held.grip_rad;
  run.gripper_open_rad = held.gripper_open_rad;
  run.jaw_opening_m = model_.JawOpeningFromGripperAngle(held.gripper_open_rad);  // the back-out's
  const std::string put_down = StrFormat(
      "put the held object (radius %.3f m) down at (%.3f, %.3f) m%s", held.radius_m, down_xy_m.x(),
      down_xy_m.y(),
      held.grip_joints_rad ? " (the grip's pose, at the height it was picked up at)" : "");
  // Down where it stands if the level pose there is free; else carried to neutral, the jaws
  // closed. Either way the jaws never open in the air.
  const motion::PlanResult down = Plan(PlaceRequest(run));
  if (down.code != motion::PlanCode::kSuccess) {
    Emit(run, {GrabState::kNeutral, "home_carrying_object",
               StrFormat("the jaws hold an object that cannot be put down here (%s: %s): "
                         "carrying it to neutral, the jaws closed",
                         motion::PlanCodeName(down.code), down.message.c_str())});
    Transition end = GoNeutral(run, nullptr, &held)
                         .value_or(Transition{GrabState::kNeutral, "at_neutral",
                                              "homed carrying the held object: open the jaws with "
                                              "Grip OPEN over the place for it",
                                              /*final=*/true, GrabOutcome::kSucceeded});
    run.result.outcome = end.outcome;
    run.result.message = end.message;
    Emit(run, end);
    return run.result;
  }
  Transition t{GrabState::kPlace, "home_holding_object",
               "the jaws hold an object: " + put_down + " before going to neutral"};
  for (;;) {
    if (t.final && t.outcome == GrabOutcome::kSucceeded) {
      t.message = put_down + ", then homed";
      run.result.message = t.message;
    }
    Emit(run, t);
    if (t.final) return run.result;
    t = Step(run);
  }
}

StatusOr<GrabResult> GrabController::LetGoAndHome(Run& run, const AroundTarget& around) {
  run.progress = [this](const dynamixel::ArmFeedback& f) { Observe(f); };
  // What RadialRetreat and BackOut back out of.
  run.place_m = Eigen::Vector3d(around.xy_m.x(), around.xy_m.y(), 0);
  run.target_radius_m = around.radius_m;
  run.gripper_open_rad = around.gripper_open_rad;
  run.jaw_opening_m = around.jaw_opening_m;
  Emit(run, {GrabState::kNeutral, "home_letting_go",
             StrFormat("the jaws stand around the target (radius %.3f m) at (%.3f, %.3f) m "
                       "without holding it: opening them and backing out along the radial line "
                       "before going to neutral",
                       around.radius_m, around.xy_m.x(), around.xy_m.y())});
  const auto finish = [&](const Ending& end) {
    const Transition t = end.value_or(
        Transition{GrabState::kNeutral, "at_neutral",
                   StrFormat("let go of the target at (%.3f, %.3f) m, backed out, then homed",
                             around.xy_m.x(), around.xy_m.y()),
                   /*final=*/true, GrabOutcome::kSucceeded});
    run.result.outcome = t.outcome;
    run.result.message = t.message;
    Emit(run, t);
    return run.result;
  };
  // Open first: jaws that were closing squeeze it, and a squeezed target goes with the arm.
  if (Ending end = MoveGripperTo(run, around.gripper_open_rad)) return finish(end);
  bool retreated = false;
  if (Ending end = RadialRetreat(run, &retreated)) return finish(end);
  collision::Scene target;
  target.cylinders.push_back(TargetObstacle("target", around.xy_m, around.radius_m));
  if (!retreated) {
    bool backed_out = false;
    if (Ending end = BackOut(run, target, &backed_out)) return finish(end);
  }
  // The way to neutral keeps clear of it, padded; GoNeutral shrinks it if the arm still touches.
  target.cylinders[0].radius_m = around.radius_m + options_.placed_obstacle_margin_m;
  target.cylinders[0].z_max_m = std::max(target.cylinders[0].z_max_m, options_.placed_top_z_m);
  Ending end = GoNeutral(run, &target);
  if (!end) {
    std::lock_guard<std::mutex> lock(mutex_);
    around_.reset();
  }
  return finish(end);
}

Status GrabController::Place(const Eigen::Vector3d& place_m) {
  if (!place_m.allFinite()) {
    return InvalidArgumentError("place: expected finite coordinates, got NaN or infinity");
  }
  std::lock_guard<std::mutex> lock(mutex_);
  if (!waiting_for_place_) {
    return FailedPreconditionError(std::string("no grab is waiting for a place position (state ") +
                                   GrabStateName(snapshot_.state) +
                                   "): expected a grab in PLACE started without one");
  }
  // The grab's thread waits for this (it does not use the refiner meanwhile).
  StatusOr<GraspIkResult> ik = GraspIk(place_m.head<2>(), place_jaw_opening_m_);
  if (!ik.ok()) {
    return Status(
        ik.status().code(),
        StrFormat("place (%.3f, %.3f) m: ", place_m.x(), place_m.y()) + ik.status().message());
  }
  place_given_m_ = place_m;
  place_cv_.notify_all();
  return OkStatus();
}

Status GrabController::Stop(StopMode mode) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (mode == StopMode::kDisableTorque) torque_off_ = true;
  if (busy_) {
    stop_requested_ = true;
    executor_.RequestStop(mode);
    place_cv_.notify_all();
    return OkStatus();
  }
  lock.unlock();
  // Idle: the servos already hold their last goal; torque off is the one thing left to do.
  if (mode == StopMode::kDisableTorque) {
    if (Status s = io_.SetTorqueEnabled(false); !s.ok()) return s;
    std::lock_guard<std::mutex> relock(mutex_);
    homed_ = false;
  }
  return OkStatus();
}

ArmSnapshot GrabController::Snapshot() {
  bool busy;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    busy = busy_;
  }
  // While a motion runs the executor's read-backs keep the snapshot fresh; idle, read here, or
  // take the read already running: it ends after this call began, and a queue of reads behind
  // it would only make every caller wait longer for data no newer.
  if (!busy) {
    std::unique_lock<std::mutex> lock(idle_read_mutex_);
    if (idle_reading_) {
      const std::uint64_t running = idle_reads_done_;
      idle_read_cv_.wait(lock, [&] { return idle_reads_done_ != running; });
    } else {
      idle_reading_ = true;
      lock.unlock();
      (void)ReadNow();
      lock.lock();
      idle_reading_ = false;
      ++idle_reads_done_;
      idle_read_cv_.notify_all();
    }
  }
  std::lock_guard<std::mutex> lock(mutex_);
  ArmSnapshot s = snapshot_;
  s.busy = busy_;
  s.homed = homed_;
  return s;
}

}  // namespace armplan::grab
