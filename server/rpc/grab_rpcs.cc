// Grab RPCs: Grab (stream of state events), Place, Stop, Home, WatchState, and the device
// health monitor. The grab itself runs on its own thread; gRPC threads only hand over.
#include "server/rpc/grab_rpcs.h"

#include <grpcpp/health_check_service_interface.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include "drivers/dynamixel/bus_config.h"
#include "drivers/serial/port.h"
#include "server/grab/clock.h"
#include "server/grab/grab_config.h"
#include "server/grab/scan_source.h"
#include "server/grab/servo_io.h"
#include "server/rpc/arm_planner_service.h"
#include "server/rpc/auth.h"
#include "server/rpc/conversions.h"
#include "server/rpc/internal/motion_stream.h"
#include "server/rpc/internal/reactors.h"
#include "server/rpc/request_checks.h"
#include "server/rpc/status_mapping.h"

namespace armplan::rpc {

struct MotionDevices {
  std::unique_ptr<dynamixel::Bus> bus;
  std::unique_ptr<dynamixel::ArmServos> servos;
  std::unique_ptr<grab::ArmServosIo> io;
  grab::SteadyClock clock;
  std::unique_ptr<grab::UrgScanSource> scans;
  std::unique_ptr<grab::GrabController> controller;
  grab::StopMode default_stop_mode = grab::StopMode::kHoldPosition;
  double health_period_s = 0.5;
  // Health monitor.
  std::mutex monitor_mutex;
  std::condition_variable monitor_cv;
  bool monitor_quit = false;
  std::thread monitor;

  ~MotionDevices() {
    // Threads of Grab and Home borrow this: stop the motion and let them wind down first.
    if (controller) {
      (void)controller->Stop(grab::StopMode::kHoldPosition);
      for (int i = 0; i < 300 && controller->busy(); ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    }
    {
      std::lock_guard<std::mutex> lock(monitor_mutex);
      monitor_quit = true;
    }
    monitor_cv.notify_all();
    if (monitor.joinable()) monitor.join();
  }
};

using internal::ThreadedWriter;

namespace {

// A GrabRequest's target, place and options, checked.
StatusOr<grab::GrabRequest> ReadGrabRequest(const v1::GrabRequest& req) {
  grab::GrabRequest g;
  switch (req.target_case()) {
    case v1::GrabRequest::kPoint: {
      ASSIGN_OR_RETURN(const Eigen::Vector3d p, ReadPoint(req.point(), "point"));
      g = grab::GrabRequest::AtPoint(p);
      break;
    }
    case v1::GrabRequest::kNearest:
      if (!req.nearest()) return FieldError("nearest", "true", "false");
      g = grab::GrabRequest::Nearest();
      break;
    default:
      return FieldError("target", "a point or nearest = true", "neither");
  }
  if (req.has_place()) {
    ASSIGN_OR_RETURN(g.place_m, ReadPoint(req.place(), "place"));
  }
  if (req.options().has_max_grip_attempts()) {
    const int n = req.options().max_grip_attempts();
    if (n < 1 || n > 10) {
      return FieldError("options.max_grip_attempts", "1..10", std::to_string(n));
    }
    g.max_grip_attempts = n;
  }
  return g;
}

// One grab: its events as they come; the final one is held for the grab's end, which fills in
// its counters.
Status RunGrab(grab::GrabController& controller, const grab::GrabRequest& g,
               internal::EventQueue<v1::GrabEvent>& events) {
  ASSIGN_OR_RETURN(
      const grab::GrabResult result,
      controller.Grab(g, [&events](const grab::GrabEvent& e) { events.Push(ToProto(e)); }));
  events.Edit([&result](std::deque<v1::GrabEvent>& unwritten) {
    for (v1::GrabEvent& e : unwritten) {
      if (e.final()) {
        e.set_grip_attempts(result.grip_attempts);
        e.set_replans(result.replans);
      }
    }
  });
  return OkStatus();
}

bool IsFinal(const v1::GrabEvent& e) { return e.final(); }

}  // namespace

StatusOr<grab::StopMode> ParseStopMode(const std::string& text) {
  if (text == "hold") return grab::StopMode::kHoldPosition;
  if (text == "disable-torque") return grab::StopMode::kDisableTorque;
  return InvalidArgumentError("stop mode: expected 'hold' or 'disable-torque', got '" + text + "'");
}

ArmPlannerService::~ArmPlannerService() {
  // The view's polls use the devices: stop them before the devices go.
  if (publisher_) publisher_->Stop();
}

grab::GrabController* ArmPlannerService::Controller() const {
  return motion_ ? motion_->controller.get() : nullptr;
}

Status ArmPlannerService::AttachServos(const MotionOptions& options) {
  dynamixel::DynamixelConfig config;
  grab::GrabOptions grab_options = options.grab;
  if (!options.bus_config_path.empty()) {
    StatusOr<dynamixel::DynamixelConfig> c =
        grab::LoadBusAndGrabConfig(options.bus_config_path, &grab_options);
    if (!c.ok()) return c.status();
    config = *c;
  }
  StatusOr<std::unique_ptr<serial::Port>> port =
      serial::Port::Open(options.servo_port, config.baud_bps);
  if (!port.ok()) {
    return UnavailableError("servo port " + options.servo_port + ": " + port.status().message());
  }
  auto m = std::make_unique<MotionDevices>();
  m->bus = std::make_unique<dynamixel::Bus>(std::move(*port), config.bus);
  m->servos = std::make_unique<dynamixel::ArmServos>(*m->bus, model_, config.arm);
  StatusOr<dynamixel::StartupReport> report = m->servos->Configure();
  if (!report.ok()) return report.status();
  std::fprintf(stderr, "armplan-server: servos on %s:\n%s", options.servo_port.c_str(),
               report->ToString().c_str());
  m->io = std::make_unique<grab::ArmServosIo>(*m->servos);
  if (lidar_) m->scans = std::make_unique<grab::UrgScanSource>(*lidar_, lidar_mutex_);
  grab_options.executor.stop_mode = options.stop_mode;
  if (options.max_tracking_error_rad) {
    grab_options.executor.max_tracking_error_rad = *options.max_tracking_error_rad;
  }
  StatusOr<std::unique_ptr<grab::GrabController>> controller =
      grab::GrabController::Create(model_, *m->io, m->scans.get(), m->clock, grab_options);
  if (!controller.ok()) return controller.status();
  m->controller = std::move(*controller);
  if (publisher_) m->controller->SetObserver(publisher_->Observer());
  m->default_stop_mode = options.stop_mode;
  m->health_period_s = options.health_period_s;
  motion_ = std::shared_ptr<MotionDevices>(std::move(m));
  return OkStatus();
}

void ArmPlannerService::MarkArmInLiveScan(perception::Detection* detection) const {
  if (!motion_) return;
  // Idle, Snapshot reads every servo; during a motion it reports the executor's last read.
  const grab::ArmSnapshot s = motion_->controller->Snapshot();
  if (!s.has_feedback) return;
  detector_.MarkArm(s.feedback.joints_rad, motion_->controller->options().self_filter_margin_m,
                    detection);
}

void ArmPlannerService::MonitorHealth(grpc::HealthCheckServiceInterface* health) {
  if (!motion_ || health == nullptr) return;
  MotionDevices* m = motion_.get();
  const std::string service_name = v1::ArmPlanner::service_full_name();
  m->monitor = std::thread([m, health, service_name] {
    bool last = true;
    std::unique_lock<std::mutex> lock(m->monitor_mutex);
    while (!m->monitor_quit) {
      lock.unlock();
      // Idle, Snapshot reads every servo; during a motion it reports the executor's last read.
      const grab::ArmSnapshot s = m->controller->Snapshot();
      const bool serving = s.feedback_error.empty() && s.state != grab::GrabState::kFault;
      if (serving != last) {
        health->SetServingStatus("", serving);
        health->SetServingStatus(service_name, serving);
        std::fprintf(
            stderr, "armplan-server: health %s%s\n", serving ? "SERVING" : "NOT_SERVING",
            serving
                ? ""
                : (": " + (s.feedback_error.empty() ? s.fault_reason : s.feedback_error)).c_str());
        last = serving;
      }
      lock.lock();
      m->monitor_cv.wait_for(lock, std::chrono::duration<double>(m->health_period_s),
                             [m] { return m->monitor_quit; });
    }
  });
}

grpc::ServerWriteReactor<v1::GrabEvent>* ArmPlannerService::Grab(grpc::CallbackServerContext* ctx,
                                                                 const v1::GrabRequest* request) {
  return internal::StreamMotion<v1::GrabEvent>(
      ctx, stream_limit(), Controller(),
      [req = *request](grab::GrabController& c,
                       internal::EventQueue<v1::GrabEvent>& events) -> Status {
        ASSIGN_OR_RETURN(const grab::GrabRequest g, ReadGrabRequest(req));
        return RunGrab(c, g, events);
      },
      &IsFinal);
}

grpc::ServerUnaryReactor* ArmPlannerService::Place(grpc::CallbackServerContext* ctx,
                                                   const v1::PlaceRequest* request,
                                                   v1::PlaceResponse*) {
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  Status s = [&]() -> Status {
    if (Status allowed = CallAuthorized(ctx); !allowed.ok()) return allowed;
    if (!motion_) return NoServosStatus();
    if (!request->has_place()) return InvalidArgumentError("place: expected a point, got none");
    StatusOr<Eigen::Vector3d> p = ReadPoint(request->place(), "place");
    if (!p.ok()) return p.status();
    return motion_->controller->Place(*p);
  }();
  reactor->Finish(ToGrpcStatus(s));
  return reactor;
}

grpc::ServerUnaryReactor* ArmPlannerService::Stop(grpc::CallbackServerContext* ctx,
                                                  const v1::StopRequest* request,
                                                  v1::StopResponse* response) {
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  Status s = [&]() -> Status {
    if (!motion_) return NoServosStatus();
    grab::StopMode mode = motion_->default_stop_mode;
    switch (request->mode()) {
      case v1::STOP_MODE_HOLD:
        mode = grab::StopMode::kHoldPosition;
        break;
      case v1::STOP_MODE_DISABLE_TORQUE:
        mode = grab::StopMode::kDisableTorque;
        break;
      case v1::STOP_MODE_UNSPECIFIED:
        break;
      default:
        return InvalidArgumentError(
            "mode: expected STOP_MODE_HOLD or STOP_MODE_DISABLE_TORQUE, got " +
            std::to_string(request->mode()));
    }
    response->set_motion_was_running(motion_->controller->busy());
    return motion_->controller->Stop(mode);
  }();
  reactor->Finish(ToGrpcStatus(s));
  return reactor;
}

grpc::ServerUnaryReactor* ArmPlannerService::Home(grpc::CallbackServerContext* ctx,
                                                  const v1::HomeRequest*,
                                                  v1::HomeResponse* response) {
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  if (Status allowed = CallAuthorized(ctx); !allowed.ok()) {
    reactor->Finish(ToGrpcStatus(allowed));
    return reactor;
  }
  if (!motion_) {
    reactor->Finish(ToGrpcStatus(NoServosStatus()));
    return reactor;
  }
  // The move takes seconds: not on a gRPC thread.
  MotionDevices* m = motion_.get();
  std::thread([m, reactor, response] {
    StatusOr<grab::GrabResult> r = m->controller->Home({});
    Status s = r.ok() ? HomeCallStatus(*r) : r.status();
    if (r.ok()) response->set_message(r->message.empty() ? "at the neutral pose" : r->message);
    reactor->Finish(ToGrpcStatus(s));
  }).detach();
  return reactor;
}

grpc::ServerWriteReactor<v1::ArmState>* ArmPlannerService::WatchState(
    grpc::CallbackServerContext* ctx, const v1::WatchStateRequest* request) {
  Status allowed = CallAuthorized(ctx);
  StatusOr<ConcurrencyLimit::Slot> slot = stream_limit().Acquire();
  if (allowed.ok() && !slot.ok()) allowed = slot.status();
  MotionDevices* m = motion_.get();
  const double rate_hz = request->rate_hz();
  auto held = std::make_shared<std::optional<ConcurrencyLimit::Slot>>();
  if (slot.ok()) held->emplace(std::move(*slot));
  return new ThreadedWriter<v1::ArmState>(
      [m, rate_hz, allowed, held](ThreadedWriter<v1::ArmState>* writer) -> grpc::Status {
        if (!allowed.ok()) return ToGrpcStatus(allowed);
        if (!m) return ToGrpcStatus(NoServosStatus());
        if (!std::isfinite(rate_hz) || rate_hz < 0 || rate_hz > 100) {
          return ToGrpcStatus(InvalidArgumentError("rate_hz: expected (0, 100] (0 for 10), got " +
                                                   std::to_string(rate_hz)));
        }
        const double period_s = 1.0 / (rate_hz == 0 ? 10.0 : rate_hz);
        auto next = std::chrono::steady_clock::now();
        while (!writer->cancelled()) {
          const grab::ArmSnapshot s = m->controller->Snapshot();
          const v1::ArmState out = ToProto(s);
          if (!writer->Write(out)) break;
          next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(
              std::chrono::duration<double>(period_s));
          if (!writer->SleepUntil(next)) break;
        }
        return grpc::Status::CANCELLED;
      },
      {});
}

}  // namespace armplan::rpc
