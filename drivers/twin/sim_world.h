// The twin with its two emulated devices in-process, for `armplan-server --sim` and `armplan-twin`:
// a client opens servo_path() and lidar_path() like any serial device and never knows it is the
// twin.
//
//   StatusOr<std::unique_ptr<SimWorld>> w = SimWorld::Start(model, scene, {.speed_factor = 1});
//   options.motion.servo_port = (*w)->servo_path();  options.lidar_port = (*w)->lidar_path();
//   SimTruth t = (*w)->Truth(/*events_after=*/0);    // objects and events with a cursor
//   (*w)->InjectFault({.kind = SimFaultKind::kServoDisconnect, .servo_id = 3});
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "drivers/dynamixel/emulator.h"
#include "drivers/hokuyo/emulator.h"
#include "drivers/twin/twin.h"
#include "drivers/twin/twin_devices.h"

namespace armplan::twin {

struct SimWorldOptions {
  double speed_factor = 1.0;  //!< Simulated seconds per wall second (TwinRunner; 0 = flat out).
  TwinOptions twin;
  //! Powered and holding the neutral pose when the server connects, like an arm its operator
  //! switched on at rest; false: limp, as the emulator's power-up control table says.
  bool hold_neutral_at_start = true;
  //! Symlinks made to the two ptys (e.g. /tmp/arm, /tmp/lidar), "" for none; removed on stop.
  std::string servo_link;
  std::string lidar_link;
};

//! One twin event with its place in the world's log (1, 2, ...).
struct SimEvent {
  std::uint64_t seq = 0;
  TwinEvent event;
};

struct SimTruth {
  double time_s = 0;  //!< Simulated time [s].
  JointVector joints_rad{};
  std::vector<ObjectState> objects;
  std::vector<SimEvent> events;  //!< seq > the cursor asked for, oldest first.
  std::uint64_t last_seq = 0;    //!< Pass as the next cursor.
  std::uint64_t unsafe_commands = 0;  //!< Twin::unsafe_commands(): goals outside joint limits.
};

enum class SimFaultKind {
  kServoDisconnect,        //!< The servo falls silent (cable pulled).
  kServoReconnect,         //!< It answers again.
  kServoDropReplies,       //!< Its next `count` replies vanish.
  kServoCorruptChecksums,  //!< Its next `count` replies have a wrong checksum.
  kServoAlarm,             //!< Its status packets carry `alarm_bits` from now on (0 clears).
  kLidarDisconnect,        //!< The LIDAR falls silent (USB pulled).
  kLidarReconnect,         //!< It answers again, as after a power cycle (laser off, no stream).
  kLidarGarble,            //!< Its next `count` replies arrive garbled.
};

struct SimFault {
  SimFaultKind kind = SimFaultKind::kServoDisconnect;
  int servo_id = 0;    //!< The servo kinds only.
  int count = 1;  //!< kServoDropReplies, kServoCorruptChecksums, kLidarGarble; 0 clears the rest.
  int alarm_bits = 0;  //!< kServoAlarm: 0x01 input voltage, 0x04 overheating, 0x20 overload.
};

class SimWorld {
 public:
  //! Builds the twin from model (its physical truth) and scene, starts both emulators on ptys
  //! and the runner thread.
  static StatusOr<std::unique_ptr<SimWorld>> Start(const ArmModel& model,
                                                   const hokuyo::SceneFile& scene,
                                                   const SimWorldOptions& options = {});
  //! Stops the runner, then the emulators (clients see the devices vanish).
  ~SimWorld();
  SimWorld(const SimWorld&) = delete;
  SimWorld& operator=(const SimWorld&) = delete;

  const std::string& servo_path() const { return bus_->slave_path(); }
  const std::string& lidar_path() const { return lidar_->device_path(); }
  double speed_factor() const { return options_.speed_factor; }

  //! Ground truth now and the events after the cursor (the world keeps the last 10,000).
  SimTruth Truth(std::uint64_t events_after);
  //! NOT_FOUND for an unknown servo, INVALID_ARGUMENT for a bad count or alarm byte.
  Status InjectFault(const SimFault& fault);

 private:
  SimWorld() = default;
  SimWorldOptions options_;
  std::shared_ptr<Twin> twin_;
  std::unique_ptr<dynamixel::Emulator> bus_;
  std::unique_ptr<hokuyo::Emulator> lidar_;
  std::unique_ptr<TwinRunner> runner_;
  std::mutex log_mutex_;
  std::vector<SimEvent> log_;
  std::uint64_t next_seq_ = 1;
};

}  // namespace armplan::twin
