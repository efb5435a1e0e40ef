// Test fixture: an emulated AX-18A bus on a real pty with a Bus connected to it.
#pragma once

#include <gtest/gtest.h>

#include <memory>

#include "drivers/dynamixel/bus.h"
#include "drivers/dynamixel/emulator.h"

namespace armplan::dynamixel::testing {

//! Generous allowance: the test machine is shared, and a late reply must not look like a fault.
inline constexpr double kTestLatencyAllowanceS = 0.2;

class EmulatedBus : public ::testing::Test {
 protected:
  void StartBus(EmulatorOptions emulator_options = {}, BusOptions bus_options = {}) {
    StatusOr<std::unique_ptr<Emulator>> emu = Emulator::Start(emulator_options);
    ASSERT_TRUE(emu.ok()) << emu.status().ToString();
    emulator_ = std::move(*emu);
    StatusOr<std::unique_ptr<serial::Port>> port =
        serial::Port::Open(emulator_->slave_path(), 1'000'000);
    ASSERT_TRUE(port.ok()) << port.status().ToString();
    bus_options.latency_allowance_s = kTestLatencyAllowanceS;
    bus_ = std::make_unique<Bus>(std::move(*port), bus_options);
  }
  void SetUp() override { StartBus(); }

  int TableValue(int id, int address, int size) {
    StatusOr<std::vector<uint8_t>> t = emulator_->ControlTable(id);
    EXPECT_TRUE(t.ok()) << t.status().ToString();
    if (!t.ok()) return -1;
    return size == 2 ? (*t)[address] | ((*t)[address + 1] << 8) : (*t)[address];
  }

  std::unique_ptr<Emulator> emulator_;
  std::unique_ptr<Bus> bus_;
};

}  // namespace armplan::dynamixel::testing
