// Perception RPC: DetectTargets, on a scan in the request or the live LIDAR.
#include <mutex>
#include <string>

#include "server/rpc/arm_planner_service.h"
#include "server/rpc/conversions.h"
#include "server/rpc/internal/reactors.h"
#include "server/rpc/request_checks.h"
#include "server/rpc/status_mapping.h"

namespace armplan::rpc {

StatusOr<perception::LaserScan> ArmPlannerService::LiveScan() const {
  std::lock_guard<std::mutex> lock(lidar_mutex_);
  if (!lidar_) return NoLidarStatus();
  StatusOr<perception::LaserScan> live = lidar_->GrabScan();
  if (!live.ok()) return LidarUnavailableStatus(live.status());
  return live;
}

Status ArmPlannerService::Detect(const v1::DetectTargetsRequest& req,
                                 v1::DetectTargetsResponse* res) const {
  perception::LaserScan scan;
  if (!req.has_scan()) {
    ASSIGN_OR_RETURN(scan, LiveScan());
    ScanToProto(scan, res->mutable_live_scan());
  } else {
    if (req.scan().ranges_m_size() > limits_.max_scan_rays) {
      return FieldError("scan.ranges_m",
                        "at most " + std::to_string(limits_.max_scan_rays) + " rays",
                        std::to_string(req.scan().ranges_m_size()));
    }
    scan = ScanFromProto(req.scan());
  }
  perception::DetectionMethod method = perception::DetectionMethod::kFit;
  switch (req.method()) {
    case v1::DETECTION_METHOD_SEED:
      method = perception::DetectionMethod::kSeed;
      break;
    case v1::DETECTION_METHOD_FIT:
    case v1::DETECTION_METHOD_UNSPECIFIED:
      break;
    default:
      return FieldError("method", "DETECTION_METHOD_FIT or DETECTION_METHOD_SEED",
                        std::to_string(req.method()));
  }
  ASSIGN_OR_RETURN(perception::Detection d, detector_.Detect(scan, method));
  if (!req.has_scan()) {
    MarkArmInLiveScan(&d);  // a request's scan has no arm pose to go with
    if (publisher_) {       // the live view shows what the LIDAR saw
      publisher_->ObserveScan(scan);
      publisher_->ObserveDetection(d);
    }
  }
  res->set_method(method == perception::DetectionMethod::kSeed ? v1::DETECTION_METHOD_SEED
                                                               : v1::DETECTION_METHOD_FIT);
  res->set_chosen_index(d.chosen_index);
  for (const perception::Target& t : d.targets) {
    TargetToProto(t, model_.lidar_mount.z_m, res->add_targets());
  }
  return OkStatus();
}

grpc::ServerUnaryReactor* ArmPlannerService::DetectTargets(grpc::CallbackServerContext* ctx,
                                                           const v1::DetectTargetsRequest* request,
                                                           v1::DetectTargetsResponse* response) {
  return internal::Answer(ctx, [&] { return Detect(*request, response); });
}

}  // namespace armplan::rpc
