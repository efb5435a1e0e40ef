// Perception RPC: DetectTargets, on a scan in the request or the live LIDAR.
#include <algorithm>
#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "planner/perception/target_tracker.h"

#include "server/rpc/arm_planner_service.h"
#include "server/rpc/conversions.h"
#include "server/rpc/internal/reactors.h"
#include "server/rpc/request_checks.h"
#include "server/rpc/status_mapping.h"

namespace armplan::rpc {
namespace {
constexpr std::uint32_t kMaxFuseScans = 40;  // 1 s at 40 Hz
// A track the last scan missed stands in for a segment of it this near its fused centre [m].
constexpr double kFusedStandInM = 0.05;
}  // namespace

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
  if (req.fuse_scans() > kMaxFuseScans) {
    return FieldError("fuse_scans", "at most " + std::to_string(kMaxFuseScans),
                      std::to_string(req.fuse_scans()));
  }
  if (req.has_scan() && req.fuse_scans() > 1) {
    return FieldError("fuse_scans", "0 or 1 with a scan in the request (fusion needs the live "
                      "LIDAR)", std::to_string(req.fuse_scans()));
  }
  if (!req.has_scan()) {
    ASSIGN_OR_RETURN(scan, LiveScan());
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
  const std::uint32_t scans = std::max<std::uint32_t>(req.fuse_scans(), 1);
  perception::TrackerOptions tracking;
  tracking.fuse_window_scans = static_cast<int>(scans);
  perception::TargetTracker tracker(tracking, detector_.lidar_xy_m());
  perception::Detection d;
  for (std::uint32_t k = 0; k < scans; ++k) {
    if (k > 0) {
      ASSIGN_OR_RETURN(scan, LiveScan());
    }
    ASSIGN_OR_RETURN(d, detector_.Detect(scan, method));
    if (!req.has_scan()) {
      MarkArmInLiveScan(&d);  // a request's scan has no arm pose to go with
      if (publisher_) {       // the live view shows what the LIDAR saw
        publisher_->ObserveScan(scan);
        publisher_->ObserveDetection(d);
      }
    }
    if (scans > 1) tracker.Update(d, scan.stamp_s > 0 ? scan.stamp_s : 0.025 * k);
  }
  if (!req.has_scan()) ScanToProto(scan, res->mutable_live_scan());
  res->set_scans_fused(scans);
  res->set_method(method == perception::DetectionMethod::kSeed ? v1::DETECTION_METHOD_SEED
                                                               : v1::DETECTION_METHOD_FIT);
  for (const perception::Target& t : d.targets) {
    TargetToProto(t, model_.lidar_mount.z_m, res->add_targets());
  }
  if (scans == 1) {
    res->set_chosen_index(d.chosen_index);
    return OkStatus();
  }
  // Each target of the last scan with a track seen in at least half of the scans gets the
  // fused estimate; a track the last scan missed (a thin cylinder seen as a line this once)
  // takes the place of the last scan's segment at its fused centre. Chosen: the nearest
  // graspable fused estimate (ChooseFusedTarget).
  const std::size_t min_seen = (scans + 1) / 2;
  const perception::FusedChoice chosen =
      perception::ChooseFusedTarget(tracker, detector_, min_seen, nullptr, 0);
  int chosen_index = -1;
  std::vector<bool> taken(d.targets.size(), false);
  for (const perception::Track& track : tracker.tracks()) {
    if (track.last_target_index >= 0) taken[static_cast<std::size_t>(track.last_target_index)] = true;
  }
  for (const perception::Track& track : tracker.tracks()) {
    if (track.window.size() < min_seen) continue;
    const perception::Target fused =
        detector_.Rejudge(track.last_target, track.fused_center_m, track.fused_radius_m);
    int index = track.last_target_index;
    if (index < 0) {
      double best_m = kFusedStandInM;
      for (std::size_t j = 0; j < d.targets.size(); ++j) {
        const double m = (d.targets[j].center_arm_m - track.fused_center_m).norm();
        if (!taken[j] && d.targets[j].verdict != perception::TargetVerdict::kArm && m < best_m) {
          best_m = m;
          index = static_cast<int>(j);
        }
      }
      if (index < 0) continue;
      taken[static_cast<std::size_t>(index)] = true;
      TargetToProto(fused, model_.lidar_mount.z_m, res->mutable_targets(index));
    }
    if (&track == chosen.track) chosen_index = index;
    v1::DetectedTarget* out = res->mutable_targets(index);
    SetPoint({fused.center_arm_m.x(), fused.center_arm_m.y(), model_.lidar_mount.z_m},
             out->mutable_fused_center_arm());
    out->set_fused_center_sigma_m(track.fused_sigma_m);
    out->set_fused_scans_seen(static_cast<std::uint32_t>(track.window.size()));
    out->set_graspable(fused.graspable());
    out->set_verdict(std::string(perception::TargetVerdictName(fused.verdict)));
    out->set_reason(perception::VerdictMessage(fused));
  }
  res->set_chosen_index(chosen_index);
  return OkStatus();
}

grpc::ServerUnaryReactor* ArmPlannerService::DetectTargets(grpc::CallbackServerContext* ctx,
                                                           const v1::DetectTargetsRequest* request,
                                                           v1::DetectTargetsResponse* response) {
  return internal::Answer(ctx, [&] { return Detect(*request, response); });
}

}  // namespace armplan::rpc
