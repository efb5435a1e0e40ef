// Phase-plane time parameterisation on a fine grid along the path, then resampling.
#include "planner/motion/time_parameterization.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

#include "common/str_format.h"
#include "planner/motion/internal/joint_path.h"

namespace armplan::motion {
namespace {

// Grid step along the path in joint space [rad]: at most 0.01 rad and at least 200 steps per
// path, so that switching points missed between grid points cost well under 1 % of the time.
constexpr double kGridStepRad = 0.01;
constexpr int kMinGridSteps = 200;
// A trajectory longer than this many control periods is refused (limits scaled to nearly
// nothing: the fuzzer's 1e-300 velocity scaling made a 4e162 s path overflow the sample count).
constexpr double kMaxSamples = 1e6;

struct Grid {
  std::vector<ArmJoints> q;
  std::vector<double> s;  // arc length in joint space [rad]
  std::vector<double> x;  // sdot^2 at each grid point
};

Grid MakeGrid(const std::vector<ArmJoints>& waypoints) {
  Grid g;
  double total = 0;
  for (std::size_t w = 1; w < waypoints.size(); ++w)
    total += JointDistance(waypoints[w - 1], waypoints[w]);
  const double step = std::min(kGridStepRad, total / kMinGridSteps);
  g.q.push_back(waypoints.front());
  g.s.push_back(0);
  for (std::size_t w = 1; w < waypoints.size(); ++w) {
    const ArmJoints& a = waypoints[w - 1];
    const ArmJoints& b = waypoints[w];
    const double len = JointDistance(a, b);
    if (len < 1e-12) continue;
    const int n = std::max(1, static_cast<int>(std::ceil(len / step)));
    for (int k = 1; k <= n; ++k) {
      const double t = static_cast<double>(k) / n;
      g.q.push_back(k < n ? Lerp(a, b, t) : b);  // the waypoint itself, exactly, at k == n
      g.s.push_back(g.s.back() + len / n);
    }
  }
  return g;
}

// The path's derivatives at each grid point, q'(s) (central differences) and q''(s) (0 at the
// ends).
void PathDerivatives(const Grid& g, std::vector<ArmJoints>* d1, std::vector<ArmJoints>* d2) {
  const std::size_t n = g.q.size();
  d1->assign(n, ArmJoints{});
  d2->assign(n, ArmJoints{});
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t lo = k == 0 ? 0 : k - 1, hi = k + 1 == n ? n - 1 : k + 1;
    const double ds_m = k == 0 ? 0 : g.s[k] - g.s[k - 1];
    const double ds_p = k + 1 == n ? 0 : g.s[k + 1] - g.s[k];
    for (std::size_t i = 0; i < kNumArmJoints; ++i) {
      (*d1)[k][i] = (g.q[hi][i] - g.q[lo][i]) / (g.s[hi] - g.s[lo]);
      if (ds_m > 0 && ds_p > 0) {
        const double back = (g.q[k][i] - g.q[k - 1][i]) / ds_m;
        const double fwd = (g.q[k + 1][i] - g.q[k][i]) / ds_p;
        (*d2)[k][i] = (fwd - back) / (0.5 * (ds_m + ds_p));
      }
    }
  }
}

// Forward/backward pass for x = sdot^2 with q'' from finite differences on the grid; a corner
// shows up as a large q'' at its grid point and so caps the speed there.
void PhasePlane(const JointLimits& lim, Grid* g) {
  const std::size_t n = g->q.size();
  std::vector<ArmJoints> d1, d2;
  PathDerivatives(*g, &d1, &d2);
  std::vector<double> x_max(n, std::numeric_limits<double>::infinity());
  for (std::size_t k = 0; k < n; ++k) {
    for (std::size_t i = 0; i < kNumArmJoints; ++i) {
      const double v = lim.max_velocity_rad_per_s[i], a = lim.max_acceleration_rad_per_s2[i];
      if (std::abs(d1[k][i]) > 1e-12) x_max[k] = std::min(x_max[k], v * v / (d1[k][i] * d1[k][i]));
      // Half the acceleration budget goes to the curvature term, half to speeding up.
      if (std::abs(d2[k][i]) > 1e-12) x_max[k] = std::min(x_max[k], 0.5 * a / std::abs(d2[k][i]));
    }
  }
  // Bounds on sddot given x at grid point k.
  auto u_bounds = [&](std::size_t k, double x, double* u_lo, double* u_hi) {
    *u_lo = -std::numeric_limits<double>::infinity();
    *u_hi = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < kNumArmJoints; ++i) {
      const double a = lim.max_acceleration_rad_per_s2[i], p = d1[k][i], c = d2[k][i] * x;
      if (std::abs(p) < 1e-12) continue;
      double lo = (-a - c) / p, hi = (a - c) / p;
      if (p < 0) std::swap(lo, hi);
      *u_lo = std::max(*u_lo, lo);
      *u_hi = std::min(*u_hi, hi);
    }
  };
  g->x.assign(n, 0);
  for (std::size_t k = 0; k + 1 < n; ++k) {
    double lo, hi;
    u_bounds(k, g->x[k], &lo, &hi);
    const double ds = g->s[k + 1] - g->s[k];
    g->x[k + 1] = std::clamp(g->x[k] + 2 * ds * hi, 0.0, x_max[k + 1]);
  }
  g->x[n - 1] = 0;
  for (std::size_t k = n - 1; k > 0; --k) {
    double lo, hi;
    u_bounds(k, g->x[k], &lo, &hi);
    const double ds = g->s[k] - g->s[k - 1];
    g->x[k - 1] = std::min(g->x[k - 1], std::max(0.0, g->x[k] - 2 * ds * lo));
  }
}

// Samples the grid's profile every dt, with every x divided by scale^2 (time stretched by scale).
JointTrajectory Resample(const Grid& g, double dt, double scale) {
  JointTrajectory traj;
  const std::size_t n = g.q.size();
  std::vector<double> t(n, 0);
  for (std::size_t k = 1; k < n; ++k) {
    const double v = (std::sqrt(g.x[k - 1]) + std::sqrt(g.x[k])) / scale;
    const double ds = g.s[k] - g.s[k - 1];
    // No speed over a stretch of path (limits so small that sdot^2 underflowed): it would take
    // forever, and the duration check below refuses it.
    t[k] = t[k - 1] + (ds <= 0 ? 0 : v > 0 ? 2 * ds / v : std::numeric_limits<double>::infinity());
  }
  traj.duration_s = t[n - 1];
  if (!(traj.duration_s / dt < kMaxSamples)) return traj;  // no points: the caller refuses it
  const int samples = static_cast<int>(std::floor(traj.duration_s / dt + 1e-9));
  traj.points.reserve(samples + 2);
  std::size_t k = 0;
  for (int j = 0; j <= samples + 1; ++j) {
    const double time = j <= samples ? j * dt : traj.duration_s;
    if (j == samples + 1 && traj.duration_s - samples * dt < 1e-9) break;
    while (k + 2 < n && t[k + 1] <= time) ++k;
    TrajectoryPoint p;
    p.time_from_start_s = time;
    if (n == 1) {
      p.positions_rad = g.q[0];
      traj.points.push_back(p);
      continue;
    }
    // Constant sddot on the interval: s(tau) = s_k + sdot_k tau + u tau^2 / 2.
    const double ds = g.s[k + 1] - g.s[k];
    const double v0 = std::sqrt(g.x[k]) / scale, v1 = std::sqrt(g.x[k + 1]) / scale;
    const double h = t[k + 1] - t[k];
    const double tau = std::clamp(time - t[k], 0.0, h);
    const double u = h > 0 ? (v1 - v0) / h : 0;
    const double s_in = std::min(ds, v0 * tau + 0.5 * u * tau * tau);
    const double sdot = v0 + u * tau;
    const double f = ds > 0 ? s_in / ds : 0;
    for (std::size_t i = 0; i < kNumArmJoints; ++i) {
      const double dq = g.q[k + 1][i] - g.q[k][i];
      p.positions_rad[i] = g.q[k][i] + f * dq;
      p.velocities_rad_per_s[i] = ds > 0 ? dq / ds * sdot : 0;
    }
    traj.points.push_back(p);
  }
  traj.points.back().positions_rad = g.q.back();
  traj.points.back().velocities_rad_per_s = {};
  return traj;
}

// Largest ratio of velocity to its limit and of sample-to-sample acceleration to its limit.
void Worst(const JointTrajectory& t, const JointLimits& lim, double* v_ratio, double* a_ratio) {
  *v_ratio = 0;
  *a_ratio = 0;
  for (std::size_t j = 0; j < t.points.size(); ++j) {
    for (std::size_t i = 0; i < kNumArmJoints; ++i) {
      *v_ratio = std::max(
          *v_ratio, std::abs(t.points[j].velocities_rad_per_s[i]) / lim.max_velocity_rad_per_s[i]);
      if (j == 0) continue;
      const double h = t.points[j].time_from_start_s - t.points[j - 1].time_from_start_s;
      if (h <= 0) continue;
      const double a =
          (t.points[j].velocities_rad_per_s[i] - t.points[j - 1].velocities_rad_per_s[i]) / h;
      *a_ratio = std::max(*a_ratio, std::abs(a) / lim.max_acceleration_rad_per_s2[i]);
    }
  }
}

}  // namespace

JointLimits LimitsFromModel(const ArmModel& model, double velocity_scaling,
                            double acceleration_scaling) {
  JointLimits l;
  for (std::size_t i = 0; i < kNumArmJoints; ++i) {
    l.max_velocity_rad_per_s[i] =
        std::min(model.joints[i].max_velocity_rad_per_s, kAx18MaxVelocityRadPerS) *
        velocity_scaling;
    l.max_acceleration_rad_per_s2[i] =
        model.joints[i].max_acceleration_rad_per_s2 * acceleration_scaling;
  }
  return l;
}

StatusOr<JointTrajectory> TimeParameterize(const std::vector<ArmJoints>& waypoints,
                                           const JointLimits& limits, double control_period_s) {
  if (waypoints.empty()) return InvalidArgumentError("path: expected at least 1 waypoint, got 0");
  if (!std::isfinite(control_period_s) || control_period_s <= 0 || control_period_s > 1) {
    return InvalidArgumentError("control period: expected a value in (0, 1] s, got " +
                                StrFormat("%.6g", control_period_s));
  }
  for (std::size_t i = 0; i < kNumArmJoints; ++i) {
    const double v = limits.max_velocity_rad_per_s[i], a = limits.max_acceleration_rad_per_s2[i];
    if (!std::isfinite(v) || v <= 0 || !std::isfinite(a) || a <= 0) {
      return InvalidArgumentError("limits of " + std::string(JointName(i)) +
                                  ": expected positive velocity and acceleration, got " +
                                  StrFormat("%.6g", v) + " rad/s and " + StrFormat("%.6g", a) +
                                  " rad/s^2");
    }
  }
  Grid g = MakeGrid(waypoints);
  if (g.q.size() == 1) {
    JointTrajectory t;
    t.points.push_back({0.0, g.q[0], {}});
    return t;
  }
  PhasePlane(limits, &g);
  // The grid profile meets the limits between grid points; sampling at the control rate can
  // still see a corner as a velocity step, so stretch time until every sample is inside.
  double scale = 1;
  for (int attempt = 0; attempt < 8; ++attempt) {
    JointTrajectory t = Resample(g, control_period_s, scale);
    if (t.points.empty()) {
      return InvalidArgumentError(StrFormat(
          "limits: the path would last %.6g s at them, expected at most %.6g control periods "
          "of %.6g s",
          t.duration_s, kMaxSamples, control_period_s));
    }
    double v_ratio, a_ratio;
    Worst(t, limits, &v_ratio, &a_ratio);
    if (v_ratio <= 1 + 1e-9 && a_ratio <= 1 + 1e-9) return t;
    scale *= std::max({v_ratio, std::sqrt(a_ratio), 1.0}) * 1.01;
  }
  return InternalError("time parameterisation: limits still exceeded after 8 time stretches");
}

double RestToRestDuration(double distance, double max_velocity, double max_acceleration) {
  const double d = std::abs(distance);
  if (d <= 0 || max_velocity <= 0 || max_acceleration <= 0) return 0;
  const double v = max_velocity, a = max_acceleration;
  return d > v * v / a ? d / v + v / a : 2 * std::sqrt(d / a);
}

double MinimumPathDuration(const std::vector<ArmJoints>& waypoints, const JointLimits& limits) {
  if (waypoints.size() < 2) return 0;
  const Grid g = MakeGrid(waypoints);
  const std::size_t n = g.q.size();
  if (n < 2) return 0;
  std::vector<ArmJoints> d1, d2;
  PathDerivatives(g, &d1, &d2);
  // The range of sddot that keeps every joint within its acceleration at (k, x = sdot^2); empty
  // (lo > hi) above the maximum-velocity curve.
  auto u_bounds = [&](std::size_t k, double x, double* u_lo, double* u_hi) {
    *u_lo = -std::numeric_limits<double>::infinity();
    *u_hi = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < kNumArmJoints; ++i) {
      const double a = limits.max_acceleration_rad_per_s2[i], p = d1[k][i], c = d2[k][i] * x;
      if (std::abs(p) < 1e-12) {
        if (std::abs(c) > a) {  // no sddot helps a joint the path does not move
          *u_lo = std::numeric_limits<double>::infinity();
          *u_hi = -std::numeric_limits<double>::infinity();
        }
        continue;
      }
      double lo = (-a - c) / p, hi = (a - c) / p;
      if (p < 0) std::swap(lo, hi);
      *u_lo = std::max(*u_lo, lo);
      *u_hi = std::min(*u_hi, hi);
    }
  };
  // The maximum-velocity curve: the velocity limits, then the largest x at which some sddot
  // keeps every joint within its acceleration (the feasible x form an interval from 0: bisect).
  std::vector<double> x_max(n, std::numeric_limits<double>::infinity());
  for (std::size_t k = 0; k < n; ++k) {
    for (std::size_t i = 0; i < kNumArmJoints; ++i) {
      const double v = limits.max_velocity_rad_per_s[i];
      if (std::abs(d1[k][i]) > 1e-12) x_max[k] = std::min(x_max[k], v * v / (d1[k][i] * d1[k][i]));
    }
    double lo, hi;
    u_bounds(k, x_max[k], &lo, &hi);
    if (lo <= hi) continue;
    double ok = 0, bad = x_max[k];
    if (!std::isfinite(bad)) bad = 1e6;
    for (int it = 0; it < 60; ++it) {
      const double mid = 0.5 * (ok + bad);
      u_bounds(k, mid, &lo, &hi);
      (lo <= hi ? ok : bad) = mid;
    }
    x_max[k] = ok;
  }
  // Forward at the largest sddot, backward at the largest deceleration, from rest to rest.
  std::vector<double> x(n, 0);
  for (std::size_t k = 0; k + 1 < n; ++k) {
    double lo, hi;
    u_bounds(k, x[k], &lo, &hi);
    const double ds = g.s[k + 1] - g.s[k];
    x[k + 1] = std::clamp(x[k] + 2 * ds * std::max(hi, 0.0), 0.0, x_max[k + 1]);
  }
  x[n - 1] = 0;
  for (std::size_t k = n - 1; k > 0; --k) {
    double lo, hi;
    u_bounds(k, x[k], &lo, &hi);
    const double ds = g.s[k] - g.s[k - 1];
    x[k - 1] = std::min(x[k - 1], std::max(0.0, x[k] - 2 * ds * std::min(lo, 0.0)));
  }
  double t = 0;
  for (std::size_t k = 1; k < n; ++k) {
    const double v = std::sqrt(x[k - 1]) + std::sqrt(x[k]);
    if (v > 0) t += 2 * (g.s[k] - g.s[k - 1]) / v;
  }
  return t;
}

int MovingSpeedUnits(double speed_rad_per_s) {
  const double rpm = std::abs(speed_rad_per_s) * 60.0 / (2 * std::numbers::pi);
  return std::clamp(static_cast<int>(std::ceil(rpm / kAx18RpmPerSpeedUnit - 1e-9)), 1,
                    kAx18MaxSpeedUnits);
}

std::vector<ServoSegment> ToServoSegments(const JointTrajectory& trajectory) {
  std::vector<ServoSegment> out;
  for (std::size_t j = 1; j < trajectory.points.size(); ++j) {
    const TrajectoryPoint& a = trajectory.points[j - 1];
    const TrajectoryPoint& b = trajectory.points[j];
    ServoSegment s;
    s.duration_s = b.time_from_start_s - a.time_from_start_s;
    s.goal_rad = b.positions_rad;
    for (std::size_t i = 0; i < kNumArmJoints; ++i) {
      const double dq = b.positions_rad[i] - a.positions_rad[i];
      s.moving_speed_units[i] = MovingSpeedUnits(s.duration_s > 0 ? dq / s.duration_s : 0);
    }
    out.push_back(s);
  }
  return out;
}

}  // namespace armplan::motion
