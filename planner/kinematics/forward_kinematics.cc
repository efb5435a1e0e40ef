// Forward kinematics and the position Jacobian of the arm (docs/KINEMATICS.md, "Forward").
//
// In the arm's (r, z) plane, with s = shoulder + elbow:
//   S = |A| (cos alpha, sin alpha)
//   E = S + |B| (sin q1, cos q1)              upper arm, straight up at q1 = 0
//   W = E + |C_new| (cos s, -sin s)           forearm, forward at s = 0
//   G = W + |D| (sin s, cos s)                gripper, D perpendicular to C_new (seed Fig. 7)
// and the base yaw turns the plane about z.
#include <cmath>
#include <numbers>

#include "planner/kinematics/arm_kinematics.h"

namespace armplan::kinematics {

ArmKinematics::ArmKinematics(const ArmModel& model) : model_(model) {
  const ArmGeometry& g = model_.geometry;
  a_r_m_ = g.shoulder_offset_m * std::cos(g.shoulder_elevation_rad);
  a_z_m_ = g.shoulder_offset_m * std::sin(g.shoulder_elevation_rad);
  b_m_ = g.upper_arm_m;
  c_new_m_ = g.forearm_m;
  for (std::size_t i = 0; i < kNumArmJoints; ++i) {
    min_rad_[i] = model_.joints[i].min_rad;
    max_rad_[i] = model_.joints[i].max_rad;
  }
  jaw_range_m_ = model_.JawOpeningRange();
}

Eigen::Vector3d ArmKinematics::GripperCenter(const ArmJoints& q, double d_m) const {
  const double s = q[1] + q[2];
  const double ss = std::sin(s), cs = std::cos(s);
  const double r = a_r_m_ + b_m_ * std::sin(q[1]) + c_new_m_ * cs + d_m * ss;
  const double z = a_z_m_ + b_m_ * std::cos(q[1]) - c_new_m_ * ss + d_m * cs;
  return {r * std::cos(q[0]), r * std::sin(q[0]), z};
}

double ArmKinematics::GripperTilt(const ArmJoints& q) {
  return std::remainder(std::numbers::pi / 2 - (q[1] + q[2]), 2 * std::numbers::pi);
}

LinkFrames ArmKinematics::Frames(const ArmJoints& q, double d_m) const {
  using Eigen::AngleAxisd;
  using Eigen::Vector3d;
  const AngleAxisd yaw(q[0], Vector3d::UnitZ());
  const double s = q[1] + q[2];
  LinkFrames f;
  f.turntable = Eigen::Isometry3d(yaw);
  f.upper_arm = Eigen::Isometry3d::Identity();
  f.upper_arm.linear() = (yaw * AngleAxisd(q[1], Vector3d::UnitY())).toRotationMatrix();
  f.upper_arm.translation() = yaw * Vector3d(a_r_m_, 0, a_z_m_);
  f.forearm = Eigen::Isometry3d::Identity();
  f.forearm.linear() =
      (yaw * AngleAxisd(s + std::numbers::pi / 2, Vector3d::UnitY())).toRotationMatrix();
  f.forearm.translation() = f.upper_arm.translation() + b_m_ * f.upper_arm.linear().col(2);
  f.gripper = Eigen::Isometry3d::Identity();
  f.gripper.linear() = (yaw * AngleAxisd(s, Vector3d::UnitY()) *
                        AngleAxisd(q[3], Vector3d::UnitZ())).toRotationMatrix();
  f.gripper.translation() = f.forearm.translation() + c_new_m_ * f.forearm.linear().col(2);
  f.tool = f.gripper;
  f.tool.translation() = f.gripper.translation() + d_m * f.gripper.linear().col(2);
  return f;
}

Eigen::Matrix<double, 3, 4> ArmKinematics::PositionJacobian(const ArmJoints& q,
                                                            double d_m) const {
  const double s = q[1] + q[2];
  const double ss = std::sin(s), cs = std::cos(s);
  const double s1 = std::sin(q[1]), c1 = std::cos(q[1]);
  const double r = a_r_m_ + b_m_ * s1 + c_new_m_ * cs + d_m * ss;
  const double dr_ds = -c_new_m_ * ss + d_m * cs;
  const double dz_ds = -c_new_m_ * cs - d_m * ss;
  const double dr_dq1 = b_m_ * c1 + dr_ds;
  const double dz_dq1 = -b_m_ * s1 + dz_ds;
  const double c0 = std::cos(q[0]), s0 = std::sin(q[0]);
  Eigen::Matrix<double, 3, 4> j;
  j << -r * s0, dr_dq1 * c0, dr_ds * c0, 0,  //
      r * c0, dr_dq1 * s0, dr_ds * s0, 0,    //
      0, dz_dq1, dz_ds, 0;
  return j;
}

double ArmKinematics::MinReachFromShoulder(double d_m) const {
  const double c = std::hypot(c_new_m_, d_m);
  return std::abs(b_m_ - c);
}

double ArmKinematics::MaxReachFromShoulder(double d_m) const {
  return b_m_ + std::hypot(c_new_m_, d_m);
}

}  // namespace armplan::kinematics
