// AX-18A control table against PROTOCOLS.md's address list; value checks and decoding.
#include "drivers/dynamixel/ax18a.h"

#include <gtest/gtest.h>

#include <set>

namespace armplan::dynamixel::ax18a {
namespace {

TEST(Ax18aTable, AddressesSizesAndDefaultsFromTheManual) {
  struct Expect {
    const char* name;
    int address, size, default_value;
    Access access;
  };
  // PROTOCOLS.md, "AX-18A control table".
  const Expect expected[] = {
      {"model_number", 0, 2, 18, Access::kReadOnly},   {"id", 3, 1, 1, Access::kReadWrite},
      {"baud_rate", 4, 1, 1, Access::kReadWrite},      {"return_delay_time", 5, 1, 250, Access::kReadWrite},
      {"cw_angle_limit", 6, 2, 0, Access::kReadWrite}, {"ccw_angle_limit", 8, 2, 1023, Access::kReadWrite},
      {"temperature_limit", 11, 1, 75, Access::kReadWrite},
      {"min_voltage_limit", 12, 1, 60, Access::kReadWrite},
      {"max_voltage_limit", 13, 1, 140, Access::kReadWrite},
      {"max_torque", 14, 2, 983, Access::kReadWrite},
      {"status_return_level", 16, 1, 2, Access::kReadWrite},
      {"alarm_led", 17, 1, 0x24, Access::kReadWrite}, {"alarm_shutdown", 18, 1, 0x24, Access::kReadWrite},
      {"torque_enable", 24, 1, 0, Access::kReadWrite}, {"led", 25, 1, 0, Access::kReadWrite},
      {"cw_compliance_margin", 26, 1, 1, Access::kReadWrite},
      {"ccw_compliance_slope", 29, 1, 32, Access::kReadWrite},
      {"goal_position", 30, 2, 512, Access::kReadWrite}, {"moving_speed", 32, 2, 0, Access::kReadWrite},
      {"torque_limit", 34, 2, 983, Access::kReadWrite},
      {"present_position", 36, 2, 512, Access::kReadOnly},
      {"present_speed", 38, 2, 0, Access::kReadOnly},   {"present_load", 40, 2, 0, Access::kReadOnly},
      {"present_voltage", 42, 1, 120, Access::kReadOnly},
      {"present_temperature", 43, 1, 35, Access::kReadOnly},
      {"registered", 44, 1, 0, Access::kReadOnly},      {"moving", 46, 1, 0, Access::kReadOnly},
      {"lock", 47, 1, 0, Access::kReadWrite},           {"punch", 48, 2, 32, Access::kReadWrite},
  };
  for (const Expect& e : expected) {
    const Field* f = FindField(e.name);
    ASSERT_NE(f, nullptr) << e.name;
    EXPECT_EQ(f->address, e.address) << e.name;
    EXPECT_EQ(f->size_bytes, e.size) << e.name;
    EXPECT_EQ(f->default_value, e.default_value) << e.name;
    EXPECT_EQ(f->access, e.access) << e.name;
    EXPECT_EQ(FieldAt(e.address), f);
  }
}

TEST(Ax18aTable, FieldsDoNotOverlapAndLeaveTheUnusedAddressesFree) {
  std::set<int> used;
  for (const Field& f : ControlTable()) {
    for (int a = f.address; a < f.address + f.size_bytes; ++a) {
      EXPECT_TRUE(used.insert(a).second) << "address " << a << " used twice";
      EXPECT_LT(a, kControlTableBytes);
    }
    EXPECT_LE(f.min_value, f.default_value) << f.name;
    EXPECT_GE(f.max_value, f.default_value) << f.name;
  }
  for (int unused : {10, 19, 20, 21, 22, 23, 45}) EXPECT_EQ(used.count(unused), 0u) << unused;
  EXPECT_EQ(used.size(), 50u - 7u);
}

TEST(Ax18aTable, CheckValueSaysExpectedAndGot) {
  const Field& goal = *FindField("goal_position");
  EXPECT_TRUE(CheckValue(goal, 1023).ok());
  const Status s = CheckValue(goal, 1024);
  EXPECT_EQ(s.code(), StatusCode::kOutOfRange);
  EXPECT_EQ(s.message(), "goal_position: expected a value in [0, 1023], got 1024");
  EXPECT_EQ(CheckValue(*FindField("present_load"), 0).code(), StatusCode::kPermissionDenied);
  EXPECT_EQ(CheckValue(*FindField("status_return_level"), 3).code(), StatusCode::kOutOfRange);
  EXPECT_EQ(FindField("no_such_field"), nullptr);
}

TEST(Ax18aTable, DirectionBitDecoding) {
  // Bit 10 set = CW; the magnitude is bits 0-9.
  EXPECT_EQ(DecodeSigned(100), 100);
  EXPECT_EQ(DecodeSigned(1024 + 100), -100);
  EXPECT_EQ(DecodeSigned(1024), 0);
  for (int v = -1023; v <= 1023; ++v) ASSERT_EQ(DecodeSigned(EncodeSigned(v)), v);
  EXPECT_EQ(EncodeSigned(-5000), 1024 + 1023);
}

TEST(Ax18aTable, FormatAndParseWithUnits) {
  EXPECT_EQ(FormatValue(*FindField("goal_position"), 512), "512 ticks (150.1 deg)");
  EXPECT_EQ(FormatValue(*FindField("return_delay_time"), 250), "250 (500 us)");
  EXPECT_EQ(FormatValue(*FindField("present_load"), 1024 + 300), "1324 (30.0 % CW)");
  EXPECT_EQ(FormatValue(*FindField("baud_rate"), 1), "1 (1000000 bps)");
  EXPECT_EQ(FormatValue(*FindField("alarm_shutdown"), 0x24), "0x24 (overload, overheating)");
  EXPECT_EQ(*ParseValue(*FindField("led"), "on"), 1);
  EXPECT_EQ(*ParseValue(*FindField("alarm_led"), "0x24"), 0x24);
  EXPECT_FALSE(ParseValue(*FindField("goal_position"), "12x").ok());
}

}  // namespace
}  // namespace armplan::dynamixel::ax18a
