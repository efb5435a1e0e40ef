// SimWorld: the twin, its two pty emulators and its runner, owned together.
#include "drivers/twin/sim_world.h"

#include "drivers/dynamixel/arm_servos.h"
#include "drivers/dynamixel/bus.h"
#include "drivers/serial/port.h"

namespace armplan::twin {

namespace {
constexpr std::size_t kMaxLoggedEvents = 10000;
}

StatusOr<std::unique_ptr<SimWorld>> SimWorld::Start(const ArmModel& model,
                                                    const hokuyo::SceneFile& scene,
                                                    const SimWorldOptions& options) {
  if (!(options.speed_factor >= 0) || options.speed_factor > 1000) {
    return InvalidArgumentError("speed factor: expected 0 (as fast as possible) .. 1000, got " +
                                std::to_string(options.speed_factor));
  }
  auto created = Twin::Create(model, scene, options.twin);
  if (!created.ok()) return created.status();
  std::unique_ptr<SimWorld> w(new SimWorld());
  w->options_ = options;
  w->twin_ = std::shared_ptr<Twin>(std::move(*created));
  dynamixel::EmulatorOptions bus_options;
  bus_options.ids = w->twin_->ServoIds();
  auto bus = dynamixel::Emulator::Start(bus_options);
  if (!bus.ok()) return bus.status();
  w->bus_ = std::move(*bus);
  if (!options.servo_link.empty()) {
    if (Status s = w->bus_->Link(options.servo_link); !s.ok()) return s;
  }
  for (int id : w->twin_->ServoIds()) {
    if (Status s = w->bus_->SetPlant(id, std::make_unique<TwinServoPlant>(w->twin_, id)); !s.ok()) {
      return s;
    }
  }
  auto lidar = hokuyo::Emulator::Start({.link_path = options.lidar_link, .sensor = {}},
                                       std::make_unique<TwinRangeSource>(w->twin_));
  if (!lidar.ok()) return lidar.status();
  w->lidar_ = std::move(*lidar);
  if (options.hold_neutral_at_start) {
    // Before any simulated time passes: the emulator's power-up control table has torque off,
    // and a limp arm would slump onto the ground before the server's Home, which cannot plan
    // out of a start in collision. Goals at neutral, then torque on, through the bus itself.
    auto port = serial::Port::Open(w->bus_->slave_path(), 1'000'000);
    if (!port.ok()) return port.status();
    // The reply allowance of the sim bus config (config/dynamixel_bus_sim.yaml): the emulator
    // answers from the twin's thread, which a loaded host may not schedule within the 4 ms of
    // real hardware.
    dynamixel::Bus bus(std::move(*port), {.max_attempts = 5, .latency_allowance_s = 0.05});
    dynamixel::ArmServos servos(bus, model);
    if (Status s = servos.SetGoalJoints(model.neutral_rad); !s.ok()) return s;
    if (Status s = servos.SetTorqueEnabled(true); !s.ok()) return s;
    // SYNC_WRITEs have no reply: a read behind them means the emulator has applied them.
    if (auto fb = servos.ReadFeedback(); !fb.ok()) return fb.status();
  }
  w->runner_ = std::make_unique<TwinRunner>(w->twin_, RunnerOptions{.speed_factor = options.speed_factor});
  return w;
}

SimWorld::~SimWorld() {
  runner_.reset();  // no physics while the devices go away
  if (lidar_) lidar_->Stop();
  lidar_.reset();
  bus_.reset();
}

SimTruth SimWorld::Truth(std::uint64_t events_after) {
  SimTruth t;
  std::lock_guard<std::mutex> lock(log_mutex_);
  for (TwinEvent& e : twin_->DrainEvents()) log_.push_back({next_seq_++, std::move(e)});
  if (log_.size() > kMaxLoggedEvents) log_.erase(log_.begin(), log_.end() - kMaxLoggedEvents);
  t.time_s = twin_->time_s();
  t.joints_rad = twin_->JointPositions();
  t.objects = twin_->Objects();
  for (const SimEvent& e : log_) {
    if (e.seq > events_after) t.events.push_back(e);
  }
  t.last_seq = next_seq_ - 1;
  t.unsafe_commands = twin_->unsafe_commands();
  return t;
}

Status SimWorld::InjectFault(const SimFault& fault) {
  const bool counted = fault.kind == SimFaultKind::kServoDropReplies ||
                       fault.kind == SimFaultKind::kServoCorruptChecksums ||
                       fault.kind == SimFaultKind::kLidarGarble;
  if (counted && (fault.count < 0 || fault.count > 100000)) {
    return InvalidArgumentError("count: expected 0..100000 replies (0 clears), got " +
                                std::to_string(fault.count));
  }
  switch (fault.kind) {
    case SimFaultKind::kServoDisconnect:
      return bus_->SetConnected(fault.servo_id, false);
    case SimFaultKind::kServoReconnect:
      return bus_->SetConnected(fault.servo_id, true);
    case SimFaultKind::kServoDropReplies:
      return bus_->DropReplies(fault.servo_id, fault.count);
    case SimFaultKind::kServoCorruptChecksums:
      return bus_->CorruptReplyChecksums(fault.servo_id, fault.count);
    case SimFaultKind::kServoAlarm:
      // Only the condition bits: the others are the servo's answers to a bad packet.
      if (fault.alarm_bits < 0 || (fault.alarm_bits & ~dynamixel::kAlarmBits) != 0) {
        return InvalidArgumentError(
            "alarm_bits: expected a combination of 0x01 input voltage, 0x04 overheating and "
            "0x20 overload, got " + std::to_string(fault.alarm_bits));
      }
      return bus_->SetAlarm(fault.servo_id, static_cast<std::uint8_t>(fault.alarm_bits));
    case SimFaultKind::kLidarDisconnect:
      lidar_->SetConnected(false);
      return OkStatus();
    case SimFaultKind::kLidarReconnect:
      lidar_->SetConnected(true);
      return OkStatus();
    case SimFaultKind::kLidarGarble:
      lidar_->GarbleReplies(fault.count);
      return OkStatus();
  }
  return InvalidArgumentError("fault kind: expected a known kind, got " +
                              std::to_string(static_cast<int>(fault.kind)));
}

}  // namespace armplan::twin
