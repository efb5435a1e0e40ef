// What the executor needs of the arm's servos, so it runs the same over the real bus, the pty
// emulator or the twin's bus: goals with speeds in one write, feedback, torque.
//
//   ArmServosIo io(arm_servos);            // over dynamixel::ArmServos
//   io.WriteGoals(q_rad, speeds_units);    // one SYNC_WRITE
//   StatusOr<dynamixel::ArmFeedback> fb = io.ReadFeedback();
#pragma once

#include <array>

#include "common/status.h"
#include "drivers/dynamixel/arm_servos.h"
#include "planner/model/arm_model.h"

namespace armplan::grab {

class ServoIo {
 public:
  virtual ~ServoIo() = default;
  //! Goal positions of all joints [rad] and moving speeds (AX-18A units, 0..1023), one write.
  virtual Status WriteGoals(const JointVector& goal_rad,
                            const std::array<int, kNumJoints>& moving_speed_units) = 0;
  //! Present positions, speeds, loads and alarm bits of every servo.
  virtual StatusOr<dynamixel::ArmFeedback> ReadFeedback() = 0;
  virtual Status SetTorqueEnabled(bool enabled) = 0;
};

//! ServoIo over dynamixel::ArmServos (which must outlive it).
class ArmServosIo final : public ServoIo {
 public:
  explicit ArmServosIo(dynamixel::ArmServos& servos) : servos_(servos) {}
  Status WriteGoals(const JointVector& goal_rad,
                    const std::array<int, kNumJoints>& moving_speed_units) override {
    return servos_.SetGoalJointsAndSpeeds(goal_rad, moving_speed_units);
  }
  StatusOr<dynamixel::ArmFeedback> ReadFeedback() override { return servos_.ReadFeedback(); }
  Status SetTorqueEnabled(bool enabled) override { return servos_.SetTorqueEnabled(enabled); }

 private:
  dynamixel::ArmServos& servos_;
};

}  // namespace armplan::grab
