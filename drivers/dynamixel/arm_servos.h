// The arm's seven AX-18A servos as joints: radians in, radians out, through planner's servo map
// (zero offsets and mirrored pairs from the YAML config).
//
//   ArmServos arm(bus, model, ArmServosOptions{});
//   StatusOr<StartupReport> report = arm.Configure();   // return delay 0, status return level
//   arm.SetGoalJoints(q);                               // one SYNC_WRITE, pairs together
//   StatusOr<ArmFeedback> fb = arm.ReadFeedback();
//
// Closing the gripper on a load is the grab executor's (server/grab/executor.h): one close loop,
// at the control rate, under Stop.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "common/status.h"
#include "drivers/dynamixel/bus.h"
#include "planner/model/arm_model.h"
#include "planner/model/servo_map.h"

namespace armplan::dynamixel {

struct ArmServosOptions {
  int return_delay_code = 0;     //!< Written to every servo at start (2 us units; 0 = fastest).
  int status_return_level = 2;   //!< Written to every servo at start (0, 1 or 2).
  //! Alarm Shutdown (register 18) of the gripper servo, written at start when it differs (it
  //! is EEPROM): the conditions that set its torque limit to 0. The factory 0x24 includes
  //! overload, which a gripper holding an object against its paddles can raise: the jaws would
  //! then go limp and drop it. The arm's other servos keep theirs. -1: left as it is.
  int gripper_alarm_shutdown = -1;
};

//! What one servo said at start-up.
struct ServoStartup {
  int id = 0;
  bool answered = false;
  int model_number = 0;
  int firmware_version = 0;
  int return_delay_before = -1, return_delay_after = -1;   //!< Register values (2 us units).
  int status_return_level_before = -1, status_return_level_after = -1;
  int alarm_shutdown_before = -1, alarm_shutdown_after = -1;  //!< Register 18; -1: not touched.
  uint8_t alarm_bits = 0;
  std::string problem;  //!< Empty when everything went as asked.
};

struct StartupReport {
  std::vector<ServoStartup> servos;
  bool all_ok() const;
  //! One line per servo, e.g. "servo 3: AX-18A (model 18, firmware 41); return delay 500 us ->
  //! 0 us; status return level 2 -> 2".
  std::string ToString() const;
};

struct ServoFeedback {
  int id = 0;
  int position_ticks = 0;
  int speed = 0;        //!< Signed: + CCW, 0.111 rpm per unit.
  int load = 0;         //!< Signed: + CCW, 0.1 % of max torque per unit.
  uint8_t alarm_bits = 0;
};

struct ArmFeedback {
  JointVector joints_rad{};                //!< From the first servo of each joint.
  std::vector<ServoFeedback> servos;       //!< Every servo, config order.
  //! Largest disagreement between the two servos of a mirrored pair, in joint angle [rad].
  double max_pair_mismatch_rad = 0;
};

class ArmServos {
 public:
  //! bus and model must outlive this object.
  ArmServos(Bus& bus, const ArmModel& model, ArmServosOptions options = {});

  //! Pings every servo, sets return delay and status return level as configured, reads them
  //! back. Fails only for invalid options; the report says what each servo did.
  StatusOr<StartupReport> Configure();
  //! Goal positions for all joints in one SYNC_WRITE (so a mirrored pair never fights).
  Status SetGoalJoints(const JointVector& q_rad);
  //! Goal position and moving speed of every servo in one 4-byte SYNC_WRITE (addresses 30-33),
  //! so a trajectory step sets where and how fast together. moving_speed_units per joint,
  //! 0..1023 (0.111 rpm per unit; 0 = the servo's maximum), copied to both servos of a pair.
  Status SetGoalJointsAndSpeeds(const JointVector& q_rad,
                                const std::array<int, kNumJoints>& moving_speed_units);
  //! Moving speed (0.111 rpm per unit) for every servo in one SYNC_WRITE.
  Status SetMovingSpeed(int moving_speed);
  //! Torque on/off for every servo in one SYNC_WRITE. On: each servo's torque limit is first
  //! restored to its Max Torque (an alarm shutdown had set it to 0).
  Status SetTorqueEnabled(bool enabled);
  //! Present position, speed and load of every servo (one 6-byte READ each).
  StatusOr<ArmFeedback> ReadFeedback();

  //! Every servo ID in config order.
  std::vector<int> ServoIds() const;

 private:
  Bus& bus_;
  const ArmModel& model_;
  ArmServosOptions options_;
};

}  // namespace armplan::dynamixel
