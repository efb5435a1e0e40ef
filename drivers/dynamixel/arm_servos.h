// The arm's seven AX-18A servos as joints: radians in, radians out, through planner's servo map
// (zero offsets and mirrored pairs from the YAML config).
//
//   ArmServos arm(bus, model, ArmServosOptions{});
//   StatusOr<StartupReport> report = arm.Configure();   // return delay 0, status return level
//   arm.SetGoalJoints(q);                               // one SYNC_WRITE, pairs together
//   StatusOr<ArmFeedback> fb = arm.ReadFeedback();
//   StatusOr<GripResult> grip = arm.CloseGripperUntilLoad();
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
  //! Present-load magnitude at which the gripper stops closing (0.1 % of max torque per unit;
  //! seed §3.1 says to find it by experiment).
  int gripper_load_threshold = 300;
  int gripper_moving_speed = 100;         //!< Closing speed (0.111 rpm per unit).
  double gripper_close_timeout_s = 3.0;   //!< Give up closing after this long [s].
  double gripper_poll_period_s = 0.005;   //!< Load polling interval while closing [s].
};

//! What one servo said at start-up.
struct ServoStartup {
  int id = 0;
  bool answered = false;
  int model_number = 0;
  int firmware_version = 0;
  int return_delay_before = -1, return_delay_after = -1;   //!< Register values (2 us units).
  int status_return_level_before = -1, status_return_level_after = -1;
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

struct GripResult {
  double jaw_opening_m = 0;   //!< Where the gripper stopped.
  double gripper_rad = 0;
  int load = 0;               //!< Signed present load when it stopped.
  bool load_reached = false;  //!< False: it closed fully (or timed out) without meeting resistance.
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
  //! Closes the gripper toward its closed limit until |present load| passes the threshold, then
  //! holds where it is and reports the jaw opening there.
  StatusOr<GripResult> CloseGripperUntilLoad();

  //! Every servo ID in config order.
  std::vector<int> ServoIds() const;

 private:
  Bus& bus_;
  const ArmModel& model_;
  ArmServosOptions options_;
};

}  // namespace armplan::dynamixel
