// CalibrateAuto: reads the request here, then the grab controller grips, moves, scans and fits on
// a thread of its own (like the moves), its events handed over through a queue to the stream.
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include "planner/model/arm_config.h"
#include "server/grab/grab_controller.h"
#include "server/rpc/arm_planner_service.h"
#include "server/rpc/conversions.h"
#include "server/rpc/internal/reactors.h"
#include "server/rpc/request_checks.h"
#include "server/rpc/status_mapping.h"

namespace armplan::rpc {

using internal::ThreadedWriter;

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
  Status allowed = CallAuthorized(ctx);
  StatusOr<ConcurrencyLimit::Slot> slot = stream_limit().Acquire();
  if (allowed.ok() && !slot.ok()) allowed = slot.status();
  grab::GrabController* c = allowed.ok() ? Controller() : nullptr;
  auto held = std::make_shared<std::optional<ConcurrencyLimit::Slot>>();
  if (slot.ok()) held->emplace(std::move(*slot));
  const int max_objects = limits_.max_scene_objects;
  auto on_cancel = [c] {
    if (c) (void)c->Stop(grab::StopMode::kHoldPosition);
  };
  return new ThreadedWriter<v1::CalibrateAutoEvent>(
      [c, req = *request, allowed, held,
       max_objects](ThreadedWriter<v1::CalibrateAutoEvent>* writer) -> grpc::Status {
        if (!allowed.ok()) return ToGrpcStatus(allowed);
        if (!c) return ToGrpcStatus(NoServosStatus());
        StatusOr<grab::CalibrateAutoRequest> r = ReadCalibrateAuto(req, max_objects);
        if (!r.ok()) return ToGrpcStatus(r.status());
        // The controller runs on its own thread; a slow client never holds the arm.
        struct Handoff {
          std::mutex mutex;
          std::condition_variable cv;
          std::deque<v1::CalibrateAutoEvent> events;
          bool done = false;
          Status status;
        };
        auto handoff = std::make_shared<Handoff>();
        std::thread runner([c, request = *r, handoff] {
          StatusOr<grab::CalibrateAutoResult> result =
              c->CalibrateAuto(request, [handoff](const grab::CalibrateAutoEvent& e) {
                v1::CalibrateAutoEvent out = ToProto(e, false);
                if (e.final && e.message.rfind("stopped", 0) == 0) out.set_stopped(true);
                std::lock_guard<std::mutex> lock(handoff->mutex);
                handoff->events.push_back(std::move(out));
                handoff->cv.notify_all();
              });
          std::lock_guard<std::mutex> lock(handoff->mutex);
          if (!result.ok()) handoff->status = result.status();
          handoff->done = true;
          handoff->cv.notify_all();
        });
        bool client_gone = false;
        for (;;) {
          std::unique_lock<std::mutex> lock(handoff->mutex);
          handoff->cv.wait(lock, [&] { return handoff->done || !handoff->events.empty(); });
          if (handoff->events.empty()) break;
          v1::CalibrateAutoEvent e = std::move(handoff->events.front());
          handoff->events.pop_front();
          lock.unlock();
          if (!client_gone && !writer->Write(e)) client_gone = true;
        }
        runner.join();
        return ToGrpcStatus(handoff->status);
      },
      on_cancel);
}

}  // namespace armplan::rpc
