// Kinematics RPCs: GetArmModel, ComputeFk, ComputeIk (+ Batch, Packed) with the NLopt refinement
// behind the analytic path, and Calibrate.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "common/str_format.h"
#include "planner/calibration/calibration.h"
#include "planner/model/arm_config.h"
#include "planner/model/servo_map.h"
#include "server/rpc/arm_planner_service.h"
#include "server/rpc/conversions.h"
#include "server/rpc/internal/reactors.h"
#include "server/rpc/request_checks.h"
#include "server/rpc/status_mapping.h"

namespace armplan::rpc {
namespace {

// Defaults of the request's optional fields (docs/API.md).
constexpr double kDefaultJawMarginM = 0.02;
constexpr double kDefaultPositionToleranceM = 1e-5;
constexpr double kDefaultTiltToleranceRad = 0.02;
constexpr double kDefaultTimeCapS = 1e-3;

// refinement.<field> within (0, max] when present.
Status CheckPositiveAtMost(const std::string& prefix, bool has, double v, const char* field,
                           double max) {
  if (!has || (std::isfinite(v) && v > 0 && v <= max)) return OkStatus();
  return FieldError(prefix + field, StrFormat("a value in (0, %g]", max), Got(v));
}

// How far the target is from the arm's outer reach, for a refinement that cannot succeed
// (a point is measured from the shoulder axis in the arm's plane, a column horizontally) [m].
double DistanceFromShoulderAxis(const ArmGeometry& g, const Eigen::Vector3d& target_m, bool point) {
  const double a_r = g.shoulder_offset_m * std::cos(g.shoulder_elevation_rad);
  const double a_z = g.shoulder_offset_m * std::sin(g.shoulder_elevation_rad);
  const double rxy = std::hypot(target_m.x(), target_m.y());
  const double dz = point ? target_m.z() - a_z : 0.0;
  return std::min(std::hypot(rxy - a_r, dz), std::hypot(rxy + a_r, dz));
}

}  // namespace

Status ArmPlannerService::Fk(const v1::ComputeFkRequest& req, v1::ComputeFkResponse* res) const {
  ASSIGN_OR_RETURN(const ArmJoints q, ReadJoints(req.joints_rad(), "joints_rad"));
  const double jaw_m = req.has_jaw_opening_m() ? req.jaw_opening_m() : default_jaw_opening_m_;
  RETURN_IF_ERROR(CheckJawOpening(model_, "jaw_opening_m", jaw_m));
  const double reach_m = model_.GripperReachFromJawOpening(jaw_m);
  const kinematics::LinkFrames f = kinematics_.Frames(q, reach_m);
  SetPoint(f.tool.translation(), res->mutable_gripper_center());
  res->set_tilt_rad(kinematics::ArmKinematics::GripperTilt(q));
  res->set_gripper_reach_m(reach_m);
  const std::pair<const char*, const Eigen::Isometry3d*> frames[] = {{"turntable", &f.turntable},
                                                                     {"upper_arm", &f.upper_arm},
                                                                     {"forearm", &f.forearm},
                                                                     {"gripper", &f.gripper},
                                                                     {"tool", &f.tool}};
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
    FillServoTicks(model_, kinematics_, q, gripper_rad, reach_m, res->mutable_servo_ticks(),
                   &error_m);
    res->set_quantization_error_m(error_m);
  }
  return OkStatus();
}

StatusOr<double> ArmPlannerService::RequestedJawOpening(const v1::ComputeIkRequest& req,
                                                        const std::string& prefix) const {
  double jaw_m = default_jaw_opening_m_;
  if (req.has_jaw_opening_m()) {
    jaw_m = req.jaw_opening_m();
  } else if (req.has_target_width_m()) {
    const double margin_m = req.has_jaw_margin_m() ? req.jaw_margin_m() : kDefaultJawMarginM;
    if (!(std::isfinite(req.target_width_m()) && req.target_width_m() > 0)) {
      return FieldError(prefix + "target_width_m", "a positive width in m",
                        Got(req.target_width_m()));
    }
    if (!(std::isfinite(margin_m) && margin_m >= 0)) {
      return FieldError(prefix + "jaw_margin_m", "a margin >= 0 m", Got(margin_m));
    }
    jaw_m = req.target_width_m() + margin_m;
  }
  RETURN_IF_ERROR(CheckJawOpening(model_, prefix + "jaw opening", jaw_m,
                                  req.has_jaw_opening_m() ? "" : "target width + margin"));
  return jaw_m;
}

Status ArmPlannerService::PrepareIk(const v1::ComputeIkRequest& req, int batch_index,
                                    IkOptions* out) const {
  // Built only on the error path: a batch item must not pay for a string.
  auto prefix = [batch_index] { return BatchPrefix(batch_index); };
  if (!std::isfinite(req.wrist_roll_rad())) {
    return CheckFinite(prefix() + "wrist_roll_rad", req.wrist_roll_rad());
  }
  double jaw_m = default_jaw_opening_m_;
  if (req.has_jaw_opening_m() || req.has_target_width_m()) {
    ASSIGN_OR_RETURN(jaw_m, RequestedJawOpening(req, prefix()));
  }
  out->jaw_opening_m = jaw_m;
  if (req.model() == v1::IK_MODEL_THREE_VECTOR) {
    out->three_vector = true;
    out->three = {.jaw_opening_m = jaw_m,
                  .wrist_roll_rad = req.wrist_roll_rad(),
                  .allow_back = !req.front_only()};
    return OkStatus();
  }
  if (req.model() != v1::IK_MODEL_FOUR_VECTOR && req.model() != v1::IK_MODEL_UNSPECIFIED) {
    return FieldError(prefix() + "model", "IK_MODEL_THREE_VECTOR or IK_MODEL_FOUR_VECTOR",
                      std::to_string(req.model()));
  }
  out->three_vector = false;
  out->four = {.jaw_opening_m = jaw_m,
               .wrist_roll_rad = req.wrist_roll_rad(),
               .allow_back = !req.front_only()};
  if (req.has_height_window()) {
    const v1::HeightWindow& w = req.height_window();
    if (!(w.min_height_m() <= w.max_height_m())) {
      return FieldError(prefix() + "height_window", "min_height_m <= max_height_m",
                        StrFormat("[%g, %g] m", w.min_height_m(), w.max_height_m()));
    }
    out->four.min_height_m = w.min_height_m();
    out->four.max_height_m = w.max_height_m();
  }
  return OkStatus();
}

Status ArmPlannerService::CheckRefinementOptions(const v1::IkRefinementOptions& r,
                                                 int batch_index) const {
  const std::string prefix = BatchPrefix(batch_index) + "refinement.";
  RETURN_IF_ERROR(CheckPositiveAtMost(prefix, r.has_position_tolerance_m(),
                                      r.position_tolerance_m(), "position_tolerance_m", 0.1));
  RETURN_IF_ERROR(CheckPositiveAtMost(prefix, r.has_tilt_tolerance_rad(), r.tilt_tolerance_rad(),
                                      "tilt_tolerance_rad", 3.15));
  RETURN_IF_ERROR(
      CheckPositiveAtMost(prefix, r.has_time_cap_s(), r.time_cap_s(), "time_cap_s", 10.0));
  if (r.has_max_evaluations() && (r.max_evaluations() <= 0 || r.max_evaluations() > 1000000)) {
    return FieldError(prefix + "max_evaluations", "1..1000000",
                      std::to_string(r.max_evaluations()));
  }
  if (!(std::isfinite(r.max_deviation_m()) && r.max_deviation_m() >= 0)) {
    return FieldError(prefix + "max_deviation_m", "a distance >= 0 m", Got(r.max_deviation_m()));
  }
  if (r.seed_joints_rad_size() != 0 &&
      r.seed_joints_rad_size() != static_cast<int>(kNumArmJoints)) {
    return FieldError(prefix + "seed_joints_rad", "0 or 4 values",
                      std::to_string(r.seed_joints_rad_size()));
  }
  for (int i = 0; i < r.seed_joints_rad_size(); ++i) {
    RETURN_IF_ERROR(
        CheckFinite(prefix + "seed_joints_rad[" + std::to_string(i) + "]", r.seed_joints_rad(i)));
  }
  if (!v1::IkObjective_IsValid(r.objective())) {
    return FieldError(prefix + "objective", "an IkObjective", std::to_string(r.objective()));
  }
  if (r.objective() == v1::IK_OBJECTIVE_NEAREST_SEED && r.seed_joints_rad_size() == 0) {
    return FieldError(prefix + "objective",
                      "seed_joints_rad (4 values) with IK_OBJECTIVE_NEAREST_SEED", "none");
  }
  return OkStatus();
}

kinematics::IkResult ArmPlannerService::SolveIk(const IkOptions& o, double x_m, double y_m,
                                                double z_m) const {
  return o.three_vector ? kinematics_.SolveThreeVector({x_m, y_m, z_m}, o.three)
                        : kinematics_.SolveFourVector({x_m, y_m}, o.four);
}

void ArmPlannerService::FillSolution(const ArmJoints& q, double jaw_opening_m, double reach_m,
                                     bool omit_servo_ticks, v1::IkSolution* out) const {
  for (double v : q) out->add_joints_rad(v);
  if (omit_servo_ticks) return;
  double error_m = 0;
  if (FillServoTicks(model_, kinematics_, q, model_.GripperAngleFromJawOpening(jaw_opening_m),
                     reach_m, out->mutable_servo_ticks(), &error_m)) {
    out->set_quantization_error_m(error_m);
  }
}

Status ArmPlannerService::Ik(const v1::ComputeIkRequest& req, v1::ComputeIkResponse* res,
                             int batch_index, double time_budget_s) const {
  const v1::Point3& t = req.target();
  const std::pair<const char*, double> coordinates[] = {
      {"target.x_m", t.x_m()}, {"target.y_m", t.y_m()}, {"target.z_m", t.z_m()}};
  for (const auto& [field, v] : coordinates) {
    if (!std::isfinite(v)) return CheckFinite(BatchPrefix(batch_index) + field, v);
  }
  IkOptions options;
  RETURN_IF_ERROR(PrepareIk(req, batch_index, &options));
  const v1::IkRefinementOptions& refinement = req.refinement();
  RETURN_IF_ERROR(CheckRefinementOptions(refinement, batch_index));
  if (!options.three_vector && refinement.exact_height()) {
    // The analytic answer counts only at the requested height.
    const double tol_m = refinement.has_position_tolerance_m() ? refinement.position_tolerance_m()
                                                               : kDefaultPositionToleranceM;
    options.four.min_height_m = std::max(options.four.min_height_m, t.z_m() - tol_m);
    options.four.max_height_m = std::min(options.four.max_height_m, t.z_m() + tol_m);
  }
  const kinematics::IkResult ik = SolveIk(options, t.x_m(), t.y_m(), t.z_m());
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
  for (const kinematics::IkSolution& s : ik.solutions()) {
    v1::IkSolution* out = res->add_solutions();
    out->set_branch(ToProto(s.branch));
    SetPoint(s.gripper_center_m, out->mutable_gripper_center());
    out->set_tilt_rad(kinematics::ArmKinematics::GripperTilt(s.joints_rad));
    FillSolution(s.joints_rad, jaw_m, reach_m, req.omit_servo_ticks(), out);
  }
  for (const kinematics::IkRejection& r : ik.rejections())
    RejectionToProto(r, res->add_rejections());
  if (!ik.ok()) res->set_message(ik.Message());
  return OkStatus();
}

kinematics::IkRequest ArmPlannerService::RefinementRequest(const v1::ComputeIkRequest& req,
                                                           const IkOptions& options,
                                                           double time_budget_s) const {
  const v1::IkRefinementOptions& o = req.refinement();
  const v1::Point3& t = req.target();
  kinematics::IkRequest r;
  r.target_m = {t.x_m(), t.y_m(), t.z_m()};
  r.kind = options.three_vector || o.exact_height() ? kinematics::IkTargetKind::kPoint
                                                    : kinematics::IkTargetKind::kColumn;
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
  r.objective = FromProto(o.objective());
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
  return r;
}

Status ArmPlannerService::Refine(const v1::ComputeIkRequest& req, const IkOptions& options,
                                 const kinematics::IkResult& analytic, double time_budget_s,
                                 v1::ComputeIkResponse* res) const {
  const kinematics::IkRequest r = RefinementRequest(req, options, time_budget_s);
  res->set_jaw_opening_m(options.jaw_opening_m);
  res->set_gripper_reach_m(model_.GripperReachFromJawOpening(options.jaw_opening_m));
  if (!r.allow_approximate) {
    // Beyond the arm's outer reach no constraint can be met: say so without searching.
    const double reach_m = kinematics_.MaxReachFromShoulder(res->gripper_reach_m());
    const double nearest_m = DistanceFromShoulderAxis(model_.geometry, r.target_m,
                                                      r.kind == kinematics::IkTargetKind::kPoint);
    if (nearest_m > reach_m) {
      res->set_status(analytic.ok() ? v1::IK_STATUS_UNREACHABLE : ToProto(analytic.status()));
      res->set_message((analytic.ok() ? std::string() : analytic.Message() + "; ") +
                       StrFormat("refinement not tried: the target is %.4f m from the shoulder "
                                 "axis, beyond the arm's outer reach of %.4f m",
                                 nearest_m, reach_m));
      return OkStatus();
    }
  }
  ASSIGN_OR_RETURN(std::unique_ptr<kinematics::IkRefiner> refiner, refiners_.Acquire());
  const kinematics::IkSolveResult out = refiner->SolveIk(r);
  refiners_.Release(std::move(refiner));

  RETURN_IF_ERROR(RefinementCallStatus(out));
  res->set_refine_evaluations(out.iterations);
  res->set_refine_time_s(out.time_s);
  res->set_refine_cut_short(out.cut_short);
  for (const kinematics::IkRejection& rej : analytic.rejections())
    RejectionToProto(rej, res->add_rejections());
  if (!out.ok()) {
    res->set_status(IkStatusOfFailure(out.failure));
    res->set_path(v1::IK_PATH_UNSPECIFIED);
    res->set_message(
        (analytic.ok() ? std::string("analytic: solved") : "analytic: " + analytic.Message()) +
        "; refinement: " + out.Message());
    return OkStatus();
  }
  res->set_status(v1::IK_STATUS_SOLVED);
  res->set_path(ToProto(out.path));
  res->set_position_error_m(out.position_error_m);
  v1::IkSolution* sol = res->add_solutions();
  sol->set_branch(ToProto(out.branch));
  SetPoint(out.gripper_center_m, sol->mutable_gripper_center());
  sol->set_tilt_rad(out.tilt_rad);
  FillSolution(out.joints_rad, options.jaw_opening_m, res->gripper_reach_m(),
               req.omit_servo_ticks(), sol);
  if (out.path == kinematics::IkPath::kApproximate) res->set_message(out.Message());
  return OkStatus();
}

Status ArmPlannerService::IkPacked(const v1::ComputeIkPackedRequest& req,
                                   v1::ComputeIkPackedResponse* res) const {
  const int n_values = req.targets_m_size();
  if (n_values % 3 != 0) {
    return FieldError("targets_m", "x, y, z per target (a multiple of 3 values)",
                      std::to_string(n_values) + " values");
  }
  const int n = n_values / 3;
  if (n > kMaxPackedTargets) {
    return FieldError("targets_m",
                      "at most " + std::to_string(kMaxPackedTargets) + " targets per call",
                      std::to_string(n));
  }
  const double* xyz = req.targets_m().data();
  for (int i = 0; i < n_values; ++i) {
    if (!std::isfinite(xyz[i])) {
      static constexpr const char* kAxis[] = {"x", "y", "z"};
      return CheckFinite("targets_m[" + std::to_string(i) + "] (target " + std::to_string(i / 3) +
                             ", " + kAxis[i % 3] + ")",
                         xyz[i]);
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
    const kinematics::IkResult ik = SolveIk(options, p[0], p[1], p[2]);
    res->add_status(ToProto(ik.status()));
    res->add_solution_count(static_cast<std::uint32_t>(ik.solutions().size()));
    for (const kinematics::IkSolution& s : ik.solutions()) {
      res->add_branch(ToProto(s.branch));
      for (double v : s.joints_rad) res->add_joints_rad(v);
      res->add_gripper_center_z_m(s.gripper_center_m.z());
    }
  }
  return OkStatus();
}

Status ArmPlannerService::Fit(const v1::CalibrateRequest& req, v1::CalibrateResponse* res) const {
  if (req.samples_size() > 0 && !req.samples_csv().empty()) {
    return FieldError("samples", "samples or samples_csv", "both");
  }
  std::vector<calibration::CalibrationSample> samples;
  if (!req.samples_csv().empty()) {
    ASSIGN_OR_RETURN(samples,
                     calibration::ParseCalibrationCsv(req.samples_csv(), "samples_csv", model_));
  }
  for (int i = 0; i < req.samples_size(); ++i) {
    const v1::CalibrationSample& in = req.samples(i);
    const std::string field = "samples[" + std::to_string(i) + "]";
    calibration::CalibrationSample out;
    ASSIGN_OR_RETURN(out.joints_rad, ReadJoints(in.joints_rad(), field + ".joints_rad"));
    out.jaw_opening_m = in.jaw_opening_m();
    out.frame = in.frame() == v1::SAMPLE_FRAME_LIDAR ? calibration::SampleFrame::kLidar
                                                     : calibration::SampleFrame::kArmBase;
    ASSIGN_OR_RETURN(out.observed_m, ReadPoint(in.observed(), field + ".observed"));
    RETURN_IF_ERROR(CheckFinite(field + ".jaw_opening_m", out.jaw_opening_m));
    samples.push_back(out);
  }
  calibration::CalibrationOptions options;
  options.fit_link_lengths = !req.hold_link_lengths();
  options.fit_palm_reach = req.fit_palm_reach();
  options.fit_shoulder_elevation = !req.hold_shoulder_elevation();
  options.fit_joint_offsets = !req.hold_joint_offsets();
  options.fit_lidar_mount = !req.hold_lidar_mount();
  for (int i = 0; i < req.hold_parameters_size(); ++i) {
    const std::string& name = req.hold_parameters(i);
    int found = -1;
    for (int k = 0; k < calibration::kNumCalibrationParams; ++k) {
      if (name == calibration::CalibrationParamName(static_cast<calibration::CalibrationParam>(k))) {
        found = k;
      }
    }
    if (found < 0) {
      return FieldError("hold_parameters[" + std::to_string(i) + "]",
                        "a parameter name such as \"joints.base_yaw.zero_offset_rad\"",
                        "\"" + name + "\"");
    }
    options.hold[static_cast<std::size_t>(found)] = true;
  }
  if (req.has_max_condition_number()) {
    if (!(req.max_condition_number() > 1)) {
      return FieldError("max_condition_number", "a number > 1", Got(req.max_condition_number()));
    }
    options.max_condition_number = req.max_condition_number();
  }
  ASSIGN_OR_RETURN(const calibration::CalibrationReport report,
                   calibration::Calibrate(model_, samples, options));
  CalibrationReportToProto(report, res);
  res->set_calibrated_config_yaml(ArmModelToYaml(report.model));
  return OkStatus();
}

grpc::ServerUnaryReactor* ArmPlannerService::GetArmModel(grpc::CallbackServerContext* ctx,
                                                         const v1::GetArmModelRequest*,
                                                         v1::ArmModel* response) {
  return internal::Answer(ctx, [&] {
    *response = model_message_;
    return OkStatus();
  });
}

grpc::ServerUnaryReactor* ArmPlannerService::ComputeFk(grpc::CallbackServerContext* ctx,
                                                       const v1::ComputeFkRequest* request,
                                                       v1::ComputeFkResponse* response) {
  return internal::Answer(ctx, [&] { return Fk(*request, response); });
}

grpc::ServerUnaryReactor* ArmPlannerService::ComputeIk(grpc::CallbackServerContext* ctx,
                                                       const v1::ComputeIkRequest* request,
                                                       v1::ComputeIkResponse* response) {
  return internal::Answer(ctx, [&] {
    RETURN_IF_ERROR(Ik(*request, response, -1, internal::SecondsLeft(ctx)));
    const StatusCode code = IkResponseCode(response->status());
    if (code != StatusCode::kOk) return Status(code, response->message());
    return OkStatus();
  });
}

grpc::ServerUnaryReactor* ArmPlannerService::ComputeIkBatch(
    grpc::CallbackServerContext* ctx, const v1::ComputeIkBatchRequest* request,
    v1::ComputeIkBatchResponse* response) {
  return internal::Answer(ctx, [&]() -> Status {
    if (request->requests_size() > kMaxBatchSize) {
      return FieldError("requests",
                        "at most " + std::to_string(kMaxBatchSize) + " targets per call",
                        std::to_string(request->requests_size()));
    }
    response->mutable_responses()->Reserve(request->requests_size());
    for (int i = 0; i < request->requests_size(); ++i) {
      Status s = Ik(request->requests(i), response->add_responses(), i, internal::SecondsLeft(ctx));
      if (!s.ok()) {
        response->Clear();
        return s;
      }
    }
    return OkStatus();
  });
}

grpc::ServerUnaryReactor* ArmPlannerService::ComputeIkPacked(
    grpc::CallbackServerContext* ctx, const v1::ComputeIkPackedRequest* request,
    v1::ComputeIkPackedResponse* response) {
  return internal::Answer(ctx, [&] {
    Status s = IkPacked(*request, response);
    if (!s.ok()) response->Clear();
    return s;
  });
}

grpc::ServerUnaryReactor* ArmPlannerService::Calibrate(grpc::CallbackServerContext* ctx,
                                                       const v1::CalibrateRequest* request,
                                                       v1::CalibrateResponse* response) {
  return internal::Answer(ctx, [&] { return Fit(*request, response); });
}

}  // namespace armplan::rpc
