// Test helpers: the reference arm and scenes for the twin, and the twin behind a real
// Dynamixel bus emulator on a pty with the real driver (ArmServos over Bus) connected to it.
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <numbers>

#include "drivers/dynamixel/arm_servos.h"
#include "drivers/dynamixel/bus.h"
#include "drivers/dynamixel/emulator.h"
#include "drivers/twin/twin.h"
#include "drivers/twin/twin_devices.h"
#include "planner/kinematics/arm_kinematics.h"
#include "tests/planner/test_model.h"

namespace armplan::twin::testing {

inline hokuyo::SceneFile Scene(const std::string& yaml) {
  StatusOr<hokuyo::SceneFile> s = hokuyo::ParseSceneYaml(yaml, "<test scene>");
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return s.ok() ? *s : hokuyo::SceneFile{};
}

//! One cylinder standing 0.25 m in front of the arm's yaw axis (the LIDAR is 0.10 m behind it).
inline hokuyo::SceneFile OneCylinderScene() {
  return Scene("cylinders:\n  - {x_m: 0.35, y_m: 0.0, radius_m: 0.03}\n");
}
inline constexpr double kCylinderAxisM = 0.25;  // from the yaw axis, arm base frame
inline constexpr double kUprightRollRad = std::numbers::pi / 2;  // jaws open horizontally

//! The level (four-vector) pose with the gripper centre at horizontal distance r_m ahead.
inline JointVector LevelPose(const ArmModel& model, double r_m, double jaw_m, double y_m = 0) {
  const kinematics::ArmKinematics kin(model);
  kinematics::IkResult ik = kin.SolveFourVector(
      {r_m, y_m}, {.jaw_opening_m = jaw_m, .wrist_roll_rad = kUprightRollRad, .allow_back = false});
  EXPECT_TRUE(ik.ok()) << ik.Message();
  JointVector q = model.neutral_rad;
  if (!ik.ok()) return q;
  const ArmJoints& a = ik.solutions()[0].joints_rad;
  q = {a[0], a[1], a[2], a[3], model.GripperAngleFromJawOpening(jaw_m)};
  return q;
}

class TwinBus : public ::testing::Test {
 protected:
  //! twin_model is the physical arm; driver_model what the driver believes (their zero offsets
  //! may differ on purpose).
  void Start(const ArmModel& twin_model, const ArmModel& driver_model,
             const hokuyo::SceneFile& scene) {
    StatusOr<std::unique_ptr<Twin>> t = Twin::Create(twin_model, scene);
    ASSERT_TRUE(t.ok()) << t.status().ToString();
    twin_ = std::shared_ptr<Twin>(std::move(*t));
    StatusOr<std::unique_ptr<dynamixel::Emulator>> emu = dynamixel::Emulator::Start({});
    ASSERT_TRUE(emu.ok()) << emu.status().ToString();
    emulator_ = std::move(*emu);
    for (int id : twin_->ServoIds()) {
      ASSERT_TRUE(emulator_->SetPlant(id, std::make_unique<TwinServoPlant>(twin_, id)).ok());
    }
    StatusOr<std::unique_ptr<serial::Port>> port =
        serial::Port::Open(emulator_->slave_path(), 1'000'000);
    ASSERT_TRUE(port.ok()) << port.status().ToString();
    // Generous: the test machine is shared, and a late reply must not look like a fault. In
    // lockstep nothing depends on the bus's speed, so waiting long costs nothing.
    bus_ = std::make_unique<dynamixel::Bus>(
        std::move(*port), dynamixel::BusOptions{.max_attempts = 5, .latency_allowance_s = 0.5});
    driver_model_ = driver_model;
    arm_ = std::make_unique<dynamixel::ArmServos>(*bus_, driver_model_);
    StatusOr<dynamixel::StartupReport> r = arm_->Configure();
    ASSERT_TRUE(r.ok() && r->all_ok()) << (r.ok() ? r->ToString() : r.status().ToString());
  }

  //! Goal q through the real driver, torque on, at moving_speed.
  void Hold(const JointVector& q, int moving_speed) {
    ASSERT_TRUE(arm_->SetMovingSpeed(moving_speed).ok());
    ASSERT_TRUE(arm_->SetGoalJoints(q).ok());
    ASSERT_TRUE(arm_->SetTorqueEnabled(true).ok());
    Flush();
  }
  //! SYNC_WRITE has no reply: the driver returns before the emulator has read the packet. A
  //! READ after it is answered only once everything before it was handled, so lockstep time
  //! does not advance under a command still in the pty.
  void Flush() { ASSERT_TRUE(bus_->Read1(twin_->ServoIds()[0], 3).ok()); }
  void SetGoals(const JointVector& q) {
    ASSERT_TRUE(arm_->SetGoalJoints(q).ok());
    Flush();
  }

  //! Lockstep: simulated time advances only here, between bus transactions.
  dynamixel::ArmFeedback StepAndRead(double dt_s) {
    twin_->Step(dt_s);
    StatusOr<dynamixel::ArmFeedback> fb = arm_->ReadFeedback();
    EXPECT_TRUE(fb.ok()) << fb.status().ToString() << " (bus retries so far: "
                         << bus_->stats().retries << ")";
    return fb.ok() ? *fb : dynamixel::ArmFeedback{};
  }

  static const dynamixel::ServoFeedback& Servo(const dynamixel::ArmFeedback& fb, int id) {
    for (const dynamixel::ServoFeedback& s : fb.servos) {
      if (s.id == id) return s;
    }
    static const dynamixel::ServoFeedback kNone;
    ADD_FAILURE() << "no feedback from servo " << id;
    return kNone;
  }

  std::shared_ptr<Twin> twin_;
  std::unique_ptr<dynamixel::Emulator> emulator_;
  std::unique_ptr<dynamixel::Bus> bus_;
  ArmModel driver_model_;
  std::unique_ptr<dynamixel::ArmServos> arm_;
};

}  // namespace armplan::twin::testing
