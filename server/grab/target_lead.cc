#include "server/grab/target_lead.h"

#include <algorithm>
#include <limits>

namespace armplan::grab {

Lead LeadTarget(const Eigen::Vector2d& xy_m, const Eigen::Vector2d& velocity_m_per_s,
                double seen_s, double now_s, double arrive_in_s, const LeadOptions& options) {
  Lead out;
  out.aim_m = xy_m;
  out.horizon_s = std::max(0.0, now_s - seen_s) + std::max(0.0, arrive_in_s);
  if (!(velocity_m_per_s.norm() >= options.min_speed_m_per_s) || !(out.horizon_s > 0)) {
    return out;
  }
  out.lead_m = velocity_m_per_s * out.horizon_s;
  if (out.lead_m.norm() > options.max_lead_m) {
    out.lead_m *= options.max_lead_m / out.lead_m.norm();
    out.clipped = true;
  }
  out.aim_m = xy_m + out.lead_m;
  return out;
}

TwoPointVelocity VelocityBetween(const Eigen::Vector2d& from_m, const Eigen::Matrix2d& from_cov_m2,
                                 double from_s, const Eigen::Vector2d& to_m,
                                 const Eigen::Matrix2d& to_cov_m2, double to_s,
                                 double min_interval_s) {
  TwoPointVelocity out;
  const double dt_s = to_s - from_s;
  if (!(dt_s > min_interval_s)) return out;
  out.valid = true;
  const Eigen::Vector2d d = to_m - from_m;
  out.velocity_m_per_s = d / dt_s;
  const Eigen::Matrix2d c = from_cov_m2 + to_cov_m2;
  out.chi2 = c.determinant() > 1e-18 ? d.dot(c.ldlt().solve(d))
                                     : std::numeric_limits<double>::infinity();
  return out;
}

}  // namespace armplan::grab
