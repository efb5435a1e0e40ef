// AX-18A control table (ROBOTIS e-Manual, AX-18A; PROTOCOLS.md).
#include "drivers/dynamixel/ax18a.h"

#include <array>
#include <charconv>
#include <cstdio>

#include "drivers/dynamixel/protocol1.h"

namespace armplan::dynamixel::ax18a {
namespace {

using enum Access;
using enum Unit;

constexpr std::array<Field, 32> kTable = {{
    {"model_number", 0, 2, kReadOnly, 0, 65535, kModelNumber, kRaw, "model number (AX-18A = 18)"},
    {"firmware_version", 2, 1, kReadOnly, 0, 255, 41, kRaw, "firmware version"},
    {"id", 3, 1, kReadWrite, 0, 253, 1, kRaw, "servo ID"},
    {"baud_rate", 4, 1, kReadWrite, 0, 254, 1, kBaudCode, "baud rate code"},
    {"return_delay_time", 5, 1, kReadWrite, 0, 254, 250, kTwoMicroseconds,
     "delay before the status packet"},
    {"cw_angle_limit", 6, 2, kReadWrite, 0, 1023, 0, kTicks, "clockwise angle limit"},
    {"ccw_angle_limit", 8, 2, kReadWrite, 0, 1023, 1023, kTicks,
     "counter-clockwise angle limit (both limits 0 = wheel mode)"},
    {"temperature_limit", 11, 1, kReadWrite, 10, 99, 75, kCelsius, "highest internal temperature"},
    {"min_voltage_limit", 12, 1, kReadWrite, 50, 160, 60, kDeciVolts, "lowest input voltage"},
    {"max_voltage_limit", 13, 1, kReadWrite, 50, 160, 140, kDeciVolts, "highest input voltage"},
    {"max_torque", 14, 2, kReadWrite, 0, 1023, 983, kTorque, "torque limit at power-up"},
    {"status_return_level", 16, 1, kReadWrite, 0, 2, 2, kRaw,
     "0 = reply to PING only, 1 = PING and READ, 2 = all"},
    {"alarm_led", 17, 1, kReadWrite, 0, 127, 0x24, kErrorBits, "errors that blink the LED"},
    {"alarm_shutdown", 18, 1, kReadWrite, 0, 127, 0x24, kErrorBits,
     "errors that set the torque limit to 0"},
    {"torque_enable", 24, 1, kReadWrite, 0, 1, 0, kBool, "torque on"},
    {"led", 25, 1, kReadWrite, 0, 1, 0, kBool, "LED on"},
    {"cw_compliance_margin", 26, 1, kReadWrite, 0, 255, 1, kTicks, "CW dead band"},
    {"ccw_compliance_margin", 27, 1, kReadWrite, 0, 255, 1, kTicks, "CCW dead band"},
    {"cw_compliance_slope", 28, 1, kReadWrite, 1, 254, 32, kRaw, "CW compliance slope"},
    {"ccw_compliance_slope", 29, 1, kReadWrite, 1, 254, 32, kRaw, "CCW compliance slope"},
    {"goal_position", 30, 2, kReadWrite, 0, 1023, 512, kTicks, "goal position"},
    {"moving_speed", 32, 2, kReadWrite, 0, 2047, 0, kSpeed,
     "joint mode: speed toward the goal, 0 = fastest; wheel mode: bit 10 = CW"},
    {"torque_limit", 34, 2, kReadWrite, 0, 1023, 983, kTorque, "torque limit"},
    {"present_position", 36, 2, kReadOnly, 0, 1023, 512, kTicks, "present position"},
    {"present_speed", 38, 2, kReadOnly, 0, 2047, 0, kSignedSpeed, "present speed"},
    {"present_load", 40, 2, kReadOnly, 0, 2047, 0, kSignedLoad, "present load"},
    {"present_voltage", 42, 1, kReadOnly, 0, 255, 120, kDeciVolts, "present input voltage"},
    {"present_temperature", 43, 1, kReadOnly, 0, 255, 35, kCelsius, "present temperature"},
    {"registered", 44, 1, kReadOnly, 0, 1, 0, kBool, "a REG_WRITE waits for ACTION"},
    {"moving", 46, 1, kReadOnly, 0, 1, 0, kBool, "moving toward the goal"},
    {"lock", 47, 1, kReadWrite, 0, 1, 0, kBool, "EEPROM locked until power-off"},
    {"punch", 48, 2, kReadWrite, 0, 1023, 32, kTorque, "minimum drive current"},
}};

}  // namespace

std::span<const Field> ControlTable() { return kTable; }

const Field* FindField(std::string_view name) {
  for (const Field& f : kTable) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

const Field* FieldAt(int address) {
  for (const Field& f : kTable) {
    if (f.address == address) return &f;
  }
  return nullptr;
}

Status CheckValue(const Field& field, int value) {
  char buf[200];
  if (field.access == Access::kReadOnly) {
    std::snprintf(buf, sizeof buf, "%.*s (address %d) is read-only",
                  static_cast<int>(field.name.size()), field.name.data(), field.address);
    return Status(StatusCode::kPermissionDenied, buf);
  }
  if (value < field.min_value || value > field.max_value) {
    std::snprintf(buf, sizeof buf, "%.*s: expected a value in [%d, %d], got %d",
                  static_cast<int>(field.name.size()), field.name.data(), field.min_value,
                  field.max_value, value);
    return OutOfRangeError(buf);
  }
  return OkStatus();
}

std::string FormatValue(const Field& field, int raw) {
  char buf[160];
  switch (field.unit) {
    case kRaw:
      std::snprintf(buf, sizeof buf, "%d", raw);
      break;
    case kTicks:
      std::snprintf(buf, sizeof buf, "%d ticks (%.1f deg)", raw, raw * kDegPerTick);
      break;
    case kSpeed:
      if (raw == 0 && field.address == 32) {
        std::snprintf(buf, sizeof buf, "0 (no speed control: as fast as possible)");
      } else {
        std::snprintf(buf, sizeof buf, "%d (%.1f rpm)", raw, (raw & 0x3FF) * kRpmPerSpeedUnit);
      }
      break;
    case kSignedSpeed: {
      const int v = DecodeSigned(raw);
      std::snprintf(buf, sizeof buf, "%d (%.1f rpm %s)", raw, (v < 0 ? -v : v) * kRpmPerSpeedUnit,
                    v < 0 ? "CW" : "CCW");
      break;
    }
    case kSignedLoad: {
      const int v = DecodeSigned(raw);
      std::snprintf(buf, sizeof buf, "%d (%.1f %% %s)", raw, (v < 0 ? -v : v) * 0.1,
                    v < 0 ? "CW" : "CCW");
      break;
    }
    case kTorque:
      std::snprintf(buf, sizeof buf, "%d (%.1f %%)", raw, raw * 0.1);
      break;
    case kTwoMicroseconds:
      std::snprintf(buf, sizeof buf, "%d (%d us)", raw, 2 * raw);
      break;
    case kDeciVolts:
      std::snprintf(buf, sizeof buf, "%d (%.1f V)", raw, raw * 0.1);
      break;
    case kCelsius:
      std::snprintf(buf, sizeof buf, "%d (%d degC)", raw, raw);
      break;
    case kBaudCode:
      std::snprintf(buf, sizeof buf, "%d (%.0f bps)", raw, BaudFromCode(raw));
      break;
    case kErrorBits:
      std::snprintf(buf, sizeof buf, "0x%02X (%s)", raw,
                    DescribeErrorBits(static_cast<uint8_t>(raw)).c_str());
      break;
    case kBool:
      std::snprintf(buf, sizeof buf, "%d (%s)", raw, raw ? "on" : "off");
      break;
  }
  return buf;
}

StatusOr<int> ReadField(Bus& bus, int id, const Field& field, uint8_t* alarm_bits) {
  StatusOr<ServoReply> r = bus.Read(id, field.address, field.size_bytes);
  if (!r.ok()) return r.status();
  if (alarm_bits != nullptr) *alarm_bits = r->error_bits;
  return field.size_bytes == 2 ? r->data[0] | (r->data[1] << 8) : r->data[0];
}

StatusOr<ServoReply> WriteField(Bus& bus, int id, const Field& field, int value) {
  if (Status s = CheckValue(field, value); !s.ok()) return s;
  return field.size_bytes == 2 ? bus.Write2(id, field.address, value)
                               : bus.Write1(id, field.address, value);
}

StatusOr<int> ParseValue(const Field& field, std::string_view text) {
  if (field.unit == kBool) {
    if (text == "on") return 1;
    if (text == "off") return 0;
  }
  int value = 0;
  int base = 10;
  std::string_view digits = text;
  if (digits.size() > 2 && digits[0] == '0' && (digits[1] == 'x' || digits[1] == 'X')) {
    base = 16;
    digits.remove_prefix(2);
  }
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value, base);
  if (ec != std::errc() || end != digits.data() + digits.size()) {
    return InvalidArgumentError("expected a number" +
                                std::string(field.unit == kBool ? " or on/off" : "") + " for " +
                                std::string(field.name) + ", got '" + std::string(text) + "'");
  }
  return value;
}

}  // namespace armplan::dynamixel::ax18a
