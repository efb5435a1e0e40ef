// Test fixture: the emulated AX-18A bus on a real pty, a Bus, ArmServos and the ServoIo over them.
#pragma once

#include <gtest/gtest.h>

#include <memory>

#include "drivers/dynamixel/arm_servos.h"
#include "drivers/dynamixel/bus.h"
#include "drivers/dynamixel/emulator.h"
#include "drivers/dynamixel/protocol1.h"
#include "planner/model/arm_config.h"
#include "planner/model/servo_map.h"
#include "server/grab/servo_io.h"

namespace armplan::grab::testing {

class ArmOnPty : public ::testing::Test {
 protected:
  void SetUp() override {
    StatusOr<ArmModel> m = LoadArmModel(ARMPLAN_SOURCE_DIR "/config/crustcrawler_ax18a.yaml");
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    model_ = *m;
    StatusOr<std::unique_ptr<dynamixel::Emulator>> emu = dynamixel::Emulator::Start({});
    ASSERT_TRUE(emu.ok()) << emu.status().ToString();
    emulator_ = std::move(*emu);
    StatusOr<std::unique_ptr<serial::Port>> port =
        serial::Port::Open(emulator_->slave_path(), 1'000'000);
    ASSERT_TRUE(port.ok()) << port.status().ToString();
    // Generous: the test machine is shared (the emulator's thread can be descheduled for tens
    // of milliseconds), and a late reply must not look like a lost servo.
    bus_ = std::make_unique<dynamixel::Bus>(std::move(*port),
                                            dynamixel::BusOptions{.latency_allowance_s = 0.2});
    servos_ = std::make_unique<dynamixel::ArmServos>(*bus_, model_);
    io_ = std::make_unique<ArmServosIo>(*servos_);
    ASSERT_TRUE(io_->SetTorqueEnabled(true).ok());
  }

  //! SYNC_WRITE has no reply: a PING answered means the emulator has handled all bytes before.
  void Flush() { ASSERT_TRUE(bus_->Ping(1).ok()); }
  int TableValue(int id, int address, int size) {
    Flush();
    StatusOr<std::vector<uint8_t>> t = emulator_->ControlTable(id);
    EXPECT_TRUE(t.ok()) << t.status().ToString();
    if (!t.ok()) return -1;
    return size == 2 ? (*t)[address] | ((*t)[address + 1] << 8) : (*t)[address];
  }
  int SyncWrites() {
    Flush();
    return emulator_->InstructionCounts()[static_cast<uint8_t>(dynamixel::Instruction::kSyncWrite)];
  }
  //! An object between the fingers: closing past contact_ticks meets a stiff spring.
  void PutObjectInGripper(double contact_ticks) {
    const int id = model_.joint(Joint::kGripper).servos.front().id;
    ASSERT_TRUE(emulator_
                    ->WithPlant(id,
                                [=](dynamixel::Plant& p) {
                                  static_cast<dynamixel::FirstOrderPlant&>(p).SetExternalTorque(
                                      [=](double ticks) {
                                        return ticks < contact_ticks
                                                   ? std::min(1.0, 0.05 * (contact_ticks - ticks))
                                                   : 0.0;
                                      });
                                })
                    .ok());
  }

  ArmModel model_;
  std::unique_ptr<dynamixel::Emulator> emulator_;
  std::unique_ptr<dynamixel::Bus> bus_;
  std::unique_ptr<dynamixel::ArmServos> servos_;
  std::unique_ptr<ArmServosIo> io_;
};

}  // namespace armplan::grab::testing
