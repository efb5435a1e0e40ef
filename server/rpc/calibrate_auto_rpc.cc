// CalibrateAuto: a motion stream (internal/motion_stream.h) like the moves: the grab controller
// grips, moves, scans and fits on the stream's motion thread.
#include <utility>

#include "planner/model/arm_config.h"
#include "server/grab/grab_controller.h"
#include "server/rpc/arm_planner_service.h"
#include "server/rpc/conversions.h"
#include "server/rpc/internal/motion_stream.h"
#include "server/rpc/request_checks.h"
#include "server/rpc/status_mapping.h"

namespace armplan::rpc {

namespace {

v1::CalibrateAutoPhase ToProto(grab::CalibratePhase p) {
  switch (p) {
    case grab::CalibratePhase::kGripped:
      return v1::CALIBRATE_AUTO_PHASE_GRIPPED;
    case grab::CalibratePhase::kPoseSet:
      return v1::CALIBRATE_AUTO_PHASE_POSE_SET;
    case grab::CalibratePhase::kSample:
      return v1::CALIBRATE_AUTO_PHASE_SAMPLE;
    case grab::CalibratePhase::kSkipped:
      return v1::CALIBRATE_AUTO_PHASE_SKIPPED;
    case grab::CalibratePhase::kDone:
      return v1::CALIBRATE_AUTO_PHASE_DONE;
  }
  return v1::CALIBRATE_AUTO_PHASE_UNSPECIFIED;
}

v1::CalibrateAutoEvent ToProto(const grab::CalibrateAutoEvent& e, bool stopped) {
  v1::CalibrateAutoEvent out;
  out.set_phase(ToProto(e.phase));
  out.set_pose_index(e.pose_index);
  out.set_num_poses(e.num_poses);
  out.set_held_out(e.held_out);
  if (e.phase == grab::CalibratePhase::kSample || e.phase == grab::CalibratePhase::kSkipped) {
    for (double q : e.joints_rad) out.add_joints_rad(q);
    SetPoint({e.observed_lidar_m.x(), e.observed_lidar_m.y(), 0}, out.mutable_observed_lidar());
    SetPoint({e.predicted_lidar_m.x(), e.predicted_lidar_m.y(), 0},
             out.mutable_predicted_lidar());
    out.set_scans_used(e.scans_used);
  }
  out.set_condition_number(e.condition_number);
  out.set_message(e.message);
  out.set_final(e.final);
  if (e.report) {
    CalibrationReportToProto(*e.report, out.mutable_report());
    out.mutable_report()->set_calibrated_config_yaml(ArmModelToYaml(e.report->model));
    out.set_held_out_rms_before_m(e.held_out_rms_before_m);
    out.set_held_out_rms_after_m(e.held_out_rms_after_m);
    out.set_held_out_samples(e.held_out_samples);
  }
  out.set_duration_s(e.duration_s);
  out.set_stopped(stopped);
  return out;
}

StatusOr<grab::CalibrateAutoRequest> ReadCalibrateAuto(const v1::CalibrateAutoRequest& req,
                                                       int max_objects) {
  grab::CalibrateAutoRequest r;
  if (req.poses() != 0) r.num_poses = req.poses();
  if (req.has_held_out_poses()) r.held_out_poses = req.held_out_poses();
  if (req.scans_per_pose() != 0) r.scans_per_pose = req.scans_per_pose();
  if (req.has_max_tilt_rad()) r.max_tilt_rad = req.max_tilt_rad();
  r.load_threshold = req.load_threshold();
  if (req.has_tube_below_m()) r.tube_below_m = req.tube_below_m();
  if (req.has_tube_above_m()) r.tube_above_m = req.tube_above_m();
  if (req.has_tube_radius_m()) r.tube_radius_m = req.tube_radius_m();
  r.keep_holding = req.keep_holding();
  ASSIGN_OR_RETURN(r.scene, ReadScene(req.scene(), max_objects));
  return r;
}

}  // namespace

grpc::ServerWriteReactor<v1::CalibrateAutoEvent>* ArmPlannerService::CalibrateAuto(
    grpc::CallbackServerContext* ctx, const v1::CalibrateAutoRequest* request) {
  const int max_objects = limits_.max_scene_objects;
  return internal::StreamMotion<v1::CalibrateAutoEvent>(
      ctx, stream_limit(), Controller(),
      [req = *request, max_objects](grab::GrabController& c,
                                    internal::EventQueue<v1::CalibrateAutoEvent>& events) -> Status {
        ASSIGN_OR_RETURN(grab::CalibrateAutoRequest r, ReadCalibrateAuto(req, max_objects));
        StatusOr<grab::CalibrateAutoResult> result =
            c.CalibrateAuto(r, [&events](const grab::CalibrateAutoEvent& e) {
              v1::CalibrateAutoEvent out = ToProto(e, false);
              if (e.final && e.message.rfind("stopped", 0) == 0) out.set_stopped(true);
              events.Push(std::move(out));
            });
        return result.ok() ? OkStatus() : result.status();
      });
}

}  // namespace armplan::rpc
