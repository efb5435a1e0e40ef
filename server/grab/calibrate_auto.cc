// GrabController::CalibrateAuto (calibrate_auto.h): grip the tube, choose the poses by the
// calibration's condition number, visit them (planned joint moves, the tube attached), scan and
// detect the tube at each, fit, go back and let go.
//
// The sample model: the LIDAR sees the tube where it crosses the scan plane. In the twin the
// tube turns with the gripper's pitch (the paddles hold it rigidly) but not along the gripper's
// normal: it settles in the jaws leaning by a fixed angle (0.07 rad measured), so the samples
// are held_tube ones (calibration.h): the crossing is the gripper centre plus the scan plane's
// height above it times the cotangent of the tube's angle, and the fit finds the lean. Poses
// keep the gripper away from the scan plane
// (its palm would hide the tube) and every arm link that crosses the plane clear of the tube's
// bearing, and the tube's bottom above the ground and the chassis.
#include "server/grab/calibrate_auto.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>

#include "common/str_format.h"
#include "planner/calibration/tube_section.h"
#include "planner/kinematics/arm_kinematics.h"
#include "server/grab/grab_controller.h"
#include "server/grab/internal/grab_run.h"
#include "server/grab/placement_check.h"

namespace armplan::grab {
namespace {

using calibration::CalibrationOptions;
using calibration::CalibrationParam;
using calibration::CalibrationSample;
using calibration::SampleFrame;

constexpr double kJointMarginRad = 0.05;    // candidate poses stay this far inside the limits
constexpr double kPlaneClearanceM = 0.035;  // the palm (radius 0.02) stays off the scan plane
constexpr double kTubeEndMarginM = 0.03;    // the scan plane this far inside the tube's ends
// The tube's bottom above the ground and the chassis, beyond its padding: the arm settles a little
// off a pose under the tube's weight, and the next move starts from where it settled.
constexpr double kGroundMarginM = 0.04;
constexpr double kSearchRadiusM = 0.06;     // the tube's circle within this of the prediction
constexpr double kSettleS = 0.6;            // the hanging tube stops swinging
constexpr double kBearingMarginM = 0.05;    // around a link crossing the plane, and the tube
constexpr double kLiftClearanceM = 0.03;
constexpr double kTubeLeanRad = 0.1;  // the tube's lean from the tool axis, for its padding    // the tube's bottom off the ground at the start

int Idx(CalibrationParam p) { return static_cast<int>(p); }

// The arm plane's points for (q1, s): shoulder, elbow, wrist, gripper centre as (r, z) [m].
struct PlanePoints {
  Eigen::Vector2d shoulder, elbow, wrist, gripper;
};
PlanePoints ArmPlane(const ArmModel& m, double q1, double q2, double reach_m) {
  const auto& g = m.geometry;
  const double s = q1 + q2;
  PlanePoints p;
  p.shoulder = Eigen::Vector2d(g.shoulder_offset_m * std::cos(g.shoulder_elevation_rad),
                               g.shoulder_offset_m * std::sin(g.shoulder_elevation_rad));
  p.elbow = p.shoulder + g.upper_arm_m * Eigen::Vector2d(std::sin(q1), std::cos(q1));
  p.wrist = p.elbow + g.forearm_m * Eigen::Vector2d(std::cos(s), -std::sin(s));
  p.gripper = p.wrist + reach_m * Eigen::Vector2d(std::sin(s), std::cos(s));
  return p;
}

Eigen::Vector2d ToLidar(const ArmModel& m, const Eigen::Vector2d& xy) {
  const double c = std::cos(m.lidar_mount.yaw_rad), s = std::sin(m.lidar_mount.yaw_rad);
  const Eigen::Vector2d v = xy - Eigen::Vector2d(m.lidar_mount.x_m, m.lidar_mount.y_m);
  return {c * v.x() + s * v.y(), -s * v.x() + c * v.y()};
}

double WrapPi(double a) { return std::remainder(a, 2 * std::numbers::pi); }

// Why a candidate pose is no good for a sample, or "" when it is.
std::string PoseProblem(const ArmModel& m, const CalibrateAutoRequest& req, const ArmJoints& q,
                        double reach_m, double tube_padding_m) {
  for (std::size_t i = 0; i < 3; ++i) {
    const JointSpec& j = m.joints[i];
    if (q[i] < j.min_rad + kJointMarginRad || q[i] > j.max_rad - kJointMarginRad) return "limits";
  }
  const PlanePoints p = ArmPlane(m, q[1], q[2], reach_m);
  const double z_scan = m.lidar_mount.z_m, zg = p.gripper.y();
  if (std::abs(zg - z_scan) < kPlaneClearanceM) return "palm in the scan plane";
  if (zg - req.tube_below_m + kTubeEndMarginM > z_scan ||
      zg + req.tube_above_m - kTubeEndMarginM < z_scan) {
    return "tube does not cross the scan plane";
  }
  const Eigen::Vector2d dir(std::cos(q[0]), std::sin(q[0]));
  const Eigen::Vector2d tube_xy = p.gripper.x() * dir;
  const double bottom = zg - req.tube_below_m;
  if (m.collision.configured) {
    const double margin = kGroundMarginM + tube_padding_m;
    if (bottom < m.collision.ground_z_m + margin) return "tube on the ground";
    const AlignedBoxSpec& c = m.collision.chassis;
    const double pad = req.tube_radius_m + margin;
    if (bottom < c.z_max_m + margin && tube_xy.x() > c.x_min_m - pad &&
        tube_xy.x() < c.x_max_m + pad && tube_xy.y() > c.y_min_m - pad &&
        tube_xy.y() < c.y_max_m + pad) {
      return "tube over the chassis";
    }
  }
  // The tube's bearing from the LIDAR against every link that crosses the scan plane.
  const Eigen::Vector2d tube_l = ToLidar(m, tube_xy);
  if (tube_l.norm() < 0.1) return "tube too near the LIDAR";
  const double tube_half = std::atan((req.tube_radius_m + kBearingMarginM) / tube_l.norm());
  const double tube_bearing = std::atan2(tube_l.y(), tube_l.x());
  const Eigen::Vector2d chain[] = {p.shoulder, p.elbow, p.wrist, p.gripper};
  const double link_radius_m = 0.035;  // the servo bodies at the joints
  auto hides = [&](double r) {
    const Eigen::Vector2d link_l = ToLidar(m, r * dir);
    const double link_half = std::atan((link_radius_m + kBearingMarginM) / link_l.norm());
    const double sep = std::abs(WrapPi(std::atan2(link_l.y(), link_l.x()) - tube_bearing));
    return sep < tube_half + link_half;
  };
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector2d a = chain[k], b = chain[k + 1];
    if ((a.y() - z_scan) * (b.y() - z_scan) > 0) continue;  // this link stays on one side
    const double t = std::abs(b.y() - a.y()) < 1e-9 ? 0.5 : (z_scan - a.y()) / (b.y() - a.y());
    if (hides(a.x() + t * (b.x() - a.x()))) return "a link hides the tube";
  }
  // A joint's servo body reaching into the plane from just below or above it (on the twin the
  // elbow, 10 mm under the plane, left the tube 4 of its 20 rays).
  for (int k = 0; k < 3; ++k) {
    if (std::abs(chain[k].y() - z_scan) < link_radius_m && hides(chain[k].x())) {
      return "a joint hides the tube";
    }
  }
  return "";
}

CalibrationSample Predicted(const ArmModel& m, const ArmJoints& q, double jaw_m) {
  CalibrationSample s;
  s.joints_rad = q;
  s.jaw_opening_m = jaw_m;
  s.frame = SampleFrame::kLidar;
  s.held_tube = true;
  s.observed_m = calibration::PredictObservation(m, s);
  return s;
}

// The condition number of a pose set by the calibration itself (its observations as the config
// predicts them), or infinity with the reason when it refuses the set.
double Condition(const ArmModel& m, const std::vector<CalibrationSample>& set,
                 const CalibrationOptions& options, std::string* why = nullptr) {
  StatusOr<calibration::CalibrationReport> r = calibration::Calibrate(m, set, options);
  if (!r.ok()) {
    if (why) *why = r.status().message();
    return std::numeric_limits<double>::infinity();
  }
  return r->condition_number;
}

// A joint's angle as a config with other zero offsets maps the same ticks.
double Remapped(const ArmModel& from, const ArmModel& to, std::size_t joint, double q) {
  const ServoSpec& a = from.joints[joint].servos.front();
  const ServoSpec& b = to.joints[joint].servos.front();
  return q - a.direction * (b.zero_offset_ticks - a.zero_offset_ticks) * from.servo.rad_per_tick();
}

// "N candidates (tilt -0.35: n, ...; rejected: why n, ...)": what the grid left and why.
std::string CandidateSummary(const std::vector<double>& tilts, const std::vector<int>& per_tilt,
                             const std::map<std::string, int>& rejected_by) {
  int total = 0;
  std::string by_tilt, why;
  for (std::size_t i = 0; i < tilts.size(); ++i) {
    total += per_tilt[i];
    by_tilt += StrFormat("%s%+.2f: %d", by_tilt.empty() ? "" : ", ", tilts[i], per_tilt[i]);
  }
  for (const auto& [problem, n] : rejected_by) {
    why += StrFormat("%s%s %d", why.empty() ? "" : ", ", problem.c_str(), n);
  }
  return StrFormat("%d candidate poses (by gripper tilt [rad] %s; rejected: %s)", total,
                   by_tilt.c_str(), why.empty() ? "none" : why.c_str());
}

double Rms(double sum_sq, int n) { return n > 0 ? std::sqrt(sum_sq / n) : 0.0; }

// What one pose's scans saw of the tube: each scan's arc (its rays), and the circle fit's centre
// there (the section fit's start), scan frame.
struct PoseScans {
  ArmJoints joints_rad{};  // read back, as model_ maps the ticks
  std::vector<calibration::TubeArc> arcs;
  std::vector<Eigen::Vector2d> circle_centers_m;
};

// The rays of the scan that the target spans.
calibration::TubeArc ArcOf(const perception::LaserScan& scan, const perception::Target& t) {
  calibration::TubeArc arc;
  arc.first_angle_rad = perception::RayAngle(scan, t.first_ray);
  arc.angle_increment_rad = scan.angle_increment_rad;
  arc.ranges_m.reserve(t.last_ray - t.first_ray + 1);
  for (std::size_t i = t.first_ray; i <= t.last_ray && i < scan.ranges_m.size(); ++i) {
    arc.ranges_m.push_back(perception::RayValid(scan, i)
                               ? scan.ranges_m[i]
                               : std::numeric_limits<double>::quiet_NaN());
  }
  return arc;
}

// The tube's axis at a pose: the mean over its scans of the tilted tube's section fitted to the
// arc (tube_section.h), its tilt and heading from `m` at joints q (as `m` maps them) with the
// lean lean_rad. *fitted: how many scans gave a centre; nullopt when none did.
std::optional<Eigen::Vector2d> SectionAxis(const ArmModel& m, const ArmJoints& q,
                                           double lean_rad, double radius_m,
                                           const PoseScans& seen, int* fitted) {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  *fitted = 0;
  for (std::size_t k = 0; k < seen.arcs.size(); ++k) {
    const calibration::TubeSection t =
        calibration::HeldTubeSection(m, q, lean_rad, radius_m, seen.circle_centers_m[k]);
    if (std::optional<Eigen::Vector2d> c = calibration::FitTubeSection(t, seen.arcs[k])) {
      sum += *c;
      ++*fitted;
    }
  }
  if (*fitted == 0) return std::nullopt;
  return Eigen::Vector2d(sum / static_cast<double>(*fitted));
}

// The mirrored pairs' readings: at each pose both servos of a pair read the one joint, so their
// difference (as the config maps their ticks) is how far the second's zero is off the first's.
struct PairReadings {
  std::array<double, 3> sum_rad{};
  std::array<int, 3> count{};
};

void AddPairReadings(const ArmModel& m, const dynamixel::ArmFeedback& fb, PairReadings* pairs) {
  std::size_t k = 0;  // fb.servos is in config order
  for (std::size_t j = 0; j < m.joints.size(); ++j) {
    const std::vector<ServoSpec>& servos = m.joints[j].servos;
    if (j < 3 && servos.size() == 2 && k + 1 < fb.servos.size() &&
        fb.servos[k].id == servos[0].id && fb.servos[k + 1].id == servos[1].id) {
      pairs->sum_rad[j] += TicksToJoint(m.servo, servos[1], fb.servos[k + 1].position_ticks) -
                           TicksToJoint(m.servo, servos[0], fb.servos[k].position_ticks);
      ++pairs->count[j];
    }
    k += servos.size();
  }
}

// The second servo of each mirrored pair moved onto the first (the fit's zero offset is the
// first's, which the joint angle is read from): the written pair no longer fights. Whole ticks;
// the joint limits narrowed again if the move took them past the servo's ticks.
Status MatchPairs(const PairReadings& pairs, calibration::CalibrationReport* report) {
  ArmModel& m = report->model;
  const double rad_per_tick = m.servo.rad_per_tick();
  for (std::size_t j = 0; j < 3; ++j) {
    if (pairs.count[j] == 0) continue;
    const double mismatch_rad = pairs.sum_rad[j] / pairs.count[j];
    ServoSpec& second = m.joints[j].servos[1];
    const int move = static_cast<int>(std::lround(second.direction * mismatch_rad / rad_per_tick));
    if (move == 0) continue;
    const int before = second.zero_offset_ticks;
    second.zero_offset_ticks += move;
    auto change = std::find_if(report->servo_offsets.begin(), report->servo_offsets.end(),
                               [&](const calibration::ServoOffsetChange& c) {
                                 return c.id == second.id;
                               });
    if (change == report->servo_offsets.end()) {
      report->servo_offsets.push_back({second.id, before, second.zero_offset_ticks});
    } else {
      change->after_ticks = second.zero_offset_ticks;
    }
    report->notes.push_back(StrFormat(
        "joints.%s: servo %d read %.4f rad off servo %d (mean of %d poses): its zero moved %+d "
        "ticks onto the first's",
        std::string(JointName(j)).c_str(), second.id, mismatch_rad, m.joints[j].servos[0].id,
        pairs.count[j], move));
  }
  calibration::NarrowJointLimitsToTicks(&m, &report->notes);
  if (Status s = m.Validate(); !s.ok()) {
    return FailedPreconditionError("calibrate auto: the mirrored pairs matched, the model is not "
                                   "a valid config: " + s.message());
  }
  return OkStatus();
}

}  // namespace

const char* CalibratePhaseName(CalibratePhase phase) {
  switch (phase) {
    case CalibratePhase::kGripped:
      return "GRIPPED";
    case CalibratePhase::kPoseSet:
      return "POSE_SET";
    case CalibratePhase::kSample:
      return "SAMPLE";
    case CalibratePhase::kSkipped:
      return "SKIPPED";
    case CalibratePhase::kDone:
      return "DONE";
  }
  return "UNKNOWN";
}

CalibrationOptions LidarOnlyOptions(bool level_only) {
  // A held tube's lean and level poses only: the lean is a constant radial shift there, like
  // alpha; it is held too.
  CalibrationOptions o;
  o.hold[static_cast<std::size_t>(Idx(CalibrationParam::kShoulderOffset))] = true;
  o.hold[static_cast<std::size_t>(Idx(CalibrationParam::kBaseYawZero))] = true;
  // |C_new| runs along the forearm, which is along the held tube: moving the wrist along the
  // tube does not move where the tube crosses the scan plane.
  o.hold[static_cast<std::size_t>(Idx(CalibrationParam::kForearm))] = true;
  // alpha moves the shoulder by |A| d(alpha) only (2 mm for 2 deg); with the shoulder's zero free
  // the fit drove it to its bound on the twin (1.57 rad, 1-sigma 1.2 rad).
  o.hold[static_cast<std::size_t>(Idx(CalibrationParam::kShoulderElevation))] = true;
  if (level_only) {
    o.hold[static_cast<std::size_t>(Idx(CalibrationParam::kElbowZero))] = true;
    o.hold[static_cast<std::size_t>(Idx(CalibrationParam::kHeldTubeTilt))] = true;
  }
  return o;
}

CalibrationOptions LidarOnlyFitOptions(bool level_only) {
  CalibrationOptions o = LidarOnlyOptions(level_only);
  // With the priors, what the samples cannot identify is fitted too (it then stays near the
  // config, within its prior, while what the samples do see corrects it): held at the config's
  // value, |A|, alpha and |C_new|'s errors (mm, 0.02 rad) bent the elbow zero 0.08 rad off.
  for (CalibrationParam p : {CalibrationParam::kShoulderOffset, CalibrationParam::kForearm,
                             CalibrationParam::kShoulderElevation}) {
    o.hold[static_cast<std::size_t>(Idx(p))] = false;
  }
  auto prior = [&](CalibrationParam p, double sigma) {
    o.prior_sigma[static_cast<std::size_t>(Idx(p))] = sigma;
  };
  constexpr double kLengthM = 0.005, kZeroRad = 3 * std::numbers::pi / 180;
  prior(CalibrationParam::kShoulderOffset, kLengthM);
  prior(CalibrationParam::kUpperArm, kLengthM);
  prior(CalibrationParam::kForearm, kLengthM);
  prior(CalibrationParam::kShoulderElevation, 2 * std::numbers::pi / 180);
  prior(CalibrationParam::kBaseYawZero, kZeroRad);
  prior(CalibrationParam::kShoulderZero, kZeroRad);
  prior(CalibrationParam::kElbowZero, kZeroRad);
  prior(CalibrationParam::kLidarX, 0.010);
  prior(CalibrationParam::kLidarY, 0.010);
  prior(CalibrationParam::kLidarYaw, kZeroRad);
  prior(CalibrationParam::kHeldTubeTilt, 0.3);
  // The tube's section fitted to its arcs, averaged over a few scans: the fitted samples' residuals
  // are 0.2-1.3 mm on the twin (a circle of the tube's radius: 1-5 mm). With 2 mm here the priors
  // held the lean at -0.14 rad against the twin's -0.07 and seed 8's held-out residual at 0.93 mm;
  // with 1 mm, -0.08 rad and 0.79 mm (24 poses).
  o.prior_noise_m = 0.001;
  return o;
}

StatusOr<CalibrateAutoResult> GrabController::CalibrateAuto(const CalibrateAutoRequest& req,
                                                           const CalibrateSink& sink) {
  if (req.num_poses < 6 || req.num_poses > 60) {
    return InvalidArgumentError(StrFormat("poses: expected 6..60, got %d", req.num_poses));
  }
  if (req.held_out_poses < 0 || req.held_out_poses > 30) {
    return InvalidArgumentError(
        StrFormat("held_out_poses: expected 0..30, got %d", req.held_out_poses));
  }
  if (req.scans_per_pose < 1 || req.scans_per_pose > 20) {
    return InvalidArgumentError(
        StrFormat("scans_per_pose: expected 1..20, got %d", req.scans_per_pose));
  }
  if (!(req.acceleration_scaling > 0 && req.acceleration_scaling <= 1)) {
    return InvalidArgumentError(StrFormat("acceleration_scaling: expected (0, 1], got %g",
                                          req.acceleration_scaling));
  }
  if (!(req.max_tilt_rad >= 0 && req.max_tilt_rad <= 0.8)) {
    return InvalidArgumentError(
        StrFormat("max_tilt_rad: expected [0, 0.8] rad, got %g", req.max_tilt_rad));
  }
  if (!(req.tube_below_m >= 0 && req.tube_above_m >= 0 && req.tube_below_m + req.tube_above_m > 0.1 &&
        req.tube_radius_m > 0 && req.tube_radius_m < 0.1)) {
    return InvalidArgumentError(StrFormat(
        "tube: expected below + above > 0.1 m and a radius in (0, 0.1) m, got %g, %g, %g",
        req.tube_below_m, req.tube_above_m, req.tube_radius_m));
  }
  if (scans_ == nullptr) {
    return FailedPreconditionError("calibrate auto: expected a LIDAR (--lidar-port), got none");
  }
  const double t0_s = clock_.NowS();
  CalibrateAutoEvent ev;
  auto emit = [&](CalibrateAutoEvent e) {
    e.duration_s = clock_.NowS() - t0_s;
    if (sink) sink(e);
  };

  // The arm is claimed for the whole calibration (the grip, the poses, the way back); the poses
  // are chosen first, and nothing moves before they pass.
  std::string why;
  if (!TryBegin(&why, /*need_homed=*/false, "a calibration")) return FailedPreconditionError(why);
  MotionGuard guard{this};
  const ArmSnapshot snap = Snapshot();
  if (!snap.has_feedback) {
    return UnavailableError("servos: expected a read-back of the joints, got " +
                            snap.feedback_error);
  }
  const JointVector start = snap.feedback.joints_rad;
  const double reach_m = model_.GripperReachFromJawOpening(2 * req.tube_radius_m);
  // The whole tube in the planner's model: from tube_below_m below the gripper centre to
  // tube_above_m above it, along the tool's y (pointing up or down by the wrist roll at the
  // start, which every pose keeps).
  const kinematics::LinkFrames frames =
      planner_->world().kinematics().Frames(ArmPart(start), reach_m);
  const double up = frames.tool.linear().col(1).z() >= 0 ? 1.0 : -1.0;
  collision::Scene scene = req.scene;
  // Padded for its lean in the jaws (about 0.07 rad on the twin: 30 mm at the top of 0.43 m).
  const double tube_padding_m =
      options_.held_object_padding_m + kTubeLeanRad * std::max(req.tube_below_m, req.tube_above_m);
  scene.attached = collision::AttachedCylinder{
      req.tube_radius_m, req.tube_below_m + req.tube_above_m, tube_padding_m,
      up * 0.5 * (req.tube_above_m - req.tube_below_m)};
  const JointSpec& gripper = model_.joints[kGripperJoint];
  const double jaw_est_m = 2 * req.tube_radius_m;

  // Candidates: base yaw across the front, the shoulder over its range, the gripper level and
  // tilted; those where the tube is seen and stays clear of the ground.
  const bool level_only = req.max_tilt_rad == 0;
  const CalibrationOptions options = LidarOnlyOptions(level_only);
  std::vector<ArmJoints> candidates;
  std::vector<Eigen::Vector3d> features;  // for spreading the poses: (q0 / 2, q1, s)
  std::vector<double> tilts{0.0};
  if (!level_only) {
    for (int k = 1; k <= 3; ++k) {
      tilts.push_back(k * req.max_tilt_rad / 3);
      tilts.push_back(-k * req.max_tilt_rad / 3);
    }
  }
  int rejected = 0;
  std::map<std::string, int> rejected_by;  // why, how many
  std::vector<int> per_tilt(tilts.size(), 0);
  for (int i = 0; i <= 10; ++i) {
    const double q0 = -1.0 + 0.2 * i;
    // The upper arm leaning forward: leaning back it brings the tube's top over the arm and the
    // gripper next to the LIDAR (on the twin the tube then touched the upper arm).
    for (int k = 0; k <= 32; ++k) {
      const double q1 = 0.05 * k;
      for (std::size_t ti = 0; ti < tilts.size(); ++ti) {
        const double s = 0.5 * std::numbers::pi + tilts[ti];
        const ArmJoints q{q0, q1, s - q1, start[3]};
        std::string problem = PoseProblem(model_, req, q, reach_m, tube_padding_m);
        if (problem.empty()) {
          const motion::StateCheckResult check = planner_->CheckState(q, jaw_est_m, scene);
          if (!check.valid) problem = "in collision";
        }
        if (!problem.empty()) {
          ++rejected;
          ++rejected_by[problem];
          continue;
        }
        ++per_tilt[ti];
        candidates.push_back(q);
        features.emplace_back(0.5 * q0, q1, s);
      }
    }
  }
  const int wanted = req.num_poses + req.held_out_poses;
  if (static_cast<int>(candidates.size()) < wanted) {
    return FailedPreconditionError(StrFormat(
        "calibrate auto: %zu candidate poses see the tube clear of the arm and the ground "
        "(%d rejected), expected at least %d: check tube_below_m/tube_above_m against the scan "
        "plane (%.3f m); %s",
        candidates.size(), rejected, wanted, model_.lidar_mount.z_m,
        CandidateSummary(tilts, per_tilt, rejected_by).c_str()));
  }
  // Farthest-point spread, then swaps that lower the condition number.
  std::vector<int> chosen;
  std::vector<double> dist(candidates.size(), std::numeric_limits<double>::infinity());
  auto take = [&](int idx) {
    chosen.push_back(idx);
    for (std::size_t c = 0; c < candidates.size(); ++c) {
      dist[c] = std::min(dist[c], (features[c] - features[static_cast<std::size_t>(idx)]).norm());
    }
  };
  take(0);
  while (static_cast<int>(chosen.size()) < req.num_poses) {
    take(static_cast<int>(std::max_element(dist.begin(), dist.end()) - dist.begin()));
  }
  auto predicted_set = [&](const std::vector<int>& idx) {
    std::vector<CalibrationSample> set;
    set.reserve(idx.size());
    for (int i : idx) {
      set.push_back(Predicted(model_, candidates[static_cast<std::size_t>(i)], jaw_est_m));
    }
    return set;
  };
  double best = Condition(model_, predicted_set(chosen), options, &why);
  const std::size_t stride = std::max<std::size_t>(1, candidates.size() / 40);
  for (std::size_t slot = 0; slot < chosen.size(); ++slot) {
    for (std::size_t c = slot % stride; c < candidates.size(); c += stride) {
      if (std::find(chosen.begin(), chosen.end(), static_cast<int>(c)) != chosen.end()) continue;
      std::vector<int> trial = chosen;
      trial[slot] = static_cast<int>(c);
      const double k = Condition(model_, predicted_set(trial), options);
      if (k < best) {
        best = k;
        chosen = trial;
      }
    }
  }
  if (!std::isfinite(best) || best > options.max_condition_number) {
    return FailedPreconditionError("calibrate auto: no identifiable pose set among " +
                                   CandidateSummary(tilts, per_tilt, rejected_by) + ": " + why);
  }
  // Held out: spread among the rest.
  std::fill(dist.begin(), dist.end(), std::numeric_limits<double>::infinity());
  for (int i : chosen) {
    for (std::size_t c = 0; c < candidates.size(); ++c) {
      dist[c] = std::min(dist[c], (features[c] - features[static_cast<std::size_t>(i)]).norm());
    }
  }
  const std::size_t num_fit = chosen.size();
  while (static_cast<int>(chosen.size()) < wanted) {
    take(static_cast<int>(std::max_element(dist.begin(), dist.end()) - dist.begin()));
  }
  ev = {};
  ev.phase = CalibratePhase::kPoseSet;
  ev.num_poses = wanted;
  ev.condition_number = best;
  ev.message = StrFormat(
      "%zu fitted + %d held-out poses of %zu candidates; condition number %.1f (%s)", num_fit,
      req.held_out_poses, candidates.size(), best,
      level_only ? "level gripper: |C_new| and the elbow zero held"
                 : "level and tilted gripper");
  emit(ev);

  // The grip on the tube, then the poses.
  GripRequest close;
  close.action = GripAction::kClose;
  close.load_threshold = req.load_threshold;
  ASSIGN_OR_RETURN(const GripResult grip, OperateGripperClaimed(close, {}));
  if (grip.outcome != GripOutcome::kHolding) {
    if (grip.outcome == GripOutcome::kClosedOnAir || grip.outcome == GripOutcome::kContact) {
      GripRequest reopen;  // as they were
      reopen.action = GripAction::kOpen;
      reopen.open_gripper_rad = std::clamp(start[kGripperJoint], gripper.min_rad, gripper.max_rad);
      (void)OperateGripperClaimed(reopen, {});
    }
    return FailedPreconditionError("calibrate auto: expected a tube between the jaws: " +
                                   grip.message);
  }
  const double hold_rad = grip.hold_rad;
  const double jaw_m = model_.JawOpeningFromGripperAngle(
      std::clamp(grip.gripper_rad, gripper.min_rad, gripper.max_rad));
  ev = {};
  ev.phase = CalibratePhase::kGripped;
  ev.num_poses = wanted;
  ev.message = grip.message;
  emit(ev);
  CalibrateAutoResult result;
  std::vector<CalibrationSample> fit_samples, held_samples;
  std::vector<PoseScans> fit_scans, held_scans;  // what each sample's scans saw
  PairReadings pairs;
  JointVector now = start;
  now[kGripperJoint] = grip.gripper_rad;
  // The tube may stand on the ground at the start (handed in there): the move off the start and
  // the move back to it model it kLiftClearanceM (and its padding) shorter at the bottom, so that the start is
  // not taken for a collision with the ground; every pose itself has the whole tube clear.
  collision::Scene scene_at_start = scene;
  const double trim_m = kLiftClearanceM + scene.attached->padding_m;
  scene_at_start.attached->height_m -= trim_m;
  scene_at_start.attached->axis_offset_m += up * 0.5 * trim_m;
  bool at_start = true;
  auto move_to = [&](const ArmJoints& goal, double gripper_goal_rad,
                     std::string* failed) -> StatusOr<bool> {
    motion::PlanRequest plan_req = PlanFrom(now, jaw_m);
    plan_req.goal = motion::PlanGoal::Joints(goal);
    plan_req.scene = at_start ? scene_at_start : scene;
    plan_req.acceleration_scaling *= req.acceleration_scaling;
    plan_req.velocity_scaling *= std::sqrt(req.acceleration_scaling);
    const motion::PlanResult plan = Plan(plan_req);
    if (plan.code != motion::PlanCode::kSuccess) {
      *failed = std::string(motion::PlanCodeName(plan.code)) + ": " + plan.message;
      return false;
    }
    if (observer_.trajectory) observer_.trajectory(plan.trajectory, gripper_goal_rad);
    const ExecutionResult exec = executor_.Execute(
        plan.trajectory, gripper_goal_rad, [this](const dynamixel::ArmFeedback& f) { Observe(f); });
    if (exec.has_feedback) now = exec.last_feedback.joints_rad;
    if (exec.code == ExecutionCode::kFinished) return true;
    const MoveResult r = FinishMove(exec);
    if (r.outcome == MoveOutcome::kStopped) {
      result.stopped = true;
      result.message = "stopped: " + r.message;
      return false;
    }
    return InternalError("calibrate auto: " + r.message);
  };

  for (std::size_t n = 0; n < chosen.size() && !result.stopped; ++n) {
    const ArmJoints goal = candidates[static_cast<std::size_t>(chosen[n])];
    ev = {};
    ev.pose_index = static_cast<int>(n);
    ev.num_poses = wanted;
    ev.held_out = n >= num_fit;
    std::string failed;
    ASSIGN_OR_RETURN(const bool there, move_to(goal, hold_rad, &failed));
    if (there) at_start = false;
    if (result.stopped) break;
    if (!there) {
      ev.phase = CalibratePhase::kSkipped;
      ev.message = "no plan to the pose: " + failed;
      emit(ev);
      continue;
    }
    clock_.SleepUntil(clock_.NowS() + kSettleS);
    ASSIGN_OR_RETURN(const dynamixel::ArmFeedback fb, ReadNow());
    Observe(fb);
    now = fb.joints_rad;
    AddPairReadings(model_, fb, &pairs);
    CalibrationSample s = Predicted(model_, ArmPart(fb.joints_rad), jaw_m);
    const Eigen::Vector2d predicted = s.observed_m.head<2>();
    PoseScans pose_scans;
    pose_scans.joints_rad = ArmPart(fb.joints_rad);
    int seen = 0;
    std::string nearby;  // what the last scan had near the prediction, for a skipped pose
    for (int k = 0; k < req.scans_per_pose; ++k) {
      StatusOr<perception::LaserScan> scan = scans_->NextScan();
      if (!scan.ok()) return UnavailableError("LIDAR: " + scan.status().message());
      if (observer_.scan) observer_.scan(*scan);
      StatusOr<perception::Detection> d = detector_.DetectFit(*scan);
      if (!d.ok()) {
        nearby = d.status().message();
        continue;
      }
      // The tube's radius is known: its axis from the arc's ranges with it (RefitNearPlace). A
      // free circle fit sat 0-5 mm toward the LIDAR on the twin (across the line of sight it
      // was within 0.6 mm), which the fit took up in the zero offsets.
      PlacementCheckOptions refit;
      refit.search_radius_m = kSearchRadiusM;
      RefitNearPlace(detector_, *scan, detector_.SensorToArm(predicted), req.tube_radius_m, refit,
                     &*d);
      for (perception::Target& t : d->targets) {
        if (t.radius_known) t.center_sensor_m = detector_.ArmToSensor(t.center_arm_m);
      }
      nearby.clear();
      for (const perception::Target& t : d->targets) {
        const double off_m = (t.center_sensor_m - predicted).norm();
        if (off_m > 2.5 * kSearchRadiusM) continue;
        nearby += StrFormat("%s%s r %.0f mm, %d points, %.0f mm off", nearby.empty() ? "" : "; ",
                            std::string(perception::TargetShapeName(t.shape)).c_str(),
                            1e3 * t.radius_m, static_cast<int>(t.num_points), 1e3 * off_m);
      }
      const perception::Target* nearest = nullptr;
      for (const perception::Target& t : d->targets) {
        if (t.shape != perception::TargetShape::kCircle) continue;
        if (t.radius_m < 0.5 * req.tube_radius_m || t.radius_m > 2 * req.tube_radius_m) continue;
        if ((t.center_sensor_m - predicted).norm() > kSearchRadiusM) continue;
        if (!nearest || (t.center_sensor_m - predicted).norm() <
                            (nearest->center_sensor_m - predicted).norm()) {
          nearest = &t;
        }
      }
      if (nearest) {
        pose_scans.arcs.push_back(ArcOf(*scan, *nearest));
        pose_scans.circle_centers_m.push_back(nearest->center_sensor_m);
        ++seen;
      }
    }
    ev.joints_rad = fb.joints_rad;
    ev.predicted_lidar_m = predicted;
    ev.scans_used = seen;
    if (seen == 0) {
      ev.phase = CalibratePhase::kSkipped;
      ev.message = StrFormat("no circle of radius %.0f mm within %.0f mm of (%.3f, %.3f) m in %d "
                             "scans (the last one near there: %s)",
                             1e3 * req.tube_radius_m, 1e3 * kSearchRadiusM, predicted.x(),
                             predicted.y(), req.scans_per_pose,
                             nearby.empty() ? "nothing" : nearby.c_str());
      emit(ev);
      continue;
    }
    // The axis from the arcs with the tube's section as the config and no lean see it (it is
    // measured again with the fitted model and lean after the fit).
    int sections = 0;
    const std::optional<Eigen::Vector2d> axis = SectionAxis(
        model_, pose_scans.joints_rad, 0.0, req.tube_radius_m, pose_scans, &sections);
    if (!axis) {
      ev.phase = CalibratePhase::kSkipped;
      ev.message = StrFormat("the tube's circle seen in %d scans, but the tilted tube's section "
                             "fitted none of the arcs (%.0f mm from the prediction)",
                             seen, 1e3 * (pose_scans.circle_centers_m.front() - predicted).norm());
      emit(ev);
      continue;
    }
    ev.scans_used = sections;
    s.observed_m = Eigen::Vector3d(axis->x(), axis->y(), 0.0);
    ev.phase = CalibratePhase::kSample;
    ev.observed_lidar_m = s.observed_m.head<2>();
    ev.message = StrFormat("tube at (%.4f, %.4f) m, %.1f mm from the prediction",
                           s.observed_m.x(), s.observed_m.y(),
                           1e3 * (ev.observed_lidar_m - predicted).norm());
    emit(ev);
    (n < num_fit ? fit_samples : held_samples).push_back(s);
    (n < num_fit ? fit_scans : held_scans).push_back(std::move(pose_scans));
  }

  // Fit (unless stopped), then back to the start and let go.
  Status fit_status = OkStatus();
  // The samples' axes measured again with the tube's section as a fitted model and lean see it
  // (the tilt is the true joints' plus the lean: 0.05 rad of error there is 0.5 mm in the long
  // semi-axis at 0.56 rad of tilt).
  auto lean_of = [](const calibration::CalibrationReport& r) {
    return r.parameters[static_cast<std::size_t>(Idx(CalibrationParam::kHeldTubeTilt))].estimate;
  };
  auto remeasured = [&](const calibration::CalibrationReport& r,
                        std::vector<CalibrationSample> samples, const std::vector<PoseScans>& scans) {
    for (std::size_t i = 0; i < samples.size(); ++i) {
      ArmJoints q = scans[i].joints_rad;
      for (std::size_t j = 0; j < 3; ++j) q[j] = Remapped(model_, r.model, j, q[j]);
      int sections = 0;
      if (const std::optional<Eigen::Vector2d> axis =
              SectionAxis(r.model, q, lean_of(r), req.tube_radius_m, scans[i], &sections)) {
        samples[i].observed_m = Eigen::Vector3d(axis->x(), axis->y(), 0.0);
      }
    }
    return samples;
  };
  if (!result.stopped) {
    StatusOr<calibration::CalibrationReport> report =
        calibration::Calibrate(model_, fit_samples, LidarOnlyFitOptions(level_only));
    for (int pass = 0; pass < 2 && report.ok(); ++pass) {
      fit_samples = remeasured(*report, fit_samples, fit_scans);
      report = calibration::Calibrate(model_, fit_samples, LidarOnlyFitOptions(level_only));
    }
    if (report.ok()) {
      result.report = std::move(*report);
      if (Status s = MatchPairs(pairs, &*result.report); !s.ok()) {
        result.report.reset();
        fit_status = s;
      }
    } else {
      fit_status = report.status();
    }
  }
  ev = {};
  ev.phase = CalibratePhase::kDone;
  ev.final = true;
  ev.num_poses = wanted;
  if (result.report) {
    double before = 0, after = 0;
    // Before: the axes as the config sees the tube's section; after: as the fitted model does.
    const std::vector<CalibrationSample> held_after =
        remeasured(*result.report, held_samples, held_scans);
    for (std::size_t i = 0; i < held_samples.size(); ++i) {
      const CalibrationSample& s = held_samples[i];
      before += (calibration::PredictObservation(model_, s) - s.observed_m).squaredNorm();
      CalibrationSample c = held_after[i];
      for (std::size_t j = 0; j < 3; ++j) {
        c.joints_rad[j] = Remapped(model_, result.report->model, j, s.joints_rad[j]);
      }
      after += (calibration::PredictObservation(result.report->model, c, lean_of(*result.report)) -
                c.observed_m)
                   .squaredNorm();
    }
    const int rows = 2 * static_cast<int>(held_samples.size());
    ev.held_out_rms_before_m = Rms(before, rows);
    ev.held_out_rms_after_m = Rms(after, rows);
    ev.held_out_samples = static_cast<int>(held_samples.size());
    ev.report = &*result.report;
  }
  if (!result.stopped) {
    std::string failed;
    at_start = true;
    StatusOr<bool> back = move_to(ArmPart(start), hold_rad, &failed);
    if (!back.ok()) return back.status();
    if (!*back && !result.stopped) {
      log_("calibrate auto: no plan back to the start pose: " + failed);
    } else if (*back && !req.keep_holding) {
      const double open_rad = std::max(start[kGripperJoint], grip.gripper_rad + 0.2);
      (void)executor_.MoveGripper(ArmPart(start), std::min(open_rad, gripper.max_rad),
                                  motion::MovingSpeedUnits(gripper.max_velocity_rad_per_s),
                                  /*stop_on_load=*/false);
    }
  }
  ev.message = result.stopped ? result.message
               : result.report
                   ? StrFormat("fitted %zu samples; held-out residual RMS %.2f mm before, %.2f "
                               "mm after (%zu samples)",
                               fit_samples.size(), 1e3 * ev.held_out_rms_before_m,
                               1e3 * ev.held_out_rms_after_m, held_samples.size())
                   : "no fit: " + fit_status.message();
  result.num_fitted_samples = static_cast<int>(fit_samples.size());
  result.samples = fit_samples;
  result.samples.insert(result.samples.end(), held_samples.begin(), held_samples.end());
  if (!result.stopped && !result.report) result.message = ev.message;
  emit(ev);
  log_("calibrate auto: " + ev.message);
  return result;
}

}  // namespace armplan::grab
