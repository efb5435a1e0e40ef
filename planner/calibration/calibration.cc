// Calibrate: sample checks, then nonlinear least squares (the residual model:
// calibration_model.cc; the report: calibration_report.cc). Why two solvers: NLopt LD_LBFGS
// (analytic gradient, parameter bounds) walks from the nominal model to the basin of the optimum
// robustly; the cost is a plain sum of squares, so a few Gauss-Newton steps on the same analytic
// Jacobian then give the last digits quadratically, and that Jacobian is the one the covariance
// needs anyway.
#include <Eigen/Cholesky>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <nlopt.hpp>
#include <numbers>
#include <string>

#include "common/str_format.h"
#include "planner/calibration/internal/calibration_model.h"

namespace armplan::calibration {
namespace {

using P = CalibrationParam;
constexpr double kDistinctPoseRad = 0.02;  // two samples closer than this are one pose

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
    case CalibrationParam::kHeldTubeTilt:
      return "tilt the gripper and vary the height of the gripper below the scan plane";
  }
  return "add samples spread over the workspace";
}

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

// The fit's samples and its free parameters (the option groups that are on and have data).
StatusOr<Fit> BuildFit(const ArmModel& nominal, std::span<const CalibrationSample> samples,
                       const CalibrationOptions& options) {
  Fit fit;
  int lidar_samples = 0, tube_samples = 0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const CalibrationSample& s = samples[i];
    if (!s.observed_m.allFinite() || !std::isfinite(s.jaw_opening_m) ||
        !std::all_of(s.joints_rad.begin(), s.joints_rad.end(),
                     [](double v) { return std::isfinite(v); })) {
      return InvalidArgumentError("sample " + std::to_string(i) + ": expected finite numbers");
    }
    const bool lidar = s.frame == SampleFrame::kLidar;
    lidar_samples += lidar;
    tube_samples += lidar && s.held_tube;
    fit.samples.push_back({s.joints_rad,
                           nominal.GripperReachFromJawOpening(s.jaw_opening_m) -
                               nominal.geometry.gripper.palm_reach_m,
                           lidar, s.observed_m, lidar && s.held_tube, nominal.lidar_mount.z_m});
    fit.rows += lidar ? 2 : 3;
  }
  for (int k = 0; k < kN; ++k) {
    const P p = static_cast<P>(k);
    const bool mount = p == P::kLidarX || p == P::kLidarY || p == P::kLidarYaw;
    const bool offset = p == P::kBaseYawZero || p == P::kShoulderZero || p == P::kElbowZero;
    const bool fitted = p == P::kHeldTubeTilt ? options.fit_held_tube_tilt && tube_samples > 0
                        : mount                      ? options.fit_lidar_mount && lidar_samples > 0
                        : offset                     ? options.fit_joint_offsets
                        : p == P::kShoulderElevation ? options.fit_shoulder_elevation
                        : p == P::kPalmReach         ? options.fit_palm_reach
                                                     : options.fit_link_lengths;
    if (fitted && !options.hold[static_cast<std::size_t>(k)]) fit.free.push_back(k);
  }
  fit.base = NominalParams(nominal);
  fit.sample_rows = fit.rows;
  for (int k : fit.free) {
    const double sigma = options.prior_sigma[static_cast<std::size_t>(k)];
    if (!(sigma >= 0) || !std::isfinite(sigma)) {
      return InvalidArgumentError(StrFormat("calibration: prior_sigma of %s: expected >= 0, got %g",
                                            CalibrationParamName(static_cast<P>(k)), sigma));
    }
    if (sigma > 0) {
      if (!(options.prior_noise_m > 0)) {
        return InvalidArgumentError(StrFormat(
            "calibration: prior_noise_m: expected > 0 with priors, got %g", options.prior_noise_m));
      }
      fit.prior_weight[static_cast<std::size_t>(k)] = options.prior_noise_m / sigma;
      ++fit.rows;
    }
  }
  if (fit.free.empty()) {
    return InvalidArgumentError("calibration: every parameter group is switched off");
  }
  return fit;
}

// Refuses too few samples and samples in fewer than three distinct poses.
Status RefuseDegenerate(std::span<const CalibrationSample> samples, const Fit& fit) {
  const int n = static_cast<int>(fit.free.size());
  const int min_samples = std::max(6, (n + 1) / 2 + 2);
  if (static_cast<int>(samples.size()) < min_samples || fit.sample_rows < 2 * n) {
    return InvalidArgumentError(
        "calibration: too few samples: expected at least " + std::to_string(min_samples) +
        " samples and " + std::to_string(2 * n) + " residuals for " + std::to_string(n) +
        " fitted parameters, got " + std::to_string(samples.size()) + " samples (" +
        std::to_string(fit.sample_rows) + " residuals); collect 20-40 poses spread over the workspace");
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
  return OkStatus();
}

// Why the samples cannot identify the parameters c points at, and what to collect instead.
Status ConditioningError(const Fit& fit, const Conditioning& c, const char* when,
                         double max_condition_number) {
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
      StrFormat("): condition number %.3g, expected at most %.3g; to identify them, ", c.condition,
                max_condition_number) +
      Hint(p) + (Hint(p) != Hint(q) ? std::string("; ") + Hint(q) : std::string()));
}

// Bounds of the scaled parameters u: a plausible neighbourhood of the nominal value.
void ScaledBounds(const Fit& fit, std::vector<double>* lb, std::vector<double>* ub) {
  const int n = static_cast<int>(fit.free.size());
  lb->resize(n);
  ub->resize(n);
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
    (*lb)[k] = (lo - v) / kScale;
    (*ub)[k] = (hi - v) / kScale;
  }
}

// NLopt LD_LBFGS in the scaled parameters from the nominal model; the parameters it ends at.
Params Lbfgs(Fit* fit, const std::vector<double>& lb, const std::vector<double>& ub,
             int max_evaluations) {
  const unsigned n = static_cast<unsigned>(fit->free.size());
  std::vector<double> u(n, 0.0);
  nlopt::opt opt(nlopt::LD_LBFGS, n);
  opt.set_lower_bounds(lb);
  opt.set_upper_bounds(ub);
  opt.set_min_objective(&Fit::Objective, fit);
  opt.set_ftol_rel(1e-14);
  opt.set_xtol_rel(1e-12);
  opt.set_maxeval(max_evaluations);
  double f = 0;
  try {
    opt.optimize(u, f);
  } catch (const std::exception&) {
    // Round-off limited near the optimum is normal for a least-squares cost; u holds the best.
  }
  return fit->FromU(u.data());
}

// Gauss-Newton steps on the same Jacobian, within the bounds, while the cost falls; leaves the
// residuals and Jacobian at *p in *r and *j and returns the sum of squares there.
double GaussNewton(const Fit& fit, const std::vector<double>& lb, const std::vector<double>& ub,
                   Params* p, Eigen::VectorXd* r, Eigen::MatrixXd* j) {
  const int n = static_cast<int>(fit.free.size());
  double ssr = fit.Evaluate(*p, r, j);
  for (int it = 0; it < 10; ++it) {
    const Eigen::VectorXd step = (j->transpose() * *j).ldlt().solve(-j->transpose() * *r);
    Params trial = *p;
    for (int k = 0; k < n; ++k) {
      const int idx = fit.free[k];
      trial[idx] = std::clamp((*p)[idx] + step[k], fit.base[idx] + kScale * lb[k],
                              fit.base[idx] + kScale * ub[k]);
    }
    Eigen::VectorXd r_trial(fit.rows);
    Eigen::MatrixXd j_trial(fit.rows, n);
    const double ssr_trial = fit.Evaluate(trial, &r_trial, &j_trial);
    if (!(ssr_trial < ssr)) break;
    const bool converged = ssr - ssr_trial < 1e-14 * ssr;
    *p = trial, ssr = ssr_trial, *r = r_trial, *j = j_trial;
    if (converged) break;
  }
  return ssr;
}

}  // namespace

StatusOr<CalibrationReport> Calibrate(const ArmModel& nominal,
                                      std::span<const CalibrationSample> samples,
                                      const CalibrationOptions& options) {
  StatusOr<Fit> built = BuildFit(nominal, samples, options);
  if (!built.ok()) return built.status();
  Fit& fit = *built;
  if (Status s = RefuseDegenerate(samples, fit); !s.ok()) return s;
  const int n = static_cast<int>(fit.free.size());
  Eigen::MatrixXd j(fit.rows, n);
  Eigen::VectorXd r(fit.rows);
  fit.Evaluate(fit.base, &r, &j);
  const double ssr_before = SampleSsr(fit, r);
  const Conditioning at_nominal = Condition(j);
  if (!(at_nominal.condition <= options.max_condition_number)) {
    return ConditioningError(fit, at_nominal, "at the nominal model", options.max_condition_number);
  }
  std::vector<double> lb, ub;
  ScaledBounds(fit, &lb, &ub);
  Params p = Lbfgs(&fit, lb, ub, options.max_evaluations);
  GaussNewton(fit, lb, ub, &p, &r, &j);
  const double ssr = SampleSsr(fit, r);
  const Conditioning at_optimum = Condition(j);
  if (!(at_optimum.condition <= options.max_condition_number)) {
    return ConditioningError(fit, at_optimum, "at the fitted model", options.max_condition_number);
  }
  return MakeReport(nominal, fit, p, r, j, ssr_before, ssr, at_optimum.condition);
}

}  // namespace armplan::calibration
