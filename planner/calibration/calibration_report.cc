// What a calibration returns: the estimates with their 1-sigma (from the covariance at the
// optimum), the residual RMS before and after, the calibrated model with its zero offsets
// rounded to whole ticks, and the readable Summary.
#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include "common/str_format.h"
#include "planner/calibration/internal/calibration_model.h"

namespace armplan::calibration {
namespace {

using P = CalibrationParam;

// Nominal value, estimate and sigma of every parameter (sigma^2 (J^T J)^-1 at the optimum).
void FillEstimates(const ArmModel& nominal, const Fit& fit, const Params& p,
                   const Eigen::MatrixXd& j, double ssr, CalibrationReport* rep) {
  const int n = static_cast<int>(fit.free.size());
  const double dof = std::max(1, fit.sample_rows - n);
  const Eigen::MatrixXd cov =
      (ssr / dof) * (j.transpose() * j).ldlt().solve(Eigen::MatrixXd::Identity(n, n));
  const Params nominal_params = NominalParams(nominal);
  for (int k = 0; k < kN; ++k) {
    CalibrationParameterEstimate& e = rep->parameters[k];
    e.param = static_cast<P>(k);
    e.nominal = nominal_params[k];
    e.estimate = p[k];
  }
  for (int k = 0; k < n; ++k) {
    CalibrationParameterEstimate& e = rep->parameters[fit.free[k]];
    e.fitted = true;
    e.sigma = std::sqrt(std::max(0.0, cov(k, k)));
  }
}

// The nominal model with the fitted geometry and mount, and each servo's zero offset moved by
// the fitted joint offset, rounded to whole ticks (the changes go into *changes). *rounded gets
// the parameters as the rounded model realises them.
ArmModel CalibratedModel(const ArmModel& nominal, const Params& p, Params* rounded,
                         std::vector<ServoOffsetChange>* changes) {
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
  *rounded = p;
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
      if (after != before) changes->push_back({servos[k].id, before, after});
      // The first servo defines the joint angle the model reads back (TicksToJoint).
      if (k == 0)
        (*rounded)[Idx(offsets[jnt])] = -servos[k].direction * (after - before) * rad_per_tick;
    }
  }
  return m;
}

}  // namespace

// A zero offset moved by the calibration can push a joint limit past the ticks its servo reaches
// (the limit was set up to the servo's end): the limit is narrowed to the last whole tick every
// servo of the joint reaches, and *notes says so.
void NarrowJointLimitsToTicks(ArmModel* m, std::vector<std::string>* notes) {
  const ServoModel& s = m->servo;
  const double rad_per_tick = s.rad_per_tick();
  for (std::size_t ji = 0; ji < m->joints.size(); ++ji) {
    JointSpec& j = m->joints[ji];
    const std::string name(JointName(ji));
    double lo = j.min_rad, hi = j.max_rad;
    for (const ServoSpec& sv : j.servos) {
      // ticks = center + direction * angle / rad_per_tick + zero_offset, within [min, max].
      const double a = sv.direction * (s.min_ticks - s.center_ticks - sv.zero_offset_ticks) *
                       rad_per_tick;
      const double b = sv.direction * (s.max_ticks - s.center_ticks - sv.zero_offset_ticks) *
                       rad_per_tick;
      lo = std::max(lo, std::min(a, b));
      hi = std::min(hi, std::max(a, b));
    }
    if (lo == j.min_rad && hi == j.max_rad) continue;
    if (!(lo < hi)) continue;  // nothing left: Validate refuses it with its reason
    if (lo != j.min_rad) {
      notes->push_back(StrFormat("joints.%s.min_rad narrowed from %.4f to %.4f rad (the fitted "
                                 "zero offset moved it past the servo's ticks)",
                                 name.c_str(), j.min_rad, lo));
    }
    if (hi != j.max_rad) {
      notes->push_back(StrFormat("joints.%s.max_rad narrowed from %.4f to %.4f rad (the fitted "
                                 "zero offset moved it past the servo's ticks)",
                                 name.c_str(), j.max_rad, hi));
    }
    j.min_rad = lo, j.max_rad = hi;
  }
}

StatusOr<CalibrationReport> MakeReport(const ArmModel& nominal, const Fit& fit, const Params& p,
                                       const Eigen::VectorXd& r, const Eigen::MatrixXd& j,
                                       double ssr_before, double ssr, double condition_number) {
  CalibrationReport rep;
  rep.num_samples = static_cast<int>(fit.samples.size());
  rep.num_residuals = fit.sample_rows;
  rep.num_fitted = static_cast<int>(fit.free.size());
  rep.evaluations = fit.evaluations;
  rep.condition_number = condition_number;
  rep.rms_before_m = Rms(ssr_before, fit.sample_rows);
  rep.rms_after_m = Rms(ssr, fit.sample_rows);
  int row = 0;
  for (const SampleModel& s : fit.samples) {
    const int k = s.lidar ? 2 : 3;
    rep.max_after_m = std::max(rep.max_after_m, r.segment(row, k).norm());
    row += k;
  }
  FillEstimates(nominal, fit, p, j, ssr, &rep);
  Params rounded{};
  ArmModel m = CalibratedModel(nominal, p, &rounded, &rep.servo_offsets);
  Eigen::VectorXd r_rounded(fit.rows);
  fit.Evaluate(rounded, &r_rounded, nullptr);
  rep.rms_after_rounding_m = Rms(SampleSsr(fit, r_rounded), fit.sample_rows);
  NarrowJointLimitsToTicks(&m, &rep.notes);
  if (Status s = m.Validate(); !s.ok()) {
    return FailedPreconditionError("calibration: the fitted model is not a valid config (" +
                                   s.message() + "); check the samples and the joint limits");
  }
  rep.model = std::move(m);
  return rep;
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
  o << StrFormat("%-34s %12s %12s %12s\n", "parameter", "nominal", "estimate", "1-sigma");
  for (const CalibrationParameterEstimate& e : parameters) {
    if (e.param == P::kHeldTubeTilt && !e.fitted) continue;  // no held-tube samples
    if (e.fitted) {
      o << StrFormat("%-34s %12.6f %12.6f %12.6f\n", CalibrationParamName(e.param), e.nominal,
                     e.estimate, e.sigma);
    } else {
      o << StrFormat("%-34s %12.6f %12s %12s\n", CalibrationParamName(e.param), e.nominal, "(held)",
                     "");
    }
  }
  for (const ServoOffsetChange& c : servo_offsets) {
    o << StrFormat("servo %d zero_offset_ticks: %d -> %d\n", c.id, c.before_ticks, c.after_ticks);
  }
  for (const std::string& note : notes) o << note << "\n";
  return o.str();
}

}  // namespace armplan::calibration
