// The service's side of the telemetry hub: the producer of the standard channels and the idle
// polls behind it (servos, LIDAR, twin). The grab's own reads, scans, plans and events reach it
// through the controller's observer (grab_rpcs.cc), DetectTargets' live scans from Detect.
// GetViewStats reports the hub's consumers and their drops.
#include <mutex>

#include "planner/model/urdf.h"
#include "server/rpc/arm_planner_service.h"
#include "server/rpc/grab_rpcs.h"
#include "server/rpc/internal/reactors.h"

namespace armplan::rpc {

void ArmPlannerService::AttachView(std::shared_ptr<view::Hub> hub,
                                   const view::ArmChannels& channels,
                                   std::vector<view::SimObjectShape> sim_shapes) {
  hub_ = hub;
  publisher_ = std::make_shared<view::ArmPublisher>(std::move(hub), channels, model_);
  if (sim_) publisher_->SetTruthSource(sim_, std::move(sim_shapes));
  publisher_->PublishRobotDescription(ArmModelToUrdf(model_));
}

void ArmPlannerService::StartView() {
  if (!publisher_) return;
  view::ArmPollers pollers;
  if (motion_) {
    // Idle, Snapshot reads the servos (the read reaches the publisher through the observer);
    // during a motion the control loop's reads are published already.
    pollers.feedback = [this] {
      grab::GrabController* c = Controller();
      if (c && !c->busy()) (void)c->Snapshot();
    };
  }
  if (lidar_) {
    // Idle only: a grab takes its own scans (and publishes them); this one would delay it.
    pollers.scan = [this] {
      if (grab::GrabController* c = Controller(); c && c->busy()) return;
      StatusOr<perception::LaserScan> scan = LiveScan();
      if (!scan.ok()) return;
      publisher_->ObserveScan(*scan);
      StatusOr<perception::Detection> d = detector_.DetectFit(*scan);
      if (!d.ok()) return;
      MarkArmInLiveScan(&*d);
      publisher_->ObserveDetection(*d);
    };
  }
  publisher_->SetPollers(std::move(pollers));
  publisher_->Start();
}

grpc::ServerUnaryReactor* ArmPlannerService::GetViewStats(grpc::CallbackServerContext* ctx,
                                                          const v1::GetViewStatsRequest*,
                                                          v1::ViewStats* response) {
  return internal::Answer(ctx, [&] {
    if (!hub_) return OkStatus();  // enabled = false
    response->set_enabled(true);
    for (const view::SubscriberStats& s : hub_->Stats()) {
      v1::ViewSubscriberStats* out = response->add_subscribers();
      out->set_name(s.name);
      out->set_delivered(s.delivered);
      out->set_dropped(s.dropped);
      out->set_queued(s.queued);
      out->set_queued_bytes(s.queued_bytes);
    }
    response->set_dropped_total(hub_->total_dropped());
    if (publisher_) response->set_publisher_dropped(publisher_->dropped());
    response->set_channels(hub_->Channels().size());
    return OkStatus();
  });
}

}  // namespace armplan::rpc
