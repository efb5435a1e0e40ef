// Proto <-> domain conversions of the armplan.v1 API: points, poses, scans, targets,
// trajectories, IK answers, calibration reports, grab events and the twin's truth. Enums map by
// explicit switch, never by arithmetic on their values. No checks here: request_checks.h.
//
//   v1::GrabEvent out = ToProto(event);   SetPoint(t.translation(), res->mutable_gripper_center());
#pragma once

#include <Eigen/Geometry>

#include "armplan/v1/arm_planner.pb.h"
#include "planner/calibration/calibration.h"
#include "planner/kinematics/arm_kinematics.h"
#include "planner/kinematics/ik_refinement.h"
#include "planner/motion/motion_planner.h"
#include "planner/perception/laser_scan.h"
#include "planner/perception/target_detector.h"
#include "server/grab/grab_controller.h"
#include "server/sim_control.h"

namespace armplan::rpc {

void SetPoint(const Eigen::Vector3d& p, v1::Point3* out);
void SetPose(const Eigen::Isometry3d& pose, v1::Pose* out);

v1::IkBranch ToProto(kinematics::IkBranch branch);
v1::IkStatus ToProto(kinematics::IkStatus status);
v1::IkPath ToProto(kinematics::IkPath path);
//! A refinement that found nothing: its failure as the answer's status (kInvalidInput, which
//! is a call error, and kNone map to UNREACHABLE).
v1::IkStatus IkStatusOfFailure(kinematics::IkFailure failure);
v1::PlanCode ToProto(motion::PlanCode code);
v1::GrabState ToProto(grab::GrabState state);
v1::GrabOutcome ToProto(grab::GrabOutcome outcome);
//! The objective of a valid v1::IkObjective (the caller checked IkObjective_IsValid).
kinematics::IkObjective FromProto(v1::IkObjective objective);

//! The model message GetArmModel returns (built once per server).
v1::ArmModel ModelToProto(const ArmModel& model, const kinematics::ArmKinematics& kinematics);

//! Servo ticks of q (arm joints) plus the gripper angle, and in *error_m how far rounding to
//! whole ticks moves the gripper centre [m]. False when q is outside the servo range.
bool FillServoTicks(const ArmModel& model, const kinematics::ArmKinematics& kinematics,
                    const ArmJoints& q, double gripper_rad, double reach_m,
                    google::protobuf::RepeatedPtrField<v1::ServoTicks>* ticks, double* error_m);
void RejectionToProto(const kinematics::IkRejection& rejection, v1::IkRejection* out);

perception::LaserScan ScanFromProto(const v1::LaserScan& in);
void ScanToProto(const perception::LaserScan& scan, v1::LaserScan* out);
//! lidar_z_m: the height at which the arm-frame centre is reported (the scan plane).
void TargetToProto(const perception::Target& target, double lidar_z_m, v1::DetectedTarget* out);

void TrajectoryToProto(const motion::JointTrajectory& in, v1::JointTrajectory* out);
//! Everything of a plan but its code and message.
void PlanResultToProto(const motion::PlanResult& plan, motion::PlannerId planner,
                       v1::MotionPlanResponse* out);

void CalibrationReportToProto(const calibration::CalibrationReport& report,
                              v1::CalibrateResponse* out);

v1::GrabEvent ToProto(const grab::GrabEvent& event);
v1::ArmState ToProto(const grab::ArmSnapshot& snapshot);

void SimTruthToProto(const SimTruth& truth, v1::SimTruth* out);

// Moves (move_rpcs.cc).
v1::MoveState ToProto(grab::MovePhase phase);
v1::MoveOutcome ToProto(grab::MoveOutcome outcome);
v1::MoveEvent ToProto(const grab::MoveEvent& event);

}  // namespace armplan::rpc
