// Constant-velocity Kalman tracking with gated nearest-neighbour association; the chase gate.
#include "planner/perception/target_tracker.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "common/str_format.h"

namespace armplan::perception {

TargetTracker::TargetTracker(TrackerOptions options, const Eigen::Vector2d& lidar_xy_m)
    : options_(options), lidar_xy_m_(lidar_xy_m) {}

const Track* TargetTracker::Find(int id) const {
  for (const Track& t : tracks_) {
    if (t.id == id) return &t;
  }
  return nullptr;
}

const Track* TargetTracker::Nearest(const Eigen::Vector2d& p) const {
  const Track* best = nullptr;
  for (const Track& t : tracks_) {
    if (!best || (t.position_m() - p).norm() < (best->position_m() - p).norm()) best = &t;
  }
  return best;
}

void TargetTracker::Predict(Track* t, double stamp_s) const {
  const double dt = std::max(stamp_s - t->stamp_s, 0.0);
  Eigen::Matrix4d f = Eigen::Matrix4d::Identity();
  f(0, 2) = f(1, 3) = dt;
  // Discrete white-noise acceleration (Bar-Shalom): q [dt^4/4 dt^3/2; dt^3/2 dt^2] per axis.
  const double q = options_.accel_sigma_m_per_s2 * options_.accel_sigma_m_per_s2;
  Eigen::Matrix4d qm = Eigen::Matrix4d::Zero();
  for (int axis = 0; axis < 2; ++axis) {
    qm(axis, axis) = q * dt * dt * dt * dt / 4;
    qm(axis, axis + 2) = qm(axis + 2, axis) = q * dt * dt * dt / 2;
    qm(axis + 2, axis + 2) = q * dt * dt;
  }
  t->state = f * t->state;
  t->covariance = f * t->covariance * f.transpose() + qm;
  t->stamp_s = stamp_s;
}

void TargetTracker::Fuse(Track* t, const TrackMeasurement* m) const {
  const long window = std::max(options_.fuse_window_scans, 1);
  if (m != nullptr) t->window.push_back(*m);
  // Only detections of the last `window` scans: a miss ages the oldest out too.
  std::erase_if(t->window,
                [&](const TrackMeasurement& w) { return w.scan_index <= scans_ - window; });
  if (t->window.empty()) return;  // keeps the last estimate
  Eigen::Matrix2d info = Eigen::Matrix2d::Zero();
  Eigen::Vector2d info_z = Eigen::Vector2d::Zero();
  double radius_sum_m = 0;
  for (const TrackMeasurement& w : t->window) {
    const Eigen::Matrix2d inv = w.covariance_m2.inverse();
    info += inv;
    info_z += inv * w.center_m;
    radius_sum_m += w.radius_m;
  }
  t->fused_noise_covariance_m2 = info.inverse();
  t->fused_covariance_m2 = t->fused_noise_covariance_m2;
  t->fused_center_m = t->fused_covariance_m2 * info_z;
  t->fused_radius_m = radius_sum_m / static_cast<double>(t->window.size());
  // The range bias moves every scan's points alike, along the line of sight from the LIDAR.
  const Eigen::Vector2d los = t->fused_center_m - lidar_xy_m_;
  if (los.norm() > 1e-9) {
    const Eigen::Vector2d u = los.normalized();
    t->fused_covariance_m2 +=
        options_.range_bias_sigma_m * options_.range_bias_sigma_m * (u * u.transpose());
  }
  const Eigen::Matrix2d& c = t->fused_covariance_m2;
  const double tr = c.trace(), det = c.determinant();
  t->fused_sigma_m = std::sqrt(0.5 * tr + std::sqrt(std::max(0.25 * tr * tr - det, 0.0)));
}

void TargetTracker::Update(const Detection& detection, double stamp_s) {
  if (stamp_s < last_stamp_s_) return;
  last_stamp_s_ = stamp_s;
  ++scans_;
  for (Track& t : tracks_) Predict(&t, stamp_s);

  // Measurements: circles (and the seed's objects) in the arm frame with their covariance.
  struct Meas {
    Eigen::Vector2d z;
    Eigen::Matrix2d r;
    double radius_m;
    std::size_t index;  // in detection.targets
    bool used = false;
  };
  std::vector<Meas> meas;
  meas.reserve(detection.targets.size());
  const double floor2 = options_.min_measurement_sigma_m * options_.min_measurement_sigma_m;
  for (std::size_t i = 0; i < detection.targets.size(); ++i) {
    const Target& t = detection.targets[i];
    if (t.shape != TargetShape::kCircle && t.shape != TargetShape::kEdges) continue;
    Eigen::Matrix2d r = t.center_covariance_m2;
    r.diagonal().array() += floor2;
    meas.push_back({t.center_arm_m, r, t.radius_m, i});
  }
  // Greedy global nearest neighbour on the Mahalanobis distance.
  struct Pair {
    double d2;
    std::size_t track, meas;
  };
  std::vector<Pair> pairs;
  for (std::size_t i = 0; i < tracks_.size(); ++i) {
    const Track& t = tracks_[i];
    for (std::size_t j = 0; j < meas.size(); ++j) {
      if (std::abs(meas[j].radius_m - t.radius_m) > options_.max_radius_change_m) continue;
      const Eigen::Vector2d innov = meas[j].z - t.position_m();
      const Eigen::Matrix2d s = t.covariance.topLeftCorner<2, 2>() + meas[j].r;
      const double d2 = innov.dot(s.inverse() * innov);
      if (d2 <= options_.gate_chi2) pairs.push_back({d2, i, j});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.d2 < b.d2; });
  std::vector<bool> track_used(tracks_.size(), false);
  for (const Pair& p : pairs) {
    if (track_used[p.track] || meas[p.meas].used) continue;
    track_used[p.track] = true;
    meas[p.meas].used = true;
    Track& t = tracks_[p.track];
    Eigen::Matrix<double, 2, 4> h = Eigen::Matrix<double, 2, 4>::Zero();
    h(0, 0) = h(1, 1) = 1;
    const Eigen::Matrix2d s = h * t.covariance * h.transpose() + meas[p.meas].r;
    const Eigen::Matrix<double, 4, 2> k = t.covariance * h.transpose() * s.inverse();
    t.state += k * (meas[p.meas].z - h * t.state);
    // Joseph form keeps the covariance symmetric positive definite.
    const Eigen::Matrix4d ikh = Eigen::Matrix4d::Identity() - k * h;
    t.covariance = ikh * t.covariance * ikh.transpose() + k * meas[p.meas].r * k.transpose();
    ++t.hits;
    t.misses = 0;
    t.radius_m += (meas[p.meas].radius_m - t.radius_m) / std::min(t.hits, 20);
    const Meas& m = meas[p.meas];
    const TrackMeasurement tm{m.z, m.r, m.radius_m, stamp_s, scans_};
    Fuse(&t, &tm);
    t.last_target = detection.targets[m.index];
    t.last_target_index = static_cast<int>(m.index);
  }
  for (std::size_t i = 0; i < tracks_.size(); ++i) {
    if (track_used[i]) continue;
    ++tracks_[i].misses;
    tracks_[i].last_target_index = -1;
    Fuse(&tracks_[i], nullptr);
  }
  std::erase_if(tracks_, [&](const Track& t) { return t.misses > options_.max_misses; });
  for (const Meas& m : meas) {
    if (m.used) continue;
    Track t;
    t.id = next_id_++;
    t.state << m.z, 0, 0;
    t.covariance = Eigen::Matrix4d::Zero();
    t.covariance.topLeftCorner<2, 2>() = m.r;
    const double v2 = options_.initial_speed_sigma_m_per_s * options_.initial_speed_sigma_m_per_s;
    t.covariance(2, 2) = t.covariance(3, 3) = v2;
    t.radius_m = m.radius_m;
    t.hits = 1;
    t.stamp_s = stamp_s;
    const TrackMeasurement tm{m.z, m.r, m.radius_m, stamp_s, scans_};
    Fuse(&t, &tm);
    t.last_target = detection.targets[m.index];
    t.last_target_index = static_cast<int>(m.index);
    tracks_.push_back(std::move(t));
  }
}

FusedChoice ChooseFusedTarget(const TargetTracker& tracker, const TargetDetector& detector,
                              std::size_t min_seen, const Eigen::Vector2d* near_m,
                              double within_m, bool require_last_scan) {
  FusedChoice best;
  double best_m = 0;
  for (const Track& track : tracker.tracks()) {
    if (track.window.size() < min_seen) continue;
    if (require_last_scan && track.last_target_index < 0) continue;
    const Target t = detector.Rejudge(track.last_target, track.fused_center_m,
                                      track.fused_radius_m);
    double key_m = 0;
    if (near_m != nullptr) {
      key_m = (t.center_arm_m - *near_m).norm();
      if (key_m > within_m) continue;
    } else {
      if (!t.graspable()) continue;
      key_m = t.reach_m;
    }
    if (best.track == nullptr || key_m < best_m) {
      best.track = &track;
      best.target = t;
      best_m = key_m;
    }
  }
  return best;
}

ChaseVerdict ChaseGate::Evaluate(const Track& target, const Eigen::Vector2d& gripper_xy_m,
                                 double now_s) {
  ChaseVerdict v;
  const double distance_m = (target.position_m() - gripper_xy_m).norm();
  if (distance_m > target.radius_m + options_.engage_margin_m) {
    // Not at the target (or retreated): a moving target may be followed (seed §3.5).
    engaged_ = holding_ = false;
    return v;
  }
  if (!engaged_) {
    engaged_ = true;
    engage_position_m_ = target.position_m();
    engage_velocity_m_per_s_ = target.velocity_m_per_s();
    engage_s_ = now_s;
  }
  v.engaged = true;
  // Where the target would be on its own, and how far beyond that it went away from the arm.
  const Eigen::Vector2d expected =
      engage_position_m_ + engage_velocity_m_per_s_ * (now_s - engage_s_);
  const Eigen::Vector2d away = target.position_m().norm() > 1e-9
                                   ? Eigen::Vector2d(target.position_m().normalized())
                                   : Eigen::Vector2d::UnitX();
  v.pushed_m = (target.position_m() - expected).dot(away);
  if (v.pushed_m > options_.max_push_m) holding_ = true;
  if (holding_) {
    v.decision = ChaseDecision::kHold;
    v.reason = StrFormat(
        "target receded %.3f m beyond its own motion once the gripper reached it "
        "(limit %.3f m): it is being pushed; not chasing (seed §4)",
        v.pushed_m, options_.max_push_m);
  }
  return v;
}

}  // namespace armplan::perception
