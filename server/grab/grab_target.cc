// The grab's target: fresh scans through perception (the arm's own segments dropped in each), the
// request resolved to a cylinder from the tracker's fused estimate over them, the track followed
// between stages, the planner's scene.
#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

#include "common/str_format.h"
#include "server/grab/grab_controller.h"
#include "server/grab/internal/grab_run.h"
#include "server/grab/jaw_fit.h"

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
  for (int k = 0; k < tracking.fuse_window_scans; ++k) {
    d = Look(run);  // each: a fresh scan, the arm masked at the joints read back, the tracker
    if (!d.ok()) return d.status();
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
  if (scans_ != nullptr) {
    StatusOr<perception::Detection> d = LookFused(run);
    if (!d.ok()) return d.status();
    detection = *d;
  }
  if (request.nearest) {
    if (!detection) {
      return FailedPreconditionError(
          "target 'nearest' needs a live scan: expected a LIDAR (--lidar-port), got none");
    }
    perception::Target chosen;
    const perception::Track* track = ChooseFused(run, nullptr, &chosen);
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
  if (Status fit =
          CheckJawFit(model_, JawFitQueryFor(options_, run.target_xy_m, width_m, detection,
                                             run.scan_increment_rad));
      !fit.ok()) {
    return fit;  // too wide or too tight: refused before any motion (docs/GRAB.md)
  }
  run.jaw_opening_m = std::clamp(width_m + options_.jaw_clearance_m, jaw_range[0], jaw_range[1]);
  run.gripper_open_rad = model_.GripperAngleFromJawOpening(run.jaw_opening_m);
  const kinematics::IkResult ik = kinematics_.SolveFourVector(
      run.target_xy_m,
      kinematics::FourVectorOptions{.jaw_opening_m = run.jaw_opening_m, .wrist_roll_rad = 0});
  if (!ik.ok()) {
    return OutOfRangeError(
        StrFormat("target (%.3f, %.3f) m: ", run.target_xy_m.x(), run.target_xy_m.y()) +
        ik.Message());
  }
  if (request.place_m) {
    if (!request.place_m->allFinite()) {
      return InvalidArgumentError("place: expected finite coordinates, got NaN or infinity");
    }
    const kinematics::IkResult place = kinematics_.SolveFourVector(
        request.place_m->head<2>(),
        kinematics::FourVectorOptions{.jaw_opening_m = run.jaw_opening_m});
    if (!place.ok()) {
      return OutOfRangeError(
          StrFormat("place (%.3f, %.3f) m: ", request.place_m->x(), request.place_m->y()) +
          place.Message());
    }
  }
  run.has_target = true;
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
    run.target_xy_m = run.seen_xy_m + run.seen_velocity_m_per_s * (now_s - run.last_seen_s);
    *lost = now_s - run.last_seen_s > options_.target_unseen_timeout_s;
    return OkStatus();
  }
  run.last_seen_s = now_s;
  run.seen_xy_m = t->position_m();
  run.seen_velocity_m_per_s = t->velocity_m_per_s();
  run.track_id = t->id;
  run.target_xy_m = t->position_m();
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
  c.z_min_m =
      model_.collision.configured ? model_.collision.ground_z_m : options_.unconfigured_ground_z_m;
  c.z_max_m = options_.target_top_z_m;
  c.radius_m = radius_m;
  return c;
}

double GrabController::TargetPadding(const Run& run) const {
  return std::min(options_.max_target_padding_m,
                  options_.target_padding_sigmas * run.target_sigma_m);
}

collision::Scene GrabController::BuildScene(const Run& run, int* grasp_index,
                                            double target_padding_m) const {
  collision::Scene scene;
  *grasp_index = -1;
  for (const perception::Target& t : run.detection.targets) {
    if (t.shape != perception::TargetShape::kCircle) continue;
    collision::CylinderObstacle c = TargetObstacle(
        "cylinder " + std::to_string(scene.cylinders.size()), t.center_arm_m, t.radius_m);
    if (*grasp_index < 0 &&
        (t.center_arm_m - run.target_xy_m).norm() <= options_.target_association_m) {
      *grasp_index = static_cast<int>(scene.cylinders.size());
      // The track's estimate is newer than any one detection.
      c = TargetObstacle("target", run.target_xy_m, t.radius_m + target_padding_m);
    }
    scene.cylinders.push_back(c);
  }
  if (*grasp_index < 0) {
    *grasp_index = static_cast<int>(scene.cylinders.size());
    scene.cylinders.push_back(
        TargetObstacle("target", run.target_xy_m, run.target_radius_m + target_padding_m));
  }
  return scene;
}

}  // namespace armplan::grab
