// "SUCCEEDED means placed": after RELEASE the grab looks at the place point in several scans
// (the arm's own segments dropped, as in every look) and judges whether the object stands there,
// upright. Pure: the detections in, the verdict out (grab_states.cc takes the scans).
//
//   PlacementVerdict v = JudgePlacement(looks, place_xy_m, radius_m, lidar_xy_m, options);
//   if (v.kind == PlacementKind::kPlaced) ...   // else v.message says where it was seen
//
// A standing cylinder cuts the scan plane in a circle: a segment no longer than its diameter
// (the visible arc), centred on its axis. A tipped tall cylinder lies below the plane (nothing
// there) or in it (a segment as long as the cylinder). The circle-vs-line decision is not
// trusted under range noise (a 15 mm cylinder at 10 mm noise often fits a line better), so the
// judgement is by the segment's extent and where its axis must be: a line's centre is on the
// near face, one radius short of the axis along the LIDAR's ray.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "planner/perception/target_detector.h"

namespace armplan::grab {

//! GrabOptions::placement; docs/GRAB.md "Checking the placement" says why each is what it is.
struct PlacementCheckOptions {
  //! Looks taken after the release. The median of their axes (per coordinate) is where the
  //! object is: a 10 mm cylinder's axis scatters by about 3 mm per look at 10 mm range noise
  //! (its arc has some 14 rays), and an outlying look is outvoted rather than averaged in.
  int scans = 5;
  //! Placed: the object stands within this of the place point for every range bias within
  //! range_bias_bound_m [m]. With no bias assumed, 12 mm
  //! off is placed and 34 mm off is off target in every one of 480 trials over four radii and
  //! three places (placement_check_test); the looks' median axis scatters by under 2 mm (1 sigma)
  //! for 10-33 mm radii at 10 mm noise (RefitNearPlace).
  double place_tolerance_m = 0.02;
  //! The LIDAR's range bias may be anything within +-this in a scene (the campaign draws it
  //! within +-10 mm; the UTM-30LX's datasheet allows +-30 mm): it moves the seen axis along the
  //! LIDAR's ray by as much, and the same bias misled the grasp, so the object can stand off by
  //! it where it is seen at the place point. Placed means within place_tolerance_m for every bias
  //! in the bound: the seen error along the ray counts this much more [m]. 0: no bias assumed
  //! (the shipped configs: at 10 mm it judged placements the twin saw within 16 mm off target).
  double range_bias_bound_m = 0;
  //! The radius is fitted at the place point within +-this of the pick's estimate (RefitNearPlace)
  //! [m]: the estimate can be wrong (the campaign's wide #0: 18 mm for a 24.8 mm cylinder), and
  //! with the estimate as the known radius the axis sat off along the LIDAR's ray by the error.
  //! An upright segment may be up to 2 (estimate + this) + upright_extent_margin_m long. 0: the
  //! estimate is the radius.
  double radius_fit_bound_m = 0.01;
  //! Segments farther than this from the place point are someone else [m].
  double search_radius_m = 0.08;
  //! A segment longer than the diameter plus this is a cylinder lying in the plane [m]: the
  //! fitted extent of a standing one scatters by a few mm at 10 mm noise.
  double upright_extent_margin_m = 0.02;
  //! Upright in at least this share of the looks (the others may miss it to noise or shadow).
  double min_upright_fraction = 0.5;
  //! The released object may still slide and rock (the campaign's wide --quick #1, #5, #6: 26-38
  //! mm off and tilting during the looks, 20-26 mm at rest): the looks go on until the median
  //! axis of the last `scans` looks agrees with that of the `scans` before them (CheckSettled),
  //! at most this long after the first look, in the grab's clock [s]. Judged on the last `scans`
  //! looks; run out, the verdict says the object had not come to rest. 0: no waiting.
  double settle_timeout_s = 1.5;
  //! At rest: the two groups' medians differ by at most this many sigma of their difference,
  //! the sigma from the looks' own scatter (successive differences, robust to a slow drift) [-].
  double settle_sigmas = 3.0;
  //! ... and at most this floor [m] when the looks scatter less (a noiseless twin's scan).
  double settle_min_motion_m = 0.002;
  //! ... and that at every look for this long [s]: a rocking cylinder's two groups agree for a
  //! moment at its turning point (wide --quick #5 judged placed at 10 mm, the truth 26 mm).
  double settle_hold_s = 0.25;
};

enum class PlacementKind {
  kPlaced,     //!< Upright within place_tolerance_m.
  kOffTarget,  //!< Upright, but farther than place_tolerance_m.
  kDropped,    //!< Nothing upright near the place point: fell, tipped or gone.
};
const char* PlacementKindName(PlacementKind kind);

struct PlacementVerdict {
  PlacementKind kind = PlacementKind::kDropped;
  Eigen::Vector2d seen_xy_m = Eigen::Vector2d::Zero();  //!< Mean axis of the upright looks.
  double error_m = 0;                                   //!< |seen - place| when seen upright [m].
  //! The farthest the object may stand from the place point given the range bias bound: the
  //! error along the LIDAR's ray grown by range_bias_bound_m [m]; judged against the tolerance.
  double worst_error_m = 0;
  //! The median radius RefitNearPlace fitted in the upright looks; 0: none fitted [m].
  double fitted_radius_m = 0;
  int looks = 0, upright = 0, lying = 0, empty = 0;
  double longest_extent_m = 0;  //!< Of the lying segments [m].
  //! The wait for the object to come to rest (settle_timeout_s): how long from the first look
  //! to the last [s], whether the last two groups agreed, how far apart they were [m].
  double waited_s = 0;
  bool at_rest = true;
  double moved_m = 0;
  std::string message;          //!< The numbers: where it was seen vs the place point.
};

//! Each segment of d (a detection of scan) whose axis, as JudgePlacement sees it, is within
//! options.search_radius_m of the place point and that is no longer than an upright object gets
//! its axis and radius from its ranges: the bearing from the segment's ends, the radius from the
//! silhouette the rays span (within options.radius_fit_bound_m of the estimate radius_m), the
//! distance by matching the mean range of the arc's central rays, which is unbiased under
//! additive range noise. A free circle fit of a 15 mm cylinder at 10 mm noise sits 5 mm toward
//! the LIDAR on average, so 20 mm off was judged placed in half the looks and 25 mm off in one in
//! ten (placement_check_test measures both ways). A segment with fewer than 3 central rays keeps
//! its fit.
void RefitNearPlace(const perception::TargetDetector& detector, const perception::LaserScan& scan,
                    const Eigen::Vector2d& place_xy_m, double radius_m,
                    const PlacementCheckOptions& options, perception::Detection* d);

//! looks: detections with the arm's segments already dropped (and RefitNearPlace applied).
//! radius_m: the object's radius as the pick estimated it (RefitNearPlace fits it). lidar_xy_m: the
//! LIDAR origin in the arm base frame.
PlacementVerdict JudgePlacement(const std::vector<perception::Detection>& looks,
                                const Eigen::Vector2d& place_xy_m, double radius_m,
                                const Eigen::Vector2d& lidar_xy_m,
                                const PlacementCheckOptions& options);

//! Whether the object near the place point has come to rest: the median axis of the last
//! options.scans looks against that of the options.scans before them (fewer looks: not
//! settled). The threshold: options.settle_sigmas sigma of the medians' difference, at least
//! options.settle_min_motion_m, along the LIDAR's ray and across it apart (the range noise is
//! along it); the per-look sigma is 1.4826 MAD / sqrt 2 of the successive differences of the
//! upright looks' axes (a slide of a few mm per look hardly moves it), a median of n looks
//! scatters about 1.25 sigma / sqrt n. No upright look in either group:
//! settled (nothing stands there to wait for); upright in one only: not settled.
struct SettleCheck {
  bool settled = false;
  double moved_m = 0;  //!< Between the two groups' medians [m].
  //! Its components along the LIDAR's ray to the place point and across it (signed) [m].
  double moved_along_m = 0, moved_across_m = 0;
  //! What each component is judged against [m].
  double threshold_along_m = 0, threshold_across_m = 0;
  //! The per-look scatter estimated from the looks, along and across the ray [m].
  double look_sigma_along_m = 0, look_sigma_across_m = 0;
  //! How long (stamps_s) the check has held up to the last look [s].
  double held_s = 0;
};
//! stamps_s: each look's time (the grab's clock); settled also needs the check to have held at
//! every look for options.settle_hold_s.
SettleCheck CheckSettled(const std::vector<perception::Detection>& looks,
                         const std::vector<double>& stamps_s, const Eigen::Vector2d& place_xy_m,
                         double radius_m, const Eigen::Vector2d& lidar_xy_m,
                         const PlacementCheckOptions& options);

//! The grab takes looks (each at stamps_s[i], the grab's clock) one by one until this is true:
//! options.scans looks with settle_timeout_s 0; else CheckSettled says settled, or
//! settle_timeout_s has passed since the first look (or scans + 100 per second of it were taken:
//! a source without stamps still ends).
bool EnoughLooks(const std::vector<perception::Detection>& looks,
                 const std::vector<double>& stamps_s, const Eigen::Vector2d& place_xy_m,
                 double radius_m, const Eigen::Vector2d& lidar_xy_m,
                 const PlacementCheckOptions& options);
//! JudgePlacement on the last options.scans looks, with the wait in v.waited_s, v.at_rest,
//! v.moved_m and the message (how long, how far the axis moved, against what at rest allows).
PlacementVerdict JudgePlacementAtRest(const std::vector<perception::Detection>& looks,
                                      const std::vector<double>& stamps_s,
                                      const Eigen::Vector2d& place_xy_m, double radius_m,
                                      const Eigen::Vector2d& lidar_xy_m,
                                      const PlacementCheckOptions& options);

}  // namespace armplan::grab
