// config/dynamixel_bus.yaml loads; bad files are refused with the key named.
#include "drivers/dynamixel/bus_config.h"

#include <gtest/gtest.h>

namespace armplan::dynamixel {
namespace {

TEST(DynamixelConfig, ShippedFileLoads) {
  StatusOr<DynamixelConfig> c = LoadDynamixelConfig(ARMPLAN_SOURCE_DIR "/config/dynamixel_bus.yaml");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->baud_bps, 1'000'000);
  EXPECT_EQ(c->arm.return_delay_code, 0);
  EXPECT_EQ(c->arm.status_return_level, 2);
  EXPECT_EQ(c->arm.gripper_load_threshold, 300);
  EXPECT_DOUBLE_EQ(c->bus.latency_allowance_s, 0.004);
  EXPECT_DOUBLE_EQ(c->bus.reopen_interval_s, 0.5);
}

TEST(DynamixelConfig, ShippedSimFileLoads) {
  StatusOr<DynamixelConfig> c =
      LoadDynamixelConfig(ARMPLAN_SOURCE_DIR "/config/dynamixel_bus_sim.yaml");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->bus.max_attempts, 5);
  EXPECT_DOUBLE_EQ(c->bus.latency_allowance_s, 0.05);
}

constexpr const char* kGood = R"(baud_bps: 1000000
max_attempts: 3
latency_allowance_s: 0.004
reopen_interval_s: 2.5
return_delay_code: 0
status_return_level: 1
gripper: {load_threshold: 250, moving_speed: 80, close_timeout_s: 2.0, poll_period_s: 0.01}
)";

TEST(DynamixelConfig, ValuesAreRead) {
  StatusOr<DynamixelConfig> c = ParseDynamixelConfig(kGood, "<test>");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->arm.status_return_level, 1);
  EXPECT_DOUBLE_EQ(c->bus.reopen_interval_s, 2.5);
  EXPECT_EQ(c->arm.gripper_load_threshold, 250);
  EXPECT_EQ(c->arm.gripper_moving_speed, 80);
  EXPECT_DOUBLE_EQ(c->arm.gripper_poll_period_s, 0.01);
}

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  text.replace(text.find(from), from.size(), to);
  return text;
}

TEST(DynamixelConfig, BadFilesNameTheKey) {
  EXPECT_EQ(ParseDynamixelConfig(Replace(kGood, "status_return_level: 1", "status_return_level: 3"), "f.yaml")
                .status()
                .message(),
            "f.yaml: status_return_level: expected a value in [0, 2], got 3");
  EXPECT_EQ(ParseDynamixelConfig(Replace(kGood, "load_threshold: 250", "load_treshold: 250"), "f.yaml")
                .status()
                .message(),
            "f.yaml: gripper.load_threshold: missing key");
  EXPECT_EQ(ParseDynamixelConfig(std::string(kGood) + "extra: 1\n", "f.yaml").status().message(),
            "f.yaml: extra: unknown key");
  EXPECT_EQ(ParseDynamixelConfig(Replace(kGood, "max_attempts: 3", "max_attempts: three"), "f.yaml")
                .status()
                .message(),
            "f.yaml: max_attempts: expected a number, got 'three'");
  EXPECT_EQ(LoadDynamixelConfig("/nonexistent.yaml").status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace armplan::dynamixel
