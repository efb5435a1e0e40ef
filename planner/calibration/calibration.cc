// Calibration by nonlinear least squares. Why two solvers: NLopt LD_LBFGS (analytic gradient,
// parameter bounds) walks from the nominal model to the basin of the optimum robustly; the cost
// is a plain sum of squares, so a few Gauss-Newton steps on the same analytic Jacobian then give
// the last digits quadratically, and that Jacobian is the one the covariance needs anyway.
//
// Forward model (as planner/kinematics/forward_kinematics.cc, with q' = q + offset, s = q1'+q2'):
//   r = |A| cos(alpha) + |B| sin q1' + |C_new| cos s + D sin s
//   z = |A| sin(alpha) + |B| cos q1' - |C_new| sin s + D cos s,   D = D0 + finger reach(jaw)
//   base frame: (r cos q0', r sin q0', z);  LIDAR frame: R(-yaw_m) ((x, y) - (x_m, y_m)).
#include "planner/calibration/calibration.h"

#include <Eigen/Cholesky>
#include <Eigen/SVD>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlopt.hpp>
#include <numbers>
#include <sstream>

#include "common/str_format.h"
#include "planner/model/servo_map.h"

namespace armplan {
namespace {

constexpr int kN = kNumCalibrationParams;
using Params = std::array<double, kN>;
using Row = Eigen::Matrix<double, 1, kN>;
constexpr double kScale = 0.01;            // parameter step of order one: 1 cm or 10 mrad
constexpr double kCostScale = 1e-6;        // residuals of order 1 mm give a cost of order one
constexpr double kDistinctPoseRad = 0.02;  // two samples closer than this are one pose

int Idx(CalibrationParam p) { return static_cast<int>(p); }

// What to collect when a parameter cannot be identified.
const char* Hint(CalibrationParam p) {
  switch (p) {
    case CalibrationParam::kShoulderOffset:
    case CalibrationParam::kShoulderElevation:
      return "add arm-base-frame samples at several base_yaw angles, with the gripper both near "
             "and far from the base and at several heights";
    case CalibrationParam::kUpperArm:
      return "vary the shoulder over most of its range";
    case CalibrationParam::kForearm:
    case CalibrationParam::kPalmReach:
      return "vary the gripper's pitch (shoulder + elbow) over at least 1 rad, and the jaw "
             "opening";
    case CalibrationParam::kBaseYawZero:
      return "add arm-base-frame samples at several base_yaw angles";
    case CalibrationParam::kShoulderZero:
    case CalibrationParam::kElbowZero:
      return "vary shoulder and elbow independently (not only shoulder + elbow = pi/2)";
    case CalibrationParam::kLidarX:
    case CalibrationParam::kLidarY:
    case CalibrationParam::kLidarYaw:
      return "add LIDAR samples with the target at several places across the scan (different "
             "base_yaw and reach)";
  }
  return "add samples spread over the workspace";
}

Params NominalParams(const ArmModel& m) {
  Params p{};
  p[Idx(CalibrationParam::kShoulderOffset)] = m.geometry.shoulder_offset_m;
  p[Idx(CalibrationParam::kShoulderElevation)] = m.geometry.shoulder_elevation_rad;
  p[Idx(CalibrationParam::kUpperArm)] = m.geometry.upper_arm_m;
  p[Idx(CalibrationParam::kForearm)] = m.geometry.forearm_m;
  p[Idx(CalibrationParam::kPalmReach)] = m.geometry.gripper.palm_reach_m;
  p[Idx(CalibrationParam::kLidarX)] = m.lidar_mount.x_m;
  p[Idx(CalibrationParam::kLidarY)] = m.lidar_mount.y_m;
  p[Idx(CalibrationParam::kLidarYaw)] = m.lidar_mount.yaw_rad;
  return p;  // offsets are 0: the fit finds the correction to the model's current offsets
}

// Residual rows of one sample (3 for the base frame, 2 for the LIDAR) and their Jacobian.
struct SampleModel {
  ArmJoints q{};
  double finger_reach_m = 0;  // |D| - D0, fixed by the jaw opening
  bool lidar = false;
  Eigen::Vector3d observed = Eigen::Vector3d::Zero();
};

int Residual(const SampleModel& s, const Params& p, double* res, Row* jac) {
  using P = CalibrationParam;
  const double a = p[Idx(P::kShoulderOffset)], al = p[Idx(P::kShoulderElevation)];
  const double b = p[Idx(P::kUpperArm)], c = p[Idx(P::kForearm)];
  const double d = p[Idx(P::kPalmReach)] + s.finger_reach_m;
  const double q0 = s.q[0] + p[Idx(P::kBaseYawZero)];
  const double q1 = s.q[1] + p[Idx(P::kShoulderZero)];
  const double q2 = s.q[2] + p[Idx(P::kElbowZero)];
  const double sum = q1 + q2, ss = std::sin(sum), cs = std::cos(sum);
  const double s1 = std::sin(q1), c1 = std::cos(q1), s0 = std::sin(q0), c0 = std::cos(q0);
  const double ca = std::cos(al), sa = std::sin(al);
  const double r = a * ca + b * s1 + c * cs + d * ss;
  const double z = a * sa + b * c1 - c * ss + d * cs;
  // d(r, z)/d(param) for the planar parameters.
  Row dr = Row::Zero(), dz = Row::Zero();
  dr[Idx(P::kShoulderOffset)] = ca, dz[Idx(P::kShoulderOffset)] = sa;
  dr[Idx(P::kShoulderElevation)] = -a * sa, dz[Idx(P::kShoulderElevation)] = a * ca;
  dr[Idx(P::kUpperArm)] = s1, dz[Idx(P::kUpperArm)] = c1;
  dr[Idx(P::kForearm)] = cs, dz[Idx(P::kForearm)] = -ss;
  dr[Idx(P::kPalmReach)] = ss, dz[Idx(P::kPalmReach)] = cs;
  const double dr_ds = -c * ss + d * cs, dz_ds = -c * cs - d * ss;
  dr[Idx(P::kShoulderZero)] = b * c1 + dr_ds, dz[Idx(P::kShoulderZero)] = -b * s1 + dz_ds;
  dr[Idx(P::kElbowZero)] = dr_ds, dz[Idx(P::kElbowZero)] = dz_ds;
  const double x = r * c0, y = r * s0;
  Row dx = c0 * dr, dy = s0 * dr;
  dx[Idx(P::kBaseYawZero)] = -r * s0;
  dy[Idx(P::kBaseYawZero)] = r * c0;
  if (!s.lidar) {
    res[0] = x - s.observed.x();
    res[1] = y - s.observed.y();
    res[2] = z - s.observed.z();
    if (jac) {
      jac[0] = dx;
      jac[1] = dy;
      jac[2] = dz;
    }
    return 3;
  }
  const double yaw = p[Idx(P::kLidarYaw)], cy = std::cos(yaw), sy = std::sin(yaw);
  const double vx = x - p[Idx(P::kLidarX)], vy = y - p[Idx(P::kLidarY)];
  const double px = cy * vx + sy * vy, py = -sy * vx + cy * vy;  // R(-yaw) v
  res[0] = px - s.observed.x();
  res[1] = py - s.observed.y();
  if (jac) {
    jac[0] = cy * dx + sy * dy;
    jac[1] = -sy * dx + cy * dy;
    jac[0][Idx(P::kLidarX)] = -cy, jac[1][Idx(P::kLidarX)] = sy;
    jac[0][Idx(P::kLidarY)] = -sy, jac[1][Idx(P::kLidarY)] = -cy;
    jac[0][Idx(P::kLidarYaw)] = py, jac[1][Idx(P::kLidarYaw)] = -px;
  }
  return 2;
}

// All residuals and the Jacobian (fitted columns only when `cols` is given).
struct Fit {
  std::vector<SampleModel> samples;
  std::vector<int> free;  // indices of the fitted parameters
  Params base{};          // values of every parameter; free ones are overwritten from u
  std::array<double, kN> lower{}, upper{};
  int rows = 0;
  int evaluations = 0;

  Params FromU(const double* u) const {
    Params p = base;
    for (std::size_t k = 0; k < free.size(); ++k) p[free[k]] = base[free[k]] + kScale * u[k];
    return p;
  }

  // Sum of squared residuals [m^2]; fills r and J (physical units, fitted columns) if given.
  double Evaluate(const Params& p, Eigen::VectorXd* r, Eigen::MatrixXd* j) const {
    double ssr = 0;
    int row = 0;
    double res[3];
    Row jr[3];
    for (const SampleModel& s : samples) {
      const int n = Residual(s, p, res, j ? jr : nullptr);
      for (int k = 0; k < n; ++k, ++row) {
        ssr += res[k] * res[k];
        if (r) (*r)[row] = res[k];
        if (j) {
          for (std::size_t f = 0; f < free.size(); ++f) (*j)(row, f) = jr[k][free[f]];
        }
      }
    }
    return ssr;
  }

  static double Objective(unsigned n, const double* u, double* grad, void* data) {
    Fit& fit = *static_cast<Fit*>(data);
    ++fit.evaluations;
    Eigen::VectorXd r(fit.rows);
    Eigen::MatrixXd j(fit.rows, static_cast<int>(n));
    const double ssr = fit.Evaluate(fit.FromU(u), &r, grad ? &j : nullptr);
    if (grad) {
      const Eigen::VectorXd g = (2 * kScale / kCostScale) * (j.transpose() * r);
      for (unsigned k = 0; k < n; ++k) grad[k] = g[k];
    }
    return ssr / kCostScale;
  }
};

// Condition number of J with unit-norm columns, and the parameter pair that is worst determined.
struct Conditioning {
  double condition = 0;
  int worst = -1, partner = -1;  // indices into Fit::free
  int zero_column = -1;
};

Conditioning Condition(const Eigen::MatrixXd& j) {
  Conditioning c;
  Eigen::MatrixXd n = j;
  for (int k = 0; k < n.cols(); ++k) {
    const double norm = n.col(k).norm();
    if (norm < 1e-12) {
      c.zero_column = k;
      c.condition = std::numeric_limits<double>::infinity();
      return c;
    }
    n.col(k) /= norm;
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(n, Eigen::ComputeThinV);
  const Eigen::VectorXd& sv = svd.singularValues();
  c.condition =
      sv[sv.size() - 1] > 0 ? sv[0] / sv[sv.size() - 1] : std::numeric_limits<double>::infinity();
  const Eigen::VectorXd v = svd.matrixV().col(sv.size() - 1).cwiseAbs();
  v.maxCoeff(&c.worst);
  double second = -1;
  for (int k = 0; k < v.size(); ++k) {
    if (k != c.worst && v[k] > second) {
      second = v[k];
      c.partner = k;
    }
  }
  return c;
}

double Rms(double ssr, int rows) { return rows > 0 ? std::sqrt(ssr / rows) : 0; }

}  // namespace

const char* CalibrationParamName(CalibrationParam p) {
  switch (p) {
    case CalibrationParam::kShoulderOffset:
      return "geometry.shoulder_offset_m";
    case CalibrationParam::kShoulderElevation:
      return "geometry.shoulder_elevation_rad";
    case CalibrationParam::kUpperArm:
      return "geometry.upper_arm_m";
    case CalibrationParam::kForearm:
      return "geometry.forearm_m";
    case CalibrationParam::kPalmReach:
      return "geometry.gripper.palm_reach_m";
    case CalibrationParam::kBaseYawZero:
      return "joints.base_yaw.zero_offset_rad";
    case CalibrationParam::kShoulderZero:
      return "joints.shoulder.zero_offset_rad";
    case CalibrationParam::kElbowZero:
      return "joints.elbow.zero_offset_rad";
    case CalibrationParam::kLidarX:
      return "lidar_mount.x_m";
    case CalibrationParam::kLidarY:
      return "lidar_mount.y_m";
    case CalibrationParam::kLidarYaw:
      return "lidar_mount.yaw_rad";
  }
  return "unknown";
}

Eigen::Vector3d PredictObservation(const ArmModel& model, const CalibrationSample& sample) {
  SampleModel s{
      sample.joints_rad,
      model.GripperReachFromJawOpening(sample.jaw_opening_m) - model.geometry.gripper.palm_reach_m,
      sample.frame == SampleFrame::kLidar, Eigen::Vector3d::Zero()};
  double res[3] = {0, 0, 0};
  Residual(s, NominalParams(model), res, nullptr);
  return {res[0], res[1], s.lidar ? 0.0 : res[2]};
}

std::string CalibrationReport::Summary() const {
  std::ostringstream o;
  o << StrFormat("calibration: %d samples, %d residuals, %d parameters fitted\n", num_samples,
                 num_residuals, num_fitted);
  o << StrFormat("residual RMS: before %.3f mm, after %.3f mm", rms_before_m * 1e3,
                 rms_after_m * 1e3)
    << StrFormat(", after rounding offsets to ticks %.3f mm; worst sample %.3f mm\n",
                 rms_after_rounding_m * 1e3, max_after_m * 1e3)
    << StrFormat("condition number (normalised Jacobian): %.1f\n", condition_number);
  char line[200];
  std::snprintf(line, sizeof line, "%-34s %12s %12s %12s\n", "parameter", "nominal", "estimate",
                "1-sigma");
  o << line;
  for (const CalibrationParameterEstimate& e : parameters) {
    if (e.fitted) {
      std::snprintf(line, sizeof line, "%-34s %12.6f %12.6f %12.6f\n",
                    CalibrationParamName(e.param), e.nominal, e.estimate, e.sigma);
    } else {
      std::snprintf(line, sizeof line, "%-34s %12.6f %12s %12s\n", CalibrationParamName(e.param),
                    e.nominal, "(held)", "");
    }
    o << line;
  }
  for (const ServoOffsetChange& c : servo_offsets) {
    o << StrFormat("servo %d zero_offset_ticks: %d -> %d\n", c.id, c.before_ticks,
                   c.after_ticks);
  }
  return o.str();
}

StatusOr<CalibrationReport> Calibrate(const ArmModel& nominal,
                                      std::span<const CalibrationSample> samples,
                                      const CalibrationOptions& options) {
  using P = CalibrationParam;
  Fit fit;
  int lidar_samples = 0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const CalibrationSample& s = samples[i];
    if (!s.observed_m.allFinite() || !std::isfinite(s.jaw_opening_m) ||
        !std::all_of(s.joints_rad.begin(), s.joints_rad.end(),
                     [](double v) { return std::isfinite(v); })) {
      return InvalidArgumentError("sample " + std::to_string(i) + ": expected finite numbers");
    }
    const bool lidar = s.frame == SampleFrame::kLidar;
    lidar_samples += lidar;
    fit.samples.push_back({s.joints_rad,
                           nominal.GripperReachFromJawOpening(s.jaw_opening_m) -
                               nominal.geometry.gripper.palm_reach_m,
                           lidar, s.observed_m});
    fit.rows += lidar ? 2 : 3;
  }
  for (int k = 0; k < kN; ++k) {
    const P p = static_cast<P>(k);
    const bool mount = p == P::kLidarX || p == P::kLidarY || p == P::kLidarYaw;
    const bool offset = p == P::kBaseYawZero || p == P::kShoulderZero || p == P::kElbowZero;
    const bool fitted = mount                        ? options.fit_lidar_mount && lidar_samples > 0
                        : offset                     ? options.fit_joint_offsets
                        : p == P::kShoulderElevation ? options.fit_shoulder_elevation
                        : p == P::kPalmReach         ? options.fit_palm_reach
                                                     : options.fit_link_lengths;
    if (fitted) fit.free.push_back(k);
  }
  fit.base = NominalParams(nominal);
  const int n = static_cast<int>(fit.free.size());
  if (n == 0) return InvalidArgumentError("calibration: every parameter group is switched off");

  // --- refuse degenerate sample sets ---
  const int min_samples = std::max(6, (n + 1) / 2 + 2);
  if (static_cast<int>(samples.size()) < min_samples || fit.rows < 2 * n) {
    return InvalidArgumentError(
        "calibration: too few samples: expected at least " + std::to_string(min_samples) +
        " samples and " + std::to_string(2 * n) + " residuals for " + std::to_string(n) +
        " fitted parameters, got " + std::to_string(samples.size()) + " samples (" +
        std::to_string(fit.rows) + " residuals); collect 20-40 poses spread over the workspace");
  }
  std::vector<ArmJoints> poses;
  for (const CalibrationSample& s : samples) {
    const bool seen = std::any_of(poses.begin(), poses.end(), [&](const ArmJoints& q) {
      for (int j = 0; j < 3; ++j) {
        if (std::abs(q[j] - s.joints_rad[j]) > kDistinctPoseRad) return false;
      }
      return true;
    });
    if (!seen) poses.push_back(s.joints_rad);
  }
  if (poses.size() < 3) {
    return InvalidArgumentError(
        "calibration: all " + std::to_string(samples.size()) + " samples are in " +
        std::to_string(poses.size()) +
        " pose(s) (joints within 0.02 rad); expected at least 3 distinct poses, better 20-40: "
        "move base_yaw, shoulder and elbow each over most of their range between samples");
  }
  Eigen::MatrixXd j(fit.rows, n);
  Eigen::VectorXd r(fit.rows);
  const double ssr_before = fit.Evaluate(fit.base, &r, &j);
  auto refuse_conditioning = [&](const Conditioning& c, const char* when) -> Status {
    if (c.zero_column >= 0) {
      const P p = static_cast<P>(fit.free[c.zero_column]);
      return FailedPreconditionError(std::string("calibration: ") + CalibrationParamName(p) +
                                     " has no effect on these samples (" + when +
                                     "); to identify it, " + Hint(p));
    }
    const P p = static_cast<P>(fit.free[c.worst]);
    const P q = static_cast<P>(fit.free[c.partner]);
    return FailedPreconditionError(
        std::string("calibration: ") + CalibrationParamName(p) + " and " + CalibrationParamName(q) +
        " cannot be told apart by these samples (" + when +
        StrFormat("): condition number %.3g, expected at most %.3g; to identify them, ",
                  c.condition, options.max_condition_number) +
        Hint(p) + (Hint(p) != Hint(q) ? std::string("; ") + Hint(q) : std::string()));
  };
  const Conditioning at_nominal = Condition(j);
  if (!(at_nominal.condition <= options.max_condition_number)) {
    return refuse_conditioning(at_nominal, "at the nominal model");
  }

  // --- NLopt LD_LBFGS in scaled parameters, bounded to a plausible neighbourhood ---
  std::vector<double> u(n, 0.0), lb(n), ub(n);
  for (int k = 0; k < n; ++k) {
    const P p = static_cast<P>(fit.free[k]);
    const double v = fit.base[fit.free[k]];
    double lo, hi;
    switch (p) {
      case P::kShoulderOffset:
      case P::kUpperArm:
      case P::kForearm:
      case P::kPalmReach:
        lo = 0.5 * v, hi = 1.5 * v;  // a length off by half is a wrong config, not calibration
        break;
      case P::kLidarX:
      case P::kLidarY:
        lo = v - 0.3, hi = v + 0.3;
        break;
      default:  // angles
        lo = v - 0.5, hi = v + 0.5;
        break;
    }
    if (p == P::kShoulderElevation) {
      lo = std::max(lo, -std::numbers::pi / 2), hi = std::min(hi, std::numbers::pi / 2);
    }
    lb[k] = (lo - v) / kScale;
    ub[k] = (hi - v) / kScale;
  }
  nlopt::opt opt(nlopt::LD_LBFGS, static_cast<unsigned>(n));
  opt.set_lower_bounds(lb);
  opt.set_upper_bounds(ub);
  opt.set_min_objective(&Fit::Objective, &fit);
  opt.set_ftol_rel(1e-14);
  opt.set_xtol_rel(1e-12);
  opt.set_maxeval(options.max_evaluations);
  double f = 0;
  try {
    opt.optimize(u, f);
  } catch (const std::exception&) {
    // Round-off limited near the optimum is normal for a least-squares cost; u holds the best.
  }

  // --- Gauss-Newton polish on the same Jacobian ---
  Params p = fit.FromU(u.data());
  double ssr = fit.Evaluate(p, &r, &j);
  for (int it = 0; it < 10; ++it) {
    const Eigen::VectorXd step = (j.transpose() * j).ldlt().solve(-j.transpose() * r);
    Params trial = p;
    for (int k = 0; k < n; ++k) {
      const int idx = fit.free[k];
      trial[idx] = std::clamp(p[idx] + step[k], fit.base[idx] + kScale * lb[k],
                              fit.base[idx] + kScale * ub[k]);
    }
    Eigen::VectorXd r_trial(fit.rows);
    Eigen::MatrixXd j_trial(fit.rows, n);
    const double ssr_trial = fit.Evaluate(trial, &r_trial, &j_trial);
    if (!(ssr_trial < ssr)) break;
    const bool converged = ssr - ssr_trial < 1e-14 * ssr;
    p = trial, ssr = ssr_trial, r = r_trial, j = j_trial;
    if (converged) break;
  }

  // --- report ---
  const Conditioning at_optimum = Condition(j);
  if (!(at_optimum.condition <= options.max_condition_number)) {
    return refuse_conditioning(at_optimum, "at the fitted model");
  }
  CalibrationReport rep;
  rep.num_samples = static_cast<int>(samples.size());
  rep.num_residuals = fit.rows;
  rep.num_fitted = n;
  rep.evaluations = fit.evaluations;
  rep.condition_number = at_optimum.condition;
  rep.rms_before_m = Rms(ssr_before, fit.rows);
  rep.rms_after_m = Rms(ssr, fit.rows);
  {
    int row = 0;
    for (const SampleModel& s : fit.samples) {
      const int k = s.lidar ? 2 : 3;
      rep.max_after_m = std::max(rep.max_after_m, r.segment(row, k).norm());
      row += k;
    }
  }
  const double dof = std::max(1, fit.rows - n);
  const Eigen::MatrixXd cov =
      (ssr / dof) * (j.transpose() * j).ldlt().solve(Eigen::MatrixXd::Identity(n, n));
  const Params nominal_params = NominalParams(nominal);
  for (int k = 0; k < kN; ++k) {
    CalibrationParameterEstimate& e = rep.parameters[k];
    e.param = static_cast<P>(k);
    e.nominal = nominal_params[k];
    e.estimate = p[k];
  }
  for (int k = 0; k < n; ++k) {
    CalibrationParameterEstimate& e = rep.parameters[fit.free[k]];
    e.fitted = true;
    e.sigma = std::sqrt(std::max(0.0, cov(k, k)));
  }

  // --- the calibrated model ---
  ArmModel m = nominal;
  m.geometry.shoulder_offset_m = p[Idx(P::kShoulderOffset)];
  m.geometry.shoulder_elevation_rad = p[Idx(P::kShoulderElevation)];
  m.geometry.upper_arm_m = p[Idx(P::kUpperArm)];
  m.geometry.forearm_m = p[Idx(P::kForearm)];
  m.geometry.gripper.palm_reach_m = p[Idx(P::kPalmReach)];
  m.lidar_mount.x_m = p[Idx(P::kLidarX)];
  m.lidar_mount.y_m = p[Idx(P::kLidarY)];
  m.lidar_mount.yaw_rad = p[Idx(P::kLidarYaw)];
  // True angle = commanded + offset, so the servo's zero moves by -direction * offset in ticks
  // (ticks = center + direction * angle / rad_per_tick + zero_offset_ticks).
  Params rounded = p;
  const double rad_per_tick = nominal.servo.rad_per_tick();
  const P offsets[3] = {P::kBaseYawZero, P::kShoulderZero, P::kElbowZero};
  for (int jnt = 0; jnt < 3; ++jnt) {
    const double delta = p[Idx(offsets[jnt])];
    std::vector<ServoSpec>& servos = m.joints[jnt].servos;
    for (std::size_t k = 0; k < servos.size(); ++k) {
      const int before = servos[k].zero_offset_ticks;
      const int after =
          static_cast<int>(std::lround(before - servos[k].direction * delta / rad_per_tick));
      servos[k].zero_offset_ticks = after;
      if (after != before) rep.servo_offsets.push_back({servos[k].id, before, after});
      // The first servo defines the joint angle the model reads back (TicksToJoint).
      if (k == 0)
        rounded[Idx(offsets[jnt])] = -servos[k].direction * (after - before) * rad_per_tick;
    }
  }
  rep.rms_after_rounding_m = Rms(fit.Evaluate(rounded, nullptr, nullptr), fit.rows);
  if (Status s = m.Validate(); !s.ok()) {
    return FailedPreconditionError("calibration: the fitted model is not a valid config (" +
                                   s.message() + "); check the samples and the joint limits");
  }
  rep.model = std::move(m);
  return rep;
}

// ----------------------------------------------------------------------------------------------
// CSV samples

namespace {

std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream s(line);
  while (std::getline(s, cell, ',')) {
    const auto b = cell.find_first_not_of(" \t\r");
    const auto e = cell.find_last_not_of(" \t\r");
    out.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
  }
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}

bool ParseDouble(const std::string& s, double* v) {
  if (s.empty()) return false;
  const char* end = s.data() + s.size();
  const auto [ptr, ec] = std::from_chars(s.data(), end, *v);
  return ec == std::errc() && ptr == end && std::isfinite(*v);
}

}  // namespace

StatusOr<std::vector<CalibrationSample>> ParseCalibrationCsv(std::string_view text,
                                                             std::string_view source_name,
                                                             const ArmModel& nominal) {
  const std::string src(source_name);
  std::istringstream in{std::string(text)};
  std::string line;
  int line_no = 0;
  std::map<std::string, int> col;
  std::vector<CalibrationSample> out;
  const char* const joint_names[4] = {"base_yaw", "shoulder", "elbow", "wrist_roll"};
  while (std::getline(in, line)) {
    ++line_no;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    const std::vector<std::string> cells = SplitCsvLine(line);
    const std::string where = src + ":" + std::to_string(line_no) + ": ";
    if (col.empty()) {
      static const std::vector<std::string> known = {"frame",
                                                     "x_m",
                                                     "y_m",
                                                     "z_m",
                                                     "base_yaw_rad",
                                                     "base_yaw_ticks",
                                                     "shoulder_rad",
                                                     "shoulder_ticks",
                                                     "elbow_rad",
                                                     "elbow_ticks",
                                                     "wrist_roll_rad",
                                                     "wrist_roll_ticks",
                                                     "jaw_opening_m",
                                                     "gripper_rad",
                                                     "gripper_ticks"};
      for (std::size_t i = 0; i < cells.size(); ++i) {
        if (std::find(known.begin(), known.end(), cells[i]) == known.end()) {
          return InvalidArgumentError(where + "unknown column \"" + cells[i] +
                                      "\"; expected names from docs/CALIBRATION.md");
        }
        if (!col.emplace(cells[i], static_cast<int>(i)).second) {
          return InvalidArgumentError(where + "column \"" + cells[i] + "\" appears twice");
        }
      }
      for (const char* req : {"frame", "x_m", "y_m"}) {
        if (!col.count(req)) {
          return InvalidArgumentError(where + "expected a column \"" + req + "\" in the header");
        }
      }
      for (int j = 0; j < 3; ++j) {
        const std::string n = joint_names[j];
        if (col.count(n + "_rad") == col.count(n + "_ticks")) {
          return InvalidArgumentError(where + "expected exactly one of \"" + n + "_rad\" and \"" +
                                      n + "_ticks\" in the header");
        }
      }
      if (col.count("jaw_opening_m") + col.count("gripper_rad") + col.count("gripper_ticks") != 1) {
        return InvalidArgumentError(where +
                                    "expected exactly one of \"jaw_opening_m\", \"gripper_rad\", "
                                    "\"gripper_ticks\" in the header");
      }
      continue;
    }
    if (cells.size() != col.size()) {
      return InvalidArgumentError(where + "expected " + std::to_string(col.size()) +
                                  " fields, got " + std::to_string(cells.size()));
    }
    CalibrationSample s;
    const std::string& frame = cells[col["frame"]];
    if (frame == "base") {
      s.frame = SampleFrame::kArmBase;
    } else if (frame == "lidar") {
      s.frame = SampleFrame::kLidar;
    } else {
      return InvalidArgumentError(where + "frame: expected \"base\" or \"lidar\", got \"" + frame +
                                  "\"");
    }
    auto number = [&](const std::string& name, double* v) -> Status {
      const std::string& cell = cells[col[name]];
      if (!ParseDouble(cell, v)) {
        return InvalidArgumentError(where + name + ": expected a finite number, got \"" + cell +
                                    "\"");
      }
      return OkStatus();
    };
    auto ticks = [&](const std::string& name, Joint joint, double* angle) -> Status {
      double t = 0;
      if (Status st = number(name, &t); !st.ok()) return st;
      if (t != std::floor(t)) {
        return InvalidArgumentError(where + name + ": expected whole ticks, got \"" +
                                    cells[col[name]] + "\"");
      }
      const JointSpec& spec = nominal.joint(joint);
      *angle = TicksToJoint(nominal.servo, spec.servos.front(), static_cast<int>(t));
      return OkStatus();
    };
    for (int j = 0; j < 4; ++j) {
      const std::string n = joint_names[j];
      Status st = OkStatus();
      if (col.count(n + "_rad")) {
        st = number(n + "_rad", &s.joints_rad[j]);
      } else if (col.count(n + "_ticks")) {
        st = ticks(n + "_ticks", static_cast<Joint>(j), &s.joints_rad[j]);
      }
      if (!st.ok()) return st;
    }
    Status st = number("x_m", &s.observed_m.x());
    if (st.ok()) st = number("y_m", &s.observed_m.y());
    if (st.ok() && s.frame == SampleFrame::kArmBase) {
      if (!col.count("z_m")) {
        return InvalidArgumentError(where +
                                    "z_m: expected a height for a \"base\" sample, but "
                                    "the header has no z_m column");
      }
      st = number("z_m", &s.observed_m.z());
    }
    if (!st.ok()) return st;
    if (col.count("jaw_opening_m")) {
      st = number("jaw_opening_m", &s.jaw_opening_m);
    } else {
      double g = 0;
      st = col.count("gripper_rad") ? number("gripper_rad", &g)
                                    : ticks("gripper_ticks", Joint::kGripper, &g);
      s.jaw_opening_m = nominal.JawOpeningFromGripperAngle(g);
    }
    if (!st.ok()) return st;
    out.push_back(s);
  }
  if (col.empty()) return InvalidArgumentError(src + ": expected a header row, got no lines");
  return out;
}

StatusOr<std::vector<CalibrationSample>> ReadCalibrationCsv(const std::string& path,
                                                            const ArmModel& nominal) {
  std::ifstream in(path);
  if (!in) return NotFoundError(path + ": cannot open the samples file");
  std::ostringstream text;
  text << in.rdbuf();
  return ParseCalibrationCsv(text.str(), path, nominal);
}

}  // namespace armplan
