// The AX-18A control table by name (PROTOCOLS.md; ROBOTIS e-Manual, AX-18A): address, size,
// access, range and unit of every field, value checks before writing, and decoding of the
// direction-bit fields.
//
//   const Field* f = FindField("goal_position");
//   if (Status s = CheckValue(*f, 512); !s.ok()) ...
//   FormatValue(*f, 512)  // "512 ticks (150.1 deg)"
//   WriteField(bus, 3, *f, 512);  // checked, then written
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "common/status.h"
#include "drivers/dynamixel/bus.h"

namespace armplan::dynamixel::ax18a {

inline constexpr int kModelNumber = 18;
inline constexpr int kControlTableBytes = 50;  //!< Addresses 0..49.
inline constexpr int kFirstRamAddress = 24;
inline constexpr int kMaxPositionTicks = 1023;
inline constexpr double kDegPerTick = 300.0 / 1023.0;
inline constexpr double kRpmPerSpeedUnit = 0.111;
inline constexpr double kStallTorqueNm = 1.8;       //!< At 12 V.
inline constexpr double kNoLoadSpeedRpm = 97.0;     //!< At 12 V.
inline constexpr int kDirectionBit = 1 << 10;       //!< CW flag of present speed / load.

enum class Access { kReadOnly, kReadWrite };

//! How FormatValue shows a raw value.
enum class Unit {
  kRaw,            //!< A plain number or code.
  kTicks,          //!< Position: 0.293 deg per tick.
  kSpeed,          //!< 0.111 rpm per unit (0 = as fast as possible for moving speed).
  kSignedSpeed,    //!< As kSpeed, bit 10 set = turning CW.
  kSignedLoad,     //!< 0.1 % of max torque per unit, bit 10 set = load in the CW direction.
  kTorque,         //!< 0.1 % of stall torque per unit.
  kTwoMicroseconds,
  kDeciVolts,
  kCelsius,
  kBaudCode,       //!< bps = 2,000,000 / (v + 1).
  kErrorBits,      //!< Alarm masks: error-byte bits.
  kBool,
};

struct Field {
  std::string_view name;
  uint8_t address;
  uint8_t size_bytes;  //!< 1 or 2 (little-endian).
  Access access;
  int min_value;
  int max_value;
  int default_value;   //!< Factory value; for ID and goal/present position see the emulator.
  Unit unit;
  std::string_view description;
};

//! Every field, in address order.
std::span<const Field> ControlTable();
//! A field by name ("goal_position"), or nullptr.
const Field* FindField(std::string_view name);
//! The field that starts at address, or nullptr.
const Field* FieldAt(int address);
//! True for EEPROM addresses (0..23): kept across power cycles, refused while lock is set.
inline bool IsEeprom(int address) { return address < kFirstRamAddress; }

//! OK if the field can be written with value; otherwise says what was expected and what was got.
Status CheckValue(const Field& field, int value);
//! "512 ticks (150.1 deg)", "250 (500 us)", "0x24 (overload, overheating)", ...
std::string FormatValue(const Field& field, int raw);
//! Parses a user's value for a field: a number, or "on"/"off" for booleans. No range check.
StatusOr<int> ParseValue(const Field& field, std::string_view text);

//! A field's raw value from a servo (1 or 2 bytes as the field needs). Alarm bits, if any, go to
//! *alarm_bits when given.
StatusOr<int> ReadField(Bus& bus, int id, const Field& field, uint8_t* alarm_bits = nullptr);
//! Checks value against the field (read-only, range) and only then writes it.
StatusOr<ServoReply> WriteField(Bus& bus, int id, const Field& field, int value);

//! Present speed/load with bit 10 as the sign: CCW positive, CW negative (magnitude 0..1023).
inline int DecodeSigned(int raw) {
  const int magnitude = raw & 0x3FF;
  return (raw & kDirectionBit) ? -magnitude : magnitude;
}
//! Inverse of DecodeSigned; |value| is clamped to 1023.
inline int EncodeSigned(int value) {
  const int magnitude = value < 0 ? -value : value;
  return (magnitude > 1023 ? 1023 : magnitude) | (value < 0 ? kDirectionBit : 0);
}

//! The baud-register codes of the rates ROBOTIS lists for the AX series (1 Mbps ... 9615 bps).
inline constexpr int kStandardBaudCodes[] = {1, 3, 4, 7, 9, 16, 34, 103, 207};

//! Baud rate of a baud-register code [bit/s].
inline double BaudFromCode(int code) { return 2'000'000.0 / (code + 1); }

}  // namespace armplan::dynamixel::ax18a
