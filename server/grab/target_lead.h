// The lead of a moving target (issue 16, "track while moving"): the grab aims where the tracker's
// velocity carries the target by the time the jaws arrive, not where it was last seen.
#pragma once

#include <Eigen/Core>
#include <Eigen/Dense>

namespace armplan::grab {

struct LeadOptions {
  //! Slower than this the tracker's velocity is its noise on a still target: no lead [m/s].
  double min_speed_m_per_s = 0.003;
  //! The lead is clipped to this length (a velocity estimate's error grows with the time it is
  //! carried forward; the look at the pre-grasp re-plans the rest) [m].
  double max_lead_m = 0.08;
};

struct Lead {
  Eigen::Vector2d aim_m = Eigen::Vector2d::Zero();   //!< Where to grasp, arm frame [m].
  Eigen::Vector2d lead_m = Eigen::Vector2d::Zero();  //!< aim - the present estimate [m].
  double horizon_s = 0;                              //!< The time carried forward [s].
  bool clipped = false;                              //!< lead_m was cut to max_lead_m.
};

//! The target at xy_m (the estimate at now_s, seen_s its last scan's time), moving at
//! velocity_m_per_s, when the jaws arrive arrive_in_s after now_s: the velocity carried over
//! the staleness of the estimate (now_s - seen_s, when the estimate is not already carried to
//! now: pass seen_s = now_s) and the remaining time.
Lead LeadTarget(const Eigen::Vector2d& xy_m, const Eigen::Vector2d& velocity_m_per_s,
                double seen_s, double now_s, double arrive_in_s, const LeadOptions& options = {});

//! A velocity from two estimates of the target (the one a plan was made from, at from_s, and the
//! look at the pre-grasp, at to_s): the tracker's own velocity between looks the arm's motion
//! separates is its range noise over a scan (+-20 mm/s along the line of sight on a still
//! target), this one the displacement over the seconds between them.
struct TwoPointVelocity {
  Eigen::Vector2d velocity_m_per_s = Eigen::Vector2d::Zero();
  //! The displacement's squared Mahalanobis distance under the two estimates' covariances: the
  //! target moved (above GrabOptions::replan_chi2) or only their noise did; +inf when singular.
  double chi2 = 0;
  bool valid = false;  //!< to_s - from_s above min_interval_s.
};
TwoPointVelocity VelocityBetween(const Eigen::Vector2d& from_m, const Eigen::Matrix2d& from_cov_m2,
                                 double from_s, const Eigen::Vector2d& to_m,
                                 const Eigen::Matrix2d& to_cov_m2, double to_s,
                                 double min_interval_s = 0.3);

}  // namespace armplan::grab
