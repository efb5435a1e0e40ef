// The residual model of the calibration, shared by its files:
//   calibration_model.cc   parameters, the forward model's residuals and Jacobian, the fit's cost
//   calibration.cc         Calibrate: sample checks, NLopt LD_LBFGS, Gauss-Newton, conditioning
//   calibration_report.cc  the report (estimates, sigmas, RMS), the calibrated model, Summary
//   calibration_csv.cc     samples from CSV
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <vector>

#include "planner/calibration/calibration.h"

namespace armplan::calibration {

constexpr int kN = kNumCalibrationParams;
using Params = std::array<double, kN>;
using Row = Eigen::Matrix<double, 1, kN>;
constexpr double kScale = 0.01;      // parameter step of order one: 1 cm or 10 mrad
constexpr double kCostScale = 1e-6;  // residuals of order 1 mm give a cost of order one

inline int Idx(CalibrationParam p) { return static_cast<int>(p); }

//! The model's values of every parameter; the offsets are 0 (the fit finds the correction).
Params NominalParams(const ArmModel& m);

// Residual rows of one sample (3 for the base frame, 2 for the LIDAR) and their Jacobian.
struct SampleModel {
  ArmJoints q{};
  double finger_reach_m = 0;  // |D| - D0, fixed by the jaw opening
  bool lidar = false;
  Eigen::Vector3d observed = Eigen::Vector3d::Zero();
  bool held_tube = false;  // lidar: a held tube crossing the scan plane at plane_z_m
  double plane_z_m = 0;
};

//! Writes the sample's residuals (predicted - observed) into res and, if jac, their rows of the
//! Jacobian; returns how many (3 or 2).
int Residual(const SampleModel& s, const Params& p, double* res, Row* jac);

// All residuals and the Jacobian (fitted columns only when `cols` is given).
struct Fit {
  std::vector<SampleModel> samples;
  std::vector<int> free;  // indices of the fitted parameters
  Params base{};          // values of every parameter; free ones are overwritten from u
  std::array<double, kN> lower{}, upper{};
  //! Prior rows after the samples' rows: weight [m per m or rad] of (p - base) per parameter,
  //! 0 for none (CalibrationOptions::prior_sigma).
  std::array<double, kN> prior_weight{};
  int sample_rows = 0;  // the samples' residual rows
  int rows = 0;         // sample_rows plus one per prior
  int evaluations = 0;

  Params FromU(const double* u) const {
    Params p = base;
    for (std::size_t k = 0; k < free.size(); ++k) p[free[k]] = base[free[k]] + kScale * u[k];
    return p;
  }

  // Sum of squared residuals [m^2], the prior rows included; fills r and J (physical units,
  // fitted columns; the samples' rows first) if given.
  double Evaluate(const Params& p, Eigen::VectorXd* r, Eigen::MatrixXd* j) const;
  // NLopt's cost in the scaled parameters u, with its gradient.
  static double Objective(unsigned n, const double* u, double* grad, void* data);
};

// The samples' part of a residual vector's sum of squares [m^2].
inline double SampleSsr(const Fit& fit, const Eigen::VectorXd& r) {
  return r.head(fit.sample_rows).squaredNorm();
}

inline double Rms(double ssr, int rows) { return rows > 0 ? std::sqrt(ssr / rows) : 0; }

// calibration_report.cc: what Calibrate returns once the fit has converged at p, with the
// residuals r, Jacobian j and sum of squares ssr there (ssr_before: at the nominal model).
StatusOr<CalibrationReport> MakeReport(const ArmModel& nominal, const Fit& fit, const Params& p,
                                       const Eigen::VectorXd& r, const Eigen::MatrixXd& j,
                                       double ssr_before, double ssr, double condition_number);

}  // namespace armplan::calibration
