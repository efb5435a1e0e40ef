// config/dynamixel_bus.yaml loads; bad files are refused with the key named, in the grab section
// too.
#include "drivers/dynamixel/bus_config.h"

#include <gtest/gtest.h>

#include <functional>
#include <string>

namespace armplan::dynamixel {
namespace {

TEST(DynamixelConfig, ShippedFileLoads) {
  StatusOr<DynamixelConfig> c = LoadDynamixelConfig(ARMPLAN_SOURCE_DIR "/config/dynamixel_bus.yaml");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->baud_bps, 1'000'000);
  EXPECT_EQ(c->arm.return_delay_code, 0);
  EXPECT_EQ(c->arm.status_return_level, 2);
  EXPECT_EQ(c->arm.gripper_alarm_shutdown, 0x04);  // overheating only: docs/DYNAMIXEL.md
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
gripper_alarm_shutdown: 4
grab: {executor: {control_period_s: 0.02}, lift_height_m: 0.04, max_replans: 5}
)";

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  text.replace(text.find(from), from.size(), to);
  return text;
}

// The grab section the way its owner (server/grab/grab_config.cc) reads it.
struct GrabNumbers {
  double control_period_s = 0, lift_height_m = 0;
  int max_replans = 0;
};
std::function<void(ConfigSection&)> ReadGrab(GrabNumbers* g) {
  return [g](ConfigSection& s) {
    ConfigSection executor = s.Map("executor");
    executor.Number("control_period_s", 0.001, 0.5, g->control_period_s);
    executor.RejectUnknownKeys();
    s.Number("lift_height_m", 0.0, 0.3, g->lift_height_m);
    s.Number("max_replans", 0, 100, g->max_replans);
  };
}

TEST(DynamixelConfig, ValuesAreRead) {
  StatusOr<DynamixelConfig> c = ParseDynamixelConfig(kGood, "<test>");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->arm.status_return_level, 1);
  EXPECT_DOUBLE_EQ(c->bus.reopen_interval_s, 2.5);
}

TEST(DynamixelConfig, TheGrabSectionIsReadAsStrictlyByItsOwner) {
  GrabNumbers g;
  StatusOr<DynamixelConfig> c = ParseDynamixelConfig(kGood, "<test>", ReadGrab(&g));
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_DOUBLE_EQ(g.control_period_s, 0.02);
  EXPECT_DOUBLE_EQ(g.lift_height_m, 0.04);
  EXPECT_EQ(g.max_replans, 5);
  const auto message = [&](const std::string& text) {
    return ParseDynamixelConfig(text, "f.yaml", ReadGrab(&g)).status().message();
  };
  EXPECT_EQ(message(Replace(kGood, "max_replans: 5", "max_replans: 500")),
            "f.yaml: grab.max_replans: expected a value in [0, 100], got 500");
  EXPECT_EQ(message(Replace(kGood, "control_period_s: 0.02", "control_period_s: 2")),
            "f.yaml: grab.executor.control_period_s: expected a value in [0.001, 0.5], got 2");
  EXPECT_EQ(message(Replace(kGood, "lift_height_m: 0.04", "lift_height_m: 0.04, lift_m: 1")),
            "f.yaml: grab.lift_m: unknown key");
  EXPECT_EQ(message(Replace(kGood, "control_period_s: 0.02", "control_period_s: 0.02, x: 1")),
            "f.yaml: grab.executor.x: unknown key");
  EXPECT_EQ(message(Replace(kGood, "lift_height_m: 0.04, ", "")),
            "f.yaml: grab.lift_height_m: missing key");
  EXPECT_EQ(message(Replace(kGood, "grab: {", "grub: {")), "f.yaml: grab: expected a mapping");
}

TEST(DynamixelConfig, BadFilesNameTheKey) {
  EXPECT_EQ(ParseDynamixelConfig(Replace(kGood, "status_return_level: 1", "status_return_level: 3"), "f.yaml")
                .status()
                .message(),
            "f.yaml: status_return_level: expected a value in [0, 2], got 3");
  EXPECT_EQ(
      ParseDynamixelConfig(Replace(kGood, "reopen_interval_s", "reopen_intervall_s"), "f.yaml")
          .status()
          .message(),
      "f.yaml: reopen_interval_s: missing key");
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
