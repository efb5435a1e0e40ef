// The grab's target: fresh scans through perception (the arm's own segments dropped in each), the
// request resolved to a cylinder from the tracker's fused estimate over them, the track followed
// between stages, the planner's scene.
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <vector>

#include "common/str_format.h"
#include "planner/collision/collision_world.h"
#include "server/grab/arm_shadow.h"
#include "server/grab/grab_controller.h"
#include "server/grab/internal/grab_run.h"
#include "server/grab/jaw_fit.h"
#include "server/grab/scan_obstacles.h"

namespace armplan::grab {
namespace {

// Why a scan has no chosen target: the nearest circle that failed only on reach says why the
// target is refused (OUT_OF_RANGE); else NOT_FOUND with what the nearest circle was.
Status NoGraspableTarget(const perception::Detection& detection) {
  const perception::Target* best = nullptr;
  for (const perception::Target& t : detection.targets) {
    if (t.shape == perception::TargetShape::kCircle && (!best || t.reach_m < best->reach_m)) {
      best = &t;
    }
  }
  if (best && (best->verdict == perception::TargetVerdict::kOutOfReach ||
               best->verdict == perception::TargetVerdict::kTooWide)) {
    return OutOfRangeError("nearest cylinder at (" +
                           StrFormat("%.3f, %.3f", best->center_arm_m.x(), best->center_arm_m.y()) +
                           ") m: " + perception::VerdictMessage(*best));
  }
  std::string why =
      StrFormat("no graspable cylinder in the scan (%zu segments)", detection.targets.size());
  if (best) why += "; nearest cylinder: " + perception::VerdictMessage(*best);
  return Status(StatusCode::kNotFound, why);
}

// A partly hidden target's radius from its ranges (OneEdgeRadius): the rays of the segment at
// xy_m with exactly one hidden end, pooled over the looks, the free end the outermost seen; 0
// when it is not hidden in half the looks or they disagree which end is.
double HiddenArcRadius(const std::vector<std::pair<perception::LaserScan, perception::Detection>>&
                           looks,
                       const Eigen::Vector2d& xy_m, double association_m, double range_sigma_m) {
  int hidden_low = 0, hidden_high = 0;
  double low_free_rad = std::numeric_limits<double>::infinity();    // hidden above: min angle
  double high_free_rad = -std::numeric_limits<double>::infinity();  // hidden below: max angle
  std::vector<ArcRay> low_rays, high_rays;
  double increment_rad = 0;
  for (const auto& [scan, d] : looks) {
    const perception::Target* seen = nullptr;
    for (const perception::Target& t : d.targets) {
      if (t.verdict != perception::TargetVerdict::kArm &&
          (t.center_arm_m - xy_m).norm() <= association_m &&
          (!seen || (t.center_arm_m - xy_m).norm() < (seen->center_arm_m - xy_m).norm())) {
        seen = &t;
      }
    }
    if (!seen || seen->occluded_ends != 1 || seen->last_ray >= scan.ranges_m.size()) continue;
    increment_rad = scan.angle_increment_rad;
    // Which end: the valid ray just below the first one nearer than it (as the detector judges).
    bool below = false;
    for (std::size_t i = seen->first_ray; i-- > 0 && seen->first_ray - i <= 3;) {
      if (!perception::RayValid(scan, i)) continue;
      below = scan.ranges_m[i] < scan.ranges_m[seen->first_ray] - 3 * range_sigma_m;
      break;
    }
    std::vector<ArcRay>& into = below ? high_rays : low_rays;
    for (std::size_t i = seen->first_ray; i <= seen->last_ray; ++i) {
      if (perception::RayValid(scan, i)) {
        into.push_back({perception::RayAngle(scan, i), scan.ranges_m[i]});
      }
    }
    if (below) {
      ++hidden_high;  // the axis lies toward the hidden, lower angles; the free end is the last
      high_free_rad = std::max(high_free_rad, perception::RayAngle(scan, seen->last_ray));
    } else {
      ++hidden_low;
      low_free_rad = std::min(low_free_rad, perception::RayAngle(scan, seen->first_ray));
    }
  }
  const int n = static_cast<int>(looks.size());
  if (hidden_low > 0 && hidden_high > 0) return 0;  // they disagree: no one free end
  if (2 * (hidden_low + hidden_high) < n || n == 0) return 0;
  return hidden_low > 0 ? OneEdgeRadius(low_rays, low_free_rad, +1, increment_rad)
                        : OneEdgeRadius(high_rays, high_free_rad, -1, increment_rad);
}

// The target (width_m wide at xy_m) and every other cylinder of the detection, for CheckJawFit.
JawFitQuery JawFitQueryFor(const GrabOptions& o, const Eigen::Vector2d& xy_m, double width_m,
                           const std::optional<perception::Detection>& d,
                           double scan_increment_rad) {
  JawFitQuery q{.target_xy_m = xy_m,
                .radius_m = 0.5 * width_m,
                .jaw_clearance_m = o.jaw_clearance_m,
                .approach_distance_m = o.approach_distance_m,
                .others = {}};
  if (!d) return q;
  // The target is the circle nearest its position (within the association distance); a second
  // one that near is a neighbour.
  const perception::Target* self = nullptr;
  for (const perception::Target& t : d->targets) {
    if (t.shape == perception::TargetShape::kCircle &&
        (t.center_arm_m - xy_m).norm() <= o.target_association_m &&
        (!self || (t.center_arm_m - xy_m).norm() < (self->center_arm_m - xy_m).norm())) {
      self = &t;
    }
  }
  // The silhouette: the segment nearest the target whatever its shape (at sigma 10 mm a wide
  // cylinder's arc is often judged a line in one scan); a line's range is to its surface, so
  // its axis lies one radius further (r = range sin h / (1 - sin h)).
  const perception::Target* seen = nullptr;
  for (const perception::Target& t : d->targets) {
    if (t.verdict != perception::TargetVerdict::kArm &&
        (t.center_arm_m - xy_m).norm() <= o.target_association_m &&
        (!seen || (t.center_arm_m - xy_m).norm() < (seen->center_arm_m - xy_m).norm())) {
      seen = &t;
    }
  }
  if (seen != nullptr) {
    const std::size_t rays = seen->last_ray + 1 - seen->first_ray;
    const double at_range_m = SilhouetteRadius(seen->range_m, rays, scan_increment_rad);
    q.silhouette_radius_m =
        seen->shape == perception::TargetShape::kCircle || seen->range_m <= at_range_m
            ? at_range_m
            : at_range_m / (1 - at_range_m / seen->range_m);
  }
  for (const perception::Target& t : d->targets) {
    if (t.shape == perception::TargetShape::kCircle && &t != self &&
        t.verdict != perception::TargetVerdict::kArm) {
      q.others.push_back({t.center_arm_m, t.radius_m});
    }
  }
  return q;
}

// The lowest a cylinder of radius_m at xy_m can reach up to without touching the arm (its
// capsules), +infinity where the arm stands over no part of it.
double CeilingOver(const std::array<collision::Capsule, collision::kNumLinkCapsules>& arm,
                   const Eigen::Vector2d& xy_m, double radius_m) {
  // Sampled along each capsule: the capsule's underside above the disc (over its axis where
  // that crosses the disc, else where its surface meets the disc's edge), less 1 mm.
  constexpr int kSamples = 32;
  constexpr double kMarginM = 0.001;
  double ceiling_m = std::numeric_limits<double>::infinity();
  for (const collision::Capsule& c : arm) {
    for (int k = 0; k <= kSamples; ++k) {
      const Eigen::Vector3d p = c.a_m + (c.b_m - c.a_m) * (static_cast<double>(k) / kSamples);
      const double off_m = std::max(0.0, (p.head<2>() - xy_m).norm() - radius_m);
      if (off_m >= c.radius_m) continue;
      ceiling_m = std::min(ceiling_m,
                           p.z() - std::sqrt(c.radius_m * c.radius_m - off_m * off_m) - kMarginM);
    }
  }
  return ceiling_m;
}

}  // namespace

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

void GrabController::RefitHiddenTarget(const perception::LaserScan& scan,
                                       const Eigen::Vector2d& near_xy_m, double radius_m,
                                       perception::Detection* d) const {
  const perception::Target* chosen = d->chosen();
  const long chosen_ray = chosen ? static_cast<long>(chosen->first_ray) : -1;
  std::vector<perception::Target> kept;
  kept.reserve(d->targets.size());
  for (perception::Target& t : d->targets) {
    const bool hidden = t.occluded_ends > 0 && (t.shape == perception::TargetShape::kCircle ||
                                                t.shape == perception::TargetShape::kLine);
    if (hidden && (t.center_arm_m - near_xy_m).norm() <= options_.target_association_m) {
      std::optional<perception::Target> refit =
          detector_.FitKnownRadius(scan, t, radius_m, options_.known_radius_sigma_m);
      // A hidden arc that no circle of the known radius explains says nothing about where the
      // object is: left out (the track goes on as last seen), not fed in as a wrong centre.
      if (!refit) continue;
      t = *refit;
    }
    kept.push_back(t);
  }
  d->targets = std::move(kept);
  d->chosen_index = -1;
  for (std::size_t i = 0; i < d->targets.size(); ++i) {
    if (static_cast<long>(d->targets[i].first_ray) == chosen_ray) {
      d->chosen_index = static_cast<int>(i);
    }
  }
}

StatusOr<GrabController::Seen> GrabController::LookOnce(Run& run) {
  StatusOr<perception::LaserScan> scan = scans_->NextScan();
  if (!scan.ok()) return UnavailableError("LIDAR scan failed: " + scan.status().message());
  if (observer_.scan) observer_.scan(*scan);
  StatusOr<perception::Detection> d = detector_.DetectFit(*scan);
  if (!d.ok()) return d.status();
  // The arm half hides the target at the pre-grasp, and the placed object at the back-out pose.
  if (run.has_target) RefitHiddenTarget(*scan, run.target_xy_m, run.target_radius_m, &*d);
  if (run.released && run.place_m) {
    RefitHiddenTarget(*scan, run.place_m->head<2>(), run.target_radius_m, &*d);
  }
  DropArmSegments(run.joints_rad, &*d);
  if (run.released && run.place_m) {
    RefitNearPlace(detector_, *scan, run.place_m->head<2>(), run.target_radius_m,
                   options_.placement, &*d);
  }
  if (observer_.detection) observer_.detection(*d);
  run.scan_increment_rad = scan->angle_increment_rad;
  run.last_scan = *scan;
  return Seen{std::move(*d), scan->stamp_s > 0 ? scan->stamp_s : clock_.NowS()};
}

StatusOr<perception::Detection> GrabController::Look(Run& run) {
  ASSIGN_OR_RETURN(Seen seen, LookOnce(run));
  run.tracker.Update(seen.detection, seen.stamp_s);
  run.detection = seen.detection;
  return std::move(seen.detection);
}

StatusOr<perception::Detection> GrabController::LookFused(Run& run) {
  perception::TrackerOptions tracking;
  tracking.fuse_window_scans = std::max(options_.target_fuse_scans, 1);
  run.tracker = perception::TargetTracker(tracking, detector_.lidar_xy_m());
  StatusOr<perception::Detection> d = Status(StatusCode::kInternal, "no scan");
  run.fused_looks.clear();
  for (int k = 0; k < tracking.fuse_window_scans; ++k) {
    d = Look(run);  // each: a fresh scan, the arm masked at the joints read back, the tracker
    if (!d.ok()) return d.status();
    run.fused_looks.emplace_back(run.last_scan, *d);
  }
  return d;
}

const perception::Track* GrabController::ChooseFused(const Run& run, const Eigen::Vector2d* near_m,
                                                     perception::Target* judged) const {
  const std::size_t min_seen =
      static_cast<std::size_t>(std::max(options_.target_fuse_scans, 1) + 1) / 2;
  perception::FusedChoice c = perception::ChooseFusedTarget(run.tracker, detector_, min_seen,
                                                            near_m, options_.target_association_m);
  if (c.track != nullptr) *judged = c.target;
  return c.track;
}

Status GrabController::ResolveTarget(const GrabRequest& request, Run& run) {
  // The run's target from the tracker's fused estimate; returns the target's width [m].
  auto adopt_fused = [&run](const perception::Target& fused, const perception::Track& track) {
    run.target_xy_m = fused.center_arm_m;
    run.target_radius_m = fused.radius_m;
    run.target_sigma_m = track.fused_sigma_m;
    run.target_noise_covariance_m2 = track.fused_noise_covariance_m2;
    run.track_id = track.id;
    return fused.width_m;
  };
  const auto jaw_range = model_.JawOpeningRange();
  double width_m = 2 * options_.default_target_radius_m;
  std::optional<perception::Detection> detection;
  std::optional<Eigen::Vector2d> pre_grasp_checked_xy_m;  // CheckPreGraspClear before a look
  if (scans_ != nullptr) {
    StatusOr<perception::Detection> d = LookFused(run);
    if (!d.ok()) return d.status();
    detection = *d;
  }
  // The place is checked again below with the target's own jaw opening.
  const auto check_place = [&](double jaw_opening_m) -> Status {
    if (!request.place_m) return OkStatus();
    if (!request.place_m->allFinite()) {
      return InvalidArgumentError("place: expected finite coordinates, got NaN or infinity");
    }
    StatusOr<GraspIkResult> place = GraspIk(request.place_m->head<2>(), jaw_opening_m);
    if (place.ok()) return OkStatus();
    return Status(place.status().code(),
                  StrFormat("place (%.3f, %.3f) m: ", request.place_m->x(), request.place_m->y()) +
                      place.status().message() + "; nothing moved");
  };
  if (request.nearest) {
    if (!detection) {
      return FailedPreconditionError(
          "target 'nearest' needs a live scan: expected a LIDAR (--lidar-port), got none");
    }
    perception::Target chosen;
    const perception::Track* track = ChooseFused(run, nullptr, &chosen);
    // Not when the scan already refuses (the nearest cylinder out of reach or too wide: refused
    // before any motion).
    if (options_.shadow_move &&
        (track != nullptr || NoGraspableTarget(*detection).code() == StatusCode::kNotFound)) {
      // An unreachable place is refused before the move (with the default target's opening).
      RETURN_IF_ERROR(
          check_place(std::clamp(2 * options_.default_target_radius_m + options_.jaw_clearance_m,
                                 jaw_range[0], jaw_range[1])));
      // A nearest cylinder seen whose every pre-grasp collides is refused before the look, as
      // one out of reach is.
      if (track != nullptr) {
        pre_grasp_checked_xy_m = chosen.center_arm_m;
        Run probe = run;
        probe.target_xy_m = chosen.center_arm_m;
        probe.target_radius_m = chosen.radius_m;
        probe.target_sigma_m = track->fused_sigma_m;
        probe.jaw_opening_m =
            std::clamp(chosen.width_m + options_.jaw_clearance_m, jaw_range[0], jaw_range[1]);
        RETURN_IF_ERROR(CheckPreGraspClear(probe));
      }
      // A nearer cylinder the arm hides would be the nearest: look from out of its way first.
      const Eigen::Vector2d chosen_xy = chosen.center_arm_m;
      const std::vector<Eigen::Vector2d> hidden =
          HiddenReachable(run.joints_rad, std::numeric_limits<double>::infinity());
      std::vector<Eigen::Vector2d> nearer;  // where a hidden cylinder would be the nearest
      nearer.reserve(hidden.size());
      for (const Eigen::Vector2d& xy : hidden) {
        if (!track || xy.norm() < chosen.reach_m) nearer.push_back(xy);
      }
      bool moved = false;
      if (!nearer.empty()) {
        RETURN_IF_ERROR(
            ShadowMove(run, *detection, hidden, nearer, track ? &chosen_xy : nullptr, &moved));
      }
      if (moved) {
        perception::Detection at_neutral = std::move(*detection);
        StatusOr<perception::Detection> d = LookFused(run);
        if (!d.ok()) return d.status();
        detection = *d;
        track = ChooseFused(run, nullptr, &chosen);
        if (log_) {
          log_(StrFormat("shadow move: %zu hidden places; from the new view ", hidden.size()) +
               (track ? StrFormat("the nearest cylinder is at (%.3f, %.3f) m",
                                  chosen.center_arm_m.x(), chosen.center_arm_m.y())
                      : std::string("no graspable cylinder")));
        }
        // The neutral view's obstacles stay known (the new pose hides another sector).
        run.chosen_from = std::move(at_neutral);
      }
    }
    if (track == nullptr) {
      Status why = NoGraspableTarget(*detection);
      return Status(why.code(), why.message() + StrFormat(" (last of %d scans; none seen in half "
                                                          "of them as a graspable cylinder)",
                                                          options_.target_fuse_scans));
    }
    width_m = adopt_fused(chosen, *track);
  } else {
    if (!request.target_m.allFinite()) {
      return InvalidArgumentError("target: expected finite coordinates, got NaN or infinity");
    }
    run.target_xy_m = request.target_m.head<2>();
    run.target_radius_m = options_.default_target_radius_m;
    const Eigen::Vector2d asked_m = run.target_xy_m;
    perception::Target fused;
    if (const perception::Track* track = detection ? ChooseFused(run, &asked_m, &fused) : nullptr;
        track != nullptr && fused.shape == perception::TargetShape::kCircle) {
      width_m = adopt_fused(fused, *track);
    } else if (detection) {
      for (const perception::Target& t : detection->targets) {
        if (t.shape == perception::TargetShape::kCircle &&
            (t.center_arm_m - run.target_xy_m).norm() <= options_.target_association_m) {
          run.target_xy_m = t.center_arm_m;
          run.target_radius_m = t.radius_m;
          run.target_sigma_m = t.center_sigma_m;
          run.target_noise_covariance_m2 = t.center_covariance_m2;
          width_m = t.width_m;
          break;
        }
      }
    }
  }
  JawFitQuery jaw_query =
      JawFitQueryFor(options_, run.target_xy_m, width_m, detection, run.scan_increment_rad);
  jaw_query.hidden_arc_radius_m =
      HiddenArcRadius(run.fused_looks, run.target_xy_m, options_.target_association_m,
                      detector_.options().range_sigma_m);
  if (Status fit = CheckJawFit(model_, jaw_query); !fit.ok()) {
    return fit;  // too wide or too tight: refused before any motion (docs/GRAB.md)
  }
  run.jaw_opening_m = std::clamp(width_m + options_.jaw_clearance_m, jaw_range[0], jaw_range[1]);
  run.gripper_open_rad = model_.GripperAngleFromJawOpening(run.jaw_opening_m);
  // The design card's chain (GraspIk): level first, then the refinement within the tilt
  // tolerance; neither: refused before any motion.
  StatusOr<GraspIkResult> ik = GraspIk(run.target_xy_m, run.jaw_opening_m);
  if (!ik.ok()) {
    return Status(ik.status().code(),
                  StrFormat("target (%.3f, %.3f) m: ", run.target_xy_m.x(), run.target_xy_m.y()) +
                      ik.status().message() + "; nothing moved");
  }
  run.grasp_z_m = ik->ik.gripper_center_m.z();
  run.grasp_ik = IkPathText(*ik);
  RETURN_IF_ERROR(check_place(run.jaw_opening_m));
  // (Once: a target checked before a look that did not move the arm is the same one.)
  if (!(pre_grasp_checked_xy_m && !run.shadow_moved &&
        (*pre_grasp_checked_xy_m - run.target_xy_m).norm() <= options_.target_association_m)) {
    RETURN_IF_ERROR(CheckPreGraspClear(run));
  }
  run.has_target = true;
  if (detection) {
    // The view the target was chosen from, and the neutral one's obstacles after a shadow move.
    std::vector<perception::Target> before = std::move(run.chosen_from.targets);
    run.chosen_from = *detection;
    for (perception::Target& t : before) run.chosen_from.targets.push_back(std::move(t));
    run.chosen_target_xy_m = run.target_xy_m;
  }
  if (const perception::Track* t = run.tracker.Nearest(run.target_xy_m);
      run.track_id < 0 && t &&
      (t->position_m() - run.target_xy_m).norm() <= options_.target_association_m) {
    run.track_id = t->id;
    run.target_sigma_m = t->fused_sigma_m;
    run.target_noise_covariance_m2 = t->fused_noise_covariance_m2;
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
  if (t == nullptr || (t->position_m() - run.target_xy_m).norm() > options_.target_reacquire_m) {
    // The arm itself hides the target from the LIDAR as it closes in (and its own segments are
    // dropped with whatever they touch): lost only when unseen for a while.
    // Meanwhile it goes on as last seen (a slowly pushed target keeps moving).
    if (run.last_seen_s < 0) {
      run.last_seen_s = now_s;
      run.seen_xy_m = run.target_xy_m;
    }
    run.target_xy_m = run.seen_xy_m + run.seen_velocity_m_per_s * (now_s - run.last_seen_s) +
                      run.contact_correction_m;
    *lost = now_s - run.last_seen_s > options_.target_unseen_timeout_s;
    return OkStatus();
  }
  run.last_seen_s = now_s;
  run.seen_xy_m = t->position_m();
  run.seen_velocity_m_per_s = t->velocity_m_per_s();
  run.track_id = t->id;
  // Plus what a contact taught about the range bias (WatchedApproach; zero until one).
  run.target_xy_m = t->position_m() + run.contact_correction_m;
  // Where it is now is the filter's (it follows a moving target); how sure, against the planned
  // estimate, its covariance; the padding's sigma stays the fused estimate's.
  run.target_noise_covariance_m2 = t->covariance.topLeftCorner<2, 2>();
  run.target_sigma_m = t->fused_sigma_m;
  return OkStatus();
}

collision::CylinderObstacle GrabController::TargetObstacle(const std::string& name,
                                                           const Eigen::Vector2d& xy_m,
                                                           double radius_m) const {
  collision::CylinderObstacle c;
  c.name = name;
  c.x_m = xy_m.x();
  c.y_m = xy_m.y();
  c.z_min_m = GroundZM();
  c.z_max_m = options_.target_top_z_m;
  c.radius_m = radius_m;
  return c;
}

motion::PlanGoal GrabController::GraspGoal(const Eigen::Vector2d& xy_m,
                                           double approach_distance_m) const {
  motion::PlanGoal g = motion::PlanGoal::LevelGrasp(xy_m, approach_distance_m);
  const double ground_z_m = GroundZM();
  g.min_height_m = ground_z_m + options_.grasp_min_above_ground_m;
  g.max_height_m = model_.lidar_mount.z_m - options_.grasp_max_below_scan_m;
  g.max_tilt_rad = options_.grasp_tilt_tolerance_rad;
  return g;
}

StatusOr<GrabController::GraspIkResult> GrabController::GraspIk(const Eigen::Vector2d& xy_m,
                                                                double jaw_opening_m) const {
  const motion::PlanGoal g = GraspGoal(xy_m, 0.0);
  kinematics::IkRequest ik;
  ik.target_m = {xy_m.x(), xy_m.y(), 0.5 * (g.min_height_m + g.max_height_m)};
  ik.kind = kinematics::IkTargetKind::kColumn;
  ik.jaw_opening_m = jaw_opening_m;
  ik.wrist_roll_rad = g.wrist_roll_rad;
  ik.position_tolerance_m = options_.move.ik_position_tolerance_m;
  ik.min_height_m = g.min_height_m;
  ik.max_height_m = g.max_height_m;
  ik.allow_back = g.allow_back;
  ik.time_cap_s = options_.move.ik_time_cap_s;
  ik.max_evaluations = 20000;
  // Level first (the analytic four-vector model answers a level column inside the window) ...
  ik.max_tilt_rad = options_.move.level_tilt_rad;
  kinematics::IkSolveResult level = refiner_->SolveIk(ik);
  if (level.ok()) return GraspIkResult{level, /*tilted=*/false};
  // ... then the refinement within the tolerance, the least tilt.
  ik.max_tilt_rad = options_.grasp_tilt_tolerance_rad;
  ik.objective = kinematics::IkObjective::kLeastTilt;
  kinematics::IkSolveResult tilted = refiner_->SolveIk(ik);
  if (tilted.ok()) return GraspIkResult{tilted, /*tilted=*/true};
  // The level model's own reason names the limit (too far, too near, a joint, the window).
  const kinematics::IkResult four = kinematics_.SolveFourVector(
      xy_m, {.jaw_opening_m = jaw_opening_m,
             .wrist_roll_rad = g.wrist_roll_rad,
             .allow_back = g.allow_back,
             .min_height_m = g.min_height_m,
             .max_height_m = g.max_height_m});
  const std::string why = StrFormat(
      "no grasp with the gripper centre on its axis at a height in [%.3f, %.3f] m: level: %s; "
      "within the tilt tolerance (|tilt| <= %.3f rad): %s",
      g.min_height_m, g.max_height_m, four.ok() ? level.Message().c_str() : four.Message().c_str(),
      options_.grasp_tilt_tolerance_rad, tilted.Message().c_str());
  if (tilted.failure == kinematics::IkFailure::kInvalidInput) return InvalidArgumentError(why);
  if (tilted.failure == kinematics::IkFailure::kTimeout) {
    return Status(StatusCode::kAborted, "IK timed out: " + why);
  }
  return OutOfRangeError(why);
}

std::string GrabController::IkPathText(const GraspIkResult& r) {
  return StrFormat("%s IK %s, tilt %.4f rad, height %.3f m",
                   r.tilted ? "the tilted fallback's" : "the level", kinematics::IkPathName(r.ik.path),
                   r.ik.tilt_rad, r.ik.gripper_center_m.z());
}

double GrabController::TargetPadding(const Run& run) const {
  return std::min(options_.max_target_padding_m,
                  options_.target_padding_sigmas * run.target_sigma_m);
}

Status GrabController::CheckPreGraspClear(const Run& run) const {
  int index = -1;
  const collision::Scene scene = BuildScene(run, &index, TargetPadding(run));
  // The full approach's pre-grasp: its goal check needs no path (a short search budget; a clear
  // goal answers SUCCESS or TIMED_OUT, either way not refused).
  constexpr double kGoalCheckBudgetS = 0.05;
  motion::PlanRequest req = PlanFrom(run.joints_rad, run.jaw_opening_m);
  req.time_budget_s = std::min(req.time_budget_s, kGoalCheckBudgetS);
  req.goal = GraspGoal(run.target_xy_m, options_.approach_distance_m);
  req.scene = scene;
  const motion::PlanResult full = Plan(req);
  if (full.code != motion::PlanCode::kGoalInCollision) return OkStatus();
  // A nearer one stands with the open fingers beside the target, where the only way in is along
  // the approach line from farther back: clear as a goal is not enough, a path there must exist
  // (found within the grab's planning budget, as APPROACH will plan it).
  req.time_budget_s = options_.plan_time_budget_s;
  std::string nearer = "none nearer is tried";
  for (double d_m = options_.approach_distance_m - 0.01;
       d_m >= options_.min_approach_distance_m - 1e-9; d_m -= 0.01) {
    req.goal = GraspGoal(run.target_xy_m, d_m);
    req.scene = scene;
    PadTargetAlongTheRay(run, index, &req.scene);
    const motion::PlanResult r = Plan(req);
    if (r.code == motion::PlanCode::kSuccess) return OkStatus();
    nearer = StrFormat("%.0f mm short: %s: %s", 1000 * d_m, motion::PlanCodeName(r.code),
                       r.message.c_str());
  }
  return FailedPreconditionError(StrFormat(
      "target (%.3f, %.3f) m: no pre-grasp on its approach line can be reached: %.0f mm short "
      "(GOAL_IN_COLLISION): %s; ... %s; nothing moved",
      run.target_xy_m.x(), run.target_xy_m.y(), 1000 * options_.approach_distance_m,
      full.message.c_str(), nearer.c_str()));
}

void GrabController::PadTargetAlongTheRay(const Run& run, int index,
                                          collision::Scene* scene) const {
  if (index < 0 || index >= static_cast<int>(scene->cylinders.size())) return;
  const Eigen::Vector2d ray =
      run.target_xy_m - Eigen::Vector2d(model_.lidar_mount.x_m, model_.lidar_mount.y_m);
  if (ray.norm() < 1e-9) return;
  const Eigen::Vector2d u = ray.normalized(), n(-u.y(), u.x());
  const double k = options_.target_padding_sigmas, cap = options_.max_target_padding_m;
  const double along_m = std::min(cap, k * run.target_sigma_m);
  const double across_m =
      std::min(cap, k * std::sqrt(std::max(0.0, n.dot(run.target_noise_covariance_m2 * n))));
  collision::CylinderObstacle& c = scene->cylinders[static_cast<std::size_t>(index)];
  const double r_m = run.target_radius_m + across_m;
  c.radius_m = r_m;
  collision::CylinderObstacle nearer = c, farther = c;
  nearer.name = c.name + " (nearer end of its spread along the ray)";
  nearer.x_m -= along_m * u.x();
  nearer.y_m -= along_m * u.y();
  farther.name = c.name + " (farther end)";
  farther.x_m += along_m * u.x();
  farther.y_m += along_m * u.y();
  collision::BoxObstacle between;
  between.name = c.name + " (its spread along the ray)";
  between.center_m = Eigen::Vector3d(c.x_m, c.y_m, 0.5 * (c.z_min_m + c.z_max_m));
  between.size_m = Eigen::Vector3d(2 * along_m, 2 * r_m, c.z_max_m - c.z_min_m);
  between.yaw_rad = std::atan2(u.y(), u.x());
  between.padding_m = c.padding_m;
  scene->cylinders.push_back(nearer);
  scene->cylinders.push_back(farther);
  if (along_m > 0) scene->boxes.push_back(between);
}

collision::Scene GrabController::BuildScene(const Run& run, int* grasp_index,
                                            double target_padding_m) const {
  collision::Scene scene;
  *grasp_index = -1;
  const ScanObstacleOptions o = ObstacleOptions();
  for (const perception::Target& t : run.detection.targets) {
    if (t.shape != perception::TargetShape::kCircle) continue;
    if (*grasp_index < 0 &&
        (t.center_arm_m - run.target_xy_m).norm() <= options_.target_association_m) {
      *grasp_index = static_cast<int>(scene.cylinders.size());
      // The track's estimate is newer than any one detection, and its radius (fused over
      // several scans) surer: one scan's fit scatters by millimetres, which a transfer ending
      // beside the target (a short approach) would spend from the padding.
      scene.cylinders.push_back(
          TargetObstacle("target", run.target_xy_m, run.target_radius_m + target_padding_m));
      continue;
    }
    scene.cylinders.push_back(CircleCylinder(t, o));
    scene.cylinders.back().name = "cylinder " + std::to_string(scene.cylinders.size() - 1);
  }
  if (*grasp_index < 0) {
    *grasp_index = static_cast<int>(scene.cylinders.size());
    scene.cylinders.push_back(
        TargetObstacle("target", run.target_xy_m, run.target_radius_m + target_padding_m));
  }
  // The latest detection's faces (its circles are above), then the first look's obstacles.
  AddScanObstacles(run.detection, /*circles=*/false, {run.target_xy_m}, &scene);
  if (!run.chosen_from.targets.empty()) {
    AddScanObstacles(run.chosen_from, /*circles=*/true,
                     {run.chosen_target_xy_m, run.target_xy_m}, &scene);
  }
  return scene;
}

ScanObstacleOptions GrabController::ObstacleOptions() const {
  ScanObstacleOptions o;
  o.padding_sigmas = options_.target_padding_sigmas;
  o.max_padding_m = options_.max_obstacle_padding_m;
  o.range_sigma_m = detector_.options().range_sigma_m;
  o.min_depth_m = options_.face_box_min_depth_m;
  o.max_depth_m = options_.face_box_max_depth_m;
  o.z_min_m = GroundZM();
  o.z_max_m = options_.obstacle_top_z_m;
  return o;
}

void GrabController::AddScanObstacles(const perception::Detection& d, bool circles,
                                      const std::vector<Eigen::Vector2d>& skip_xy_m,
                                      collision::Scene* scene) const {
  const ScanObstacleOptions o = ObstacleOptions();
  const double widest_m = model_.JawOpeningRange()[1];
  const auto near_skipped = [&](const Eigen::Vector2d& xy) {
    return std::any_of(skip_xy_m.begin(), skip_xy_m.end(), [&](const Eigen::Vector2d& s) {
      return (xy - s).norm() <= options_.target_association_m;
    });
  };
  for (const perception::Target& t : d.targets) {
    if (t.verdict == perception::TargetVerdict::kArm) continue;
    if (t.shape == perception::TargetShape::kCircle && circles) {
      if (near_skipped(t.center_arm_m)) continue;
      scene->cylinders.push_back(CircleCylinder(t, o));
      scene->cylinders.back().name = "cylinder " + std::to_string(scene->cylinders.size() - 1);
    } else if (t.shape == perception::TargetShape::kLine) {
      // A short face at a skipped object is that object seen flat under noise.
      if (t.width_m <= widest_m && near_skipped(t.center_arm_m)) continue;
      scene->boxes.push_back(FaceBox(t, detector_.lidar_xy_m(), o));
      scene->boxes.back().name = "face " + std::to_string(scene->boxes.size() - 1);
    }
  }
}

void GrabController::AddRunObstacles(const Run& run, std::vector<Eigen::Vector2d> skip_xy_m,
                                     collision::Scene* scene) const {
  skip_xy_m.push_back(run.target_xy_m);
  skip_xy_m.push_back(run.chosen_target_xy_m);
  AddScanObstacles(run.detection, /*circles=*/true, skip_xy_m, scene);
  AddScanObstacles(run.chosen_from, /*circles=*/true, skip_xy_m, scene);
}

std::vector<Eigen::Vector2d> GrabController::HiddenReachable(const JointVector& q_rad,
                                                             double nearer_than_m) const {
  std::vector<Eigen::Vector2d> hidden;
  StatusOr<collision::CollisionWorld> world = collision::CollisionWorld::Create(model_);
  const double r = options_.default_target_radius_m;
  const double jaw_m = 2 * r + options_.jaw_clearance_m;
  if (!world.ok() || !world->SetScene({}, model_.JawOpeningFromGripperAngle(q_rad[4])).ok()) {
    return hidden;
  }
  const std::vector<ShadowSector> sectors = ArmShadow(world->LinkCapsules(ArmPart(q_rad)), model_);
  const Eigen::Vector2d lidar(model_.lidar_mount.x_m, model_.lidar_mount.y_m);
  const double step = options_.shadow_grid_m;
  for (const ShadowSector& s : sectors) {
    // Polar samples about the LIDAR, as far out as the arm could reach.
    const ArmGeometry& g = model_.geometry;
    const double far_m = lidar.norm() + g.shoulder_offset_m + g.upper_arm_m + g.forearm_m +
                         g.gripper.palm_reach_m + g.gripper.finger_length_m + r;
    for (double d = s.range_m + r; d <= far_m; d += step) {
      const double dbearing = step / d;
      for (double b = s.bearing_min_rad; b <= s.bearing_max_rad; b += dbearing) {
        const double a = b + model_.lidar_mount.yaw_rad;
        const Eigen::Vector2d xy = lidar + d * Eigen::Vector2d(std::cos(a), std::sin(a));
        if (!(xy.norm() < nearer_than_m) || !InShadow(sectors, xy, r, model_)) continue;
        if (!kinematics_.SolveFourVector(xy, {.jaw_opening_m = jaw_m}).ok()) continue;
        hidden.push_back(xy);
      }
    }
  }
  return hidden;
}

Status GrabController::ShadowMove(Run& run, const perception::Detection& d,
                                  const std::vector<Eigen::Vector2d>& hidden_xy_m,
                                  const std::vector<Eigen::Vector2d>& must_see_xy_m,
                                  const Eigen::Vector2d* keep_visible_m, bool* moved) {
  *moved = false;
  const double jaw_m = model_.JawOpeningFromGripperAngle(run.joints_rad[kGripperJoint]);
  // What is seen, and wherever a hidden cylinder may stand: the arm keeps clear of both.
  StatusOr<collision::CollisionWorld> world = collision::CollisionWorld::Create(model_);
  if (!world.ok()) return OkStatus();
  const auto start = world->LinkCapsules(ArmPart(run.joints_rad));
  collision::Scene scene;
  AddScanObstacles(d, /*circles=*/true, {}, &scene);
  // A look, not a reach: it keeps as wide of what it sees as the way from a placed object does
  // (in the quick campaign's too_wide family it brushed a 40 mm cylinder it saw in part).
  for (collision::CylinderObstacle& c : scene.cylinders)
    c.padding_m += options_.placed_obstacle_margin_m;
  for (collision::BoxObstacle& b : scene.boxes) b.padding_m += options_.placed_obstacle_margin_m;
  const double r = options_.default_target_radius_m + options_.shadow_grid_m / std::sqrt(2.0);
  for (const Eigen::Vector2d& xy : hidden_xy_m) {
    // Of unknown height, but crossing the scan plane (or no look would see it either), and
    // lower than the arm at the start wherever that stands over it (it is there untouched):
    // where the arm itself crosses the scan plane over it, nothing that could be seen stands.
    const double top_m = std::min(options_.obstacle_top_z_m, CeilingOver(start, xy, r));
    if (top_m < model_.lidar_mount.z_m) continue;
    scene.cylinders.push_back(TargetObstacle("hidden", xy, r));
    scene.cylinders.back().z_max_m = top_m;
  }
  scene = ClearOfStart(scene, ArmPart(run.joints_rad), jaw_m);
  if (!world->SetScene(scene, jaw_m).ok()) return OkStatus();
  // Plan-view test: some capsule point of the arm at q within a hidden place's reach.
  const auto stands_over = [&](const std::array<collision::Capsule, collision::kNumLinkCapsules>& cs,
                               const Eigen::Vector2d& h) {
    for (const collision::Capsule& c : cs) {
      constexpr int kSamples = 16;
      for (int k = 0; k <= kSamples; ++k) {
        const Eigen::Vector2d p =
            (c.a_m + (c.b_m - c.a_m) * (static_cast<double>(k) / kSamples)).head<2>();
        if ((p - h).norm() < r + c.radius_m) return true;
      }
    }
    return false;
  };
  // The hidden places the arm at the start does not stand over (near the yaw axis it always
  // does: nothing crossing the scan plane stands there).
  std::vector<Eigen::Vector2d> keep_off;
  keep_off.reserve(hidden_xy_m.size());
  for (const Eigen::Vector2d& h : hidden_xy_m) {
    if (!stands_over(start, h)) keep_off.push_back(h);
  }
  // The candidates: the arm leant to either side (yaw, then shoulder and elbow), nearest first.
  struct Candidate {
    ArmJoints q;
    double distance;
  };
  std::vector<Candidate> candidates;
  const ArmJoints q0 = ArmPart(run.joints_rad);
  const JointSpec& yaw = model_.joints[0];
  constexpr double kYawStep = 0.2, kStep = 0.3;
  for (double y = yaw.min_rad; y <= yaw.max_rad; y += kYawStep) {
    for (double sh = -1.2; sh <= 1.2 + 1e-9; sh += kStep) {
      for (double el = 0.3; el <= 2.1 + 1e-9; el += kStep) {
        const ArmJoints q{y, sh, el, q0[3]};
        bool inside = true;
        for (std::size_t j = 0; j < kNumArmJoints; ++j) {
          inside = inside && q[j] >= model_.joints[j].min_rad && q[j] <= model_.joints[j].max_rad;
        }
        if (!inside || !world->IsValid(q)) continue;
        // Over none of the hidden places (in plan view): whatever stands there, however tall or
        // short, the arm there cannot touch it.
        const auto capsules = world->LinkCapsules(q);
        if (std::any_of(keep_off.begin(), keep_off.end(),
                        [&](const Eigen::Vector2d& h) { return stands_over(capsules, h); })) {
          continue;
        }
        const std::vector<ShadowSector> shadow = ArmShadow(capsules, model_);
        const double radius_m = options_.default_target_radius_m;
        bool clears = keep_visible_m == nullptr || !InShadow(shadow, *keep_visible_m, 0, model_);
        for (std::size_t k = 0; clears && k < must_see_xy_m.size(); ++k) {
          // Not even partly hidden: a cylinder there must show its whole silhouette.
          for (const ShadowSector& s : shadow) {
            const Eigen::Vector2d rel =
                must_see_xy_m[k] - Eigen::Vector2d(model_.lidar_mount.x_m, model_.lidar_mount.y_m);
            const double b = std::atan2(rel.y(), rel.x()) - model_.lidar_mount.yaw_rad;
            const double half = std::asin(std::min(1.0, radius_m / rel.norm()));
            if (b + half >= s.bearing_min_rad && b - half <= s.bearing_max_rad &&
                rel.norm() + radius_m >= s.range_m) {
              clears = false;
              break;
            }
          }
        }
        if (!clears) continue;
        double dist = 0;
        for (std::size_t j = 0; j < kNumArmJoints; ++j) dist += std::abs(q[j] - q0[j]);
        candidates.push_back({q, dist});
      }
    }
  }
  std::sort(candidates.begin(), candidates.end(),
            [](const Candidate& a, const Candidate& b) { return a.distance < b.distance; });
  constexpr std::size_t kTries = 3;
  for (std::size_t i = 0; i < std::min(kTries, candidates.size()); ++i) {
    motion::PlanRequest req = PlanFrom(run.joints_rad, jaw_m);
    req.goal = motion::PlanGoal::Joints(candidates[i].q);
    req.scene = scene;
    const motion::PlanResult plan = Plan(req);
    if (plan.code != motion::PlanCode::kSuccess) continue;
    if (log_) {
      log_(StrFormat("shadow move: %zu places within reach hidden by the arm; to joints "
                     "(%.2f, %.2f, %.2f, %.2f) rad to look again",
                     hidden_xy_m.size(), candidates[i].q[0], candidates[i].q[1],
                     candidates[i].q[2], candidates[i].q[3]));
    }
    if (observer_.trajectory) observer_.trajectory(plan.trajectory, run.joints_rad[kGripperJoint]);
    const ExecutionResult exec =
        executor_.Execute(plan.trajectory, run.joints_rad[kGripperJoint], run.progress);
    run.shadow_moved = true;
    if (exec.code != ExecutionCode::kFinished) {
      std::lock_guard<std::mutex> lock(mutex_);
      homed_ = false;
      return Status(StatusCode::kAborted, "the shadow move did not finish: " + exec.message);
    }
    run.joints_rad = exec.last_feedback.joints_rad;
    *moved = true;
    return OkStatus();
  }
  if (log_) {
    log_(StrFormat("shadow move: %zu places hidden by the arm, but none of %zu candidate poses "
                   "has a plan; choosing from the neutral view",
                   hidden_xy_m.size(), candidates.size()));
  }
  return OkStatus();
}

}  // namespace armplan::grab
