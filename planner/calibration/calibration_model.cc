// The residual model of the calibration: the parameters, each sample's residuals with their
// analytic Jacobian, and the least-squares cost that the solvers (calibration.cc) minimise.
//
// Forward model (as planner/kinematics/forward_kinematics.cc, with q' = q + offset, s = q1'+q2'):
//   r = |A| cos(alpha) + |B| sin q1' + |C_new| cos s + D sin s
//   z = |A| sin(alpha) + |B| cos q1' - |C_new| sin s + D cos s,   D = D0 + finger reach(jaw)
//   base frame: (r cos q0', r sin q0', z);  LIDAR frame: R(-yaw_m) ((x, y) - (x_m, y_m)).
// A held tube (LIDAR samples): its axis is the gripper's normal in the arm plane turned by the
// tilt t, (-cos u, sin u) with u = s + t, so it crosses the scan plane z_l at
//   r_tube = r - (z_l - z) cot u.
#include "planner/calibration/internal/calibration_model.h"

#include <cmath>

namespace armplan::calibration {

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
  Row ds = Row::Zero();  // d(q1' + q2')
  ds[Idx(P::kShoulderZero)] = 1, ds[Idx(P::kElbowZero)] = 1;
  dr[Idx(P::kShoulderOffset)] = ca, dz[Idx(P::kShoulderOffset)] = sa;
  dr[Idx(P::kShoulderElevation)] = -a * sa, dz[Idx(P::kShoulderElevation)] = a * ca;
  dr[Idx(P::kUpperArm)] = s1, dz[Idx(P::kUpperArm)] = c1;
  dr[Idx(P::kForearm)] = cs, dz[Idx(P::kForearm)] = -ss;
  dr[Idx(P::kPalmReach)] = ss, dz[Idx(P::kPalmReach)] = cs;
  const double dr_ds = -c * ss + d * cs, dz_ds = -c * cs - d * ss;
  dr[Idx(P::kShoulderZero)] = b * c1 + dr_ds, dz[Idx(P::kShoulderZero)] = -b * s1 + dz_ds;
  dr[Idx(P::kElbowZero)] = dr_ds, dz[Idx(P::kElbowZero)] = dz_ds;
  double rr = r;  // radial distance of what is observed
  Row drr = dr;
  if (s.lidar && s.held_tube) {
    const double u = sum + p[Idx(P::kHeldTubeTilt)], su = std::sin(u), cu = std::cos(u);
    const double h = s.plane_z_m - z, cot = cu / su;
    Row du = ds;
    du[Idx(P::kHeldTubeTilt)] = 1;
    rr = r - h * cot;
    drr = dr + cot * dz + (h / (su * su)) * du;
  }
  const double x = rr * c0, y = rr * s0;
  Row dx = c0 * drr, dy = s0 * drr;
  dx[Idx(P::kBaseYawZero)] = -rr * s0;
  dy[Idx(P::kBaseYawZero)] = rr * c0;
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

double Fit::Evaluate(const Params& p, Eigen::VectorXd* r, Eigen::MatrixXd* j) const {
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
  for (std::size_t f = 0; f < free.size(); ++f) {
    const int k = free[f];
    const double w = prior_weight[static_cast<std::size_t>(k)];
    if (w <= 0) continue;
    const double res_k = w * (p[k] - base[k]);
    ssr += res_k * res_k;
    if (r) (*r)[row] = res_k;
    if (j) {
      j->row(row).setZero();
      (*j)(row, static_cast<Eigen::Index>(f)) = w;
    }
    ++row;
  }
  return ssr;
}

double Fit::Objective(unsigned n, const double* u, double* grad, void* data) {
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
    case CalibrationParam::kHeldTubeTilt:
      return "held_tube.tilt_rad";
  }
  return "unknown";
}

Eigen::Vector3d PredictObservation(const ArmModel& model, const CalibrationSample& sample,
                                   double held_tube_tilt_rad) {
  SampleModel s{
      sample.joints_rad,
      model.GripperReachFromJawOpening(sample.jaw_opening_m) - model.geometry.gripper.palm_reach_m,
      sample.frame == SampleFrame::kLidar, Eigen::Vector3d::Zero(), sample.held_tube,
      model.lidar_mount.z_m};
  double res[3] = {0, 0, 0};
  Params p = NominalParams(model);
  p[Idx(CalibrationParam::kHeldTubeTilt)] = held_tube_tilt_rad;
  Residual(s, p, res, nullptr);
  return {res[0], res[1], s.lidar ? 0.0 : res[2]};
}

}  // namespace armplan::calibration
