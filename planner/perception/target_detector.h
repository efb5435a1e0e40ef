// Finds graspable cylinders in a LaserScan, two ways: the seed's method (§3.3) kept as the
// reference, and ours (adaptive-breakpoint segmentation, circle fit with uncertainty, line fit for
// flat faces, rejection with a reason, the LIDAR mount transform, the nearest graspable chosen).
//
//   TargetDetector detector(model);                    // ArmModel from config/
//   StatusOr<Detection> d = detector.Detect(scan, DetectionMethod::kFit);
//   if (d.ok() && d->chosen()) { const Target& t = *d->chosen(); t.center_arm_m ... }
//   for (const Target& t : d->targets) std::cout << VerdictMessage(t);
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"
#include "planner/kinematics/arm_kinematics.h"
#include "planner/model/arm_model.h"
#include "planner/model/servo_map.h"
#include "planner/perception/laser_scan.h"

namespace armplan::perception {

struct CircleFitOptions;  // circle_fit.h
struct CircleFit;
struct TangentRay;

enum class DetectionMethod : std::uint8_t {
  kSeed = 0,  //!< Seed §3.3: nearest point, neighbour-jump edges, midpoint of the extremes.
  kFit = 1,   //!< Ours: segmentation + circle/line fits.
};
std::string_view DetectionMethodName(DetectionMethod method);  // "seed", "fit"

enum class TargetShape : std::uint8_t {
  kCircle = 0,  //!< A circle fit: a cylinder's cross-section.
  kLine = 1,    //!< A flat face (box side, wall).
  kEdges = 2,   //!< The seed's two extremes; no shape model.
  kPoints = 3,  //!< Too few points for any model.
};
std::string_view TargetShapeName(TargetShape shape);

//! Why a target is or is not graspable. value/limit in Target say by how much.
enum class TargetVerdict : std::uint8_t {
  kGraspable = 0,
  kTooFewPoints,  //!< value = points, limit = minimum.
  kFlatFace,      //!< A line, not a cylinder; value = face length [m].
  kTooWide,       //!< value = width + clearance [m], limit = widest jaw opening [m].
  kTooNarrow,     //!< value = width [m], limit = narrowest jaw opening [m].
  kOutOfReach,    //!< value = distance from the yaw axis [m] (four-vector IK found no solution).
  kFitFailed,     //!< The circle fit did not converge.
  kArm,           //!< The arm's own link where it crosses the scan plane (MarkArm); value =
                  //!< centre to the link's crossing, limit = link + target radius + margin [m].
};
std::string_view TargetVerdictName(TargetVerdict verdict);

struct Target {
  TargetShape shape = TargetShape::kPoints;
  std::size_t first_ray = 0, last_ray = 0;  //!< Inclusive ray indices in the scan.
  std::size_t num_points = 0;               //!< Valid rays used.
  Eigen::Vector2d center_sensor_m = Eigen::Vector2d::Zero();  //!< LIDAR frame [m].
  Eigen::Vector2d center_arm_m = Eigen::Vector2d::Zero();     //!< Arm base frame [m].
  double radius_m = 0;  //!< Circle: fitted; seed: width / 2; line: half the length [m].
  double width_m = 0;   //!< What the jaws must span: 2 r, the seed's projection [m].
  double range_m = 0;   //!< LIDAR origin to the centre [m].
  double reach_m = 0;   //!< Arm yaw axis to the centre, horizontal [m].
  //! Covariance of the centre in the arm frame [m^2]; zero for the seed (it has no model).
  Eigen::Matrix2d center_covariance_m2 = Eigen::Matrix2d::Zero();
  double center_sigma_m = 0;  //!< sqrt of the largest eigenvalue of the covariance [m].
  double radius_sigma_m = 0;  //!< [m].
  double fit_rms_m = 0;       //!< RMS residual of the shape fit [m].
  //! Segment ends (0-2) next to a nearer surface, e.g. the arm in front of the target: the
  //! object goes on behind it, so that end is no silhouette and a free fit's radius and centre
  //! are unreliable there (a short arc); FitKnownRadius fits such a target again.
  int occluded_ends = 0;
  //! The radius was given (FitKnownRadius), not fitted.
  bool radius_known = false;
  //! A line: the face's two ends (the extremes of its points along the fitted line), in ray
  //! order, arm frame [m] ...
  std::array<Eigen::Vector2d, 2> face_ends_arm_m = {Eigen::Vector2d::Zero(),
                                                    Eigen::Vector2d::Zero()};
  //! ... and how far the face may go on unseen past either end: the spacing of two rays at the
  //! farther end's range (the next ray missed it) [m].
  double face_end_gap_m = 0;
  TargetVerdict verdict = TargetVerdict::kGraspable;
  double verdict_value = 0, verdict_limit = 0;
  bool graspable() const { return verdict == TargetVerdict::kGraspable; }
};
//! "graspable", or e.g. "too wide: 0.130 m with clearance; the jaws open to 0.117 m".
std::string VerdictMessage(const Target& target);

//! The chi-square quantile with dof degrees of freedom at the standard normal quantile z
//! (Wilson-Hilferty; within 1 % for dof >= 3 at z <= 3.1).
double ChiSquareQuantile(double dof, double z);

struct Detection {
  DetectionMethod method = DetectionMethod::kFit;
  std::vector<Target> targets;  //!< Every segment (fit) or the one object (seed), in ray order.
  int chosen_index = -1;        //!< Index of the nearest graspable target, -1 for none.
  const Target* chosen() const {
    return chosen_index < 0 ? nullptr : &targets[static_cast<std::size_t>(chosen_index)];
  }
};

struct DetectorOptions {
  // Both methods.
  double jaw_clearance_m = 0.01;  //!< Width + clearance must fit the widest jaw opening [m].

  // The seed's method (§3.3).
  double seed_field_of_view_rad = std::numbers::pi;  //!< Front arc considered [rad].
  //! Range gate in the LIDAR frame [m]; <= 0 derives it from the arm's reach and mount.
  double seed_min_range_m = 0;
  double seed_max_range_m = 0;
  int seed_moving_average_rays = 5;  //!< Window of the moving-average filter (odd).
  double seed_edge_jump_m = 0.05;    //!< Neighbour range jump that marks an edge [m].

  // Ours.
  double range_sigma_m = 0.01;  //!< Range noise of the sensor [m] (UTM-30LX: ~10 mm).
  //! Adaptive breakpoint (Borges & Aldon 2004): the smallest incidence angle at which a surface
  //! still counts as continuous [rad].
  double breakpoint_lambda_rad = 10.0 * std::numbers::pi / 180.0;
  int max_gap_rays = 1;               //!< Invalid rays bridged inside one object.
  double max_range_m = 5.0;           //!< Rays beyond are background [m].
  std::size_t min_points = 5;         //!< Fewer valid rays: kTooFewPoints.
  double max_circle_radius_m = 0.25;  //!< Larger fits are flat faces [m].
  //! A segment is a circle when the circle explains it better than a line by this F statistic
  //! ((rss_line - rss_circle) / (rss_circle / (n - 3))).
  double circle_f_threshold = 2.0;
  //! Below that threshold a segment is still a circle (a thin cylinder whose sagitta is about the
  //! noise) unless the data are evidence of a flat face (TargetDetector::CircleStillPlausible):
  //! longer than the widest cylinder the jaws span shows, the line better than the circle by
  //! (rss_circle - rss_line) / range_sigma^2 > flat_face_chi2_1 (chi^2_1 at 0.99), or the
  //! circle's rss / range_sigma^2 above chi^2_{n-3} at the normal quantile circle_fit_z (3.09:
  //! 0.999). Such a circle is kept only when graspable.
  double flat_face_chi2_1 = 6.63;
  double circle_fit_z = 3.09;
  //! Use the silhouette rays (the last ray on the object next to a farther or empty ray) as
  //! tangency constraints: on a 0.25 deg grid they pin the radius far better than range noise.
  bool use_silhouette_tangents = true;
};

class TargetDetector {
 public:
  explicit TargetDetector(const ArmModel& model, DetectorOptions options = {});

  //! INVALID_ARGUMENT for a malformed scan (ValidateLaserScan); otherwise the targets found.
  StatusOr<Detection> Detect(const LaserScan& scan, DetectionMethod method) const;
  StatusOr<Detection> DetectSeed(const LaserScan& scan) const;
  StatusOr<Detection> DetectFit(const LaserScan& scan) const;

  //! Marks the targets that are the arm itself at joint angles q (base, shoulder, elbow, wrist,
  //! gripper): within link radius + target radius + margin_m of where a link's axis crosses the
  //! LIDAR's scan plane (links nearly parallel to the plane are skipped). Those become kArm, and
  //! the nearest graspable target is chosen again among the rest.
  void MarkArm(const JointVector& q_rad, double margin_m, Detection* d) const;

  //! A target judged again at another centre (arm frame) and radius, e.g. a track's fused
  //! estimate: its centre, radius, width, ranges and verdict follow; a target that is the arm
  //! (kArm) or not a circle keeps its verdict.
  Target Rejudge(const Target& target, const Eigen::Vector2d& center_arm_m, double radius_m) const;
  //! A segment of scan (target's rays, DetectFit's) fitted again as a circle of a known radius
  //! (e.g. the track's, when the arm hides part of the target): the centre by a geometric fit of
  //! the visible arc, two parameters, from behind the points along the line of sight; its
  //! covariance from the residuals (at least the range noise) plus radius_sigma_m along the line
  //! of sight; then judged. Nullopt when the segment has too few points, the fit does not
  //! converge or the circle does not explain the ranges within the noise (chi-square).
  std::optional<Target> FitKnownRadius(const LaserScan& scan, const Target& target,
                                       double radius_m, double radius_sigma_m) const;
  //! LIDAR frame -> arm base frame (the model's lidar_mount), and back.
  Eigen::Vector2d SensorToArm(const Eigen::Vector2d& p_sensor_m) const;
  Eigen::Vector2d ArmToSensor(const Eigen::Vector2d& p_arm_m) const;
  //! The LIDAR's origin in the arm base frame [m].
  Eigen::Vector2d lidar_xy_m() const { return mount_translation_m_; }
  //! The seed's range gate in the LIDAR frame actually used [m].
  double seed_min_range_m() const { return seed_min_range_m_; }
  double seed_max_range_m() const { return seed_max_range_m_; }
  const DetectorOptions& options() const { return options_; }
  const ArmModel& model() const { return kinematics_.model(); }

 private:
  // Fills the verdict of a target whose centre and width are set; circles and seed targets.
  void Judge(Target* t) const;
  void ChooseNearest(Detection* d) const;
  // DetectFit's shape and verdict for one segment of points (target_detector.cc).
  // For a segment whose curvature is not significant: true unless the data are evidence of a
  // flat face (DetectorOptions::flat_face_chi2_1).
  bool CircleStillPlausible(std::span<const Eigen::Vector2d> seg,
                            std::span<const TangentRay> tangents, const CircleFit& circle) const;
  void ClassifySegment(const LaserScan& scan, std::span<const Eigen::Vector2d> seg,
                       const CircleFitOptions& fit_options, Target* t) const;

  kinematics::ArmKinematics kinematics_;
  DetectorOptions options_;
  std::array<double, 2> jaw_range_m_;
  double seed_min_range_m_, seed_max_range_m_;
  Eigen::Matrix2d mount_rotation_;
  Eigen::Vector2d mount_translation_m_;
};

}  // namespace armplan::perception
