// SimControl over the twin: its truth and faults in the service's terms.
#include "server/sim/twin_sim_control.h"

#include <utility>

namespace armplan::rpc {
namespace {

twin::SimFaultKind ToTwin(SimFaultKind kind) {
  switch (kind) {
    case SimFaultKind::kServoDisconnect:
      return twin::SimFaultKind::kServoDisconnect;
    case SimFaultKind::kServoReconnect:
      return twin::SimFaultKind::kServoReconnect;
    case SimFaultKind::kServoDropReplies:
      return twin::SimFaultKind::kServoDropReplies;
    case SimFaultKind::kServoCorruptChecksums:
      return twin::SimFaultKind::kServoCorruptChecksums;
    case SimFaultKind::kServoAlarm:
      return twin::SimFaultKind::kServoAlarm;
    case SimFaultKind::kLidarDisconnect:
      return twin::SimFaultKind::kLidarDisconnect;
    case SimFaultKind::kLidarReconnect:
      return twin::SimFaultKind::kLidarReconnect;
    case SimFaultKind::kLidarGarble:
      return twin::SimFaultKind::kLidarGarble;
  }
  return twin::SimFaultKind::kServoDisconnect;  // unreachable: every kind is listed
}

class TwinSimControl final : public SimControl {
 public:
  explicit TwinSimControl(std::shared_ptr<twin::SimWorld> world) : world_(std::move(world)) {}

  SimTruth Truth(std::uint64_t events_after) override {
    const twin::SimTruth t = world_->Truth(events_after);
    SimTruth out;
    out.time_s = t.time_s;
    out.joints_rad = t.joints_rad;
    out.last_seq = t.last_seq;
    out.unsafe_commands = t.unsafe_commands;
    out.objects.reserve(t.objects.size());
    for (const twin::ObjectState& o : t.objects) {
      out.objects.push_back({o.name, o.is_static, o.position_m, o.orientation, o.tilt_rad,
                             o.speed_m_per_s, o.grasped, o.tipped});
    }
    out.events.reserve(t.events.size());
    for (const twin::SimEvent& e : t.events) {
      out.events.push_back({e.seq, e.event.time_s, twin::EventKindName(e.event.kind),
                            e.event.object, e.event.detail});
    }
    return out;
  }

  Status InjectFault(const SimFault& fault) override {
    return world_->InjectFault({.kind = ToTwin(fault.kind),
                                .servo_id = fault.servo_id,
                                .count = fault.count,
                                .alarm_bits = fault.alarm_bits});
  }

 private:
  std::shared_ptr<twin::SimWorld> world_;
};

}  // namespace

std::shared_ptr<SimControl> MakeTwinSimControl(std::shared_ptr<twin::SimWorld> world) {
  return std::make_shared<TwinSimControl>(std::move(world));
}

StatusOr<StartedSim> StartTwinSim(const ArmModel& model, const hokuyo::SceneFile& scene,
                                  double speed_factor) {
  twin::SimWorldOptions options;
  options.speed_factor = speed_factor;
  ASSIGN_OR_RETURN(std::shared_ptr<twin::SimWorld> world,
                   twin::SimWorld::Start(model, scene, options));
  StartedSim out{
      .control = nullptr, .servo_path = world->servo_path(), .lidar_path = world->lidar_path()};
  out.control = MakeTwinSimControl(std::move(world));
  return out;
}

}  // namespace armplan::rpc
