// ArmPlanner handlers: validate at the edge ("expected X, got Y"), call planner/, map results.
#include "server/rpc/arm_planner_service.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "common/str_format.h"
#include "planner/calibration/calibration.h"
#include "planner/model/arm_config.h"
#include "planner/model/servo_map.h"
#include "server/rpc/auth.h"
#include "server/rpc/status_mapping.h"

namespace armplan::rpc {
namespace {

constexpr double kDefaultJawMarginM = 0.02;
constexpr double kDefaultPositionToleranceM = 1e-5;
constexpr double kDefaultTiltToleranceRad = 0.02;
constexpr double kDefaultTimeCapS = 1e-3;

Status NotFinite(const std::string& field, double v) {
  return InvalidArgumentError(field + ": expected a finite number, got " + StrFormat("%g", v));
}

void SetPoint(const Eigen::Vector3d& p, v1::Point3* out) {
  out->set_x_m(p.x());
  out->set_y_m(p.y());
  out->set_z_m(p.z());
}

void SetPose(const Eigen::Isometry3d& t, v1::Pose* out) {
  SetPoint(t.translation(), out->mutable_position());
  const Eigen::Quaterniond q(t.linear());
  out->mutable_orientation()->set_x(q.x());
  out->mutable_orientation()->set_y(q.y());
  out->mutable_orientation()->set_z(q.z());
  out->mutable_orientation()->set_w(q.w());
}

v1::IkBranch ToProto(IkBranch b) { return static_cast<v1::IkBranch>(static_cast<int>(b) + 1); }
v1::IkStatus ToProto(IkStatus s) { return static_cast<v1::IkStatus>(static_cast<int>(s) + 1); }

// Ticks for all servos of q plus the gripper, and how far rounding to ticks moves the gripper.
bool FillTicks(const ArmModel& model, const ArmKinematics& kin, const ArmJoints& q,
               double gripper_rad, double reach_m,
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
  *error_m = (kin.GripperCenter({qq[0], qq[1], qq[2], qq[3]}, quantized_reach_m) -
              kin.GripperCenter(q, reach_m)).norm();
  return true;
}

v1::ArmModel BuildModelMessage(const ArmModel& m, const ArmKinematics& kin) {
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
      kin.MaxReachFromShoulder(m.GripperReachFromJawOpening(jaw[0])));
  return out;
}

// What is left of the client's deadline [s] (infinity without one).
double SecondsLeft(grpc::CallbackServerContext* ctx) {
  const auto deadline = ctx->deadline();
  if (deadline == std::chrono::system_clock::time_point::max()) {
    return std::numeric_limits<double>::infinity();
  }
  return std::chrono::duration<double>(deadline - std::chrono::system_clock::now()).count();
}

template <typename Fn>
grpc::ServerUnaryReactor* Answer(grpc::CallbackServerContext* ctx, Fn&& fn) {
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  // The token interceptor's verdict comes first: a refused call does no work (server/rpc/auth.h).
  Status allowed = CallAuthorized(ctx);
  reactor->Finish(ToGrpcStatus(allowed.ok() ? fn() : allowed));
  return reactor;
}

}  // namespace

ArmPlannerService::ArmPlannerService(const ArmModel& model, const ServiceLimits& limits)
    : model_(model),
      kinematics_(model_),
      default_jaw_opening_m_(model_.JawOpeningFromGripperAngle(
          model_.neutral_rad[static_cast<int>(Joint::kGripper)])),
      model_message_(BuildModelMessage(model_, kinematics_)),
      limits_(limits) {}

void ArmPlannerService::AttachLidar(std::unique_ptr<hokuyo::UrgDriver> lidar) {
  std::lock_guard<std::mutex> lock(lidar_mutex_);
  lidar_ = std::move(lidar);
}

Status ArmPlannerService::Fk(const v1::ComputeFkRequest& req, v1::ComputeFkResponse* res) const {
  if (req.joints_rad_size() != static_cast<int>(kNumArmJoints)) {
    return InvalidArgumentError(
        "joints_rad: expected 4 values (base_yaw, shoulder, elbow, wrist_roll), got " +
        std::to_string(req.joints_rad_size()));
  }
  ArmJoints q;
  for (std::size_t i = 0; i < kNumArmJoints; ++i) {
    q[i] = req.joints_rad(static_cast<int>(i));
    if (!std::isfinite(q[i])) {
      return NotFinite("joints_rad[" + std::to_string(i) + "] (" + std::string(JointName(i)) + ")",
                       q[i]);
    }
  }
  const double jaw_m = req.has_jaw_opening_m() ? req.jaw_opening_m() : default_jaw_opening_m_;
  const auto range = model_.JawOpeningRange();
  if (!std::isfinite(jaw_m) || jaw_m < range[0] || jaw_m > range[1]) {
    return InvalidArgumentError("jaw_opening_m: expected an opening in [" +
                                StrFormat("%.4f", range[0]) + ", " + StrFormat("%.4f", range[1]) +
                                "] m, got " + StrFormat("%g", jaw_m));
  }
  const double reach_m = model_.GripperReachFromJawOpening(jaw_m);
  const LinkFrames f = kinematics_.Frames(q, reach_m);
  SetPoint(f.tool.translation(), res->mutable_gripper_center());
  res->set_tilt_rad(ArmKinematics::GripperTilt(q));
  res->set_gripper_reach_m(reach_m);
  const std::pair<const char*, const Eigen::Isometry3d*> frames[] = {
      {"turntable", &f.turntable}, {"upper_arm", &f.upper_arm}, {"forearm", &f.forearm},
      {"gripper", &f.gripper}, {"tool", &f.tool}};
  for (const auto& [name, pose] : frames) {
    v1::LinkFrame* lf = res->add_frames();
    lf->set_name(name);
    SetPose(*pose, lf->mutable_pose());
  }
  const Eigen::Matrix<double, 3, 4> j = kinematics_.PositionJacobian(q, reach_m);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) res->add_jacobian(j(r, c));
  }
  const double gripper_rad = model_.GripperAngleFromJawOpening(jaw_m);
  StatusOr<std::vector<ServoGoal>> goals =
      JointsToServoGoals(model_, {q[0], q[1], q[2], q[3], gripper_rad});
  res->set_within_limits(goals.ok());
  if (!goals.ok()) {
    res->set_limits_message(goals.status().message());
  } else {
    double error_m = 0;
    FillTicks(model_, kinematics_, q, gripper_rad, reach_m, res->mutable_servo_ticks(), &error_m);
    res->set_quantization_error_m(error_m);
  }
  return OkStatus();
}

Status ArmPlannerService::PrepareIk(const v1::ComputeIkRequest& req, int batch_index,
                                    IkOptions* out) const {
  // Built only on the error path: a batch item must not pay for a string.
  auto prefix = [batch_index] {
    return batch_index < 0 ? std::string() : "requests[" + std::to_string(batch_index) + "].";
  };
  if (!std::isfinite(req.wrist_roll_rad())) {
    return NotFinite(prefix() + "wrist_roll_rad", req.wrist_roll_rad());
  }
  double jaw_m = default_jaw_opening_m_;
  if (req.has_jaw_opening_m()) {
    jaw_m = req.jaw_opening_m();
  } else if (req.has_target_width_m()) {
    const double margin_m = req.has_jaw_margin_m() ? req.jaw_margin_m() : kDefaultJawMarginM;
    if (!std::isfinite(req.target_width_m()) || req.target_width_m() <= 0) {
      return InvalidArgumentError(prefix() +
                                  "target_width_m: expected a positive width in m, got " +
                                  StrFormat("%g", req.target_width_m()));
    }
    if (!std::isfinite(margin_m) || margin_m < 0) {
      return InvalidArgumentError(prefix() + "jaw_margin_m: expected a margin >= 0 m, got " +
                                  StrFormat("%g", margin_m));
    }
    jaw_m = req.target_width_m() + margin_m;
  }
  const auto range = model_.JawOpeningRange();
  if (!std::isfinite(jaw_m) || jaw_m < range[0] || jaw_m > range[1]) {
    return InvalidArgumentError(prefix() + "jaw opening: expected an opening in [" +
                                StrFormat("%.4f", range[0]) + ", " + StrFormat("%.4f", range[1]) +
                                "] m, got " + StrFormat("%g", jaw_m) +
                                (req.has_jaw_opening_m() ? "" : " (target width + margin)"));
  }
  out->jaw_opening_m = jaw_m;
  if (req.model() == v1::IK_MODEL_THREE_VECTOR) {
    out->three_vector = true;
    out->three = {.jaw_opening_m = jaw_m, .wrist_roll_rad = req.wrist_roll_rad(),
                  .allow_back = !req.front_only()};
    return OkStatus();
  }
  if (req.model() != v1::IK_MODEL_FOUR_VECTOR && req.model() != v1::IK_MODEL_UNSPECIFIED) {
    return InvalidArgumentError(prefix() + "model: expected IK_MODEL_THREE_VECTOR or "
                                "IK_MODEL_FOUR_VECTOR, got " + std::to_string(req.model()));
  }
  out->three_vector = false;
  out->four = {.jaw_opening_m = jaw_m, .wrist_roll_rad = req.wrist_roll_rad(),
               .allow_back = !req.front_only()};
  if (req.has_height_window()) {
    const v1::HeightWindow& w = req.height_window();
    if (std::isnan(w.min_height_m()) || std::isnan(w.max_height_m()) ||
        w.min_height_m() > w.max_height_m()) {
      return InvalidArgumentError(
          prefix() + "height_window: expected min_height_m <= max_height_m, got [" +
          StrFormat("%g", w.min_height_m()) + ", " + StrFormat("%g", w.max_height_m()) + "] m");
    }
    out->four.min_height_m = w.min_height_m();
    out->four.max_height_m = w.max_height_m();
  }
  return OkStatus();
}

Status ArmPlannerService::CheckRefinementOptions(const v1::IkRefinementOptions& r,
                                                 int batch_index) const {
  const std::string prefix = (batch_index < 0 ? std::string()
                                              : "requests[" + std::to_string(batch_index) + "].") +
                             "refinement.";
  auto positive = [&](bool has, double v, const char* field, double max) -> Status {
    if (has && !(std::isfinite(v) && v > 0 && v <= max)) {
      return InvalidArgumentError(prefix + field + ": expected a value in (0, " +
                                  StrFormat("%g", max) + "], got " + StrFormat("%g", v));
    }
    return OkStatus();
  };
  if (Status s = positive(r.has_position_tolerance_m(), r.position_tolerance_m(),
                          "position_tolerance_m", 0.1); !s.ok()) return s;
  if (Status s = positive(r.has_tilt_tolerance_rad(), r.tilt_tolerance_rad(), "tilt_tolerance_rad",
                          3.15); !s.ok()) return s;
  if (Status s = positive(r.has_time_cap_s(), r.time_cap_s(), "time_cap_s", 10.0); !s.ok()) return s;
  if (r.has_max_evaluations() && (r.max_evaluations() <= 0 || r.max_evaluations() > 1000000)) {
    return InvalidArgumentError(prefix + "max_evaluations: expected 1..1000000, got " +
                                std::to_string(r.max_evaluations()));
  }
  if (!std::isfinite(r.max_deviation_m()) || r.max_deviation_m() < 0) {
    return InvalidArgumentError(prefix + "max_deviation_m: expected a distance >= 0 m, got " +
                                StrFormat("%g", r.max_deviation_m()));
  }
  if (r.seed_joints_rad_size() != 0 && r.seed_joints_rad_size() != static_cast<int>(kNumArmJoints)) {
    return InvalidArgumentError(prefix + "seed_joints_rad: expected 0 or 4 values, got " +
                                std::to_string(r.seed_joints_rad_size()));
  }
  for (int i = 0; i < r.seed_joints_rad_size(); ++i) {
    if (!std::isfinite(r.seed_joints_rad(i))) {
      return NotFinite(prefix + "seed_joints_rad[" + std::to_string(i) + "]", r.seed_joints_rad(i));
    }
  }
  if (r.objective() == v1::IK_OBJECTIVE_NEAREST_SEED && r.seed_joints_rad_size() == 0) {
    return InvalidArgumentError(prefix + "objective: IK_OBJECTIVE_NEAREST_SEED expects "
                                "seed_joints_rad (4 values), got none");
  }
  if (!v1::IkObjective_IsValid(r.objective())) {
    return InvalidArgumentError(prefix + "objective: expected an IkObjective, got " +
                                std::to_string(r.objective()));
  }
  return OkStatus();
}

IkResult ArmPlannerService::SolveIk(const IkOptions& o, double x_m, double y_m,
                                    double z_m) const {
  return o.three_vector ? kinematics_.SolveThreeVector({x_m, y_m, z_m}, o.three)
                        : kinematics_.SolveFourVector({x_m, y_m}, o.four);
}

Status ArmPlannerService::Ik(const v1::ComputeIkRequest& req, v1::ComputeIkResponse* res,
                             int batch_index, double time_budget_s) const {
  const v1::Point3& t = req.target();
  const std::pair<const char*, double> coordinates[] = {
      {"target.x_m", t.x_m()}, {"target.y_m", t.y_m()}, {"target.z_m", t.z_m()}};
  for (const auto& [field, v] : coordinates) {
    if (!std::isfinite(v)) {
      return NotFinite(
          (batch_index < 0 ? "" : "requests[" + std::to_string(batch_index) + "].") + field, v);
    }
  }
  IkOptions options;
  if (Status s = PrepareIk(req, batch_index, &options); !s.ok()) return s;
  const v1::IkRefinementOptions& refinement = req.refinement();
  if (Status s = CheckRefinementOptions(refinement, batch_index); !s.ok()) return s;
  if (!options.three_vector && refinement.exact_height()) {
    // The analytic answer counts only at the requested height.
    const double tol_m = refinement.has_position_tolerance_m() ? refinement.position_tolerance_m()
                                                               : kDefaultPositionToleranceM;
    options.four.min_height_m = std::max(options.four.min_height_m, t.z_m() - tol_m);
    options.four.max_height_m = std::min(options.four.max_height_m, t.z_m() + tol_m);
  }
  const IkResult ik = SolveIk(options, t.x_m(), t.y_m(), t.z_m());
  if (!refinement.disabled() &&
      (!ik.ok() || refinement.objective() != v1::IK_OBJECTIVE_UNSPECIFIED)) {
    return Refine(req, options, ik, time_budget_s, res);
  }
  res->set_path(ik.ok() ? v1::IK_PATH_ANALYTIC : v1::IK_PATH_UNSPECIFIED);

  const double jaw_m = options.jaw_opening_m;
  const double reach_m = model_.GripperReachFromJawOpening(jaw_m);
  res->set_status(ToProto(ik.status()));
  res->set_jaw_opening_m(jaw_m);
  res->set_gripper_reach_m(reach_m);
  const double gripper_rad = model_.GripperAngleFromJawOpening(jaw_m);
  for (const IkSolution& s : ik.solutions()) {
    v1::IkSolution* out = res->add_solutions();
    out->set_branch(ToProto(s.branch));
    for (double v : s.joints_rad) out->add_joints_rad(v);
    SetPoint(s.gripper_center_m, out->mutable_gripper_center());
    out->set_tilt_rad(ArmKinematics::GripperTilt(s.joints_rad));
    if (!req.omit_servo_ticks()) {
      double error_m = 0;
      if (FillTicks(model_, kinematics_, s.joints_rad, gripper_rad, reach_m,
                    out->mutable_servo_ticks(), &error_m)) {
        out->set_quantization_error_m(error_m);
      }
    }
  }
  for (const IkRejection& r : ik.rejections()) {
    v1::IkRejection* out = res->add_rejections();
    out->set_status(ToProto(r.status));
    out->set_branch(ToProto(r.branch));
    if (r.status == IkStatus::kJointLimits) out->set_joint(std::string(JointName(r.joint)));
    out->set_value(r.value);
    out->set_limit(r.limit);
  }
  if (!ik.ok()) res->set_message(ik.Message());
  return OkStatus();
}

Status ArmPlannerService::Fit(const v1::CalibrateRequest& req,
                             v1::CalibrateResponse* res) const {
  if (req.samples_size() > 0 && !req.samples_csv().empty()) {
    return InvalidArgumentError("expected samples or samples_csv, got both");
  }
  std::vector<CalibrationSample> samples;
  if (!req.samples_csv().empty()) {
    StatusOr<std::vector<CalibrationSample>> parsed =
        ParseCalibrationCsv(req.samples_csv(), "samples_csv", model_);
    if (!parsed.ok()) return parsed.status();
    samples = std::move(*parsed);
  }
  for (int i = 0; i < req.samples_size(); ++i) {
    const v1::CalibrationSample& in = req.samples(i);
    const std::string field = "samples[" + std::to_string(i) + "]";
    if (in.joints_rad_size() != static_cast<int>(kNumArmJoints)) {
      return InvalidArgumentError(field + ".joints_rad: expected 4 values, got " +
                                  std::to_string(in.joints_rad_size()));
    }
    CalibrationSample out;
    for (std::size_t k = 0; k < kNumArmJoints; ++k) out.joints_rad[k] = in.joints_rad(k);
    out.jaw_opening_m = in.jaw_opening_m();
    out.frame = in.frame() == v1::SAMPLE_FRAME_LIDAR ? SampleFrame::kLidar : SampleFrame::kArmBase;
    out.observed_m = {in.observed().x_m(), in.observed().y_m(), in.observed().z_m()};
    for (double v : {out.joints_rad[0], out.joints_rad[1], out.joints_rad[2], out.joints_rad[3],
                     out.jaw_opening_m, out.observed_m.x(), out.observed_m.y(),
                     out.observed_m.z()}) {
      if (!std::isfinite(v)) return NotFinite(field, v);
    }
    samples.push_back(out);
  }
  CalibrationOptions options;
  options.fit_link_lengths = !req.hold_link_lengths();
  options.fit_palm_reach = req.fit_palm_reach();
  options.fit_shoulder_elevation = !req.hold_shoulder_elevation();
  options.fit_joint_offsets = !req.hold_joint_offsets();
  options.fit_lidar_mount = !req.hold_lidar_mount();
  if (req.has_max_condition_number()) {
    if (!(req.max_condition_number() > 1)) {
      return InvalidArgumentError("max_condition_number: expected a number > 1, got " +
                                  StrFormat("%g", req.max_condition_number()));
    }
    options.max_condition_number = req.max_condition_number();
  }
  StatusOr<CalibrationReport> report = armplan::Calibrate(model_, samples, options);
  if (!report.ok()) return report.status();
  for (const CalibrationParameterEstimate& p : report->parameters) {
    v1::CalibrationEstimate* e = res->add_parameters();
    e->set_name(CalibrationParamName(p.param));
    e->set_fitted(p.fitted);
    e->set_nominal(p.nominal);
    e->set_estimate(p.estimate);
    e->set_sigma(p.sigma);
  }
  for (const ServoOffsetChange& c : report->servo_offsets) {
    v1::ServoTicks* t = res->add_new_zero_offset_ticks();
    t->set_id(c.id);
    t->set_ticks(c.after_ticks);
  }
  res->set_rms_before_m(report->rms_before_m);
  res->set_rms_after_m(report->rms_after_m);
  res->set_rms_after_rounding_m(report->rms_after_rounding_m);
  res->set_max_after_m(report->max_after_m);
  res->set_condition_number(report->condition_number);
  res->set_num_samples(report->num_samples);
  res->set_summary(report->Summary());
  res->set_calibrated_config_yaml(ArmModelToYaml(report->model));
  return OkStatus();
}

Status ArmPlannerService::Detect(const v1::DetectTargetsRequest& req,
                                 v1::DetectTargetsResponse* res) const {
  perception::LaserScan scan;
  if (!req.has_scan()) {
    std::lock_guard<std::mutex> lock(lidar_mutex_);
    if (!lidar_) {
      return FailedPreconditionError(
          "scan: expected a LaserScan in the request; this server has no live LIDAR "
          "(start it with --lidar-port)");
    }
    StatusOr<perception::LaserScan> live = lidar_->GrabScan();
    if (!live.ok()) {
      return UnavailableError("live LIDAR: " + live.status().message());
    }
    scan = std::move(*live);
    v1::LaserScan* out = res->mutable_live_scan();
    out->set_angle_min_rad(scan.angle_min_rad);
    if (std::isfinite(scan.angle_max_rad)) out->set_angle_max_rad(scan.angle_max_rad);
    out->set_angle_increment_rad(scan.angle_increment_rad);
    out->set_time_increment_s(scan.time_increment_s);
    out->set_scan_time_s(scan.scan_time_s);
    out->set_range_min_m(scan.range_min_m);
    out->set_range_max_m(scan.range_max_m);
    out->mutable_ranges_m()->Add(scan.ranges_m.begin(), scan.ranges_m.end());
  } else {
    const v1::LaserScan& in = req.scan();
    if (in.ranges_m_size() > limits_.max_scan_rays) {
      return InvalidArgumentError("scan.ranges_m: expected at most " +
                                  std::to_string(limits_.max_scan_rays) + " rays, got " +
                                  std::to_string(in.ranges_m_size()));
    }
    scan.angle_min_rad = in.angle_min_rad();
    if (in.has_angle_max_rad()) scan.angle_max_rad = in.angle_max_rad();
    scan.angle_increment_rad = in.angle_increment_rad();
    scan.time_increment_s = in.time_increment_s();
    scan.scan_time_s = in.scan_time_s();
    scan.range_min_m = in.range_min_m();
    scan.range_max_m = in.range_max_m();
    scan.ranges_m.assign(in.ranges_m().begin(), in.ranges_m().end());
  }
  perception::DetectionMethod method = perception::DetectionMethod::kFit;
  if (req.method() == v1::DETECTION_METHOD_SEED) {
    method = perception::DetectionMethod::kSeed;
  } else if (req.method() != v1::DETECTION_METHOD_FIT &&
             req.method() != v1::DETECTION_METHOD_UNSPECIFIED) {
    return InvalidArgumentError("method: expected DETECTION_METHOD_FIT or DETECTION_METHOD_SEED, got " +
                                std::to_string(req.method()));
  }
  StatusOr<perception::Detection> d = detector_.Detect(scan, method);
  if (!d.ok()) return d.status();
  if (!req.has_scan()) MarkArmInLiveScan(&*d);  // a request's scan has no arm pose to go with
  res->set_method(method == perception::DetectionMethod::kSeed ? v1::DETECTION_METHOD_SEED
                                                               : v1::DETECTION_METHOD_FIT);
  res->set_chosen_index(d->chosen_index);
  for (const perception::Target& t : d->targets) {
    v1::DetectedTarget* out = res->add_targets();
    out->set_shape(std::string(perception::TargetShapeName(t.shape)));
    out->set_first_ray(static_cast<std::uint32_t>(t.first_ray));
    out->set_last_ray(static_cast<std::uint32_t>(t.last_ray));
    out->set_num_points(static_cast<std::uint32_t>(t.num_points));
    SetPoint({t.center_sensor_m.x(), t.center_sensor_m.y(), 0.0}, out->mutable_center_sensor());
    SetPoint({t.center_arm_m.x(), t.center_arm_m.y(), model_.lidar_mount.z_m},
             out->mutable_center_arm());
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
  return OkStatus();
}

template <typename T>
StatusOr<std::unique_ptr<T>> ArmPlannerService::Pool<T>::Acquire() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!free_.empty()) {
      std::unique_ptr<T> item = std::move(free_.back());
      free_.pop_back();
      return item;
    }
  }
  return factory_(model_);
}

template <typename T>
void ArmPlannerService::Pool<T>::Release(std::unique_ptr<T> item) {
  std::lock_guard<std::mutex> lock(mutex_);
  free_.push_back(std::move(item));
}

Status ArmPlannerService::Refine(const v1::ComputeIkRequest& req, const IkOptions& options,
                                 const IkResult& analytic, double time_budget_s,
                                 v1::ComputeIkResponse* res) const {
  const v1::IkRefinementOptions& o = req.refinement();
  const v1::Point3& t = req.target();
  IkRequest r;
  r.target_m = {t.x_m(), t.y_m(), t.z_m()};
  r.kind = options.three_vector || o.exact_height() ? IkTargetKind::kPoint : IkTargetKind::kColumn;
  r.jaw_opening_m = options.jaw_opening_m;
  r.wrist_roll_rad = req.wrist_roll_rad();
  r.position_tolerance_m =
      o.has_position_tolerance_m() ? o.position_tolerance_m() : kDefaultPositionToleranceM;
  if (options.three_vector) {
    if (o.has_tilt_tolerance_rad()) r.max_tilt_rad = o.tilt_tolerance_rad();
  } else {
    r.max_tilt_rad = o.has_tilt_tolerance_rad() ? o.tilt_tolerance_rad() : kDefaultTiltToleranceRad;
    r.min_height_m = options.four.min_height_m;
    r.max_height_m = options.four.max_height_m;
  }
  r.objective = static_cast<IkObjective>(o.objective());
  if (o.seed_joints_rad_size() == static_cast<int>(kNumArmJoints)) {
    r.seed_rad = ArmJoints{o.seed_joints_rad(0), o.seed_joints_rad(1), o.seed_joints_rad(2),
                           o.seed_joints_rad(3)};
  }
  r.allow_back = !req.front_only();
  r.allow_approximate = o.allow_approximate();
  r.max_deviation_m = o.max_deviation_m();
  r.time_cap_s = std::min(o.has_time_cap_s() ? o.time_cap_s() : kDefaultTimeCapS,
                          std::max(time_budget_s, 1e-6));
  if (o.has_max_evaluations()) r.max_evaluations = o.max_evaluations();

  res->set_jaw_opening_m(options.jaw_opening_m);
  res->set_gripper_reach_m(model_.GripperReachFromJawOpening(options.jaw_opening_m));
  if (!r.allow_approximate) {
    // Beyond the arm's outer reach no constraint can be met: say so without searching. (A point
    // is measured from the shoulder axis in the arm's plane, a column horizontally.)
    const double reach_m = kinematics_.MaxReachFromShoulder(res->gripper_reach_m());
    const ArmGeometry& g = model_.geometry;
    const double a_r = g.shoulder_offset_m * std::cos(g.shoulder_elevation_rad);
    const double a_z = g.shoulder_offset_m * std::sin(g.shoulder_elevation_rad);
    const double rxy = std::hypot(t.x_m(), t.y_m());
    const double dz = r.kind == IkTargetKind::kPoint ? t.z_m() - a_z : 0.0;
    const double nearest_m = std::min(std::hypot(rxy - a_r, dz), std::hypot(rxy + a_r, dz));
    if (nearest_m > reach_m) {
      res->set_status(analytic.ok() ? v1::IK_STATUS_UNREACHABLE : ToProto(analytic.status()));
      res->set_message(
          (analytic.ok() ? std::string() : analytic.Message() + "; ") +
          StrFormat("refinement not tried: the target is %.4f m from the shoulder axis, ",
                    nearest_m) +
          StrFormat("beyond the arm's outer reach of %.4f m", reach_m));
      return OkStatus();
    }
  }
  StatusOr<std::unique_ptr<IkRefiner>> refiner = refiners_.Acquire();
  if (!refiner.ok()) return refiner.status();
  const IkSolveResult out = (*refiner)->SolveIk(r);
  refiners_.Release(std::move(*refiner));

  res->set_refine_evaluations(out.iterations);
  res->set_refine_time_s(out.time_s);
  res->set_refine_cut_short(out.cut_short);
  for (const IkRejection& rej : analytic.rejections()) {
    v1::IkRejection* p = res->add_rejections();
    p->set_status(ToProto(rej.status));
    p->set_branch(ToProto(rej.branch));
    if (rej.status == IkStatus::kJointLimits) p->set_joint(std::string(JointName(rej.joint)));
    p->set_value(rej.value);
    p->set_limit(rej.limit);
  }
  if (out.ok()) {
    res->set_status(v1::IK_STATUS_SOLVED);
    res->set_path(static_cast<v1::IkPath>(out.path));
    res->set_position_error_m(out.position_error_m);
    v1::IkSolution* sol = res->add_solutions();
    sol->set_branch(ToProto(out.branch));
    for (double v : out.joints_rad) sol->add_joints_rad(v);
    SetPoint(out.gripper_center_m, sol->mutable_gripper_center());
    sol->set_tilt_rad(out.tilt_rad);
    if (!req.omit_servo_ticks()) {
      double error_m = 0;
      if (FillTicks(model_, kinematics_, out.joints_rad,
                    model_.GripperAngleFromJawOpening(options.jaw_opening_m),
                    res->gripper_reach_m(), sol->mutable_servo_ticks(), &error_m)) {
        sol->set_quantization_error_m(error_m);
      }
    }
    if (out.path == IkPath::kApproximate) res->set_message(out.Message());
    return OkStatus();
  }
  switch (out.failure) {
    case IkFailure::kInvalidInput:
      return InvalidArgumentError("refinement: " + out.Message());
    case IkFailure::kTimeout: res->set_status(v1::IK_STATUS_TIMEOUT); break;
    case IkFailure::kJointLimits: res->set_status(v1::IK_STATUS_JOINT_LIMITS); break;
    case IkFailure::kUnreachable:
    case IkFailure::kNone: res->set_status(v1::IK_STATUS_UNREACHABLE); break;
  }
  res->set_path(v1::IK_PATH_UNSPECIFIED);
  res->set_message((analytic.ok() ? std::string("analytic: solved") : "analytic: " + analytic.Message()) +
                   "; refinement: " + out.Message());
  return OkStatus();
}

namespace {

// Reads exactly 4 finite joint angles.
Status ReadJoints(const google::protobuf::RepeatedField<double>& in, const std::string& field,
                  ArmJoints* out) {
  if (in.size() != static_cast<int>(kNumArmJoints)) {
    return InvalidArgumentError(field + ": expected 4 values (base_yaw, shoulder, elbow, "
                                "wrist_roll), got " + std::to_string(in.size()));
  }
  for (int i = 0; i < in.size(); ++i) {
    if (!std::isfinite(in[i])) return NotFinite(field + "[" + std::to_string(i) + "]", in[i]);
    (*out)[i] = in[i];
  }
  return OkStatus();
}

void FillTrajectory(const JointTrajectory& in, v1::JointTrajectory* out) {
  out->set_duration_s(in.duration_s);
  out->mutable_points()->Reserve(static_cast<int>(in.points.size()));
  for (const TrajectoryPoint& p : in.points) {
    v1::TrajectoryPoint* q = out->add_points();
    q->set_time_from_start_s(p.time_from_start_s);
    for (double v : p.positions_rad) q->add_positions_rad(v);
    for (double v : p.velocities_rad_per_s) q->add_velocities_rad_per_s(v);
  }
}

}  // namespace

Status ArmPlannerService::ReadScene(const v1::Scene& in, Scene* out) const {
  if (in.cylinders_size() > limits_.max_scene_objects ||
      in.boxes_size() > limits_.max_scene_objects) {
    return InvalidArgumentError("scene: expected at most " +
                                std::to_string(limits_.max_scene_objects) +
                                " cylinders and boxes each, got " +
                                std::to_string(in.cylinders_size()) + " and " +
                                std::to_string(in.boxes_size()));
  }
  for (int i = 0; i < in.cylinders_size(); ++i) {
    const v1::CylinderObstacle& c = in.cylinders(i);
    const std::string f = "scene.cylinders[" + std::to_string(i) + "]";
    for (double v : {c.x_m(), c.y_m(), c.z_min_m(), c.z_max_m(), c.radius_m(), c.padding_m()}) {
      if (!std::isfinite(v)) return NotFinite(f, v);
    }
    if (c.radius_m() <= 0 || c.padding_m() < 0 || c.z_min_m() >= c.z_max_m()) {
      return InvalidArgumentError(
          f +
          ": expected radius_m > 0, padding_m >= 0 and z_min_m < "
          "z_max_m, got radius " +
          StrFormat("%g", c.radius_m()) + " m, padding " + StrFormat("%g", c.padding_m()) +
          " m, z [" + StrFormat("%g", c.z_min_m()) + ", " + StrFormat("%g", c.z_max_m()) + "] m");
    }
    out->cylinders.push_back({c.name().empty() ? "c" + std::to_string(i) : c.name(), c.x_m(),
                              c.y_m(), c.z_min_m(), c.z_max_m(), c.radius_m(), c.padding_m()});
  }
  for (int i = 0; i < in.boxes_size(); ++i) {
    const v1::BoxObstacle& b = in.boxes(i);
    const std::string f = "scene.boxes[" + std::to_string(i) + "]";
    for (double v : {b.center().x_m(), b.center().y_m(), b.center().z_m(), b.size_x_m(),
                     b.size_y_m(), b.size_z_m(), b.yaw_rad(), b.padding_m()}) {
      if (!std::isfinite(v)) return NotFinite(f, v);
    }
    if (b.size_x_m() <= 0 || b.size_y_m() <= 0 || b.size_z_m() <= 0 || b.padding_m() < 0) {
      return InvalidArgumentError(f + ": expected positive sizes and padding_m >= 0");
    }
    BoxObstacle box;
    box.name = b.name().empty() ? "b" + std::to_string(i) : b.name();
    box.center_m = {b.center().x_m(), b.center().y_m(), b.center().z_m()};
    box.size_m = {b.size_x_m(), b.size_y_m(), b.size_z_m()};
    box.yaw_rad = b.yaw_rad();
    box.padding_m = b.padding_m();
    out->boxes.push_back(box);
  }
  if (in.has_held_object()) {
    const v1::HeldObject& h = in.held_object();
    if (!(h.radius_m() > 0 && h.height_m() > 0 && h.padding_m() >= 0) ||
        !std::isfinite(h.radius_m() + h.height_m() + h.padding_m())) {
      return InvalidArgumentError("scene.held_object: expected radius_m > 0, height_m > 0, "
                                  "padding_m >= 0");
    }
    out->attached = AttachedCylinder{h.radius_m(), h.height_m(), h.padding_m()};
  }
  return OkStatus();
}

Status ArmPlannerService::Plan(const v1::MotionPlanRequest& req, v1::MotionPlanResponse* res,
                               double time_budget_s) const {
  PlanRequest r;
  if (Status s = ReadJoints(req.start_joints_rad(), "start_joints_rad", &r.start_rad); !s.ok()) {
    return s;
  }
  r.jaw_opening_m = req.has_jaw_opening_m() ? req.jaw_opening_m() : default_jaw_opening_m_;
  const auto jaw = model_.JawOpeningRange();
  if (!(r.jaw_opening_m >= jaw[0] && r.jaw_opening_m <= jaw[1])) {
    return InvalidArgumentError("jaw_opening_m: expected an opening in [" +
                                StrFormat("%.4f", jaw[0]) + ", " + StrFormat("%.4f", jaw[1]) +
                                "] m, got " + StrFormat("%g", r.jaw_opening_m));
  }
  const v1::MotionGoal& g = req.goal();
  switch (g.goal_case()) {
    case v1::MotionGoal::kJoints:
      r.goal.kind = PlanGoal::Kind::kJoints;
      if (Status s = ReadJoints(g.joints().joints_rad(), "goal.joints.joints_rad",
                                &r.goal.joints_rad); !s.ok()) {
        return s;
      }
      break;
    case v1::MotionGoal::kPosition: {
      const v1::Point3& p = g.position();
      if (!std::isfinite(p.x_m() + p.y_m() + p.z_m())) {
        return InvalidArgumentError("goal.position: expected finite coordinates");
      }
      r.goal = PlanGoal::Position({p.x_m(), p.y_m(), p.z_m()});
      break;
    }
    case v1::MotionGoal::kLevelGrasp: {
      const v1::LevelGraspGoal& l = g.level_grasp();
      const double approach_m = l.has_approach_distance_m() ? l.approach_distance_m() : 0.05;
      if (!std::isfinite(l.x_m() + l.y_m()) || !(approach_m >= 0 && approach_m <= 0.3)) {
        return InvalidArgumentError(
            "goal.level_grasp: expected finite x_m, y_m and "
            "approach_distance_m in [0, 0.3] m, got approach " +
            StrFormat("%g", approach_m) + " m");
      }
      r.goal = PlanGoal::LevelGrasp({l.x_m(), l.y_m()}, approach_m);
      if (l.has_height_window()) {
        if (!(l.height_window().min_height_m() <= l.height_window().max_height_m())) {
          return InvalidArgumentError("goal.level_grasp.height_window: expected min_height_m <= "
                                      "max_height_m");
        }
        r.goal.min_height_m = l.height_window().min_height_m();
        r.goal.max_height_m = l.height_window().max_height_m();
      }
      break;
    }
    case v1::MotionGoal::GOAL_NOT_SET:
      return InvalidArgumentError("goal: expected joints, position or level_grasp, got none");
  }
  if (g.has_wrist_roll_rad()) {
    if (!std::isfinite(g.wrist_roll_rad())) return NotFinite("goal.wrist_roll_rad", g.wrist_roll_rad());
    r.goal.wrist_roll_rad = g.wrist_roll_rad();
  }
  r.goal.allow_back = !g.front_only();
  if (Status s = ReadScene(req.scene(), &r.scene); !s.ok()) return s;
  StatusOr<PlannerId> planner = ParsePlannerId(req.planner_id());
  if (!planner.ok()) return InvalidArgumentError("planner_id: " + planner.status().message());
  r.planner = *planner;
  const double budget_s =
      req.has_time_budget_s() ? req.time_budget_s() : std::min(1.0, limits_.max_planning_time_s);
  if (!(budget_s > 0 && budget_s <= limits_.max_planning_time_s)) {
    return InvalidArgumentError("time_budget_s: expected a value in (0, " +
                                StrFormat("%g", limits_.max_planning_time_s) + "] s, got " +
                                StrFormat("%g", budget_s));
  }
  const bool deadline_bound = time_budget_s < budget_s;
  r.time_budget_s = std::max(std::min(budget_s, time_budget_s), 1e-4);
  if (req.has_seed()) r.seed = req.seed();
  r.max_planner_iterations = req.max_planner_iterations();
  auto scaling = [](bool has, double v, const char* field, double* out) -> Status {
    if (!has) return OkStatus();
    if (!(v > 0 && v <= 1)) {
      return InvalidArgumentError(std::string(field) + ": expected a value in (0, 1], got " +
                                  StrFormat("%g", v));
    }
    *out = v;
    return OkStatus();
  };
  if (Status s = scaling(req.has_velocity_scaling(), req.velocity_scaling(), "velocity_scaling",
                         &r.velocity_scaling); !s.ok()) return s;
  if (Status s = scaling(req.has_acceleration_scaling(), req.acceleration_scaling(),
                         "acceleration_scaling", &r.acceleration_scaling); !s.ok()) return s;
  if (req.has_control_period_s()) {
    if (!(req.control_period_s() >= 0.001 && req.control_period_s() <= 1)) {
      return InvalidArgumentError("control_period_s: expected a period in [0.001, 1] s, got " +
                                  StrFormat("%g", req.control_period_s()));
    }
    r.control_period_s = req.control_period_s();
  }
  r.simplify = !req.skip_simplify();
  r.smooth = !req.skip_smooth();
  r.append_approach = req.append_approach();
  if (req.has_grasp_cylinder_index()) {
    if (req.grasp_cylinder_index() < 0 ||
        req.grasp_cylinder_index() >= static_cast<int>(r.scene.cylinders.size())) {
      return InvalidArgumentError("grasp_cylinder_index: expected an index into scene.cylinders "
                                  "(0.." + std::to_string(r.scene.cylinders.size()) + "), got " +
                                  std::to_string(req.grasp_cylinder_index()));
    }
    r.grasp_cylinder_index = req.grasp_cylinder_index();
  }
  r.append_lift_retreat = req.append_lift_retreat();
  if (req.has_lift_height_m()) r.lift_height_m = req.lift_height_m();
  r.report_clearance = req.report_clearance();

  // Each plan holds a gRPC callback thread for up to its budget: refuse beyond the cap rather
  // than queue behind it.
  StatusOr<ConcurrencyLimit::Slot> in_flight = plans_.Acquire();
  if (!in_flight.ok()) return in_flight.status();
  StatusOr<std::unique_ptr<MotionPlanner>> planner_obj = planners_.Acquire();
  if (!planner_obj.ok()) {
    return FailedPreconditionError("motion planning needs the config's collision section: " +
                                   planner_obj.status().message());
  }
  const PlanResult out = (*planner_obj)->Plan(r);
  planners_.Release(std::move(*planner_obj));

  if (out.code == PlanCode::kInvalidRequest) return InvalidArgumentError(out.message);
  if (out.code == PlanCode::kTimedOut && deadline_bound) {
    return DeadlineExceededError("the call's deadline ended planning: " + out.message);
  }
  res->set_code(static_cast<v1::PlanCode>(static_cast<int>(out.code) + 1));
  res->set_message(out.message);
  for (const ArmJoints& q : out.path_rad) {
    v1::Waypoint* w = res->add_path();
    for (double v : q) w->add_joints_rad(v);
  }
  FillTrajectory(out.trajectory, res->mutable_trajectory());
  if (!out.approach.points.empty()) FillTrajectory(out.approach, res->mutable_approach());
  if (!out.lift.points.empty()) FillTrajectory(out.lift, res->mutable_lift());
  if (!out.retreat.points.empty()) FillTrajectory(out.retreat, res->mutable_retreat());
  v1::PlanStats* st = res->mutable_stats();
  st->set_total_s(out.stats.total_s);
  st->set_planning_s(out.stats.planning_s);
  st->set_simplify_s(out.stats.simplify_s);
  st->set_parameterize_s(out.stats.parameterize_s);
  st->set_seed(out.stats.seed);
  st->set_direct_connection(out.stats.direct_connection);
  if (out.stats.goal_branch >= 0) {
    st->set_goal_branch(ToProto(static_cast<IkBranch>(out.stats.goal_branch)));
  }
  st->set_path_length_rad(out.stats.path_length_rad);
  st->set_min_clearance_m(out.stats.min_clearance_m);
  st->set_collision_checks(out.stats.collision_checks);
  st->set_planner_id(PlannerName(r.planner));
  return OkStatus();
}

Status ArmPlannerService::Check(const v1::CheckStateRequest& req,
                                v1::CheckStateResponse* res) const {
  ArmJoints q;
  if (Status s = ReadJoints(req.joints_rad(), "joints_rad", &q); !s.ok()) return s;
  const double jaw_m = req.has_jaw_opening_m() ? req.jaw_opening_m() : default_jaw_opening_m_;
  const auto jaw = model_.JawOpeningRange();
  if (!(jaw_m >= jaw[0] && jaw_m <= jaw[1])) {
    return InvalidArgumentError("jaw_opening_m: expected an opening in [" +
                                StrFormat("%.4f", jaw[0]) + ", " + StrFormat("%.4f", jaw[1]) +
                                "] m, got " + StrFormat("%g", jaw_m));
  }
  Scene scene;
  if (Status s = ReadScene(req.scene(), &scene); !s.ok()) return s;
  StatusOr<std::unique_ptr<MotionPlanner>> planner = planners_.Acquire();
  if (!planner.ok()) {
    return FailedPreconditionError("state checks need the config's collision section: " +
                                   planner.status().message());
  }
  const StateCheckResult out = (*planner)->CheckState(q, jaw_m, scene);
  planners_.Release(std::move(*planner));
  res->set_valid(out.valid);
  res->set_message(out.message);
  res->set_clearance_m(out.clearance.distance_m);
  res->set_closest_pair(out.closest_pair);
  return OkStatus();
}

Status ArmPlannerService::IkPacked(const v1::ComputeIkPackedRequest& req,
                                   v1::ComputeIkPackedResponse* res) const {
  const int n_values = req.targets_m_size();
  if (n_values % 3 != 0) {
    return InvalidArgumentError("targets_m: expected x, y, z per target (a multiple of 3 values), "
                                "got " + std::to_string(n_values) + " values");
  }
  const int n = n_values / 3;
  if (n > kMaxPackedTargets) {
    return InvalidArgumentError("targets_m: expected at most " + std::to_string(kMaxPackedTargets) +
                                " targets per call, got " + std::to_string(n));
  }
  const double* xyz = req.targets_m().data();
  for (int i = 0; i < n_values; ++i) {
    if (!std::isfinite(xyz[i])) {
      static constexpr const char* kAxis[] = {"x", "y", "z"};
      return InvalidArgumentError("targets_m[" + std::to_string(i) + "] (target " +
                                  std::to_string(i / 3) + ", " + kAxis[i % 3] +
                                  "): expected a finite number, got " + StrFormat("%g", xyz[i]));
    }
  }
  IkOptions options;
  if (Status s = PrepareIk(req.options(), -1, &options); !s.ok()) {
    return InvalidArgumentError("options." + s.message());
  }
  res->set_jaw_opening_m(options.jaw_opening_m);
  res->mutable_status()->Reserve(n);
  res->mutable_solution_count()->Reserve(n);
  for (int i = 0; i < n; ++i) {
    const double* p = xyz + 3 * static_cast<std::ptrdiff_t>(i);
    const IkResult ik = SolveIk(options, p[0], p[1], p[2]);
    res->add_status(ToProto(ik.status()));
    res->add_solution_count(static_cast<std::uint32_t>(ik.solutions().size()));
    for (const IkSolution& s : ik.solutions()) {
      res->add_branch(ToProto(s.branch));
      for (double v : s.joints_rad) res->add_joints_rad(v);
      res->add_gripper_center_z_m(s.gripper_center_m.z());
    }
  }
  return OkStatus();
}

grpc::ServerUnaryReactor* ArmPlannerService::GetArmModel(grpc::CallbackServerContext* ctx,
                                                         const v1::GetArmModelRequest*,
                                                         v1::ArmModel* response) {
  return Answer(ctx, [&] {
    *response = model_message_;
    return OkStatus();
  });
}

grpc::ServerUnaryReactor* ArmPlannerService::ComputeFk(grpc::CallbackServerContext* ctx,
                                                       const v1::ComputeFkRequest* request,
                                                       v1::ComputeFkResponse* response) {
  return Answer(ctx, [&] { return Fk(*request, response); });
}

grpc::ServerUnaryReactor* ArmPlannerService::ComputeIk(grpc::CallbackServerContext* ctx,
                                                       const v1::ComputeIkRequest* request,
                                                       v1::ComputeIkResponse* response) {
  return Answer(ctx, [&] {
    Status s = Ik(*request, response, -1, SecondsLeft(ctx));
    if (!s.ok()) return s;
    const StatusCode code = IkResponseCode(response->status());
    if (code != StatusCode::kOk) return Status(code, response->message());
    return OkStatus();
  });
}

grpc::ServerUnaryReactor* ArmPlannerService::ComputeIkBatch(
    grpc::CallbackServerContext* ctx, const v1::ComputeIkBatchRequest* request,
    v1::ComputeIkBatchResponse* response) {
  return Answer(ctx, [&]() -> Status {
    if (request->requests_size() > kMaxBatchSize) {
      return InvalidArgumentError("requests: expected at most " + std::to_string(kMaxBatchSize) +
                                  " targets per call, got " +
                                  std::to_string(request->requests_size()));
    }
    response->mutable_responses()->Reserve(request->requests_size());
    for (int i = 0; i < request->requests_size(); ++i) {
      Status s = Ik(request->requests(i), response->add_responses(), i, SecondsLeft(ctx));
      if (!s.ok()) {
        response->Clear();
        return s;
      }
    }
    return OkStatus();
  });
}


grpc::ServerUnaryReactor* ArmPlannerService::Calibrate(grpc::CallbackServerContext* ctx,
                                                       const v1::CalibrateRequest* request,
                                                       v1::CalibrateResponse* response) {
  return Answer(ctx, [&] { return Fit(*request, response); });
}

grpc::ServerUnaryReactor* ArmPlannerService::DetectTargets(
    grpc::CallbackServerContext* ctx, const v1::DetectTargetsRequest* request,
    v1::DetectTargetsResponse* response) {
  return Answer(ctx, [&] { return Detect(*request, response); });
}

grpc::ServerUnaryReactor* ArmPlannerService::PlanMotion(grpc::CallbackServerContext* ctx,
                                                        const v1::MotionPlanRequest* request,
                                                        v1::MotionPlanResponse* response) {
  return Answer(ctx, [&] { return Plan(*request, response, SecondsLeft(ctx)); });
}

grpc::ServerUnaryReactor* ArmPlannerService::CheckState(grpc::CallbackServerContext* ctx,
                                                        const v1::CheckStateRequest* request,
                                                        v1::CheckStateResponse* response) {
  return Answer(ctx, [&] { return Check(*request, response); });
}

grpc::ServerUnaryReactor* ArmPlannerService::ComputeIkPacked(
    grpc::CallbackServerContext* ctx, const v1::ComputeIkPackedRequest* request,
    v1::ComputeIkPackedResponse* response) {
  return Answer(ctx, [&] {
    Status s = IkPacked(*request, response);
    if (!s.ok()) response->Clear();
    return s;
  });
}

}  // namespace armplan::rpc
