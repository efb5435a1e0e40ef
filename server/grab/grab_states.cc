// The grab's states, one method each: what the stage does and which state comes next, with the
// named condition (docs/GRAB.md). GrabController::Grab runs them in a loop.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "common/str_format.h"
#include "planner/motion/time_parameterization.h"
#include "planner/motion/trajectory_checks.h"
#include "server/grab/cycle_floor.h"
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

// A placement verdict as the grab's outcome (*outcome) and the condition of its event.
const char* PlacementOutcome(PlacementKind kind, GrabOutcome* outcome) {
  switch (kind) {
    case PlacementKind::kOffTarget:
      *outcome = GrabOutcome::kPlacedOffTarget;
      return "placed_off_target";
    case PlacementKind::kDropped:
      *outcome = GrabOutcome::kDropped;
      return "placed_object_missing";
    case PlacementKind::kPlaced:
      break;
  }
  *outcome = GrabOutcome::kSucceeded;
  return "placed_upright";
}

// The squared Mahalanobis distance of a move d under covariance c; +inf when c is singular (no
// uncertainty known: every move counts).
double MoveChi2(const Eigen::Vector2d& d, const Eigen::Matrix2d& c) {
  if (!(c.determinant() > 1e-18)) return std::numeric_limits<double>::infinity();
  return d.dot(c.ldlt().solve(d));
}

// The largest gripper tilt along a trajectory [rad].
double MaxTilt(const motion::JointTrajectory& t) {
  double tilt = 0;
  for (const motion::TrajectoryPoint& p : t.points) {
    tilt = std::max(tilt, std::abs(kinematics::ArmKinematics::GripperTilt(
                              {p.positions_rad[0], p.positions_rad[1], p.positions_rad[2],
                               p.positions_rad[3]})));
  }
  return tilt;
}

double L1Distance(const ArmJoints& a, const ArmJoints& b) {
  double d = 0;
  for (std::size_t j = 0; j < kNumArmJoints; ++j) d += std::abs(a[j] - b[j]);
  return d;
}

// The IK solution nearest q (L1 over the joints); none when there is none.
std::optional<kinematics::IkSolution> Nearest(const kinematics::IkResult& ik, const ArmJoints& q) {
  const kinematics::IkSolution* best = nullptr;
  for (const kinematics::IkSolution& s : ik.solutions()) {
    if (!best || L1Distance(s.joints_rad, q) < L1Distance(best->joints_rad, q)) best = &s;
  }
  if (best == nullptr) return std::nullopt;
  return *best;
}

// The trajectory, every segment, against the scene (no finger allowed into anything).
motion::TrajectoryCheck CheckClear(const ArmModel& model, const collision::Scene& scene,
                                   double jaw_opening_m, const motion::JointTrajectory& t) {
  if (t.points.empty()) return {};
  StatusOr<collision::CollisionWorld> world = collision::CollisionWorld::Create(model);
  if (!world.ok() || !world->SetScene(scene, jaw_opening_m).ok()) return {};
  return motion::CheckTrajectory(model, &*world, t.points.front().positions_rad, t);
}

}  // namespace

motion::PlanResult GrabController::PlanClear(motion::PlanRequest req) const {
  if (!req.seed) req.seed = motion::PlanSeed(req);
  motion::PlanResult r;
  std::string touched;
  for (int attempt = 0; attempt < 3; ++attempt, ++*req.seed) {
    r = planner_->Plan(req);
    if (r.code != motion::PlanCode::kSuccess) return r;
    const motion::TrajectoryCheck c =
        CheckClear(model_, req.scene, req.jaw_opening_m, r.trajectory);
    if (c.ok()) return r;
    touched = c.message;
  }
  r.code = motion::PlanCode::kPlanningFailed;
  r.message =
      "each of 3 paths found, as timed, touches the scene between the states the planner "
      "checked; the last: " +
      touched;
  return r;
}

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
  // Planned at the present estimate; a target whose tracked velocity is significant is then
  // planned again at where it will be when the jaws arrive (the lead: this plan's transfer and
  // approach timed, target_lead.h); once, the look at the pre-grasp re-plans what is left.
  motion::PlanRequest transfer;
  motion::PlanResult to_pre;
  double padding_m = 0, approach_padding_m = 0;
  run.lead_note.clear();
  // The first pass's, kept while the led aim is planned: a led aim with no plan is not led.
  struct Unled {
    Eigen::Vector2d target_xy_m;
    motion::PlanRequest transfer;
    motion::PlanResult to_pre, plan;
    double padding_m, approach_padding_m;
  };
  std::optional<Unled> unled;
  run.observed_xy_m = run.target_xy_m;  // a look's (the plan's first pass is at it)
  run.observed_covariance_m2 = run.target_noise_covariance_m2;
  run.observed_s = clock_.NowS();
  const auto RestoreUnled = [&](const Unled& u) {
    run.target_xy_m = u.target_xy_m;
    transfer = u.transfer;
    to_pre = u.to_pre;
    run.plan = u.plan;
    padding_m = u.padding_m;
    approach_padding_m = u.approach_padding_m;
    run.lead_note.clear();
  };
  for (int pass = 0; pass < 2; ++pass) {
    // Until the jaws are around it the target is an obstacle: its cylinder padded by its centre's
    // uncertainty. The transfer to the pre-grasp keeps clear of that (nothing may touch it) ...
    padding_m = TargetPadding(run);
    transfer = PlanFrom(run.joints_rad, run.jaw_opening_m);
    transfer.goal = GraspGoal(run.target_xy_m, options_.approach_distance_m);
    int padded_index = -1;
    transfer.scene = BuildScene(run, &padded_index, padding_m);
    to_pre = PlanClear(transfer);
    if (to_pre.code == motion::PlanCode::kStartStateInCollision && padding_m > 0) {
      // Back at a pre-grasp after a miss or a re-plan, a target that came nearer may put the
      // padding around the arm: the bare cylinder then, the arm already stands clear of it.
      if (log_) log_("the start touches the padded target; planning around its bare cylinder");
      transfer.scene = BuildScene(run, &padded_index, 0.0);
      to_pre = PlanClear(transfer);
    }
    // At the inner end of the reach every pre-grasp that far short folds the upper arm onto the
    // LIDAR housing: a shorter approach, as long as the checker finds the open fingers clear of
    // the padded target there.
    // (A nearer pre-grasp that is free may still be out of the search's reach in its pocket
    // beside the housing, TIMED_OUT: the next nearer one then too.)
    const std::string full_why = to_pre.message;
    const bool folded = to_pre.code == motion::PlanCode::kGoalInCollision;
    if (folded) {
      // Such a pre-grasp stands with the open fingers beside the target: judged by the
      // uncertainty across the ray, not by its largest axis (the range bias, along it).
      PadTargetAlongTheRay(run, padded_index, &transfer.scene);
    }
    for (double d_m = options_.approach_distance_m - 0.01;
         folded && to_pre.code != motion::PlanCode::kSuccess &&
         d_m >= options_.min_approach_distance_m - 1e-9;
         d_m -= 0.01) {
      transfer.goal.approach_distance_m = d_m;
      to_pre = PlanClear(transfer);
      if (to_pre.code == motion::PlanCode::kSuccess && log_) {
        log_(StrFormat("approach shortened to %.0f mm (%.0f mm short: %s)", 1000 * d_m,
                       1000 * options_.approach_distance_m, full_why.c_str()));
      } else if (to_pre.code != motion::PlanCode::kSuccess) {
        to_pre.message = full_why + StrFormat("; and %.0f mm short: ", 1000 * d_m) + to_pre.message;
      }
    }
    if (to_pre.code != motion::PlanCode::kSuccess && unled) {  // the led aim: no plan there
      if (log_) log_("lead: no transfer to the led aim (" + to_pre.message + "); not led");
      RestoreUnled(*unled);
      break;
    }
    if (to_pre.code != motion::PlanCode::kSuccess) {
      const std::string why = std::string(motion::PlanCodeName(to_pre.code)) + ": " +
                              to_pre.message +
                              StrFormat(" (target padded by %.1f mm)", 1000 * padding_m);
      return AbortToNeutral(run, "no_plan_to_target", why, GrabOutcome::kAborted,
                            "no plan to the target: " + why);
    }
    // ... and from the pre-grasp the straight, level (or within the tilt tolerance), radial
    // approach, where only the fingers may enter the target's padded cylinder (padded as far as
    // the palm's front leaves room: MaxLevelGraspRadius), then the lift and the retreat holding it.
    motion::PlanRequest req = PlanFrom(run.joints_rad, run.jaw_opening_m);
    req.start_rad = to_pre.trajectory.points.back().positions_rad;
    int grasp_index = -1;
    req.goal = transfer.goal;
    approach_padding_m = std::clamp(
        MaxLevelGraspRadius(model_, options_.jaw_clearance_m) - run.target_radius_m, 0.0,
        padding_m);
    req.scene = BuildScene(run, &grasp_index, approach_padding_m);
    req.grasp_cylinder_index = grasp_index;
    req.append_approach = true;
    req.append_lift_retreat = true;
    req.held_object = collision::AttachedCylinder{run.target_radius_m, options_.held_object_height_m,
                                                  options_.held_object_padding_m};
    req.lift_height_m = options_.lift_height_m;
    run.plan = Plan(req);
    run.centring_moved = false;
    if (run.plan.code != motion::PlanCode::kSuccess && unled) {
      if (log_) log_("lead: no approach to the led aim (" + run.plan.message + "); not led");
      RestoreUnled(*unled);
      break;
    }
    if (pass > 0 || !options_.lead || !run.lead_velocity_m_per_s ||
        run.plan.code != motion::PlanCode::kSuccess) {
      break;
    }
    const double arrive_in_s = to_pre.trajectory.duration_s + run.plan.trajectory.duration_s +
                               options_.lead_look_s + ApproachToGripS(run);
    const Lead lead = LeadTarget(run.target_xy_m, *run.lead_velocity_m_per_s, clock_.NowS(),
                                 clock_.NowS(), arrive_in_s, options_.lead_limits);
    if (lead.lead_m.norm() < 0.5 * options_.replan_threshold_m) break;
    run.lead_note = StrFormat("; led by (%+.1f, %+.1f) mm: %.1f mm/s over %.2f s to the grip%s",
                              1000 * lead.lead_m.x(), 1000 * lead.lead_m.y(),
                              1000 * run.lead_velocity_m_per_s->norm(), lead.horizon_s,
                              lead.clipped ? " (clipped)" : "");
    if (log_) log_("lead" + run.lead_note);
    unled = Unled{run.target_xy_m, transfer, to_pre, run.plan, padding_m, approach_padding_m};
    run.target_xy_m = lead.aim_m;
  }
  if (run.plan.code != motion::PlanCode::kSuccess) {
    const std::string why =
        std::string(motion::PlanCodeName(run.plan.code)) + ": " + run.plan.message +
        StrFormat(" (target padded by %.1f mm along the approach)", 1000 * approach_padding_m);
    return AbortToNeutral(run, "no_plan_to_target", why, GrabOutcome::kAborted,
                          "no plan to the target: " + why);
  }
  // The planner may have grasped otherwise than GraspIk (the refinement when every level pair
  // collides): the grasp's height is the plan's.
  if (!run.plan.approach_path_rad.empty()) {
    run.grasp_z_m = kinematics_
                        .GripperCenter(run.plan.approach_path_rad.back(),
                                       model_.GripperReachFromJawOpening(run.jaw_opening_m))
                        .z();
  }
  // The approach plan starts at the transfer's pre-grasp; when it chose another branch's
  // pre-grasp, the way there must keep clear of the padded target too.
  const motion::JointTrajectory& hop = run.plan.trajectory;
  if (hop.duration_s > 0) {
    const motion::TrajectoryCheck c = CheckClear(model_, transfer.scene, run.jaw_opening_m, hop);
    if (!c.ok()) {
      return AbortToNeutral(run, "no_plan_to_target", c.message, GrabOutcome::kAborted,
                            "no plan to the target: the pre-grasp's branch change touches the "
                            "padded target: " +
                                c.message);
    }
  }
  if (Ending end = Move(run, to_pre.trajectory, run.gripper_open_rad)) return *end;
  if (hop.duration_s > 0) {
    if (Ending end = Move(run, hop, run.gripper_open_rad)) return *end;
  }
  const Eigen::Vector2d planned_xy = run.target_xy_m;
  const Eigen::Matrix2d planned_covariance_m2 = run.target_noise_covariance_m2;
  const double planned_sigma_m = run.target_sigma_m;
  bool lost = false;
  if (Status s = UpdateTarget(run, &lost); !s.ok()) {
    return Fault(run, "lidar_unavailable", s.message(), run.joints_rad);
  }
  if (lost) {
    return AbortToNeutral(run, "target_lost", "the tracked cylinder is gone from the scan",
                          GrabOutcome::kAborted, "target lost");
  }
  // A target moving significantly is judged where it will be when the jaws close (the lead the
  // plan aimed at), not where it is now.
  // Its velocity: the displacement since the estimate the plan was made from, when significant.
  const TwoPointVelocity tv =
      VelocityBetween(run.observed_xy_m, run.observed_covariance_m2, run.observed_s,
                      run.target_xy_m, run.target_noise_covariance_m2, clock_.NowS());
  run.lead_velocity_m_per_s.reset();
  if (options_.lead && tv.valid && tv.chi2 > options_.replan_chi2 &&
      (run.target_xy_m - run.observed_xy_m).norm() > options_.replan_threshold_m) {
    run.lead_velocity_m_per_s = tv.velocity_m_per_s;
  }
  Eigen::Vector2d expected_xy = run.target_xy_m;
  if (run.lead_velocity_m_per_s) {
    expected_xy = LeadTarget(run.target_xy_m, *run.lead_velocity_m_per_s, clock_.NowS(),
                             clock_.NowS(), ApproachToGripS(run), options_.lead_limits)
                      .aim_m;
  }
  const Eigen::Vector2d moved = expected_xy - planned_xy;
  const double moved_m = moved.norm();
  const double moved_chi2 =
      MoveChi2(moved, planned_covariance_m2 + run.target_noise_covariance_m2);
  if (moved_m > options_.replan_threshold_m && moved_chi2 <= options_.replan_chi2) {
    // Farther than the threshold but within what the two estimates' noise explains (a scan the
    // arm half hides, say): no move; the plan's estimate, from more scans, stands.
    if (log_) {
      log_(StrFormat("target seen %.3f m from the planned estimate, not significant "
                     "(chi2 %.1f <= %.2f): no re-plan",
                     moved_m, moved_chi2, options_.replan_chi2));
    }
    run.target_xy_m = planned_xy;
    run.target_noise_covariance_m2 = planned_covariance_m2;
    run.target_sigma_m = planned_sigma_m;
  } else if (moved_m > options_.replan_threshold_m) {
    const StatusOr<GraspIkResult> ik = GraspIk(run.target_xy_m, run.jaw_opening_m);
    if (!ik.ok()) {
      return AbortToNeutral(run, "target_left_reach", ik.status().message(),
                            GrabOutcome::kAborted, "target_left_reach: " + ik.status().message());
    }
    run.grasp_z_m = ik->ik.gripper_center_m.z();
    if (run.result.replans >= options_.max_replans) {
      const std::string msg =
          StrFormat("moved %.3f m after %d re-plans", moved_m, run.result.replans);
      return AbortToNeutral(run, "target_keeps_moving", msg, GrabOutcome::kAborted,
                            "target_keeps_moving: " + msg);
    }
    ++run.result.replans;
    return {GrabState::kApproach, "target_moved",
            StrFormat("moved %.3f m (threshold %.3f m; chi2 %.1f > %.2f): re-plan %d of at most %d",
                      moved_m, options_.replan_threshold_m, moved_chi2, options_.replan_chi2,
                      run.result.replans, options_.max_replans) +
                (expected_xy != run.target_xy_m ? " (where the jaws would meet it)" : "") +
                run.lead_note};
  }
  {
    // From here until the grip holds it or the jaws back off it, the fingers are beside it.
    std::lock_guard<std::mutex> lock(mutex_);
    around_ =
        AroundTarget{run.target_xy_m, run.target_radius_m, run.gripper_open_rad, run.jaw_opening_m};
  }
  std::optional<perception::ChaseVerdict> held;
  if (Ending end = WatchedApproach(run, &held)) return *end;
  if (held) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      around_.reset();  // backed off to the pre-grasp
    }
    ++run.chase_events;
    const std::string why =
        held->reason + StrFormat("; contact correction now (%+.1f, %+.1f) mm",
                                 1000 * run.contact_correction_m.x(),
                                 1000 * run.contact_correction_m.y());
    if (run.chase_events >= options_.max_chase_events) {
      const std::string msg = StrFormat("the chase gate held %d times (at most %d): ",
                                        run.chase_events, options_.max_chase_events) +
                              why;
      return AbortToNeutral(run, "target_evades", msg, GrabOutcome::kTargetEvades,
                            "target_evades: " + msg);
    }
    run.rescan = true;
    return {GrabState::kApproach, "target_pushed",
            why + StrFormat("; backed off to the pre-grasp, re-approach (hold %d of at most %d)",
                            run.chase_events, options_.max_chase_events)};
  }
  bool backed_off = false;
  std::string centring;
  if (Ending end = CentreAtGrasp(run, &backed_off, &centring)) return *end;
  if (backed_off) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      around_.reset();
    }
    run.rescan = true;
    return {GrabState::kApproach, "off_centre",
            centring + "; backed off to the pre-grasp, re-approach"};
  }
  ++run.result.grip_attempts;
  const bool refined = run.plan.stats.grasp_ik_path == kinematics::IkPath::kRefined;
  return {GrabState::kGrip, "at_grasp_pose",
          StrFormat("closing (attempt %d of %d); grasp by IK %s, tilt %.4f rad; ",
                    run.result.grip_attempts, run.max_grip_attempts,
                    refined ? "REFINED" : "ANALYTIC (level)", run.plan.stats.grasp_tilt_rad) +
              centring};
}

namespace {

// The slow limits the planner times the approach with (PlanRequest::approach_velocity_scaling).
motion::JointLimits ApproachLimits(const ArmModel& model, const GrabOptions& o) {
  return motion::LimitsFromModel(
      model, o.velocity_scaling * motion::PlanRequest{}.approach_velocity_scaling,
      o.acceleration_scaling);
}

double MaxJointStep(const ArmJoints& a, const ArmJoints& b) {
  double m = 0;
  for (std::size_t j = 0; j < kNumArmJoints; ++j) m = std::max(m, std::abs(a[j] - b[j]));
  return m;
}

}  // namespace

double GrabController::ApproachToGripS(const Run& run) const {
  const std::vector<ArmJoints>& path = run.plan.approach_path_rad;
  const double looks_s = options_.lead_look_s * std::max(0, options_.centring_scans);
  if (scans_ == nullptr) return run.plan.approach.duration_s;  // no looks, no steps
  if (path.size() < 2 || !(options_.approach_step_m > 0)) {
    return run.plan.approach.duration_s + looks_s;
  }
  // As WatchedApproach steps it: each step timed from rest to rest, a look after each.
  const double reach_m = model_.GripperReachFromJawOpening(run.jaw_opening_m);
  const motion::JointLimits limits = ApproachLimits(model_, options_);
  double total_s = looks_s;
  std::size_t from = 0;
  for (std::size_t i = 1; i < path.size(); ++i) {
    const bool last = i + 1 == path.size();
    if (!last && (kinematics_.GripperCenter(path[i], reach_m).head<2>() -
                  kinematics_.GripperCenter(path[from], reach_m).head<2>())
                         .norm() < options_.approach_step_m) {
      continue;
    }
    const std::vector<ArmJoints> piece(path.begin() + static_cast<std::ptrdiff_t>(from),
                                       path.begin() + static_cast<std::ptrdiff_t>(i) + 1);
    StatusOr<motion::JointTrajectory> step =
        motion::TimeParameterize(piece, limits, options_.executor.control_period_s);
    total_s += step.ok() ? step->duration_s : 0.0;
    if (!last) total_s += options_.lead_look_s;
    from = i;
  }
  return total_s;
}

GrabController::Ending GrabController::WatchedApproach(
    Run& run, std::optional<perception::ChaseVerdict>* held) {
  held->reset();
  const std::vector<ArmJoints>& path = run.plan.approach_path_rad;
  if (scans_ == nullptr || run.track_id < 0 || path.size() < 2 || !(options_.approach_step_m > 0)) {
    return Move(run, run.plan.approach, run.gripper_open_rad);
  }
  const double reach_m = model_.GripperReachFromJawOpening(run.jaw_opening_m);
  const auto centre_xy = [&](const ArmJoints& q) -> Eigen::Vector2d {
    return kinematics_.GripperCenter(q, reach_m).head<2>();
  };
  const motion::JointLimits limits = ApproachLimits(model_, options_);
  const double palm_to_centre_m = reach_m - model_.geometry.gripper.palm_reach_m;
  perception::ChaseGate gate(options_.chase);
  std::size_t from = 0;
  for (std::size_t i = 1; i < path.size(); ++i) {
    const bool last = i + 1 == path.size();
    if (!last && (centre_xy(path[i]) - centre_xy(path[from])).norm() < options_.approach_step_m) {
      continue;
    }
    const std::vector<ArmJoints> piece(path.begin() + static_cast<std::ptrdiff_t>(from),
                                       path.begin() + static_cast<std::ptrdiff_t>(i) + 1);
    StatusOr<motion::JointTrajectory> step =
        motion::TimeParameterize(piece, limits, options_.executor.control_period_s);
    if (!step.ok()) {
      return Fault(run, "approach_untimed", "a step of the approach: " + step.status().message(),
                   run.joints_rad);
    }
    if (Ending end = Move(run, *step, run.gripper_open_rad)) return end;
    from = i;
    if (last) break;  // at the grasp pose: the centring's looks come next
    // A look with the arm at rest (masked at the joints read back, the pose of the scan's time).
    bool lost = false;
    if (Status s = UpdateTarget(run, &lost); !s.ok()) {
      return Fault(run, "lidar_unavailable", s.message(), run.joints_rad);
    }
    const perception::Track* seen = run.tracker.Find(run.track_id);
    if (seen == nullptr || seen->misses > 0) continue;  // hidden by the arm: nothing to judge
    perception::Track track = *seen;
    track.state.head<2>() += run.contact_correction_m;
    const Eigen::Vector2d jaw = centre_xy(ArmPart(run.joints_rad));
    const Eigen::Vector2d u = jaw.norm() > 1e-9 ? Eigen::Vector2d(jaw.normalized())
                                                : Eigen::Vector2d::UnitX();
    // Nothing along the line can touch the target before the palm's front reaches its near face:
    // the jaws' centre (palm-to-centre - radius) past its centre, less what a range bias of up to
    // chase_max_bias_m may hide. Shallower, a "recession" is the scans' (the arm hiding part of
    // the arc shifts the fit away), not a push: the gate is not asked.
    const double depth_m = (jaw - track.position_m()).dot(u);
    if (depth_m < palm_to_centre_m - run.target_radius_m - options_.chase_max_bias_m) continue;
    const perception::ChaseVerdict v = gate.Evaluate(track, jaw, clock_.NowS());
    if (v.decision != perception::ChaseDecision::kHold) continue;
    // Being pushed: since the contact began the target went along with the jaws, so the jaws'
    // depth relative to its estimate now (FK against the scans) is the depth at which the
    // contact began, whatever the range bias. Short of the estimate's centre (the target stands
    // nearer than the scans say), every later estimate moves along the line by the difference
    // plus chase_backoff_margin_m: the re-approach stops short of the contact.
    const double short_m = std::min(0.0, depth_m - options_.chase_backoff_margin_m);
    run.contact_correction_m += short_m * u;
    if (log_) log_("chase gate: " + v.reason);
    *held = v;
    if (Ending end = BackToPreGrasp(run, i)) return end;
    // The corrected target stands nearer: back as far again, so that the re-approach starts
    // clear of it (no line there: the re-plan starts from the pre-grasp).
    bool moved = false;
    if (short_m < 0) return MoveAlongApproach(run, short_m, &moved);
    return std::nullopt;
  }
  return std::nullopt;
}

GrabController::Ending GrabController::BackToPreGrasp(Run& run, std::size_t reached_index) {
  const std::vector<ArmJoints>& path = run.plan.approach_path_rad;
  if (path.empty()) return Move(run, Reversed(run.plan.approach), run.gripper_open_rad);
  std::vector<ArmJoints> back{ArmPart(run.joints_rad)};
  for (std::size_t i = std::min(reached_index, path.size() - 1) + 1; i-- > 0;) {
    if (MaxJointStep(path[i], back.back()) > 1e-4) back.push_back(path[i]);
  }
  if (back.size() < 2) return std::nullopt;  // already there
  StatusOr<motion::JointTrajectory> t = motion::TimeParameterize(
      back, ApproachLimits(model_, options_), options_.executor.control_period_s);
  if (!t.ok()) {
    return Fault(run, "approach_untimed", "the way back to the pre-grasp: " + t.status().message(),
                 run.joints_rad);
  }
  return Move(run, *t, run.gripper_open_rad);
}

GrabController::Ending GrabController::MoveAlongApproach(Run& run, double along_m, bool* moved) {
  *moved = false;
  // A tilted grasp (the refinement's) has no level line to slide along.
  if (run.plan.stats.grasp_ik_path == kinematics::IkPath::kRefined) return std::nullopt;
  const ArmJoints q0 = ArmPart(run.joints_rad);
  const double reach_m = model_.GripperReachFromJawOpening(run.jaw_opening_m);
  const Eigen::Vector2d c0 = kinematics_.GripperCenter(q0, reach_m).head<2>();
  if (c0.norm() < 1e-3) return std::nullopt;
  const Eigen::Vector2d u = c0.normalized();
  const kinematics::FourVectorOptions opt{.jaw_opening_m = run.jaw_opening_m,
                                          .wrist_roll_rad = q0[3]};
  constexpr double kStepM = 0.005;
  constexpr double kMaxStepRad = 0.2;  // a larger jump between 5 mm samples is a branch flip
  const int n = std::max(1, static_cast<int>(std::ceil(std::abs(along_m) / kStepM)));
  std::vector<ArmJoints> path{q0};
  path.reserve(static_cast<std::size_t>(n) + 1);
  for (int k = 1; k <= n; ++k) {
    const kinematics::IkResult ik = kinematics_.SolveFourVector(c0 + u * (along_m * k / n), opt);
    const ArmJoints* best = nullptr;
    for (const kinematics::IkSolution& s : ik.solutions()) {
      if (!best || MaxJointStep(s.joints_rad, path.back()) < MaxJointStep(*best, path.back())) {
        best = &s.joints_rad;
      }
    }
    if (best == nullptr || MaxJointStep(*best, path.back()) > kMaxStepRad) return std::nullopt;
    path.push_back(*best);
  }
  StatusOr<motion::JointTrajectory> line = motion::TimeParameterize(
      path, ApproachLimits(model_, options_), options_.executor.control_period_s);
  if (!line.ok()) return std::nullopt;
  // As the approach is checked: only the fingers may enter the target's cylinder.
  StatusOr<collision::CollisionWorld> world = collision::CollisionWorld::Create(model_);
  if (!world.ok()) return std::nullopt;
  int grasp_index = -1;
  const collision::Scene scene = BuildScene(run, &grasp_index, 0.0);
  if (!world->SetScene(scene, run.jaw_opening_m).ok()) return std::nullopt;
  if (grasp_index >= 0) world->AllowFingerContact(grasp_index);
  const motion::TrajectoryCheck c = motion::CheckTrajectory(model_, &*world, q0, *line);
  if (!c.ok()) {
    if (log_) log_("the centring correction is blocked (" + c.message + ")");
    return std::nullopt;
  }
  if (Ending end = Move(run, *line, run.gripper_open_rad)) return end;
  *moved = true;
  return std::nullopt;
}

GrabController::Ending GrabController::CentreAtGrasp(Run& run, bool* backed_off,
                                                     std::string* note) {
  *backed_off = false;
  if (scans_ == nullptr || options_.centring_scans <= 0 || run.track_id < 0) {
    *note = "centring not checked (no LIDAR or no tracked target)";
    return std::nullopt;
  }
  // Each paddle has (opening / 2 - radius) of room beside a centred target; the tolerance keeps
  // a share of it for what the looks do not see (their noise is added as 2 sigma of their mean).
  const double room_m = std::max(0.0, 0.5 * run.jaw_opening_m - run.target_radius_m);
  const double tolerance_m = options_.centring_tolerance_fraction * room_m;
  const double reach_m = model_.GripperReachFromJawOpening(run.jaw_opening_m);
  const std::size_t grasp_index =
      run.plan.approach_path_rad.empty() ? 0 : run.plan.approach_path_rad.size() - 1;
  for (int corrections = 0;; ++corrections) {
    const Eigen::Vector2d expected_raw = run.target_xy_m - run.contact_correction_m;
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    double variance_sum_m2 = 0;
    int seen = 0;
    for (int k = 0; k < options_.centring_scans; ++k) {
      StatusOr<perception::Detection> d = Look(run);
      if (!d.ok()) return Fault(run, "lidar_unavailable", d.status().message(), run.joints_rad);
      const perception::Target* best = nullptr;
      for (const perception::Target& t : d->targets) {
        if (t.shape != perception::TargetShape::kCircle) continue;
        const double e_m = (t.center_arm_m - expected_raw).norm();
        if (e_m <= options_.target_association_m &&
            (best == nullptr || e_m < (best->center_arm_m - expected_raw).norm())) {
          best = &t;
        }
      }
      if (best == nullptr) continue;
      sum += best->center_arm_m;
      variance_sum_m2 += best->center_sigma_m * best->center_sigma_m;
      ++seen;
    }
    if (seen == 0) {
      *note = StrFormat("centring: the target unseen in %d looks at the grasp pose (the arm hides "
                        "it): closing on the approach's estimate",
                        options_.centring_scans);
      return std::nullopt;
    }
    const Eigen::Vector2d measured = sum / static_cast<double>(seen) + run.contact_correction_m;
    const double mean_sigma_m = std::sqrt(variance_sum_m2) / seen;
    const Eigen::Vector2d jaw =
        kinematics_.GripperCenter(ArmPart(run.joints_rad), reach_m).head<2>();
    const Eigen::Vector2d u =
        jaw.norm() > 1e-9 ? Eigen::Vector2d(jaw.normalized()) : Eigen::Vector2d::UnitX();
    const Eigen::Vector2d across_u(-u.y(), u.x());
    const double along_m = (measured - jaw).dot(u), across_m = (measured - jaw).dot(across_u);
    const double limit_m = tolerance_m + 2 * mean_sigma_m;
    *note = StrFormat(
        "centring: target %+.1f mm along, %+.1f mm across the jaws' centre, limit %.1f mm "
        "(tolerance %.2f x (jaw opening %.1f / 2 - radius %.1f) = %.1f mm, + 2 x the looks' "
        "sigma %.1f mm; %d of %d looks saw it; %d correction(s))",
        1000 * along_m, 1000 * across_m, 1000 * limit_m, options_.centring_tolerance_fraction,
        1000 * run.jaw_opening_m, 1000 * run.target_radius_m, 1000 * tolerance_m,
        1000 * mean_sigma_m, seen, options_.centring_scans, corrections);
    if (std::abs(along_m) <= limit_m && std::abs(across_m) <= limit_m) return std::nullopt;
    if (std::abs(across_m) <= limit_m && corrections < options_.max_centring_corrections) {
      bool moved = false;
      if (Ending end = MoveAlongApproach(run, along_m, &moved)) return end;
      if (moved) {
        run.centring_moved = true;
        if (log_) log_(*note + ": corrected along the approach line");
        continue;
      }
    }
    if (run.centring_backoffs >= 1) {
      *note += "; still off-centre after a re-approach: closing anyway";
      return std::nullopt;
    }
    ++run.centring_backoffs;
    if (Ending end = BackToPreGrasp(run, grasp_index)) return end;
    *backed_off = true;
    return std::nullopt;
  }
}

// GRIP: close until the load threshold (then LIFT), or closed on nothing: open again, back off
// along the approach line and try again from APPROACH, or give up after the last attempt.
GrabController::Transition GrabController::Grip(Run& run) {
  const double close_from_s = clock_.NowS(), close_from_rad = run.joints_rad[kGripperJoint];
  const GripperCloseResult grip = executor_.CloseGripper(ArmPart(run.joints_rad), run.progress);
  RecordStep(run, /*gripper=*/true, close_from_s, 0,
             GripperFloorS(model_, close_from_rad, grip.gripper_rad,
                           options_.executor.gripper_moving_speed_units));
  if (grip.execution.code != ExecutionCode::kFinished) return Interrupted(run, grip.execution);
  run.joints_rad = grip.execution.last_feedback.joints_rad;
  const int threshold = options_.executor.gripper_load_threshold;
  if (grip.load_reached) {
    run.grip_rad = grip.hold_rad;
    run.grip_goal_rad = run.last_goal_rad;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      held_ = HeldObject{run.target_radius_m, run.grip_rad, run.gripper_open_rad,
                         ArmPart(run.joints_rad)};
      around_.reset();
    }
    return {GrabState::kLift, "load_threshold_reached",
            StrFormat("load %d at gripper %.3f rad (threshold %d)", grip.load, grip.gripper_rad,
                      threshold)};
  }
  const std::string miss = StrFormat("gripper closed to %.3f rad with load %d, below %d",
                                     grip.gripper_rad, grip.load, threshold);
  if (Ending end = MoveGripperTo(run, run.gripper_open_rad)) return *end;
  if (Ending end = BackToPreGrasp(run, run.plan.approach_path_rad.size())) return *end;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    around_.reset();
  }
  // Closed on nothing after an approach no contact stopped: the target is not beside the
  // paddles, and not nearer (the palm would have met it first, and the chase gate seen that):
  // it stands farther than the scans say (a range bias). The next approach goes deeper.
  if (options_.miss_advance_m > 0 && run.target_xy_m.norm() > 1e-9) {
    run.contact_correction_m += options_.miss_advance_m * run.target_xy_m.normalized();
  }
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
  motion::JointTrajectory lift = run.plan.lift;
  if (run.centring_moved && !lift.points.empty() &&
      MaxJointStep(ArmPart(run.joints_rad), lift.points.front().positions_rad) > 0.01) {
    // The centring moved the jaws along the approach line: from where they are to the planned
    // lift's end (a few centimetres up and along the line, the object held). Not for the sag
    // of the grip alone (the read-back joints a few hundredths off the plan's): the planned,
    // straight-up lift then, as without the centring (a joint-space line from the sagged grasp
    // drags the object before it rises).
    StatusOr<motion::JointTrajectory> t = motion::TimeParameterize(
        {ArmPart(run.joints_rad), lift.points.back().positions_rad},
        ApproachLimits(model_, options_), options_.executor.control_period_s);
    if (!t.ok()) {
      return Fault(run, "no_lift", "the lift from the centred grasp: " + t.status().message(),
                   run.joints_rad);
    }
    lift = *std::move(t);
  }
  // Neither waits to settle: the retreat continues from the lift's end, PLACE from the retreat's.
  if (Ending end = Move(run, lift, run.grip_rad, /*settle=*/false)) return *end;
  if (Ending end = Move(run, run.plan.retreat, run.grip_rad, /*settle=*/false)) return *end;
  if (run.place_m) {
    return {GrabState::kPlace, "lifted",
            StrFormat("to the place position (%.3f, %.3f) m", run.place_m->x(), run.place_m->y())};
  }
  {
    // Before the event: a caller may answer it with Place at once.
    std::lock_guard<std::mutex> lock(mutex_);
    waiting_for_place_ = true;
    place_jaw_opening_m_ = run.jaw_opening_m;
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
  if (!run.place_joints_rad && !run.set_down_rad) {
    if (std::optional<UprightPlace> up = UprightPlacePose(run)) {
      const Eigen::Vector2d asked = run.place_m->head<2>();
      const double moved_m = (up->stand_xy_m - asked).norm();
      run.set_down_rad = up->joints_rad;
      std::string note = StrFormat(
          "the level pose at (%.3f, %.3f) m is %.1f mm below the grasp's height and would press "
          "the object into the ground: set down with the gripper centre %.1f mm above the "
          "grasp's height at (%.3f, %.3f) m, its pitch %+.3f rad from the grasp's, the object's "
          "foot %.1f mm farther out",
          asked.x(), asked.y(), 1000 * up->level_below_m, 1000 * options_.place_drop_m,
          up->xy_m.x(), up->xy_m.y(), up->pitch_change_rad,
          1000 * (up->stand_xy_m - up->xy_m).dot(asked.normalized()));
      // From the release on the object is where its foot stands.
      run.place_m = Eigen::Vector3d(up->stand_xy_m.x(), up->stand_xy_m.y(), run.place_m->z());
      if (moved_m > 5e-4) {  // the bisection's own 0.1 mm is no move
        run.asked_place_xy_m = asked;
        note += StrFormat(
            "; it stands at (%.3f, %.3f) m, %.1f mm toward the grasp's reach on its bearing "
            "(more pitch than %.3f rad would release it leaning)",
            up->stand_xy_m.x(), up->stand_xy_m.y(), 1000 * moved_m,
            PlacePitchToleranceRad(run.target_radius_m));
      }
      Emit(run, {GrabState::kPlace, "set_down_at_grasp_height", note});
    }
  }
  const motion::PlanRequest req = PlaceRequest(run);
  motion::PlanResult to_place = Plan(req);
  // The carried object stands in the jaws: a detour around an obstacle that tips the gripper
  // (4 DOF: shoulder and elbow set the tilt) swings it over. Then the level way around.
  const double max_tilt_rad =
      std::max(req.max_lift_tilt_rad,
               std::abs(kinematics::ArmKinematics::GripperTilt(ArmPart(run.joints_rad)))) +
      0.05;
  const double tilt_rad = MaxTilt(to_place.trajectory);
  if (to_place.code != motion::PlanCode::kSuccess || tilt_rad > max_tilt_rad) {
    const std::string why =
        to_place.code != motion::PlanCode::kSuccess
            ? std::string(motion::PlanCodeName(to_place.code)) + ": " + to_place.message
            : StrFormat("the planned path tilts the carried object by %.2f rad, expected at "
                        "most %.2f rad",
                        tilt_rad, max_tilt_rad);
    StatusOr<motion::JointTrajectory> level = LevelTransfer(run, req);
    if (!level.ok()) {
      return Fault(run, "no_plan_to_place", why + "; no level path: " + level.status().message(),
                   run.joints_rad);
    }
    if (log_) log_("to the place: " + why + "; the level way around instead");
    to_place.trajectory = *std::move(level);
  } else if (!run.place_joints_rad) {
    // The grab's own place (not Home's put-down, which starts over the place point): carried
    // at the lift's height, then set down.
    const std::vector<motion::JointTrajectory> legs =
        SetDown(req, to_place.trajectory.points.back().positions_rad, max_tilt_rad);
    if (legs.size() == 2) {
      // The transfer needs no settling: the descent continues from its end and settles.
      if (Ending end = Move(run, legs[0], run.grip_rad, /*settle=*/false)) return *end;
      if (Ending end = Move(run, legs[1], run.grip_rad)) return *end;
      return {GrabState::kRelease, "at_place_position", "opening the gripper"};
    }
    if (log_) log_("to the place: no set-down from above it; straight to the place pose");
  }
  if (Ending end = Move(run, to_place.trajectory, run.grip_rad)) return *end;
  return {GrabState::kRelease, "at_place_position", "opening the gripper"};
}

// A transfer straight to the place pose descends the lift's height along its whole arc: with the
// lift at 2 cm the held tube's bottom met the ground half-way round and slid on it for the last
// ~0.5 rad of base yaw (the twin's truth, issue 16's clutter pytest), which held the base 0.033 rad
// short of its goal (inside settle_tolerance_rad), tilted the tube in the jaws and left it
// 10 mm across the ray from the place point.
std::vector<motion::JointTrajectory> GrabController::SetDown(const motion::PlanRequest& req,
                                                             const ArmJoints& q_place,
                                                             double max_tilt_rad) const {
  if (options_.lift_height_m <= 0) return {};
  const double reach_m = model_.GripperReachFromJawOpening(req.jaw_opening_m);
  const Eigen::Vector3d place_m = kinematics_.GripperCenter(q_place, reach_m);
  // Only where the straight transfer would come down by more than half the lift, i.e. onto the
  // ground it was lifted off: a place pose as high as the start (a level pose at another reach
  // stands higher) is reached in the air, and a set-down there swings the tube with the
  // gripper's pitch just before the release (the twin: ScanObstaclesTwinTest's hidden
  // cylinder, placed from 35 mm up, tipped).
  if (place_m.z() >
      kinematics_.GripperCenter(req.start_rad, reach_m).z() - 0.5 * options_.lift_height_m) {
    return {};
  }
  const Eigen::Vector3d above = place_m + Eigen::Vector3d(0, 0, options_.lift_height_m);
  // Position-only IK (the lift's own: a 4-DOF arm cannot rise level), the nearest solution.
  const std::optional<kinematics::IkSolution> best =
      Nearest(kinematics_.SolveThreeVector(
                  above, {.jaw_opening_m = req.jaw_opening_m, .wrist_roll_rad = q_place[3]}),
              q_place);
  if (!best || std::abs(kinematics::ArmKinematics::GripperTilt(best->joints_rad)) > max_tilt_rad)
    return {};
  motion::PlanRequest transfer = req;
  transfer.goal = motion::PlanGoal::Joints(best->joints_rad);
  motion::PlanResult over = Plan(transfer);
  if (over.code != motion::PlanCode::kSuccess || MaxTilt(over.trajectory) > max_tilt_rad)
    return {};
  motion::PlanRequest down = req;
  down.start_rad = best->joints_rad;
  down.goal = motion::PlanGoal::Joints(q_place);
  down.velocity_scaling = req.velocity_scaling * options_.approach_velocity_scaling;
  motion::PlanResult descent = Plan(down);
  if (descent.code != motion::PlanCode::kSuccess) return {};
  std::vector<motion::JointTrajectory> legs;
  legs.reserve(2);
  legs.push_back(std::move(over.trajectory));
  legs.push_back(std::move(descent.trajectory));
  return legs;
}

double GrabController::HoldJawOpening(const Run& run) const {
  const JointSpec& gripper = model_.joints[kGripperJoint];
  return model_.JawOpeningFromGripperAngle(
      std::clamp(run.grip_rad, gripper.min_rad, gripper.max_rad));
}

double GrabController::PlacePitchToleranceRad(double radius_m) const {
  return std::max(
      options_.place_pitch_tolerance_rad,
      options_.place_tip_fraction * std::atan2(2 * radius_m, options_.place_object_height_m));
}

std::optional<GrabController::UprightPlace> GrabController::UprightPlacePose(const Run& run) const {
  if (!run.grip_goal_rad || !run.place_m) return std::nullopt;
  const double jaw_opening_m = HoldJawOpening(run);
  const ArmJoints& q_grip = *run.grip_goal_rad;
  const double reach_m = model_.GripperReachFromJawOpening(jaw_opening_m);
  const Eigen::Vector3d grasp_m = kinematics_.GripperCenter(q_grip, reach_m);
  const double grip_pitch_rad = kinematics::ArmKinematics::GripperTilt(q_grip);
  const Eigen::Vector2d asked = run.place_m->head<2>();
  const double r_asked = asked.norm();
  if (!(r_asked > 1e-6)) return std::nullopt;
  // A level pose at the place as high as the grasp or higher releases the object in the air (it
  // drops and stands: docs/GRAB.md); none at all is the planner's to refuse or refine.
  const std::optional<kinematics::IkSolution> level =
      Nearest(kinematics_.SolveFourVector(
                  asked, {.jaw_opening_m = jaw_opening_m, .wrist_roll_rad = q_grip[3]}),
              q_grip);
  if (!level) return std::nullopt;
  const double level_z_m = kinematics_.GripperCenter(level->joints_rad, reach_m).z();
  if (level_z_m >= grasp_m.z()) return std::nullopt;
  // With no wrist pitch the gripper centre's reach and height fix the pitch: the pose at the
  // release height at reach r, if its pitch is within the tolerance of the grip's. The object
  // turns with the jaws about the grip: its foot, the grasp's height below the gripper centre,
  // stands that height x sin(the pitch change) farther out (nose up) than the gripper centre,
  // and there it rights itself when the jaws open (the twin: released leaning 0.05-0.07 rad,
  // wide tubes stood 20-26 mm past a gripper centre set at the place asked for).
  const double z_m = grasp_m.z() + options_.place_drop_m;
  const double ground_z_m = GroundZM();
  const double foot_below_m = std::max(grasp_m.z() - ground_z_m, 0.0);
  const double tolerance_rad = PlacePitchToleranceRad(run.target_radius_m);
  const Eigen::Vector2d bearing = asked / r_asked;
  const auto pose_at = [&](double r_m) -> std::optional<UprightPlace> {
    const Eigen::Vector2d xy = bearing * r_m;
    const std::optional<kinematics::IkSolution> s = Nearest(
        kinematics_.SolveThreeVector({xy.x(), xy.y(), z_m},
                                     {.jaw_opening_m = jaw_opening_m, .wrist_roll_rad = q_grip[3]}),
        q_grip);
    if (!s) return std::nullopt;
    const double change_rad =
        kinematics::ArmKinematics::GripperTilt(s->joints_rad) - grip_pitch_rad;
    if (!(std::abs(change_rad) <= tolerance_rad)) return std::nullopt;
    return UprightPlace{s->joints_rad, xy, xy + bearing * foot_below_m * std::sin(change_rad),
                        change_rad, grasp_m.z() - level_z_m};
  };
  // Near the grasp's reach the pitch is near the grasp's (at it, place_drop_m higher needs a
  // little; a few millimetres nearer, where the level pose stands that much higher, none): the
  // nearest such reach in 2 mm steps; then, toward the place asked for, the farthest whose foot
  // does not pass it and whose pitch stays within the tolerance (bisected to 0.1 mm): the
  // object stands where asked if any pose within the tolerance sets it there.
  const double r_grasp = grasp_m.head<2>().norm();
  const double toward = r_asked > r_grasp ? 1.0 : -1.0;
  const auto short_of_asked = [&](const UprightPlace& p) {
    return toward * (p.stand_xy_m.dot(bearing) - r_asked) <= 0;
  };
  double good_m = r_grasp, bad_m = r_asked + toward * 0.05;  // a gripper past it: a foot short
  std::optional<UprightPlace> best;
  for (int k = 0; k <= 25 && !best; ++k) {
    for (const double side : {toward, -toward}) {
      if (k == 0 && side != toward) continue;
      good_m = r_grasp + side * 0.002 * k;
      if ((best = pose_at(good_m))) break;
    }
  }
  if (!best) return std::nullopt;
  while (std::abs(bad_m - good_m) > 1e-4) {
    const double mid_m = 0.5 * (good_m + bad_m);
    if (std::optional<UprightPlace> p = pose_at(mid_m); p && short_of_asked(*p)) {
      best = p;
      good_m = mid_m;
    } else {
      bad_m = mid_m;
    }
  }
  return best;
}

motion::PlanRequest GrabController::PlaceRequest(const Run& run) const {
  motion::PlanRequest req = PlanFrom(run.joints_rad, HoldJawOpening(run));
  req.goal = run.place_joints_rad ? motion::PlanGoal::Joints(*run.place_joints_rad)
             : run.set_down_rad   ? motion::PlanGoal::Joints(*run.set_down_rad)
                                  : GraspGoal(run.place_m->head<2>(), 0.0);
  req.scene.attached = collision::AttachedCylinder{
      run.target_radius_m, options_.held_object_height_m, options_.held_object_padding_m};
  // Around everything the scans saw but the object in the jaws (where it was picked).
  AddRunObstacles(run, {}, &req.scene);
  // The object stands at least as tall as the scan plane (the LIDAR saw it), so its centre of
  // mass is at least half that high. A grasp lower than that (the outer end of the reach) holds
  // it as an inverted pendulum on the jaws' friction, and the servos' lag in a brisk transfer
  // (the gripper pitching 0.1 rad past the plan as it starts) turns it past what they hold:
  // carried gently.
  const double ground_z_m = GroundZM();
  if (run.grasp_z_m - ground_z_m < 0.5 * (model_.lidar_mount.z_m - ground_z_m)) {
    req.acceleration_scaling *= options_.low_grasp_carry_scaling;
    req.velocity_scaling *= std::sqrt(options_.low_grasp_carry_scaling);
  }
  return req;
}

// RELEASE: open the jaws to the approach opening; then NEUTRAL.
GrabController::Transition GrabController::Release(Run& run) {
  if (Ending end = MoveGripperTo(run, run.gripper_open_rad)) return *end;
  run.released = true;
  {
    // Until the arm is back at neutral the open jaws stand at the placed object: a Stop there
    // leaves Home to back out of it first (a path straight to neutral knocked it over).
    std::lock_guard<std::mutex> lock(mutex_);
    held_.reset();
    around_ = AroundTarget{run.place_m->head<2>(), run.target_radius_m, run.gripper_open_rad,
                           run.jaw_opening_m};
  }
  return {GrabState::kNeutral, "released", "returning to the neutral pose"};
}

// NEUTRAL (the end of every grab that did not stop or fault): to the neutral pose, after a
// release backing out of the placed cylinder first and looking whether it stands at the place
// point; the final event says how it went.
GrabController::Transition GrabController::ReturnToNeutral(Run& run) {
  if (!run.released) {  // an abort or a miss: run.result has its outcome already
    // The target (padded) stays an obstacle: the jaws were never around it.
    collision::Scene scene;
    if (run.has_target) {
      int index = -1;
      scene = BuildScene(run, &index, TargetPadding(run));
    }
    if (Ending end = GoNeutral(run, run.has_target ? &scene : nullptr)) return *end;
    return {GrabState::kNeutral, "at_neutral", run.result.message, /*final=*/true,
            run.result.outcome};
  }
  // Back out along the radial line the open jaws slide off it by; then look; then to neutral
  // around the placed cylinder (radius + margin): a direct path swept the open jaws sideways
  // through it and knocked it over (the twin: released, pushed, tipped).
  bool retreated = false;
  if (Ending end = RadialRetreat(run, &retreated)) return *end;
  collision::Scene placed;
  placed.cylinders.push_back(TargetObstacle("target", run.place_m->head<2>(), run.target_radius_m));
  bool backed_out = retreated;
  if (!retreated) {
    if (Ending end = BackOut(run, placed, &backed_out)) return *end;
  }
  GrabOutcome outcome = GrabOutcome::kSucceeded;
  std::string placement = "placement not checked: no LIDAR";
  Eigen::Vector2d placed_xy = run.place_m->head<2>();
  bool look_again = false;
  if (scans_ != nullptr) {
    StatusOr<PlacementVerdict> v = CheckPlacement(run);
    if (!v.ok()) return Fault(run, "lidar_unavailable", v.status().message(), run.joints_rad);
    if (executor_.stop_requested()) {
      ExecutionResult stop;
      stop.code = ExecutionCode::kStopped;
      stop.message = StrFormat(
          "stopped while looking at the placed object (%d look(s), not judged): holding position",
          v->looks);
      return Interrupted(run, stop);
    }
    placement = v->message;
    const char* condition = PlacementOutcome(v->kind, &outcome);
    if (v->kind == PlacementKind::kOffTarget) placed_xy = v->seen_xy_m;
    look_again = v->kind == PlacementKind::kDropped && v->lying == 0;
    if (!look_again) Emit(run, {GrabState::kNeutral, condition, placement});
  }
  // Where it stands, padded: the way to neutral keeps clear of it. Placed, the place point
  // (where the arm put it; the looks' mean scatters by a few mm); else where it was seen.
  placed.cylinders[0] =
      TargetObstacle("placed", placed_xy, run.target_radius_m + options_.placed_obstacle_margin_m);
  placed.cylinders[0].z_max_m = std::max(placed.cylinders[0].z_max_m, options_.placed_top_z_m);
  // And around everything else the scans saw (the placed object's own segments left out).
  AddRunObstacles(run, {run.place_m->head<2>(), placed_xy}, &placed);
  // Without a back-out the jaws may still be around it in the planner's model: GoNeutral then
  // shrinks it until the start is clear of it (ClearOfStart), rather than forget it.
  if (Ending end = GoNeutral(run, &placed)) return *end;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    around_.reset();
  }
  if (look_again) {
    // Nothing at all where it should stand: the arm at the back-out pose may hide the place
    // point from the LIDAR behind it. Judged again from neutral.
    StatusOr<PlacementVerdict> v = CheckPlacement(run);
    if (!v.ok()) return Fault(run, "lidar_unavailable", v.status().message(), run.joints_rad);
    placement = v->message + " (looked again at neutral; at the back-out pose: " + placement + ")";
    Emit(run, {GrabState::kNeutral, PlacementOutcome(v->kind, &outcome), placement});
  }
  run.result.outcome = outcome;
  if (outcome == GrabOutcome::kSucceeded) {
    run.result.message = StrFormat("grabbed and placed after %d grip attempt(s), %d re-plan(s); ",
                                   run.result.grip_attempts, run.result.replans) +
                         placement;
  } else {
    run.result.message = std::string(outcome == GrabOutcome::kDropped
                                         ? "released, but not standing at the place point: "
                                         : "released off the place point: ") +
                         placement;
  }
  return {GrabState::kNeutral, "at_neutral", run.result.message, /*final=*/true, outcome};
}

GrabController::Ending GrabController::RadialRetreat(Run& run, bool* retreated) {
  *retreated = false;
  const ArmJoints q0 = ArmPart(run.joints_rad);
  const Eigen::Vector2d xy = run.place_m->head<2>();
  const double r = xy.norm(), d = options_.approach_distance_m;
  if (!(r > d) || d <= 0) return std::nullopt;
  // IK samples from the place back along the radial line, each on the branch the arm is on
  // (the nearest solution at the place), the wrist roll as it is.
  const kinematics::FourVectorOptions opt{.jaw_opening_m = run.jaw_opening_m,
                                          .wrist_roll_rad = q0[3]};
  const auto nearest = [](const kinematics::IkResult& ik, const ArmJoints& q,
                          const kinematics::IkBranch* branch) -> const kinematics::IkSolution* {
    const kinematics::IkSolution* best = nullptr;
    double best_d = 0;
    for (const kinematics::IkSolution& s : ik.solutions()) {
      if (branch && s.branch != *branch) continue;
      double dist = 0;
      for (std::size_t j = 0; j < kNumArmJoints; ++j) dist += std::abs(s.joints_rad[j] - q[j]);
      if (!best || dist < best_d) {
        best = &s;
        best_d = dist;
      }
    }
    return best;
  };
  const kinematics::IkResult at_place = kinematics_.SolveFourVector(xy, opt);
  const kinematics::IkSolution* first = nearest(at_place, q0, nullptr);
  if (!first) return std::nullopt;
  const kinematics::IkBranch branch = first->branch;
  // The line runs the approach distance, then on until no part of the arm touches the placed
  // cylinder grown by the margin (the fingers reach past the gripper centre), at most twice the
  // approach distance: from there the way to neutral can keep clear of it.
  StatusOr<collision::CollisionWorld> clear_world = collision::CollisionWorld::Create(model_);
  collision::Scene padded;
  padded.cylinders.push_back(
      TargetObstacle("placed", xy, run.target_radius_m + options_.placed_obstacle_margin_m));
  padded.cylinders[0].z_max_m = std::max(padded.cylinders[0].z_max_m, options_.placed_top_z_m);
  const bool can_check = clear_world.ok() && clear_world->SetScene(padded, run.jaw_opening_m).ok();
  constexpr double kStepM = 0.005;
  // From where the gripper centre stands along the line (short of the object's axis when a stop
  // left the arm part way along its approach) to the approach distance short of the axis, on to
  // twice that.
  const double from_m = std::min(
      r, kinematics_.GripperCenter(q0, model_.GripperReachFromJawOpening(run.jaw_opening_m))
             .head<2>()
             .dot(xy / r));
  const int n_min = std::max(1, static_cast<int>(std::ceil((from_m - (r - d)) / kStepM)));
  const int n_max = static_cast<int>(std::floor((from_m - std::max(r - 2 * d, 0.01)) / kStepM));
  std::vector<ArmJoints> path;
  path.reserve(static_cast<std::size_t>(std::max(n_min, n_max)) + 1);
  path.push_back(q0);
  constexpr double kMaxStepRad = 0.2;  // a larger jump between 5 mm samples is a branch flip
  for (int k = 1; k <= std::max(n_min, n_max); ++k) {
    const double reach = from_m - kStepM * k;
    const kinematics::IkResult ik = kinematics_.SolveFourVector(xy * (reach / r), opt);
    const kinematics::IkSolution* s = nearest(ik, path.back(), &branch);
    bool jump = s == nullptr;
    for (std::size_t j = 0; s && j < kNumArmJoints; ++j) {
      jump = jump || std::abs(s->joints_rad[j] - path.back()[j]) > kMaxStepRad;
    }
    if (jump) {
      if (k <= n_min) return std::nullopt;
      break;  // as far as the line goes
    }
    path.push_back(s->joints_rad);
    if (k >= n_min && (!can_check || clear_world->IsValid(s->joints_rad))) break;
  }
  StatusOr<motion::JointTrajectory> line =
      motion::TimeParameterize(path,
                               motion::LimitsFromModel(
                                   model_,
                                   options_.velocity_scaling * options_.approach_velocity_scaling,
                                   options_.acceleration_scaling),
                               options_.executor.control_period_s);
  if (!line.ok()) return std::nullopt;
  // Checked like the grasp's approach: only the fingers may touch the placed cylinder (a copy
  // thinner by half the jaw clearance, the place error), nothing may touch anything else.
  StatusOr<collision::CollisionWorld> world = collision::CollisionWorld::Create(model_);
  if (world.ok()) {
    collision::Scene placed;
    placed.cylinders.push_back(
        TargetObstacle("placed", xy,
                       std::max(options_.placed_min_radius_m,
                                run.target_radius_m - options_.jaw_clearance_m / 2)));
    if (world->SetScene(placed, run.jaw_opening_m).ok()) {
      world->AllowFingerContact(0);
      const motion::TrajectoryCheck c = motion::CheckTrajectory(model_, &*world, q0, *line);
      if (!c.ok()) {
        if (log_) log_("the radial retreat is blocked (" + c.message + "); planning one");
        return std::nullopt;
      }
    }
  }
  // No settling: the looks and the way to neutral start from where the read-back puts the arm.
  if (Ending end = Move(run, *line, run.gripper_open_rad, /*settle=*/false)) return end;
  *retreated = true;
  return std::nullopt;
}

StatusOr<PlacementVerdict> GrabController::CheckPlacement(Run& run) {
  // Until the object is at rest (placement.settle_timeout_s): each look a fresh scan, so the
  // wait is in the grab's clock (the lockstep twin steps while the scans come).
  std::vector<perception::Detection> looks;
  std::vector<double> stamps_s;
  const Eigen::Vector2d lidar_xy_m(model_.lidar_mount.x_m, model_.lidar_mount.y_m);
  // A Stop ends the wait at the next look (ReturnToNeutral then stops).
  do {
    ASSIGN_OR_RETURN(Seen seen, LookOnce(run));
    looks.push_back(std::move(seen.detection));
    stamps_s.push_back(seen.stamp_s);
  } while (!executor_.stop_requested() &&
           !EnoughLooks(looks, stamps_s, run.place_m->head<2>(), run.target_radius_m, lidar_xy_m,
                        options_.placement));
  PlacementVerdict v = JudgePlacementAtRest(looks, stamps_s, run.place_m->head<2>(),
                                            run.target_radius_m, lidar_xy_m, options_.placement);
  // Set down nearer than asked (UprightPlacePose): standing there is not at the place asked for.
  if (run.asked_place_xy_m && v.kind == PlacementKind::kPlaced) {
    const double asked_error_m = (v.seen_xy_m - *run.asked_place_xy_m).norm();
    if (asked_error_m > options_.placement.place_tolerance_m) {
      v.kind = PlacementKind::kOffTarget;
      v.message += StrFormat(
          "; %.1f mm from the place asked for (%.3f, %.3f) m, expected at most "
          "%.1f mm (set down toward the grasp's reach on its bearing: a level pose there "
          "presses it into the ground)",
          1000 * asked_error_m, run.asked_place_xy_m->x(), run.asked_place_xy_m->y(),
          1000 * options_.placement.place_tolerance_m);
    }
  }
  return v;
}

// To the pre-grasp pose short of the placed cylinder; no plan is no failure (*backed_out false).
GrabController::Ending GrabController::BackOut(Run& run, const collision::Scene& placed,
                                               bool* backed_out) {
  motion::PlanRequest req = PlanFrom(run.joints_rad, run.jaw_opening_m);
  req.goal = GraspGoal(run.place_m->head<2>(), options_.approach_distance_m);
  // The jaws stand around it, within the place error: the back-out's copy is thinner so that
  // the start (fingers beside the cylinder) is not already a collision in the model.
  req.scene = placed;
  req.scene.cylinders[0].radius_m =
      std::max(options_.placed_min_radius_m, run.target_radius_m - options_.jaw_clearance_m / 2);
  req.grasp_cylinder_index = 0;
  const motion::PlanResult back = Plan(req);
  if (back.code != motion::PlanCode::kSuccess) {
    if (log_) {
      log_(std::string("no retreat plan from the place pose (") +
           motion::PlanCodeName(back.code) + ": " + back.message + "); straight to neutral");
    }
    return std::nullopt;
  }
  if (Ending end = Move(run, back.trajectory, run.gripper_open_rad)) return end;
  *backed_out = true;
  return std::nullopt;
}

StatusOr<motion::JointTrajectory> GrabController::LevelTransfer(
    const Run& run, const motion::PlanRequest& req) const {
  StatusOr<collision::CollisionWorld> world = collision::CollisionWorld::Create(model_);
  if (!world.ok()) return world.status();
  RETURN_IF_ERROR(world->SetScene(req.scene, req.jaw_opening_m));
  const ArmJoints q0 = ArmPart(run.joints_rad);
  const kinematics::FourVectorOptions opt{.jaw_opening_m = req.jaw_opening_m,
                                          .wrist_roll_rad = q0[3],
                                          .allow_back = false};
  const Eigen::Vector3d c0 = kinematics_.GripperCenter(
      q0, model_.GripperReachFromJawOpening(req.jaw_opening_m));
  const double r0 = c0.head<2>().norm(), b0 = std::atan2(c0.y(), c0.x());
  const Eigen::Vector2d place = run.place_m->head<2>();
  const double r1 = place.norm(), b1 = std::atan2(place.y(), place.x());
  // The level pose at (reach, bearing) nearest q, or none.
  const auto level_at = [&](double r, double b, const ArmJoints& q) -> std::optional<ArmJoints> {
    const kinematics::IkResult ik =
        kinematics_.SolveFourVector(r * Eigen::Vector2d(std::cos(b), std::sin(b)), opt);
    std::optional<ArmJoints> best;
    double best_d = 0;
    for (const kinematics::IkSolution& s : ik.solutions()) {
      double d = 0;
      for (std::size_t j = 0; j < kNumArmJoints; ++j) d += std::abs(s.joints_rad[j] - q[j]);
      if (!best || d < best_d) {
        best = s.joints_rad;
        best_d = d;
      }
    }
    return best;
  };
  // Radially from r0 to the arc's reach, round the yaw axis at that reach (only the yaw turns:
  // level throughout), radially to the place; the arc's reach nearest the straight way first.
  constexpr double kStepM = 0.005, kYawStepRad = 0.05, kReachStepM = 0.01;
  std::vector<double> reaches;
  for (double r = 0.08; r <= 0.45; r += kReachStepM) reaches.push_back(r);
  const double mid = 0.5 * (r0 + r1);
  std::sort(reaches.begin(), reaches.end(),
            [mid](double a, double b) { return std::abs(a - mid) < std::abs(b - mid); });
  std::string last_why = "no level pose along any arc";
  for (const double rk : reaches) {
    std::vector<ArmJoints> path{q0};
    bool ok = true;
    const auto radial = [&](double from, double to, double b) {
      const int n = std::max(1, static_cast<int>(std::ceil(std::abs(to - from) / kStepM)));
      for (int k = 1; ok && k <= n; ++k) {
        const std::optional<ArmJoints> q = level_at(from + (to - from) * k / n, b, path.back());
        if (!q) ok = false;
        else path.push_back(*q);
      }
    };
    radial(r0, rk, b0);
    if (ok) {
      const ArmJoints at = path.back();
      const int n = std::max(1, static_cast<int>(std::ceil(std::abs(b1 - b0) / kYawStepRad)));
      for (int k = 1; k <= n; ++k) {
        ArmJoints q = at;
        q[0] = at[0] + (b1 - b0) * k / n;
        path.push_back(q);
      }
      radial(rk, r1, b1);
    }
    if (!ok) continue;
    // Gently: a standing tube held at its middle swings in the jaws when the arm brakes hard,
    // and leans on them after the release (the twin: released, grasped again, tipped).
    StatusOr<motion::JointTrajectory> t = motion::TimeParameterize(
        path,
        motion::LimitsFromModel(model_, options_.velocity_scaling * 0.5,
                                options_.acceleration_scaling * 0.25),
        options_.executor.control_period_s);
    if (!t.ok()) {
      last_why = t.status().message();
      continue;
    }
    const motion::TrajectoryCheck c = motion::CheckTrajectory(model_, &*world, q0, *t);
    if (c.ok()) {
      if (log_) log_(StrFormat("level way round at reach %.2f m (from %.2f m to %.2f m)", rk, r0, r1));
      return t;
    }
    last_why = StrFormat("at reach %.2f m: ", rk) + c.message;
  }
  return Status(StatusCode::kAborted, last_why);
}

}  // namespace armplan::grab
