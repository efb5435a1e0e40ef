// The controller's moves: MoveToJoints, MoveToPoint, ExecuteTrajectory. Each claims the arm like
// a grab, reads where it is, builds the scene (the request's plus the live scan's cylinders),
// makes its trajectory, re-checks it whoever made it (motion/trajectory_checks.h) at the jaw
// opening before and after, and only then runs it through the executor.
#include <algorithm>
#include <cmath>

#include "common/str_format.h"
#include "planner/kinematics/ik_refinement.h"
#include "server/grab/grab_controller.h"
#include "server/grab/internal/grab_run.h"

namespace armplan::grab {
namespace {

Status CheckStatus(const motion::TrajectoryCheck& c) {
  const std::string why = std::string("trajectory refused (") +
                          motion::TrajectoryCheckCodeName(c.code) +
                          "), nothing moved: " + c.message;
  switch (c.code) {
    case motion::TrajectoryCheckCode::kOk:
      return OkStatus();
    case motion::TrajectoryCheckCode::kMalformed:
      return InvalidArgumentError(why);
    case motion::TrajectoryCheckCode::kJointLimit:
    case motion::TrajectoryCheckCode::kVelocityLimit:
    case motion::TrajectoryCheckCode::kAccelerationLimit:
      return OutOfRangeError(why);
    case motion::TrajectoryCheckCode::kStartMismatch:
    case motion::TrajectoryCheckCode::kCollision:
      return FailedPreconditionError(why);
  }
  return InternalError(why);
}

Status PlanStatus(const motion::PlanResult& plan) {
  const std::string why = std::string("no motion (") + motion::PlanCodeName(plan.code) +
                          "), nothing moved: " + plan.message;
  switch (plan.code) {
    case motion::PlanCode::kSuccess:
      return OkStatus();
    case motion::PlanCode::kStartStateInCollision:
    case motion::PlanCode::kGoalInCollision:
      return FailedPreconditionError(why);
    case motion::PlanCode::kNoIkSolution:
    case motion::PlanCode::kInvalidGoal:
      return OutOfRangeError(why);
    case motion::PlanCode::kPlanningFailed:
    case motion::PlanCode::kTimedOut:
      return Status(StatusCode::kAborted, why);
    case motion::PlanCode::kInvalidRequest:
      return InvalidArgumentError(why);
  }
  return InternalError(why);
}

// The trajectory's position at time t_s (linear between points, held after the end).
ArmJoints PlannedAt(const motion::JointTrajectory& t, double t_s, std::size_t* cursor) {
  const std::vector<motion::TrajectoryPoint>& p = t.points;
  while (*cursor + 1 < p.size() && p[*cursor + 1].time_from_start_s <= t_s) ++*cursor;
  if (*cursor + 1 >= p.size()) return p.back().positions_rad;
  const motion::TrajectoryPoint& a = p[*cursor];
  const motion::TrajectoryPoint& b = p[*cursor + 1];
  const double f = std::clamp(
      (t_s - a.time_from_start_s) / (b.time_from_start_s - a.time_from_start_s), 0.0, 1.0);
  ArmJoints q;
  for (std::size_t i = 0; i < kNumArmJoints; ++i) {
    q[i] = a.positions_rad[i] + f * (b.positions_rad[i] - a.positions_rad[i]);
  }
  return q;
}

}  // namespace

const char* MoveOutcomeName(MoveOutcome outcome) {
  switch (outcome) {
    case MoveOutcome::kSucceeded:
      return "SUCCEEDED";
    case MoveOutcome::kStopped:
      return "STOPPED";
    case MoveOutcome::kFaulted:
      return "FAULTED";
  }
  return "UNKNOWN";
}

const char* MovePhaseName(MovePhase phase) {
  switch (phase) {
    case MovePhase::kAccepted:
      return "ACCEPTED";
    case MovePhase::kMoving:
      return "MOVING";
    case MovePhase::kDone:
      return "DONE";
  }
  return "UNKNOWN";
}

StatusOr<collision::Scene> GrabController::SceneWithLiveObstacles(const collision::Scene& request,
                                                                  const JointVector& q_rad) {
  collision::Scene scene = request;
  if (scans_ == nullptr) return scene;
  StatusOr<perception::LaserScan> scan = scans_->NextScan();
  if (!scan.ok()) {
    return UnavailableError("LIDAR scan failed, the scene cannot be checked: " +
                            scan.status().message());
  }
  StatusOr<perception::Detection> d = detector_.DetectFit(*scan);
  if (!d.ok()) return d.status();
  DropArmSegments(q_rad, &*d);
  int n = 0;
  for (const perception::Target& t : d->targets) {
    if (t.shape != perception::TargetShape::kCircle) continue;
    scene.cylinders.push_back(
        TargetObstacle(StrFormat("scan cylinder %d", n++), t.center_arm_m, t.radius_m));
  }
  return scene;
}

StatusOr<MovePlan> GrabController::PlanJointMove(const JointVector& measured_rad,
                                                 const ArmJoints& goal_rad, double jaw_opening_m,
                                                 const collision::Scene& scene) {
  motion::PlanRequest req = PlanFrom(measured_rad, jaw_opening_m);
  req.goal = motion::PlanGoal::Joints(goal_rad);
  req.scene = scene;
  const motion::PlanResult plan = Plan(req);
  RETURN_IF_ERROR(PlanStatus(plan));
  MovePlan out;
  out.trajectory = plan.trajectory;
  out.jaw_opening_m = jaw_opening_m;
  out.gripper_rad = model_.GripperAngleFromJawOpening(jaw_opening_m);
  out.how = plan.stats.direct_connection ? "straight joint-space line" : "planned around the scene";
  return out;
}

MoveResult GrabController::FinishMove(const ExecutionResult& exec) {
  MoveResult r;
  r.cycles = exec.cycles;
  if (exec.code == ExecutionCode::kFinished) return r;
  std::lock_guard<std::mutex> lock(mutex_);
  homed_ = false;
  if (exec.code == ExecutionCode::kStopped) {
    r.outcome = MoveOutcome::kStopped;
    r.message = exec.message;
    return r;
  }
  r.outcome = MoveOutcome::kFaulted;
  r.message = std::string(ExecutionCodeName(exec.code)) + ": " + exec.message;
  // FAULT from anywhere (as in a grab): health turns NOT_SERVING until Home.
  snapshot_.state = GrabState::kFault;
  snapshot_.fault_reason = "move: " + r.message;
  return r;
}

StatusOr<MoveResult> GrabController::RunMove(const collision::Scene& request_scene,
                                             const MovePrepare& prepare, const MoveSink& sink) {
  std::string why;
  if (!TryBegin(&why, /*need_homed=*/true)) return FailedPreconditionError(why);
  MotionGuard guard{this};
  StatusOr<dynamixel::ArmFeedback> fb = ReadNow();
  if (!fb.ok()) return UnavailableError("servos: " + fb.status().message());
  const JointVector measured = fb->joints_rad;
  const JointSpec& gripper = model_.joints[kGripperJoint];
  const double jaw_now_m = model_.JawOpeningFromGripperAngle(
      std::clamp(measured[kGripperJoint], gripper.min_rad, gripper.max_rad));
  ASSIGN_OR_RETURN(const collision::Scene scene, SceneWithLiveObstacles(request_scene, measured));
  ASSIGN_OR_RETURN(const MovePlan plan, prepare(measured, scene));

  const auto jaw_range = model_.JawOpeningRange();
  if (!(plan.jaw_opening_m >= jaw_range[0] && plan.jaw_opening_m <= jaw_range[1])) {
    return InvalidArgumentError(StrFormat("jaw_opening_m: expected [%.4f, %.4f] m, got %g",
                                          jaw_range[0], jaw_range[1], plan.jaw_opening_m));
  }
  // Whoever made the trajectory, it is checked here against this scene, at both jaw openings
  // (the jaws move during the motion).
  StatusOr<collision::CollisionWorld> world = collision::CollisionWorld::Create(model_);
  if (!world.ok())
    return FailedPreconditionError("moves need a collision model: " + world.status().message());
  for (double jaw_m : {jaw_now_m, plan.jaw_opening_m}) {
    if (Status s = world->SetScene(scene, jaw_m); !s.ok()) {
      return InvalidArgumentError("scene: " + s.message());
    }
    RETURN_IF_ERROR(CheckStatus(motion::CheckTrajectory(model_, &*world, ArmPart(measured),
                                                        plan.trajectory, options_.move.check)));
  }
  if (!(plan.gripper_rad >= gripper.min_rad && plan.gripper_rad <= gripper.max_rad)) {
    return OutOfRangeError(StrFormat("gripper: expected a goal in [%.4f, %.4f] rad, got %.4f",
                                     gripper.min_rad, gripper.max_rad, plan.gripper_rad));
  }

  const kinematics::ArmKinematics& kin = kinematics_;
  auto event = [&](MovePhase phase, const JointVector& q) {
    MoveEvent e;
    e.phase = phase;
    e.joints_rad = q;
    e.time_s = clock_.NowS();
    e.duration_s = plan.trajectory.duration_s;
    const double g_rad = std::clamp(q[kGripperJoint], gripper.min_rad, gripper.max_rad);
    e.gripper_center_m = kin.GripperCenter(ArmPart(q), model_.GripperReachFromGripperAngle(g_rad));
    e.jaw_opening_m = model_.JawOpeningFromGripperAngle(g_rad);
    return e;
  };
  MoveEvent accepted = event(MovePhase::kAccepted, measured);
  accepted.message = plan.how;
  accepted.trajectory = &plan.trajectory;
  if (sink) sink(accepted);

  const double t0_s = clock_.NowS();
  std::size_t cursor = 0;
  auto on_cycle = [&](const dynamixel::ArmFeedback& f) {
    Observe(f);
    if (!sink) return;
    const double t_s = clock_.NowS() - t0_s;
    MoveEvent e = event(MovePhase::kMoving, f.joints_rad);
    const double d_s = plan.trajectory.duration_s;
    e.fraction_done = d_s > 0 ? std::clamp(t_s / d_s, 0.0, 1.0) : 1.0;
    const ArmJoints planned = PlannedAt(plan.trajectory, t_s, &cursor);
    for (std::size_t i = 0; i < kNumArmJoints; ++i) {
      e.tracking_error_rad = std::max(e.tracking_error_rad, std::abs(f.joints_rad[i] - planned[i]));
    }
    sink(e);
  };
  ExecutionResult exec = executor_.Execute(plan.trajectory, plan.gripper_rad, on_cycle);
  // The jaws may still be on their way when the arm has settled: wait for them too.
  if (exec.code == ExecutionCode::kFinished &&
      std::abs(exec.last_feedback.joints_rad[kGripperJoint] - plan.gripper_rad) >
          options_.executor.gripper_closed_tolerance_rad) {
    const GripperCloseResult g = executor_.MoveGripper(
        plan.trajectory.points.back().positions_rad, plan.gripper_rad,
        motion::MovingSpeedUnits(gripper.max_velocity_rad_per_s), /*stop_on_load=*/false, on_cycle);
    exec.code = g.execution.code;
    exec.message = g.execution.message;
    exec.cycles += g.execution.cycles;
    if (g.execution.has_feedback) exec.last_feedback = g.execution.last_feedback;
  }
  const JointVector hold = exec.has_feedback ? exec.last_feedback.joints_rad : measured;
  if (exec.code != ExecutionCode::kFinished && exec.code != ExecutionCode::kStopped) {
    (void)executor_.HoldAt(hold);  // a limp arm drops what it holds
  }
  MoveResult result = FinishMove(exec);
  MoveEvent done = event(MovePhase::kDone, hold);
  done.fraction_done = result.outcome == MoveOutcome::kSucceeded ? 1.0 : 0.0;
  if (result.outcome != MoveOutcome::kSucceeded && plan.trajectory.duration_s > 0) {
    done.fraction_done = std::clamp((clock_.NowS() - t0_s) / plan.trajectory.duration_s, 0.0, 1.0);
  }
  done.final = true;
  done.outcome = result.outcome;
  done.message = result.outcome == MoveOutcome::kSucceeded ? "at the goal" : result.message;
  log_(std::string("move ") + MoveOutcomeName(result.outcome) + ": " + done.message);
  if (sink) sink(done);
  return result;
}

StatusOr<MoveResult> GrabController::MoveToJoints(const MoveToJointsRequest& request,
                                                  const MoveSink& sink) {
  return RunMove(
      request.scene,
      [&](const JointVector& measured, const collision::Scene& scene) -> StatusOr<MovePlan> {
        const JointSpec& g = model_.joints[kGripperJoint];
        const double jaw_m = request.jaw_opening_m.value_or(model_.JawOpeningFromGripperAngle(
            std::clamp(measured[kGripperJoint], g.min_rad, g.max_rad)));
        return PlanJointMove(measured, request.joints_rad, jaw_m, scene);
      },
      sink);
}

StatusOr<MoveResult> GrabController::MoveToPoint(const MoveToPointRequest& request,
                                                 const MoveSink& sink) {
  if (!request.target_m.allFinite()) {
    return InvalidArgumentError("target: expected finite coordinates, got NaN or infinity");
  }
  return RunMove(
      request.scene,
      [&](const JointVector& measured, const collision::Scene& scene) -> StatusOr<MovePlan> {
        const JointSpec& g = model_.joints[kGripperJoint];
        const JointSpec& roll = model_.joints[3];
        kinematics::IkRequest ik;
        ik.target_m = request.target_m;
        ik.jaw_opening_m = request.jaw_opening_m.value_or(model_.JawOpeningFromGripperAngle(
            std::clamp(measured[kGripperJoint], g.min_rad, g.max_rad)));
        ik.wrist_roll_rad =
            request.wrist_roll_rad.value_or(std::clamp(measured[3], roll.min_rad, roll.max_rad));
        ik.max_tilt_rad = request.max_tilt_rad.value_or(options_.move.level_tilt_rad);
        ik.position_tolerance_m = options_.move.ik_position_tolerance_m;
        ik.seed_rad = ArmPart(measured);
        ik.allow_back = request.allow_back;
        ik.time_cap_s = options_.move.ik_time_cap_s;
        ik.max_evaluations = 20000;
        kinematics::IkRefiner refiner(model_);
        const kinematics::IkSolveResult r = refiner.SolveIk(ik);
        if (!r.ok()) {
          const std::string why = StrFormat("target (%.3f, %.3f, %.3f) m: ", request.target_m.x(),
                                            request.target_m.y(), request.target_m.z()) +
                                  r.Message();
          if (r.failure == kinematics::IkFailure::kInvalidInput) return InvalidArgumentError(why);
          if (r.failure == kinematics::IkFailure::kTimeout) {
            return Status(StatusCode::kAborted, "IK timed out, nothing moved: " + why);
          }
          return OutOfRangeError(why + "; nothing moved");
        }
        ASSIGN_OR_RETURN(MovePlan plan,
                         PlanJointMove(measured, r.joints_rad, ik.jaw_opening_m, scene));
        plan.how = StrFormat("IK %s, tilt %.4f rad, %.2g m off; ", kinematics::IkPathName(r.path),
                             r.tilt_rad, r.position_error_m) +
                   plan.how;
        return plan;
      },
      sink);
}

StatusOr<MoveResult> GrabController::ExecuteTrajectory(const ExecuteTrajectoryRequest& request,
                                                       const MoveSink& sink) {
  return RunMove(
      request.scene,
      [&](const JointVector& measured, const collision::Scene&) -> StatusOr<MovePlan> {
        const JointSpec& g = model_.joints[kGripperJoint];
        MovePlan plan;
        plan.trajectory = request.trajectory;
        plan.jaw_opening_m = request.jaw_opening_m.value_or(model_.JawOpeningFromGripperAngle(
            std::clamp(measured[kGripperJoint], g.min_rad, g.max_rad)));
        plan.gripper_rad = model_.GripperAngleFromJawOpening(plan.jaw_opening_m);
        plan.how = StrFormat("the client's trajectory, %zu points over %.3f s",
                             request.trajectory.points.size(), request.trajectory.duration_s);
        return plan;
      },
      sink);
}

}  // namespace armplan::grab
