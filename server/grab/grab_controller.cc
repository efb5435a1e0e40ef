// Grab state machine: stages, named transition conditions, fault handling.
#include "server/grab/grab_controller.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "common/str_format.h"

namespace armplan::grab {
namespace {

constexpr std::size_t kGripper = static_cast<std::size_t>(Joint::kGripper);

ArmJoints ArmPart(const JointVector& q) { return {q[0], q[1], q[2], q[3]}; }

// The same path backwards in time (backing off a missed grasp along the approach line).
JointTrajectory Reversed(const JointTrajectory& t) {
  JointTrajectory out;
  out.duration_s = t.duration_s;
  for (auto it = t.points.rbegin(); it != t.points.rend(); ++it) {
    TrajectoryPoint p = *it;
    p.time_from_start_s = t.duration_s - it->time_from_start_s;
    for (double& v : p.velocities_rad_per_s) v = -v;
    out.points.push_back(p);
  }
  return out;
}

// Fault condition names by executor outcome (docs/GRAB.md).
const char* FaultCondition(ExecutionCode code) {
  switch (code) {
    case ExecutionCode::kTrackingError: return "tracking_error";
    case ExecutionCode::kServoAlarm: return "servo_alarm";
    case ExecutionCode::kServoLost: return "servo_not_answering";
    case ExecutionCode::kLimitViolation: return "joint_limit_refused";
    case ExecutionCode::kIoError: return "bus_error";
    case ExecutionCode::kInvalidInput: return "invalid_trajectory";
    default: return "executor_failed";
  }
}

bool Finite(const Eigen::Vector3d& p) { return p.allFinite(); }

}  // namespace

const char* GrabStateName(GrabState state) {
  switch (state) {
    case GrabState::kNeutral: return "NEUTRAL";
    case GrabState::kApproach: return "APPROACH";
    case GrabState::kGrip: return "GRIP";
    case GrabState::kLift: return "LIFT";
    case GrabState::kPlace: return "PLACE";
    case GrabState::kRelease: return "RELEASE";
    case GrabState::kFault: return "FAULT";
  }
  return "UNKNOWN";
}

const char* GrabOutcomeName(GrabOutcome outcome) {
  switch (outcome) {
    case GrabOutcome::kSucceeded: return "SUCCEEDED";
    case GrabOutcome::kMissed: return "MISSED";
    case GrabOutcome::kAborted: return "ABORTED";
    case GrabOutcome::kStopped: return "STOPPED";
    case GrabOutcome::kFaulted: return "FAULTED";
  }
  return "UNKNOWN";
}

struct GrabController::Run {
  GrabState state = GrabState::kNeutral;
  EventSink sink;
  perception::TargetTracker tracker;
  int track_id = -1;
  bool has_target = false;
  Eigen::Vector2d target_xy_m = Eigen::Vector2d::Zero();
  double target_radius_m = 0;
  double jaw_opening_m = 0;   // for the approach
  double gripper_open_rad = 0;
  perception::Detection detection;  // the latest, for the scene
  double last_seen_s = -1;          // controller clock when the target was last in a scan
  Eigen::Vector2d seen_xy_m = Eigen::Vector2d::Zero();              // ... where, and
  Eigen::Vector2d seen_velocity_m_per_s = Eigen::Vector2d::Zero();  // how fast it moved
  JointVector joints_rad{};
  GrabResult result;
};

StatusOr<std::unique_ptr<GrabController>> GrabController::Create(const ArmModel& model,
                                                                 ServoIo& io, ScanSource* scans,
                                                                 Clock& clock,
                                                                 GrabOptions options) {
  if (!(options.executor.control_period_s > 0 && options.executor.control_period_s <= 0.5)) {
    return InvalidArgumentError(StrFormat("control_period_s: expected (0, 0.5] s, got %g",
                                          options.executor.control_period_s));
  }
  if (options.max_grip_attempts < 1) {
    return InvalidArgumentError(
        StrFormat("max_grip_attempts: expected at least 1, got %d", options.max_grip_attempts));
  }
  StatusOr<std::unique_ptr<MotionPlanner>> planner = MotionPlanner::Create(model);
  if (!planner.ok()) return planner.status();
  return std::unique_ptr<GrabController>(
      new GrabController(model, io, scans, clock, options, std::move(*planner)));
}

GrabController::GrabController(const ArmModel& model, ServoIo& io, ScanSource* scans, Clock& clock,
                               GrabOptions options, std::unique_ptr<MotionPlanner> planner)
    : model_(model),
      io_(io),
      scans_(scans),
      clock_(clock),
      options_(options),
      planner_(std::move(planner)),
      kinematics_(model),
      detector_(model),
      executor_(model, io, clock, options.executor),
      log_([](const std::string& line) { std::fprintf(stderr, "grab: %s\n", line.c_str()); }) {}

GrabController::~GrabController() = default;

bool GrabController::TryBegin(std::string* why_not, bool need_homed) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (busy_) {
    *why_not = std::string("a motion is already running (state ") +
               GrabStateName(snapshot_.state) + "): expected no grab or home in progress; Stop it "
               "or wait for its end";
    return false;
  }
  if (need_homed && !homed_) {
    *why_not = std::string("the arm is not homed (state ") + GrabStateName(snapshot_.state) +
               (snapshot_.fault_reason.empty() ? "" : ", " + snapshot_.fault_reason) +
               "): expected Home first";
    return false;
  }
  busy_ = true;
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
  std::lock_guard<std::mutex> lock(mutex_);
  snapshot_.feedback = fb;
  snapshot_.has_feedback = true;
  snapshot_.feedback_time_s = clock_.NowS();
  snapshot_.feedback_error.clear();
}

void GrabController::Emit(Run& run, GrabState state, const std::string& condition,
                          const std::string& message, bool final, GrabOutcome outcome) {
  GrabEvent e;
  e.previous = run.state;
  e.state = state;
  e.condition = condition;
  e.message = message;
  e.has_target = run.has_target;
  if (run.has_target) {
    // The level grasp's height follows from the reach (four-vector model).
    FourVectorOptions opt{.jaw_opening_m = run.jaw_opening_m};
    IkResult ik = kinematics_.SolveFourVector(run.target_xy_m, opt);
    const double z = ik.ok() ? ik.solutions().front().gripper_center_m.z() : 0.0;
    e.target_m = {run.target_xy_m.x(), run.target_xy_m.y(), z};
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (snapshot_.has_feedback) e.joints_rad = snapshot_.feedback.joints_rad;
    snapshot_.state = state;
    snapshot_.has_target = e.has_target;
    snapshot_.target_m = e.target_m;
    snapshot_.busy = busy_;
    if (state == GrabState::kFault) snapshot_.fault_reason = condition + ": " + message;
  }
  e.time_s = clock_.NowS();
  e.final = final;
  e.outcome = outcome;
  run.state = state;
  log_(std::string(GrabStateName(e.previous)) + " -> " + GrabStateName(state) + " [" + condition +
       "] " + message + (final ? std::string(" (") + GrabOutcomeName(outcome) + ")" : ""));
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

void GrabController::DropArmSegments(const JointVector& q, perception::Detection* d) const {
  detector_.MarkArm(q, options_.self_filter_margin_m, d);
  const perception::Target* chosen = d->chosen();
  std::vector<perception::Target> kept;
  int chosen_index = -1;
  for (const perception::Target& t : d->targets) {
    if (t.verdict == perception::TargetVerdict::kArm) continue;
    if (&t == chosen) chosen_index = static_cast<int>(kept.size());
    kept.push_back(t);
  }
  d->targets = std::move(kept);
  d->chosen_index = chosen_index;
}

StatusOr<perception::Detection> GrabController::Look(Run& run) {
  StatusOr<perception::LaserScan> scan = scans_->NextScan();
  if (!scan.ok()) return UnavailableError("LIDAR scan failed: " + scan.status().message());
  StatusOr<perception::Detection> d = detector_.DetectFit(*scan);
  if (!d.ok()) return d.status();
  DropArmSegments(run.joints_rad, &*d);
  run.tracker.Update(*d, scan->stamp_s > 0 ? scan->stamp_s : clock_.NowS());
  run.detection = *d;
  return d;
}

Status GrabController::ResolveTarget(const GrabRequest& request, Run& run) {
  const auto jaw_range = model_.JawOpeningRange();
  double width_m = 2 * options_.default_target_radius_m;
  std::optional<perception::Detection> detection;
  if (scans_ != nullptr) {
    StatusOr<perception::Detection> d = Look(run);
    if (!d.ok()) return d.status();
    detection = *d;
  }
  if (request.nearest) {
    if (!detection) {
      return FailedPreconditionError(
          "target 'nearest' needs a live scan: expected a LIDAR (--lidar-port), got none");
    }
    const perception::Target* chosen = detection->chosen();
    if (chosen == nullptr) {
      // The nearest circle that failed only on reach says why the target is refused.
      const perception::Target* best = nullptr;
      for (const perception::Target& t : detection->targets) {
        if (t.shape == perception::TargetShape::kCircle && (!best || t.reach_m < best->reach_m)) {
          best = &t;
        }
      }
      if (best && best->verdict == perception::TargetVerdict::kOutOfReach) {
        return OutOfRangeError(
            "nearest cylinder at (" +
            StrFormat("%.3f, %.3f", best->center_arm_m.x(), best->center_arm_m.y()) +
            ") m: " + perception::VerdictMessage(*best));
      }
      std::string why =
          StrFormat("no graspable cylinder in the scan (%zu segments)", detection->targets.size());
      if (best) why += "; nearest cylinder: " + perception::VerdictMessage(*best);
      return Status(StatusCode::kNotFound, why);
    }
    run.target_xy_m = chosen->center_arm_m;
    run.target_radius_m = chosen->radius_m;
    width_m = chosen->width_m;
  } else {
    if (!Finite(request.target_m)) {
      return InvalidArgumentError("target: expected finite coordinates, got NaN or infinity");
    }
    run.target_xy_m = request.target_m.head<2>();
    run.target_radius_m = options_.default_target_radius_m;
    if (detection) {
      for (const perception::Target& t : detection->targets) {
        if (t.shape == perception::TargetShape::kCircle &&
            (t.center_arm_m - run.target_xy_m).norm() <= options_.target_association_m) {
          run.target_xy_m = t.center_arm_m;
          run.target_radius_m = t.radius_m;
          width_m = t.width_m;
          break;
        }
      }
    }
  }
  run.jaw_opening_m = std::clamp(width_m + options_.jaw_clearance_m, jaw_range[0], jaw_range[1]);
  run.gripper_open_rad = model_.GripperAngleFromJawOpening(run.jaw_opening_m);
  const IkResult ik = kinematics_.SolveFourVector(
      run.target_xy_m, FourVectorOptions{.jaw_opening_m = run.jaw_opening_m, .wrist_roll_rad = 0});
  if (!ik.ok()) {
    return OutOfRangeError(
        StrFormat("target (%.3f, %.3f) m: ", run.target_xy_m.x(), run.target_xy_m.y()) +
        ik.Message());
  }
  if (request.place_m) {
    if (!Finite(*request.place_m)) {
      return InvalidArgumentError("place: expected finite coordinates, got NaN or infinity");
    }
    const IkResult place = kinematics_.SolveFourVector(
        request.place_m->head<2>(), FourVectorOptions{.jaw_opening_m = run.jaw_opening_m});
    if (!place.ok()) {
      return OutOfRangeError(
          StrFormat("place (%.3f, %.3f) m: ", request.place_m->x(), request.place_m->y()) +
          place.Message());
    }
  }
  run.has_target = true;
  if (const perception::Track* t = run.tracker.Nearest(run.target_xy_m);
      t && (t->position_m() - run.target_xy_m).norm() <= options_.target_association_m) {
    run.track_id = t->id;
  }
  return OkStatus();
}

Status GrabController::UpdateTarget(Run& run, bool* lost) {
  *lost = false;
  if (scans_ == nullptr) return OkStatus();
  StatusOr<perception::Detection> d = Look(run);
  if (!d.ok()) return d.status();
  // A point target with nothing seen there at the start is gone to blind (GrabRequest): there is
  // no track to follow or to lose.
  if (run.track_id < 0) return OkStatus();
  const perception::Track* t = run.track_id >= 0 ? run.tracker.Find(run.track_id) : nullptr;
  if (t == nullptr || t->misses > 0) {
    // Not seen in this scan (a jump beyond the gate starts a new track): the nearest track that
    // was seen now takes over.
    const perception::Track* best = nullptr;
    for (const perception::Track& c : run.tracker.tracks()) {
      if (c.misses == 0 && (!best || (c.position_m() - run.target_xy_m).norm() <
                                         (best->position_m() - run.target_xy_m).norm())) {
        best = &c;
      }
    }
    t = best;
  }
  const double now_s = clock_.NowS();
  if (t == nullptr || (t->position_m() - run.target_xy_m).norm() > 3 * options_.target_association_m) {
    // The arm itself hides the target from the LIDAR as it closes in (and its own segments are
    // dropped with whatever they touch): lost only when unseen for a while.
    // Meanwhile it goes on as last seen (a slowly pushed target keeps moving).
    if (run.last_seen_s < 0) {
      run.last_seen_s = now_s;
      run.seen_xy_m = run.target_xy_m;
    }
    run.target_xy_m = run.seen_xy_m + run.seen_velocity_m_per_s * (now_s - run.last_seen_s);
    *lost = now_s - run.last_seen_s > options_.target_unseen_timeout_s;
    return OkStatus();
  }
  run.last_seen_s = now_s;
  run.seen_xy_m = t->position_m();
  run.seen_velocity_m_per_s = t->velocity_m_per_s();
  run.track_id = t->id;
  run.target_xy_m = t->position_m();
  return OkStatus();
}

Scene GrabController::BuildScene(const Run& run, int* grasp_index) const {
  Scene scene;
  *grasp_index = -1;
  const double ground_z = model_.collision.configured ? model_.collision.ground_z_m : -0.2;
  for (const perception::Target& t : run.detection.targets) {
    if (t.shape != perception::TargetShape::kCircle) continue;
    CylinderObstacle c;
    c.name = "cylinder " + std::to_string(scene.cylinders.size());
    c.x_m = t.center_arm_m.x();
    c.y_m = t.center_arm_m.y();
    c.z_min_m = ground_z;
    c.z_max_m = options_.target_top_z_m;
    c.radius_m = t.radius_m;
    if (*grasp_index < 0 &&
        (t.center_arm_m - run.target_xy_m).norm() <= options_.target_association_m) {
      *grasp_index = static_cast<int>(scene.cylinders.size());
      c.name = "target";
      // The track's estimate is newer than any one detection.
      c.x_m = run.target_xy_m.x();
      c.y_m = run.target_xy_m.y();
    }
    scene.cylinders.push_back(c);
  }
  if (*grasp_index < 0) {
    CylinderObstacle c;
    c.name = "target";
    c.x_m = run.target_xy_m.x();
    c.y_m = run.target_xy_m.y();
    c.z_min_m = ground_z;
    c.z_max_m = options_.target_top_z_m;
    c.radius_m = run.target_radius_m;
    *grasp_index = static_cast<int>(scene.cylinders.size());
    scene.cylinders.push_back(c);
  }
  return scene;
}

GrabResult GrabController::Fault(Run& run, const std::string& condition,
                                 const std::string& message, const JointVector& hold_rad) {
  // Hold where the arm is: a limp arm drops what it holds and falls on what is below.
  const Status hold = executor_.HoldAt(hold_rad);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    homed_ = false;
  }
  Emit(run, GrabState::kFault, condition,
       message + (hold.ok() ? "; holding position" : "; the hold command failed: " + hold.message()),
       /*final=*/true, GrabOutcome::kFaulted);
  run.result.outcome = GrabOutcome::kFaulted;
  run.result.message = condition + ": " + message;
  return run.result;
}

GrabResult GrabController::Interrupted(Run& run, const ExecutionResult& exec) {
  if (exec.code == ExecutionCode::kStopped) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      homed_ = false;
    }
    Emit(run, run.state, "stop_requested", exec.message, /*final=*/true, GrabOutcome::kStopped);
    run.result.outcome = GrabOutcome::kStopped;
    run.result.message = exec.message;
    return run.result;
  }
  const JointVector hold = exec.has_feedback ? exec.last_feedback.joints_rad : exec.last_command_rad;
  return Fault(run, FaultCondition(exec.code), exec.message, hold);
}

bool GrabController::GoNeutral(Run& run, GrabResult* result, const Scene* scene) {
  PlanRequest req;
  req.start_rad = ArmPart(run.joints_rad);
  if (scene != nullptr) req.scene = *scene;
  req.goal = PlanGoal::Joints(ArmPart(model_.neutral_rad));
  req.jaw_opening_m = model_.JawOpeningFromGripperAngle(
      std::clamp(run.joints_rad[kGripper], model_.joints[kGripper].min_rad,
                 model_.joints[kGripper].max_rad));
  req.time_budget_s = options_.plan_time_budget_s;
  req.velocity_scaling = options_.velocity_scaling;
  req.acceleration_scaling = options_.acceleration_scaling;
  req.control_period_s = options_.executor.control_period_s;
  const PlanResult plan = planner_->Plan(req);
  if (plan.code != PlanCode::kSuccess) {
    *result = Fault(run, "no_path_to_neutral",
                    std::string(PlanCodeName(plan.code)) + ": " + plan.message, run.joints_rad);
    return false;
  }
  const ExecutionResult exec =
      executor_.Execute(plan.trajectory, model_.neutral_rad[kGripper],
                        [this](const dynamixel::ArmFeedback& fb) { Observe(fb); });
  if (exec.code != ExecutionCode::kFinished) {
    *result = Interrupted(run, exec);
    return false;
  }
  run.joints_rad = exec.last_feedback.joints_rad;
  std::lock_guard<std::mutex> lock(mutex_);
  homed_ = true;
  snapshot_.fault_reason.clear();
  return true;
}

StatusOr<GrabResult> GrabController::Home(const EventSink& sink) {
  std::string why;
  if (!TryBegin(&why, /*need_homed=*/false)) return FailedPreconditionError(why);
  struct Ender {
    GrabController* c;
    ~Ender() { c->End(); }
  } ender{this};
  Run run;
  run.sink = sink;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    run.state = snapshot_.state;
  }
  StatusOr<dynamixel::ArmFeedback> fb = ReadNow();
  if (!fb.ok()) return UnavailableError("servos: " + fb.status().message());
  run.joints_rad = fb->joints_rad;
  // Torque may be off: at power-up, or after a Stop that disabled it.
  if (Status s = io_.SetTorqueEnabled(true); !s.ok()) {
    return UnavailableError("servos: torque enable failed: " + s.message());
  }
  Emit(run, GrabState::kNeutral, "home_requested", "moving to the neutral pose");
  GrabResult result;
  if (!GoNeutral(run, &result)) return result;
  Emit(run, GrabState::kNeutral, "at_neutral", "homed", /*final=*/true, GrabOutcome::kSucceeded);
  return run.result;
}

Status GrabController::Place(const Eigen::Vector3d& place_m) {
  if (!Finite(place_m)) {
    return InvalidArgumentError("place: expected finite coordinates, got NaN or infinity");
  }
  const IkResult ik = kinematics_.SolveFourVector(place_m.head<2>(), FourVectorOptions{});
  if (!ik.ok()) {
    return OutOfRangeError(StrFormat("place (%.3f, %.3f) m: ", place_m.x(), place_m.y()) +
                           ik.Message());
  }
  std::lock_guard<std::mutex> lock(mutex_);
  if (!waiting_for_place_) {
    return FailedPreconditionError(std::string("no grab is waiting for a place position (state ") +
                                   GrabStateName(snapshot_.state) +
                                   "): expected a grab in PLACE started without one");
  }
  place_given_m_ = place_m;
  place_cv_.notify_all();
  return OkStatus();
}

Status GrabController::Stop(StopMode mode) {
  std::unique_lock<std::mutex> lock(mutex_);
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

StatusOr<GrabResult> GrabController::Grab(const GrabRequest& request, const EventSink& sink) {
  std::string why;
  if (!TryBegin(&why, /*need_homed=*/true)) return FailedPreconditionError(why);
  struct Ender {
    GrabController* c;
    ~Ender() { c->End(); }
  } ender{this};
  const int max_attempts =
      request.max_grip_attempts > 0 ? request.max_grip_attempts : options_.max_grip_attempts;
  Run run;
  run.sink = sink;
  StatusOr<dynamixel::ArmFeedback> fb = ReadNow();
  if (!fb.ok()) return UnavailableError("servos: " + fb.status().message());
  run.joints_rad = fb->joints_rad;
  // Refusals happen here, before anything moves.
  if (Status s = ResolveTarget(request, run); !s.ok()) return s;
  const auto progress = [this](const dynamixel::ArmFeedback& f) { Observe(f); };

  Emit(run, GrabState::kApproach, "grab_accepted",
       StrFormat("target (%.3f, %.3f) m, radius %.3f m; jaws open to %.3f m", run.target_xy_m.x(),
                 run.target_xy_m.y(), run.target_radius_m, run.jaw_opening_m));
  double grip_rad = 0;
  PlanResult plan;
  for (;;) {
    // APPROACH: plan from where the arm is to the pre-grasp, the approach and the lift.
    int grasp_index = -1;
    PlanRequest req;
    req.start_rad = ArmPart(run.joints_rad);
    req.jaw_opening_m = run.jaw_opening_m;
    req.goal = PlanGoal::LevelGrasp(run.target_xy_m, options_.approach_distance_m);
    req.scene = BuildScene(run, &grasp_index);
    req.grasp_cylinder_index = grasp_index;
    req.append_approach = true;
    req.append_lift_retreat = true;
    req.held_object = AttachedCylinder{run.target_radius_m, 0.08, 0.002};
    req.lift_height_m = options_.lift_height_m;
    req.time_budget_s = options_.plan_time_budget_s;
    req.velocity_scaling = options_.velocity_scaling;
    req.acceleration_scaling = options_.acceleration_scaling;
    req.control_period_s = options_.executor.control_period_s;
    plan = planner_->Plan(req);
    if (plan.code != PlanCode::kSuccess) {
      Emit(run, GrabState::kNeutral, "no_plan_to_target",
           std::string(PlanCodeName(plan.code)) + ": " + plan.message);
      run.result.outcome = GrabOutcome::kAborted;
      run.result.message = std::string("no plan to the target: ") + PlanCodeName(plan.code) +
                           ": " + plan.message;
      GrabResult failed;
      if (!GoNeutral(run, &failed)) return failed;
      Emit(run, GrabState::kNeutral, "at_neutral", run.result.message, true, GrabOutcome::kAborted);
      return run.result;
    }
    ExecutionResult exec = executor_.Execute(plan.trajectory, run.gripper_open_rad, progress);
    if (exec.code != ExecutionCode::kFinished) return Interrupted(run, exec);
    run.joints_rad = exec.last_feedback.joints_rad;
    // Track: a target that moved since the plan gets a new one from here (seed §3.5).
    const Eigen::Vector2d planned_xy = run.target_xy_m;
    bool lost = false;
    if (Status s = UpdateTarget(run, &lost); !s.ok()) {
      return Fault(run, "lidar_unavailable", s.message(), run.joints_rad);
    }
    if (lost) {
      Emit(run, GrabState::kNeutral, "target_lost", "the tracked cylinder is gone from the scan");
      run.result.outcome = GrabOutcome::kAborted;
      run.result.message = "target lost";
      GrabResult failed;
      if (!GoNeutral(run, &failed)) return failed;
      Emit(run, GrabState::kNeutral, "at_neutral", "target lost", true, GrabOutcome::kAborted);
      return run.result;
    }
    const double moved_m = (run.target_xy_m - planned_xy).norm();
    if (moved_m > options_.replan_threshold_m) {
      const IkResult ik = kinematics_.SolveFourVector(
          run.target_xy_m, FourVectorOptions{.jaw_opening_m = run.jaw_opening_m});
      if (!ik.ok() || run.result.replans >= options_.max_replans) {
        const std::string why = !ik.ok() ? "target_left_reach" : "target_keeps_moving";
        const std::string msg =
            !ik.ok() ? ik.Message()
                     : StrFormat("moved %.3f m after %d re-plans", moved_m, run.result.replans);
        Emit(run, GrabState::kNeutral, why, msg);
        run.result.outcome = GrabOutcome::kAborted;
        run.result.message = why + ": " + msg;
        GrabResult failed;
        if (!GoNeutral(run, &failed)) return failed;
        Emit(run, GrabState::kNeutral, "at_neutral", run.result.message, true,
             GrabOutcome::kAborted);
        return run.result;
      }
      ++run.result.replans;
      Emit(run, GrabState::kApproach, "target_moved",
           StrFormat("moved %.3f m (threshold %.3f m): re-plan %d of at most %d", moved_m,
                     options_.replan_threshold_m, run.result.replans, options_.max_replans));
      continue;
    }
    exec = executor_.Execute(plan.approach, run.gripper_open_rad, progress);
    if (exec.code != ExecutionCode::kFinished) return Interrupted(run, exec);
    run.joints_rad = exec.last_feedback.joints_rad;

    // GRIP: close until the load threshold, or closed on nothing.
    ++run.result.grip_attempts;
    Emit(run, GrabState::kGrip, "at_grasp_pose",
         StrFormat("closing (attempt %d of %d)", run.result.grip_attempts, max_attempts));
    const GripperCloseResult grip = executor_.CloseGripper(ArmPart(run.joints_rad), progress);
    if (grip.execution.code != ExecutionCode::kFinished) return Interrupted(run, grip.execution);
    run.joints_rad = grip.execution.last_feedback.joints_rad;
    if (grip.load_reached) {
      grip_rad = grip.hold_rad;
      Emit(run, GrabState::kLift, "load_threshold_reached",
           StrFormat("load %d at gripper %.3f rad (threshold %d)", grip.load, grip.gripper_rad,
                     options_.executor.gripper_load_threshold));
      break;
    }
    // A miss: open again and back off along the approach line.
    const std::string miss =
        StrFormat("gripper closed to %.3f rad with load %d, below %d", grip.gripper_rad, grip.load,
                  options_.executor.gripper_load_threshold);
    const GripperCloseResult open = executor_.MoveGripper(
        ArmPart(run.joints_rad), run.gripper_open_rad,
        MovingSpeedUnits(model_.joints[kGripper].max_velocity_rad_per_s), false, progress);
    if (open.execution.code != ExecutionCode::kFinished) return Interrupted(run, open.execution);
    exec = executor_.Execute(Reversed(plan.approach), run.gripper_open_rad, progress);
    if (exec.code != ExecutionCode::kFinished) return Interrupted(run, exec);
    run.joints_rad = exec.last_feedback.joints_rad;
    if (run.result.grip_attempts >= max_attempts) {
      Emit(run, GrabState::kNeutral, "grip_missed_retries_exhausted",
           miss + StrFormat(" on all %d attempts", max_attempts));
      run.result.outcome = GrabOutcome::kMissed;
      run.result.message =
          StrFormat("missed the target on all %d grip attempts: ", max_attempts) + miss;
      GrabResult failed;
      if (!GoNeutral(run, &failed)) return failed;
      Emit(run, GrabState::kNeutral, "at_neutral", run.result.message, true, GrabOutcome::kMissed);
      return run.result;
    }
    Emit(run, GrabState::kApproach, "grip_missed_retry",
         miss + StrFormat("; backed off, retrying (%d of %d)", run.result.grip_attempts + 1,
                          max_attempts));
    bool lost_again = false;
    if (Status s = UpdateTarget(run, &lost_again); !s.ok()) {
      return Fault(run, "lidar_unavailable", s.message(), run.joints_rad);
    }
  }

  // LIFT: straight up, then back along the radial line, holding the object.
  ExecutionResult exec = executor_.Execute(plan.lift, grip_rad, progress);
  if (exec.code != ExecutionCode::kFinished) return Interrupted(run, exec);
  exec = executor_.Execute(plan.retreat, grip_rad, progress);
  if (exec.code != ExecutionCode::kFinished) return Interrupted(run, exec);
  run.joints_rad = exec.last_feedback.joints_rad;

  // PLACE: the requested position, or wait for Place().
  std::optional<Eigen::Vector3d> place = request.place_m;
  if (place) {
    Emit(run, GrabState::kPlace, "lifted",
         StrFormat("to the place position (%.3f, %.3f) m", place->x(), place->y()));
  } else {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      waiting_for_place_ = true;
    }
    Emit(run, GrabState::kPlace, "lifted_waiting_for_place", "holding; waiting for Place");
    std::unique_lock<std::mutex> lock(mutex_);
    // Real time: Place and Stop come from other threads whatever the clock.
    while (!place_given_m_ && !stop_requested_) {
      place_cv_.wait_for(lock, std::chrono::milliseconds(20));
    }
    waiting_for_place_ = false;
    const bool stopped = stop_requested_;
    place = place_given_m_;
    lock.unlock();
    if (stopped) {
      ExecutionResult stop;
      stop.code = ExecutionCode::kStopped;
      stop.message = "stopped while waiting for Place: holding position";
      return Interrupted(run, stop);
    }
    Emit(run, GrabState::kPlace, "place_received",
         StrFormat("to (%.3f, %.3f) m", place->x(), place->y()));
  }
  {
    PlanRequest req;
    req.start_rad = ArmPart(run.joints_rad);
    req.jaw_opening_m = model_.JawOpeningFromGripperAngle(
        std::clamp(grip_rad, model_.joints[kGripper].min_rad, model_.joints[kGripper].max_rad));
    req.goal = PlanGoal::LevelGrasp(place->head<2>(), 0.0);
    req.scene.attached = AttachedCylinder{run.target_radius_m, 0.08, 0.002};
    req.time_budget_s = options_.plan_time_budget_s;
    req.velocity_scaling = options_.velocity_scaling;
    req.acceleration_scaling = options_.acceleration_scaling;
    req.control_period_s = options_.executor.control_period_s;
    const PlanResult to_place = planner_->Plan(req);
    if (to_place.code != PlanCode::kSuccess) {
      return Fault(run, "no_plan_to_place",
                   std::string(PlanCodeName(to_place.code)) + ": " + to_place.message,
                   run.joints_rad);
    }
    exec = executor_.Execute(to_place.trajectory, grip_rad, progress);
    if (exec.code != ExecutionCode::kFinished) return Interrupted(run, exec);
    run.joints_rad = exec.last_feedback.joints_rad;
  }

  // RELEASE: open the jaws to the approach opening.
  Emit(run, GrabState::kRelease, "at_place_position", "opening the gripper");
  const GripperCloseResult open = executor_.MoveGripper(
      ArmPart(run.joints_rad), run.gripper_open_rad,
      MovingSpeedUnits(model_.joints[kGripper].max_velocity_rad_per_s), false, progress);
  if (open.execution.code != ExecutionCode::kFinished) return Interrupted(run, open.execution);
  run.joints_rad = open.execution.last_feedback.joints_rad;

  Emit(run, GrabState::kNeutral, "released", "returning to the neutral pose");
  // Back out the way the jaws came in, then to neutral around the placed cylinder: a direct
  // path to neutral swept the open jaws sideways through it and knocked it over (the twin).
  Scene placed;
  CylinderObstacle c;
  c.name = "target";
  c.x_m = place->x();
  c.y_m = place->y();
  c.z_min_m = model_.collision.configured ? model_.collision.ground_z_m : -0.2;
  c.z_max_m = options_.target_top_z_m;
  c.radius_m = run.target_radius_m;
  placed.cylinders.push_back(c);
  bool backed_out = false;
  {
    PlanRequest req;
    req.start_rad = ArmPart(run.joints_rad);
    req.jaw_opening_m = run.jaw_opening_m;
    req.goal = PlanGoal::LevelGrasp(place->head<2>(), options_.approach_distance_m);
    // The jaws stand around it, within the place error: the back-out's copy is thinner so that
    // the start (fingers beside the cylinder) is not already a collision in the model.
    req.scene = placed;
    req.scene.cylinders[0].radius_m = std::max(0.002, c.radius_m - options_.jaw_clearance_m / 2);
    req.grasp_cylinder_index = 0;
    req.time_budget_s = options_.plan_time_budget_s;
    req.velocity_scaling = options_.velocity_scaling;
    req.acceleration_scaling = options_.acceleration_scaling;
    req.control_period_s = options_.executor.control_period_s;
    const PlanResult back = planner_->Plan(req);
    if (back.code == PlanCode::kSuccess) {
      exec = executor_.Execute(back.trajectory, run.gripper_open_rad, progress);
      if (exec.code != ExecutionCode::kFinished) return Interrupted(run, exec);
      run.joints_rad = exec.last_feedback.joints_rad;
      backed_out = true;
    } else if (log_) {
      log_(std::string("grab: no retreat plan from the place pose (") + PlanCodeName(back.code) +
           ": " + back.message + "); straight to neutral");
    }
  }
  GrabResult failed;
  // Without the back-out (the jaws still touch the cylinder in the planner's model, so every
  // plan from here starts in collision) the direct way is all there is.
  if (!GoNeutral(run, &failed, backed_out ? &placed : nullptr)) return failed;
  run.result.outcome = GrabOutcome::kSucceeded;
  run.result.message = StrFormat("grabbed and placed after %d grip attempt(s), %d re-plan(s)",
                                 run.result.grip_attempts, run.result.replans);
  Emit(run, GrabState::kNeutral, "at_neutral", run.result.message, true, GrabOutcome::kSucceeded);
  return run.result;
}

}  // namespace armplan::grab
