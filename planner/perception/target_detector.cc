// Our detector: adaptive-breakpoint segmentation, circle/line fits, verdicts, the chosen target.
#include "planner/perception/target_detector.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "common/str_format.h"
#include "planner/perception/circle_fit.h"

namespace armplan::perception {
namespace {

std::string Mm(double m) { return StrFormat("%.3f m", m); }

double LargestEigenvalue(const Eigen::Matrix2d& m) {
  const double tr = m.trace(), det = m.determinant();
  const double disc = std::sqrt(std::max(0.25 * tr * tr - det, 0.0));
  return 0.5 * tr + disc;
}

// Valid rays as points in the LIDAR frame, in ray order. cos/sin by rotation recurrence,
// re-anchored every 128 rays: ~30x cheaper than sincos per ray at < 1e-14 rad drift.
void ValidRayPoints(const LaserScan& scan, double max_range_m, std::vector<Eigen::Vector2d>* points,
                    std::vector<std::uint32_t>* ray_of_point) {
  const std::size_t n = scan.ranges_m.size();
  points->reserve(n);
  ray_of_point->reserve(n);
  const double dc = std::cos(scan.angle_increment_rad), ds = std::sin(scan.angle_increment_rad);
  double c = 0, s = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (i % 128 == 0) {
      c = std::cos(RayAngle(scan, i));
      s = std::sin(RayAngle(scan, i));
    } else {
      const double c_next = c * dc - s * ds;
      s = s * dc + c * ds;
      c = c_next;
    }
    const double r = scan.ranges_m[i];
    // ClassifyRay's test, inlined: NaN fails both comparisons.
    const bool valid = r >= scan.range_min_m && r <= scan.range_max_m && r <= max_range_m &&
                       (scan.ray_status.empty() || scan.ray_status[i] == RayStatus::kValid);
    if (!valid) continue;
    points->emplace_back(r * c, r * s);
    ray_of_point->push_back(static_cast<std::uint32_t>(i));
  }
}

// Borges & Aldon's adaptive threshold for points k rays apart: r sin(k dphi) /
// sin(lambda - k dphi) + noise; the factors for k = 1 .. max_gap + 1, computed once.
class BreakpointTest {
 public:
  BreakpointTest(const LaserScan& scan, const DetectorOptions& o,
                 const std::vector<Eigen::Vector2d>& points,
                 const std::vector<std::uint32_t>& ray_of_point)
      : scan_(scan),
        points_(points),
        ray_of_point_(ray_of_point),
        max_rays_(static_cast<std::size_t>(std::max(o.max_gap_rays, 0)) + 1),
        noise_m_(4 * o.range_sigma_m) {  // 4 sigma of one range is 2.8 sigma of a difference
    for (std::size_t k = 1; k <= std::min<std::size_t>(max_rays_, factor_.size() - 1); ++k) {
      const double dphi = static_cast<double>(k) * scan.angle_increment_rad;
      factor_[k] = std::sin(dphi) / std::sin(o.breakpoint_lambda_rad - dphi);
    }
  }

  //! True when points a < b do not lie on one surface.
  bool Breaks(std::size_t a, std::size_t b) const {
    const std::uint32_t rays = ray_of_point_[b] - ray_of_point_[a];
    if (rays > max_rays_ || rays >= factor_.size()) return true;
    const double d_max = scan_.ranges_m[ray_of_point_[a]] * factor_[rays] + noise_m_;
    return (points_[b] - points_[a]).squaredNorm() > d_max * d_max;
  }

 private:
  const LaserScan& scan_;
  const std::vector<Eigen::Vector2d>& points_;
  const std::vector<std::uint32_t>& ray_of_point_;
  std::size_t max_rays_;
  double noise_m_;
  std::array<double, 8> factor_{};
};

// The last ray still on the object beyond a segment end, when that end is a silhouette (the
// next ray sees nothing or a surface far behind), or -1 (an occluder, the field's edge).
// Rays grazing the object may have split off as a short tail of rising ranges: walk over it.
long SilhouetteRay(const LaserScan& scan, const DetectorOptions& o, std::size_t edge_ray, int dir) {
  const double background_jump_m = std::max(0.05, 5 * o.range_sigma_m);
  const long n = static_cast<long>(scan.ranges_m.size());
  long last = static_cast<long>(edge_ray);
  for (int step = 0; step < 4; ++step) {
    const long nb = last + dir;
    if (nb < 0 || nb >= n) return -1;
    const std::size_t i = static_cast<std::size_t>(nb);
    const RayStatus st = ClassifyRay(scan, i);
    if (st != RayStatus::kValid) {
      const bool empty = st == RayStatus::kNoObject || st == RayStatus::kAboveRangeMax ||
                         st == RayStatus::kNotANumber;
      return empty ? last : -1;
    }
    const double dr = scan.ranges_m[i] - scan.ranges_m[static_cast<std::size_t>(last)];
    if (dr > background_jump_m) return last;
    if (dr < -3 * o.range_sigma_m) return -1;
    last = nb;
  }
  return -1;
}

// Whether the segment end at edge_ray is hidden by a nearer surface: the next valid ray beyond
// it (over at most max_gap_rays invalid ones) sees something in front of the segment's end.
bool OccludedEnd(const LaserScan& scan, const DetectorOptions& o, std::size_t edge_ray, int dir) {
  const long n = static_cast<long>(scan.ranges_m.size());
  const double edge_m = scan.ranges_m[edge_ray];
  for (long step = 1; step <= o.max_gap_rays + 1; ++step) {
    const long nb = static_cast<long>(edge_ray) + dir * step;
    if (nb < 0 || nb >= n) return false;
    const std::size_t i = static_cast<std::size_t>(nb);
    if (ClassifyRay(scan, i) != RayStatus::kValid) continue;
    return scan.ranges_m[i] < edge_m - 3 * o.range_sigma_m;
  }
  return false;
}

}  // namespace

std::string_view DetectionMethodName(DetectionMethod method) {
  return method == DetectionMethod::kSeed ? "seed" : "fit";
}

std::string_view TargetShapeName(TargetShape shape) {
  switch (shape) {
    case TargetShape::kCircle:
      return "circle";
    case TargetShape::kLine:
      return "line";
    case TargetShape::kEdges:
      return "edges";
    case TargetShape::kPoints:
      return "points";
  }
  return "unknown";
}

std::string_view TargetVerdictName(TargetVerdict verdict) {
  switch (verdict) {
    case TargetVerdict::kGraspable:
      return "graspable";
    case TargetVerdict::kTooFewPoints:
      return "too_few_points";
    case TargetVerdict::kFlatFace:
      return "flat_face";
    case TargetVerdict::kTooWide:
      return "too_wide";
    case TargetVerdict::kTooNarrow:
      return "too_narrow";
    case TargetVerdict::kOutOfReach:
      return "out_of_reach";
    case TargetVerdict::kFitFailed:
      return "fit_failed";
    case TargetVerdict::kArm:
      return "arm";
  }
  return "unknown";
}

std::string VerdictMessage(const Target& t) {
  switch (t.verdict) {
    case TargetVerdict::kGraspable:
      return "graspable";
    case TargetVerdict::kTooFewPoints:
      return "too few points: " + std::to_string(static_cast<int>(t.verdict_value)) +
             " valid rays; a target needs " + std::to_string(static_cast<int>(t.verdict_limit));
    case TargetVerdict::kFlatFace:
      return "flat face " + Mm(t.verdict_value) + " long, not a cylinder";
    case TargetVerdict::kTooWide:
      return "too wide: " + Mm(t.verdict_value) + " with clearance; the jaws open to " +
             Mm(t.verdict_limit);
    case TargetVerdict::kTooNarrow:
      return "too narrow: " + Mm(t.verdict_value) + "; the jaws close to " + Mm(t.verdict_limit);
    case TargetVerdict::kOutOfReach:
      return "out of reach: centre " + Mm(t.verdict_value) +
             " from the yaw axis; no level-gripper (four-vector) solution" +
             (t.verdict_limit > 0 ? "; with the gripper level it reaches " + Mm(t.verdict_limit)
                                  : std::string());
    case TargetVerdict::kFitFailed:
      return "circle fit failed";
    case TargetVerdict::kArm:
      return "the arm itself: centre " + Mm(t.verdict_value) + " from a link's crossing of the scan "
             "plane (within " + Mm(t.verdict_limit) + ")";
  }
  return "unknown";
}

TargetDetector::TargetDetector(const ArmModel& model, DetectorOptions options)
    : kinematics_(model), options_(options), jaw_range_m_(model.JawOpeningRange()) {
  const MountTransform& m = model.lidar_mount;
  mount_rotation_ << std::cos(m.yaw_rad), -std::sin(m.yaw_rad), std::sin(m.yaw_rad),
      std::cos(m.yaw_rad);
  mount_translation_m_ = Eigen::Vector2d(m.x_m, m.y_m);
  // The seed's gate: the arm's outer reach from its yaw axis, seen from the LIDAR.
  const double reach_m =
      model.geometry.shoulder_offset_m * std::cos(model.geometry.shoulder_elevation_rad) +
      kinematics_.MaxReachFromShoulder(model.GripperReachFromJawOpening(jaw_range_m_[1]));
  seed_min_range_m_ = options_.seed_min_range_m > 0 ? options_.seed_min_range_m : 0.0;
  seed_max_range_m_ = options_.seed_max_range_m > 0 ? options_.seed_max_range_m
                                                    : reach_m + mount_translation_m_.norm();
}

Eigen::Vector2d TargetDetector::SensorToArm(const Eigen::Vector2d& p) const {
  return mount_translation_m_ + mount_rotation_ * p;
}

Eigen::Vector2d TargetDetector::ArmToSensor(const Eigen::Vector2d& p) const {
  return mount_rotation_.transpose() * (p - mount_translation_m_);
}

Target TargetDetector::Rejudge(const Target& target, const Eigen::Vector2d& center_arm_m,
                               double radius_m) const {
  Target t = target;
  t.center_sensor_m = ArmToSensor(center_arm_m);
  t.center_arm_m = center_arm_m;
  t.range_m = t.center_sensor_m.norm();
  t.reach_m = center_arm_m.norm();
  if (t.shape != TargetShape::kCircle || t.verdict == TargetVerdict::kArm) return t;
  t.radius_m = radius_m;
  t.width_m = 2 * radius_m;
  t.verdict_value = t.verdict_limit = 0;
  Judge(&t);
  return t;
}

std::optional<Target> TargetDetector::FitKnownRadius(const LaserScan& scan, const Target& target,
                                                     double radius_m,
                                                     double radius_sigma_m) const {
  const DetectorOptions& o = options_;
  if (!(radius_m > 0) || target.last_ray >= scan.ranges_m.size()) return std::nullopt;
  std::vector<Eigen::Vector2d> points;
  points.reserve(target.last_ray - target.first_ray + 1);
  for (std::size_t i = target.first_ray; i <= target.last_ray; ++i) {
    if (ClassifyRay(scan, i) != RayStatus::kValid || scan.ranges_m[i] > o.max_range_m) continue;
    const double a = RayAngle(scan, i);
    points.emplace_back(scan.ranges_m[i] * std::cos(a), scan.ranges_m[i] * std::sin(a));
  }
  const std::size_t n = points.size();
  if (n < std::max<std::size_t>(o.min_points, 3)) return std::nullopt;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& p : points) mean += p;
  mean /= static_cast<double>(n);
  if (mean.norm() < 1e-9) return std::nullopt;
  // From behind the points along the line of sight (the sensor sees the near side); Gauss-Newton
  // on the geometric residuals |p - c| - r, two parameters.
  Eigen::Vector2d c = mean + radius_m * mean.normalized();
  Eigen::Matrix2d jtj = Eigen::Matrix2d::Identity();
  double rss_m2 = 0;
  bool converged = false;
  for (int iteration = 0; iteration < 30; ++iteration) {
    jtj.setZero();
    Eigen::Vector2d jte = Eigen::Vector2d::Zero();
    rss_m2 = 0;
    for (const Eigen::Vector2d& p : points) {
      const Eigen::Vector2d d = p - c;
      const double dist = d.norm();
      if (dist < 1e-9) continue;
      const Eigen::Vector2d j = -d / dist;  // d(|p - c| - r)/dc
      const double e = dist - radius_m;
      jtj += j * j.transpose();
      jte += j * e;
      rss_m2 += e * e;
    }
    if (std::abs(jtj.determinant()) < 1e-12) return std::nullopt;
    const Eigen::Vector2d step = -jtj.ldlt().solve(jte);
    c += step;
    if (step.norm() < 1e-7) {
      converged = true;
      break;
    }
  }
  // The centre must stay behind the points: a circle seen from inside is no cylinder.
  if (!converged || c.norm() <= mean.norm()) return std::nullopt;
  // A circle of that radius shows at most 2 r across the line of sight (plus the noise), and it
  // must explain the ranges, the sensor's noise model, within the noise: chi^2_{n-2}.
  const Eigen::Vector2d across(-c.y(), c.x());
  double lo_m = std::numeric_limits<double>::infinity(), hi_m = -lo_m;
  for (const Eigen::Vector2d& p : points) {
    const double s = p.dot(across) / c.norm();
    lo_m = std::min(lo_m, s);
    hi_m = std::max(hi_m, s);
  }
  if (hi_m - lo_m > 2 * radius_m + o.range_sigma_m) return std::nullopt;
  const double sigma2 = o.range_sigma_m * o.range_sigma_m;
  const double dof = static_cast<double>(n) - 2.0;
  const double range_rss_m2 = CircleRangeRss(points, c, radius_m);
  if (std::max(rss_m2, range_rss_m2) / sigma2 > ChiSquareQuantile(dof, o.circle_fit_z)) {
    return std::nullopt;
  }
  Target t = target;
  t.shape = TargetShape::kCircle;
  t.radius_known = true;
  t.center_sensor_m = c;
  t.radius_m = radius_m;
  t.width_m = 2 * radius_m;
  t.num_points = n;
  t.fit_rms_m = std::sqrt(rss_m2 / static_cast<double>(n));
  const Eigen::Vector2d los = c.normalized();
  const Eigen::Matrix2d cov_sensor = std::max(rss_m2 / dof, sigma2) * jtj.inverse() +
                                     radius_sigma_m * radius_sigma_m * (los * los.transpose());
  t.center_covariance_m2 = mount_rotation_ * cov_sensor * mount_rotation_.transpose();
  t.center_sigma_m = std::sqrt(LargestEigenvalue(t.center_covariance_m2));
  t.radius_sigma_m = radius_sigma_m;
  t.verdict = TargetVerdict::kGraspable;
  t.verdict_value = t.verdict_limit = 0;
  Judge(&t);
  return t;
}

StatusOr<Detection> TargetDetector::Detect(const LaserScan& scan, DetectionMethod method) const {
  return method == DetectionMethod::kSeed ? DetectSeed(scan) : DetectFit(scan);
}

void TargetDetector::Judge(Target* t) const {
  t->center_arm_m = SensorToArm(t->center_sensor_m);
  t->range_m = t->center_sensor_m.norm();
  t->reach_m = t->center_arm_m.norm();
  const double needed_m = t->width_m + options_.jaw_clearance_m;
  if (needed_m > jaw_range_m_[1]) {
    t->verdict = TargetVerdict::kTooWide;
    t->verdict_value = needed_m;
    t->verdict_limit = jaw_range_m_[1];
    return;
  }
  if (t->width_m < jaw_range_m_[0]) {
    t->verdict = TargetVerdict::kTooNarrow;
    t->verdict_value = t->width_m;
    t->verdict_limit = jaw_range_m_[0];
    return;
  }
  kinematics::FourVectorOptions ik_options;
  ik_options.jaw_opening_m = std::clamp(needed_m, jaw_range_m_[0], jaw_range_m_[1]);
  const kinematics::IkResult ik = kinematics_.SolveFourVector(t->center_arm_m, ik_options);
  if (!ik.ok()) {
    t->verdict = TargetVerdict::kOutOfReach;
    t->verdict_value = t->reach_m;
    t->verdict_limit = 0;
    for (const kinematics::IkRejection& r : ik.rejections()) {
      // A four-vector TOO_FAR gives the horizontal span the upper arm would need (value) and
      // its length (limit); the level-gripper reach from the yaw axis is the reach less the excess.
      if (r.status == kinematics::IkStatus::kTooFar && r.level_gripper &&
          (r.branch == kinematics::IkBranch::kFrontElbowUp ||
           r.branch == kinematics::IkBranch::kFrontElbowDown)) {
        t->verdict_limit = t->reach_m - (r.value - r.limit);
        break;
      }
    }
    return;
  }
  t->verdict = TargetVerdict::kGraspable;
}

void TargetDetector::MarkArm(const JointVector& q_rad, double margin_m, Detection* d) const {
  const ArmModel& model = kinematics_.model();
  const double scan_z_m = model.lidar_mount.z_m;
  const kinematics::LinkFrames f = kinematics_.Frames(
      ArmJoints{q_rad[0], q_rad[1], q_rad[2], q_rad[3]},
      model.GripperReachFromJawOpening(model.JawOpeningFromGripperAngle(q_rad[4])));
  const std::array<std::pair<Eigen::Vector3d, Eigen::Vector3d>, 3> links = {{
      {f.upper_arm.translation(), f.forearm.translation()},
      {f.forearm.translation(), f.gripper.translation()},
      {f.gripper.translation(), f.tool.translation()},
  }};
  const std::array<double, 3> radius_m = {model.collision.upper_arm.radius_m,
                                          model.collision.forearm.radius_m,
                                          std::hypot(model.geometry.gripper.palm_half_width_m,
                                                     model.geometry.gripper.palm_half_depth_m)};
  bool marked = false;
  for (std::size_t k = 0; k < links.size(); ++k) {
    const auto& [a, b] = links[k];
    const double dz = b.z() - a.z();
    if (std::abs(dz) < 1e-6) continue;  // parallel to the plane: crosses nowhere or everywhere
    const double t = (scan_z_m - a.z()) / dz;
    if (t < -0.2 || t > 1.2) continue;  // a little past the ends: the brackets and servo bodies
    const Eigen::Vector2d crossing = (a + std::clamp(t, 0.0, 1.0) * (b - a)).head<2>();
    for (Target& target : d->targets) {
      const double distance_m = (target.center_arm_m - crossing).norm();
      const double limit_m = radius_m[k] + target.radius_m + margin_m;
      if (distance_m < limit_m && target.verdict != TargetVerdict::kArm) {
        target.verdict = TargetVerdict::kArm;
        target.verdict_value = distance_m;
        target.verdict_limit = limit_m;
        marked = true;
      }
    }
  }
  if (marked) {
    d->chosen_index = -1;
    ChooseNearest(d);
  }
}

void TargetDetector::ChooseNearest(Detection* d) const {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < d->targets.size(); ++i) {
    const Target& t = d->targets[i];
    if (t.graspable() && t.reach_m < best) {
      best = t.reach_m;
      d->chosen_index = static_cast<int>(i);
    }
  }
}

StatusOr<Detection> TargetDetector::DetectFit(const LaserScan& scan) const {
  if (Status s = ValidateLaserScan(scan); !s.ok()) return s;
  const DetectorOptions& o = options_;
  std::vector<Eigen::Vector2d> points;
  std::vector<std::uint32_t> ray_of_point;
  ValidRayPoints(scan, o.max_range_m, &points, &ray_of_point);

  Detection out;
  out.method = DetectionMethod::kFit;
  const BreakpointTest breakpoint(scan, o, points, ray_of_point);
  std::size_t begin = 0;
  CircleFitOptions fit_options;
  fit_options.point_sigma_m = o.range_sigma_m;
  for (std::size_t k = 1; k <= points.size(); ++k) {
    // A break must hold against the point after too, so that one noisy range cannot split a
    // surface in two.
    if (k < points.size() && (!breakpoint.Breaks(k - 1, k) ||
                              (k + 1 < points.size() && !breakpoint.Breaks(k - 1, k + 1)))) {
      continue;
    }
    const std::span<const Eigen::Vector2d> seg(points.data() + begin, k - begin);
    Target t;
    t.first_ray = ray_of_point[begin];
    t.last_ray = ray_of_point[k - 1];
    t.num_points = seg.size();
    begin = k;
    ClassifySegment(scan, seg, fit_options, &t);
    out.targets.push_back(t);
  }
  ChooseNearest(&out);
  return out;
}

// Too few points, a flat face (long and straight, or better explained by a line than by a
// circle) or a circle, judged; t's rays and point count are set.
void TargetDetector::ClassifySegment(const LaserScan& scan, std::span<const Eigen::Vector2d> seg,
                                     const CircleFitOptions& fit_options, Target* t) const {
  const DetectorOptions& o = options_;
  if (seg.size() < o.min_points) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& p : seg) mean += p;
    t->center_sensor_m = mean / static_cast<double>(seg.size());
    t->center_arm_m = SensorToArm(t->center_sensor_m);
    t->range_m = t->center_sensor_m.norm();
    t->reach_m = t->center_arm_m.norm();
    t->verdict = TargetVerdict::kTooFewPoints;
    t->verdict_value = static_cast<double>(seg.size());
    t->verdict_limit = static_cast<double>(o.min_points);
    return;
  }
  t->occluded_ends = static_cast<int>(OccludedEnd(scan, o, t->first_ray, -1)) +
                     static_cast<int>(OccludedEnd(scan, o, t->last_ray, +1));
  const LineFit line = FitLine(seg);
  auto as_line = [&] {
    t->shape = TargetShape::kLine;
    t->center_sensor_m = line.centroid_m;
    t->center_arm_m = SensorToArm(t->center_sensor_m);
    t->range_m = t->center_sensor_m.norm();
    t->reach_m = t->center_arm_m.norm();
    t->width_m = line.length_m;
    t->radius_m = 0.5 * line.length_m;
    t->fit_rms_m = line.rms_residual_m;
    t->center_covariance_m2.setZero();
    t->center_sigma_m = t->radius_sigma_m = 0;
    t->verdict = TargetVerdict::kFlatFace;
    t->verdict_value = line.length_m;
    t->verdict_limit = 0;
    double lo = 0, hi = 0;
    for (const Eigen::Vector2d& p : seg) {
      const double s = (p - line.centroid_m).dot(line.direction);
      lo = std::min(lo, s);
      hi = std::max(hi, s);
    }
    const Eigen::Vector2d a = line.centroid_m + lo * line.direction;
    const Eigen::Vector2d b = line.centroid_m + hi * line.direction;
    // In ray order: the end nearer the segment's first point first.
    const bool swap = (seg.front() - b).norm() < (seg.front() - a).norm();
    t->face_ends_arm_m = {SensorToArm(swap ? b : a), SensorToArm(swap ? a : b)};
    t->face_end_gap_m = std::max(a.norm(), b.norm()) * scan.angle_increment_rad;
  };
  // Long and straight: a wall or a box side; no circle fit needed.
  if (line.length_m > 2 * o.max_circle_radius_m && line.rms_residual_m < 3 * o.range_sigma_m) {
    as_line();
    return;
  }
  TangentRay tangents[2];
  std::size_t num_tangents = 0;
  if (o.use_silhouette_tangents) {
    const double inc = scan.angle_increment_rad;
    const long lo = SilhouetteRay(scan, o, t->first_ray, -1);
    const long hi = SilhouetteRay(scan, o, t->last_ray, +1);
    if (lo >= 0) {
      const std::size_t r = static_cast<std::size_t>(lo);
      tangents[num_tangents++] = {RayAngle(scan, r) - 0.5 * inc,
                                  scan.ranges_m[r] * inc / std::sqrt(12.0)};
    }
    if (hi >= 0) {
      const std::size_t r = static_cast<std::size_t>(hi);
      tangents[num_tangents++] = {RayAngle(scan, r) + 0.5 * inc,
                                  scan.ranges_m[r] * inc / std::sqrt(12.0)};
    }
  }
  const CircleFit circle =
      FitCircle(seg, std::span<const TangentRay>(tangents, num_tangents), fit_options);
  const double dof = static_cast<double>(seg.size()) - 3.0;
  const double f = circle.ok && circle.rss_m2 > 0
                       ? (line.rss_m2 - circle.rss_m2) / (circle.rss_m2 / std::max(dof, 1.0))
                       : (circle.ok ? std::numeric_limits<double>::infinity() : 0.0);
  if (!circle.ok || circle.radius_m > o.max_circle_radius_m) {
    as_line();
    return;
  }
  // Curvature not significant (the F test) is not yet evidence of a flat face: a thin cylinder's
  // sagitta is about the range noise (10-16 mm at sigma = 10 mm). A flat face needs one of: a
  // segment longer than a graspable cylinder shows, the line significantly better than the
  // circle, or the circle not fitting the noise (CircleStillPlausible).
  const bool ambiguous = f < o.circle_f_threshold;
  if (ambiguous &&
      !CircleStillPlausible(seg, std::span<const TangentRay>(tangents, num_tangents), circle)) {
    as_line();
    return;
  }
  t->shape = TargetShape::kCircle;
  t->center_sensor_m = circle.center_m;
  t->radius_m = circle.radius_m;
  t->width_m = 2 * circle.radius_m;
  t->fit_rms_m = circle.rms_residual_m;
  t->center_covariance_m2 =
      mount_rotation_ * circle.covariance_m2.topLeftCorner<2, 2>() * mount_rotation_.transpose();
  t->center_sigma_m = std::sqrt(LargestEigenvalue(t->center_covariance_m2));
  t->radius_sigma_m = std::sqrt(std::max(circle.covariance_m2(2, 2), 0.0));
  Judge(t);
  // A segment kept only because it could be a cylinder stays one only when it is a target.
  if (ambiguous && !t->graspable()) as_line();
}

bool TargetDetector::CircleStillPlausible(std::span<const Eigen::Vector2d> seg,
                                          std::span<const TangentRay> tangents,
                                          const CircleFit& circle) const {
  const DetectorOptions& o = options_;
  // Both models judged by their range residuals, the sensor's noise model: a line fitted across
  // the points would turn along the rays when the noise is larger than the segment is wide.
  const LineFit line = FitLineAlongRays(seg);
  // Longer than the widest cylinder the jaws span shows (its chord is at most 2 r).
  if (line.length_m + o.jaw_clearance_m > jaw_range_m_[1]) return false;
  const double sigma2 = o.range_sigma_m * o.range_sigma_m;
  // The circle at its best under the same noise model: the fitted one or, with both
  // silhouettes, the one between them with the least range residuals.
  const double rss_circle = std::min(CircleRangeRss(seg, circle.center_m, circle.radius_m),
                                     SilhouetteCircleRangeRss(seg, tangents));
  // The silhouettes pin the circle's radius, so a flat face shows as a circle with larger range
  // residuals than the line; (rss_circle - rss_line) / sigma^2 is then significant at
  // chi^2_1(0.99) = 6.63 (a one-parameter difference: the circle's curvature).
  if ((rss_circle - line.rss_m2) / sigma2 > o.flat_face_chi2_1) return false;
  // The circle must explain the ranges to within the noise: rss / sigma^2 <= chi^2_{n-3}.
  const double dof = static_cast<double>(seg.size()) - 3.0;
  return dof >= 1 && rss_circle / sigma2 <= ChiSquareQuantile(dof, o.circle_fit_z);
}

double ChiSquareQuantile(double dof, double z) {
  // Wilson-Hilferty: (chi^2_k / k)^(1/3) is about normal, mean 1 - 2/(9k), variance 2/(9k).
  const double v = 2.0 / (9.0 * dof);
  const double c = 1.0 - v + z * std::sqrt(v);
  return dof * c * c * c;
}

}  // namespace armplan::perception
