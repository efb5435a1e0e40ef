// Proto <-> domain conversions (conversions.h).
#include "server/rpc/conversions.h"

#include <cmath>
#include <string>
#include <utility>

#include "planner/model/servo_map.h"

namespace armplan::rpc {

void SetPoint(const Eigen::Vector3d& p, v1::Point3* out) {
  out->set_x_m(p.x());
  out->set_y_m(p.y());
  out->set_z_m(p.z());
}

void SetPose(const Eigen::Isometry3d& pose, v1::Pose* out) {
  SetPoint(pose.translation(), out->mutable_position());
  const Eigen::Quaterniond q(pose.linear());
  out->mutable_orientation()->set_x(q.x());
  out->mutable_orientation()->set_y(q.y());
  out->mutable_orientation()->set_z(q.z());
  out->mutable_orientation()->set_w(q.w());
}

v1::IkBranch ToProto(kinematics::IkBranch branch) {
  switch (branch) {
    case kinematics::IkBranch::kFrontElbowUp:
      return v1::IK_BRANCH_FRONT_ELBOW_UP;
    case kinematics::IkBranch::kFrontElbowDown:
      return v1::IK_BRANCH_FRONT_ELBOW_DOWN;
    case kinematics::IkBranch::kBackElbowUp:
      return v1::IK_BRANCH_BACK_ELBOW_UP;
    case kinematics::IkBranch::kBackElbowDown:
      return v1::IK_BRANCH_BACK_ELBOW_DOWN;
  }
  return v1::IK_BRANCH_UNSPECIFIED;
}

v1::IkStatus ToProto(kinematics::IkStatus status) {
  switch (status) {
    case kinematics::IkStatus::kSolved:
      return v1::IK_STATUS_SOLVED;
    case kinematics::IkStatus::kInvalidInput:
      return v1::IK_STATUS_INVALID_INPUT;
    case kinematics::IkStatus::kTooFar:
      return v1::IK_STATUS_TOO_FAR;
    case kinematics::IkStatus::kTooClose:
      return v1::IK_STATUS_TOO_CLOSE;
    case kinematics::IkStatus::kJawOutOfRange:
      return v1::IK_STATUS_JAW_OUT_OF_RANGE;
    case kinematics::IkStatus::kOutsideHeightWindow:
      return v1::IK_STATUS_OUTSIDE_HEIGHT_WINDOW;
    case kinematics::IkStatus::kJointLimits:
      return v1::IK_STATUS_JOINT_LIMITS;
  }
  return v1::IK_STATUS_UNSPECIFIED;
}

v1::IkPath ToProto(kinematics::IkPath path) {
  switch (path) {
    case kinematics::IkPath::kNone:
      return v1::IK_PATH_UNSPECIFIED;
    case kinematics::IkPath::kAnalytic:
      return v1::IK_PATH_ANALYTIC;
    case kinematics::IkPath::kRefined:
      return v1::IK_PATH_REFINED;
    case kinematics::IkPath::kApproximate:
      return v1::IK_PATH_APPROXIMATE;
  }
  return v1::IK_PATH_UNSPECIFIED;
}

v1::IkStatus IkStatusOfFailure(kinematics::IkFailure failure) {
  switch (failure) {
    case kinematics::IkFailure::kTimeout:
      return v1::IK_STATUS_TIMEOUT;
    case kinematics::IkFailure::kJointLimits:
      return v1::IK_STATUS_JOINT_LIMITS;
    case kinematics::IkFailure::kInvalidInput:
    case kinematics::IkFailure::kUnreachable:
    case kinematics::IkFailure::kNone:
      return v1::IK_STATUS_UNREACHABLE;
  }
  return v1::IK_STATUS_UNREACHABLE;
}

v1::PlanCode ToProto(motion::PlanCode code) {
  switch (code) {
    case motion::PlanCode::kSuccess:
      return v1::PLAN_CODE_SUCCESS;
    case motion::PlanCode::kStartStateInCollision:
      return v1::PLAN_CODE_START_STATE_IN_COLLISION;
    case motion::PlanCode::kGoalInCollision:
      return v1::PLAN_CODE_GOAL_IN_COLLISION;
    case motion::PlanCode::kNoIkSolution:
      return v1::PLAN_CODE_NO_IK_SOLUTION;
    case motion::PlanCode::kPlanningFailed:
      return v1::PLAN_CODE_PLANNING_FAILED;
    case motion::PlanCode::kTimedOut:
      return v1::PLAN_CODE_TIMED_OUT;
    case motion::PlanCode::kInvalidGoal:
      return v1::PLAN_CODE_INVALID_GOAL;
    case motion::PlanCode::kInvalidRequest:
      return v1::PLAN_CODE_INVALID_REQUEST;
  }
  return v1::PLAN_CODE_UNSPECIFIED;
}

v1::GrabState ToProto(grab::GrabState state) {
  switch (state) {
    case grab::GrabState::kNeutral:
      return v1::GRAB_STATE_NEUTRAL;
    case grab::GrabState::kApproach:
      return v1::GRAB_STATE_APPROACH;
    case grab::GrabState::kGrip:
      return v1::GRAB_STATE_GRIP;
    case grab::GrabState::kLift:
      return v1::GRAB_STATE_LIFT;
    case grab::GrabState::kPlace:
      return v1::GRAB_STATE_PLACE;
    case grab::GrabState::kRelease:
      return v1::GRAB_STATE_RELEASE;
    case grab::GrabState::kFault:
      return v1::GRAB_STATE_FAULT;
  }
  return v1::GRAB_STATE_UNSPECIFIED;
}

v1::GrabOutcome ToProto(grab::GrabOutcome outcome) {
  switch (outcome) {
    case grab::GrabOutcome::kSucceeded:
      return v1::GRAB_OUTCOME_SUCCEEDED;
    case grab::GrabOutcome::kMissed:
      return v1::GRAB_OUTCOME_MISSED;
    case grab::GrabOutcome::kAborted:
      return v1::GRAB_OUTCOME_ABORTED;
    case grab::GrabOutcome::kStopped:
      return v1::GRAB_OUTCOME_STOPPED;
    case grab::GrabOutcome::kFaulted:
      return v1::GRAB_OUTCOME_FAULTED;
    case grab::GrabOutcome::kPlacedOffTarget:
      return v1::GRAB_OUTCOME_PLACED_OFF_TARGET;
    case grab::GrabOutcome::kDropped:
      return v1::GRAB_OUTCOME_DROPPED;
    case grab::GrabOutcome::kTargetEvades:
      return v1::GRAB_OUTCOME_TARGET_EVADES;
  }
  return v1::GRAB_OUTCOME_UNSPECIFIED;
}

kinematics::IkObjective FromProto(v1::IkObjective objective) {
  switch (objective) {
    case v1::IK_OBJECTIVE_NEAREST_SEED:
      return kinematics::IkObjective::kNearestSeed;
    case v1::IK_OBJECTIVE_MAX_LIMIT_MARGIN:
      return kinematics::IkObjective::kMaxLimitMargin;
    case v1::IK_OBJECTIVE_LEAST_TILT:
      return kinematics::IkObjective::kLeastTilt;
    default:
      return kinematics::IkObjective::kNone;
  }
}

v1::ArmModel ModelToProto(const ArmModel& m, const kinematics::ArmKinematics& kinematics) {
  v1::ArmModel out;
  out.set_name(m.name);
  const ArmGeometry& g = m.geometry;
  out.set_shoulder_offset_m(g.shoulder_offset_m);
  out.set_shoulder_elevation_rad(g.shoulder_elevation_rad);
  out.set_upper_arm_m(g.upper_arm_m);
  out.set_forearm_m(g.forearm_m);
  out.set_palm_reach_m(g.gripper.palm_reach_m);
  out.set_finger_length_m(g.gripper.finger_length_m);
  out.set_pivot_offset_m(g.gripper.pivot_offset_m);
  const auto jaw = m.JawOpeningRange();
  out.set_min_jaw_opening_m(jaw[0]);
  out.set_max_jaw_opening_m(jaw[1]);
  for (std::size_t i = 0; i < kNumJoints; ++i) {
    const JointSpec& j = m.joints[i];
    v1::JointInfo* info = out.add_joints();
    info->set_name(std::string(JointName(i)));
    info->set_min_rad(j.min_rad);
    info->set_max_rad(j.max_rad);
    info->set_max_velocity_rad_per_s(j.max_velocity_rad_per_s);
    info->set_max_acceleration_rad_per_s2(j.max_acceleration_rad_per_s2);
    info->set_neutral_rad(m.neutral_rad[i]);
    for (const ServoSpec& s : j.servos) {
      v1::Servo* sv = info->add_servos();
      sv->set_id(s.id);
      sv->set_direction(s.direction);
      sv->set_zero_offset_ticks(s.zero_offset_ticks);
    }
  }
  out.set_servo_model(m.servo.model_name);
  out.set_servo_min_ticks(m.servo.min_ticks);
  out.set_servo_max_ticks(m.servo.max_ticks);
  out.set_servo_center_ticks(m.servo.center_ticks);
  out.set_servo_range_rad(m.servo.range_rad);
  Eigen::Isometry3d mount = Eigen::Isometry3d::Identity();
  mount.translation() = Eigen::Vector3d(m.lidar_mount.x_m, m.lidar_mount.y_m, m.lidar_mount.z_m);
  mount.linear() = Eigen::AngleAxisd(m.lidar_mount.yaw_rad, Eigen::Vector3d::UnitZ()).matrix();
  SetPose(mount, out.mutable_lidar_mount());
  out.set_max_reach_from_shoulder_m(
      kinematics.MaxReachFromShoulder(m.GripperReachFromJawOpening(jaw[0])));
  return out;
}

bool FillServoTicks(const ArmModel& model, const kinematics::ArmKinematics& kinematics,
                    const ArmJoints& q, double gripper_rad, double reach_m,
                    google::protobuf::RepeatedPtrField<v1::ServoTicks>* ticks, double* error_m) {
  const JointVector full = {q[0], q[1], q[2], q[3], gripper_rad};
  StatusOr<std::vector<ServoGoal>> goals = JointsToServoGoals(model, full);
  if (!goals.ok()) return false;
  for (const ServoGoal& g : *goals) {
    v1::ServoTicks* t = ticks->Add();
    t->set_id(g.id);
    t->set_ticks(g.ticks);
  }
  const JointVector qq = QuantizeJoints(model, full);
  const double quantized_reach_m = model.GripperReachFromGripperAngle(qq[4]);
  *error_m = (kinematics.GripperCenter({qq[0], qq[1], qq[2], qq[3]}, quantized_reach_m) -
              kinematics.GripperCenter(q, reach_m))
                 .norm();
  return true;
}

void RejectionToProto(const kinematics::IkRejection& r, v1::IkRejection* out) {
  out->set_status(ToProto(r.status));
  out->set_branch(ToProto(r.branch));
  if (r.status == kinematics::IkStatus::kJointLimits)
    out->set_joint(std::string(JointName(r.joint)));
  out->set_value(r.value);
  out->set_limit(r.limit);
}

perception::LaserScan ScanFromProto(const v1::LaserScan& in) {
  perception::LaserScan scan;
  scan.angle_min_rad = in.angle_min_rad();
  if (in.has_angle_max_rad()) scan.angle_max_rad = in.angle_max_rad();
  scan.angle_increment_rad = in.angle_increment_rad();
  scan.time_increment_s = in.time_increment_s();
  scan.scan_time_s = in.scan_time_s();
  scan.range_min_m = in.range_min_m();
  scan.range_max_m = in.range_max_m();
  scan.ranges_m.assign(in.ranges_m().begin(), in.ranges_m().end());
  return scan;
}

void ScanToProto(const perception::LaserScan& scan, v1::LaserScan* out) {
  out->set_angle_min_rad(scan.angle_min_rad);
  if (std::isfinite(scan.angle_max_rad)) out->set_angle_max_rad(scan.angle_max_rad);
  out->set_angle_increment_rad(scan.angle_increment_rad);
  out->set_time_increment_s(scan.time_increment_s);
  out->set_scan_time_s(scan.scan_time_s);
  out->set_range_min_m(scan.range_min_m);
  out->set_range_max_m(scan.range_max_m);
  out->mutable_ranges_m()->Add(scan.ranges_m.begin(), scan.ranges_m.end());
}

void TargetToProto(const perception::Target& t, double lidar_z_m, v1::DetectedTarget* out) {
  out->set_shape(std::string(perception::TargetShapeName(t.shape)));
  out->set_first_ray(static_cast<std::uint32_t>(t.first_ray));
  out->set_last_ray(static_cast<std::uint32_t>(t.last_ray));
  out->set_num_points(static_cast<std::uint32_t>(t.num_points));
  SetPoint({t.center_sensor_m.x(), t.center_sensor_m.y(), 0.0}, out->mutable_center_sensor());
  SetPoint({t.center_arm_m.x(), t.center_arm_m.y(), lidar_z_m}, out->mutable_center_arm());
  out->set_radius_m(t.radius_m);
  out->set_width_m(t.width_m);
  out->set_range_m(t.range_m);
  out->set_reach_m(t.reach_m);
  out->set_center_sigma_m(t.center_sigma_m);
  out->set_radius_sigma_m(t.radius_sigma_m);
  out->set_fit_rms_m(t.fit_rms_m);
  out->set_graspable(t.graspable());
  out->set_verdict(std::string(perception::TargetVerdictName(t.verdict)));
  out->set_reason(perception::VerdictMessage(t));
}

void TrajectoryToProto(const motion::JointTrajectory& in, v1::JointTrajectory* out) {
  out->set_duration_s(in.duration_s);
  out->mutable_points()->Reserve(static_cast<int>(in.points.size()));
  for (const motion::TrajectoryPoint& p : in.points) {
    v1::TrajectoryPoint* q = out->add_points();
    q->set_time_from_start_s(p.time_from_start_s);
    for (double v : p.positions_rad) q->add_positions_rad(v);
    for (double v : p.velocities_rad_per_s) q->add_velocities_rad_per_s(v);
  }
}

void PlanResultToProto(const motion::PlanResult& plan, motion::PlannerId planner,
                       v1::MotionPlanResponse* out) {
  for (const ArmJoints& q : plan.path_rad) {
    v1::Waypoint* w = out->add_path();
    for (double v : q) w->add_joints_rad(v);
  }
  for (const ArmJoints& q : plan.sampled_path_rad) {
    v1::Waypoint* w = out->add_sampled_path();
    for (double v : q) w->add_joints_rad(v);
  }
  TrajectoryToProto(plan.trajectory, out->mutable_trajectory());
  if (!plan.approach.points.empty()) TrajectoryToProto(plan.approach, out->mutable_approach());
  if (!plan.lift.points.empty()) TrajectoryToProto(plan.lift, out->mutable_lift());
  if (!plan.retreat.points.empty()) TrajectoryToProto(plan.retreat, out->mutable_retreat());
  v1::PlanStats* st = out->mutable_stats();
  st->set_total_s(plan.stats.total_s);
  st->set_planning_s(plan.stats.planning_s);
  st->set_simplify_s(plan.stats.simplify_s);
  st->set_parameterize_s(plan.stats.parameterize_s);
  st->set_seed(plan.stats.seed);
  st->set_direct_connection(plan.stats.direct_connection);
  if (plan.stats.goal_branch >= 0) {
    st->set_goal_branch(ToProto(static_cast<kinematics::IkBranch>(plan.stats.goal_branch)));
  }
  st->set_path_length_rad(plan.stats.path_length_rad);
  st->set_min_clearance_m(plan.stats.min_clearance_m);
  st->set_collision_checks(plan.stats.collision_checks);
  st->set_planner_id(motion::PlannerName(planner));
  st->set_optimized(plan.stats.optimized);
  st->set_optimizer_outcome(plan.stats.optimizer_outcome);
  st->set_optimize_s(plan.stats.optimize_s);
  st->set_sampled_duration_s(plan.stats.sampled_duration_s);
  st->set_optimized_duration_s(plan.stats.optimized_duration_s);
}

void CalibrationReportToProto(const calibration::CalibrationReport& report,
                              v1::CalibrateResponse* out) {
  for (const calibration::CalibrationParameterEstimate& p : report.parameters) {
    v1::CalibrationEstimate* e = out->add_parameters();
    e->set_name(calibration::CalibrationParamName(p.param));
    e->set_fitted(p.fitted);
    e->set_nominal(p.nominal);
    e->set_estimate(p.estimate);
    e->set_sigma(p.sigma);
  }
  for (const calibration::ServoOffsetChange& c : report.servo_offsets) {
    v1::ServoTicks* t = out->add_new_zero_offset_ticks();
    t->set_id(c.id);
    t->set_ticks(c.after_ticks);
  }
  out->set_rms_before_m(report.rms_before_m);
  out->set_rms_after_m(report.rms_after_m);
  out->set_rms_after_rounding_m(report.rms_after_rounding_m);
  out->set_max_after_m(report.max_after_m);
  out->set_condition_number(report.condition_number);
  out->set_num_samples(report.num_samples);
  out->set_summary(report.Summary());
}

v1::GrabEvent ToProto(const grab::GrabEvent& e) {
  v1::GrabEvent out;
  out.set_state(ToProto(e.state));
  out.set_previous_state(ToProto(e.previous));
  out.set_condition(e.condition);
  out.set_message(e.message);
  if (e.has_target) SetPoint(e.target_m, out.mutable_target());
  if (e.has_target) out.set_target_sigma_m(e.target_sigma_m);
  for (double q : e.joints_rad) out.add_joints_rad(q);
  out.set_time_s(e.time_s);
  out.set_final(e.final);
  if (e.final) out.set_outcome(ToProto(e.outcome));
  return out;
}

v1::ArmState ToProto(const grab::ArmSnapshot& s) {
  v1::ArmState out;
  out.set_state(ToProto(s.state));
  out.set_busy(s.busy);
  out.set_homed(s.homed);
  if (s.has_target) SetPoint(s.target_m, out.mutable_target());
  if (s.has_feedback) {
    for (double q : s.feedback.joints_rad) out.add_joints_rad(q);
    for (const dynamixel::ServoFeedback& f : s.feedback.servos) {
      v1::ServoStatus* st = out.add_servos();
      st->set_id(f.id);
      st->set_position_ticks(f.position_ticks);
      st->set_speed(f.speed);
      st->set_load(f.load);
      st->set_alarm_bits(f.alarm_bits);
    }
  }
  out.set_fault_reason(s.fault_reason);
  out.set_feedback_error(s.feedback_error);
  out.set_time_s(s.feedback_time_s);
  return out;
}

void SimTruthToProto(const SimTruth& t, v1::SimTruth* out) {
  out->set_time_s(t.time_s);
  for (double q : t.joints_rad) out->add_joints_rad(q);
  for (const SimObjectTruth& o : t.objects) {
    v1::SimObject* obj = out->add_objects();
    obj->set_name(o.name);
    obj->set_is_static(o.is_static);
    SetPoint(o.position_m, obj->mutable_position());
    obj->set_qw(o.orientation.w());
    obj->set_qx(o.orientation.x());
    obj->set_qy(o.orientation.y());
    obj->set_qz(o.orientation.z());
    obj->set_tilt_rad(o.tilt_rad);
    obj->set_speed_m_per_s(o.speed_m_per_s);
    obj->set_grasped(o.grasped);
    obj->set_tipped(o.tipped);
  }
  for (const SimEventRecord& e : t.events) {
    v1::SimEvent* ev = out->add_events();
    ev->set_seq(e.seq);
    ev->set_time_s(e.time_s);
    ev->set_kind(e.kind);
    ev->set_object(e.object);
    ev->set_detail(e.detail);
  }
  out->set_last_seq(t.last_seq);
  out->set_unsafe_commands(t.unsafe_commands);
}

// ---- Moves (move_rpcs.cc) ----

v1::MoveState ToProto(grab::MovePhase phase) {
  switch (phase) {
    case grab::MovePhase::kAccepted:
      return v1::MOVE_STATE_ACCEPTED;
    case grab::MovePhase::kMoving:
      return v1::MOVE_STATE_MOVING;
    case grab::MovePhase::kDone:
      return v1::MOVE_STATE_DONE;
  }
  return v1::MOVE_STATE_UNSPECIFIED;
}

v1::MoveOutcome ToProto(grab::MoveOutcome outcome) {
  switch (outcome) {
    case grab::MoveOutcome::kSucceeded:
      return v1::MOVE_OUTCOME_SUCCEEDED;
    case grab::MoveOutcome::kStopped:
      return v1::MOVE_OUTCOME_STOPPED;
    case grab::MoveOutcome::kFaulted:
      return v1::MOVE_OUTCOME_FAULTED;
  }
  return v1::MOVE_OUTCOME_UNSPECIFIED;
}

v1::MoveEvent ToProto(const grab::MoveEvent& e) {
  v1::MoveEvent out;
  out.set_state(ToProto(e.phase));
  out.set_fraction_done(e.fraction_done);
  for (double q : e.joints_rad) out.add_joints_rad(q);
  out.set_tracking_error_rad(e.tracking_error_rad);
  out.set_time_s(e.time_s);
  SetPoint(e.gripper_center_m, out.mutable_gripper_center());
  out.set_final(e.final);
  if (e.final) out.set_outcome(ToProto(e.outcome));
  out.set_message(e.message);
  if (e.trajectory != nullptr) TrajectoryToProto(*e.trajectory, out.mutable_trajectory());
  out.set_duration_s(e.duration_s);
  out.set_jaw_opening_m(e.jaw_opening_m);
  return out;
}

}  // namespace armplan::rpc
