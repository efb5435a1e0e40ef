// The service's side of the telemetry hub: the producer of the standard channels and the idle
// polls behind it (servos, LIDAR, twin). The grab's own reads, scans, plans and events reach it
// through the controller's observer (grab_rpcs.cc), DetectTargets' live scans from Detect.
#include <mutex>

#include "planner/model/urdf.h"
#include "server/rpc/arm_planner_service.h"
#include "server/rpc/grab_rpcs.h"

namespace armplan::rpc {

void ArmPlannerService::AttachView(std::shared_ptr<view::Hub> hub,
                                   const view::ArmChannels& channels,
                                   std::vector<view::SimObjectShape> sim_shapes) {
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

}  // namespace armplan::rpc
