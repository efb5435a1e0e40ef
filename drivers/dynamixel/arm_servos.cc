// Joint-level access to the arm's AX-18A servos.
#include "drivers/dynamixel/arm_servos.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

#include "common/str_format.h"
#include "drivers/dynamixel/ax18a.h"

namespace armplan::dynamixel {
namespace {

constexpr int kAddrModel = 0, kAddrReturnDelay = 5, kAddrStatusReturnLevel = 16;
constexpr int kAddrTorqueEnable = 24, kAddrGoal = 30, kAddrMovingSpeed = 32, kAddrPresent = 36;
constexpr int kAddrMaxTorque = 14, kAddrTorqueLimit = 34, kAddrAlarmShutdown = 18;

// Status return level and return delay of one servo; false with the reason on a failed read.
bool ReadLevels(Bus& bus, int id, int* level, int* delay_code, std::string* problem) {
  StatusOr<int> srl = bus.Read1(id, kAddrStatusReturnLevel);
  StatusOr<int> delay = bus.Read1(id, kAddrReturnDelay);
  if (!srl.ok() || !delay.ok()) {
    *problem = (!srl.ok() ? srl.status() : delay.status()).message();
    return false;
  }
  *level = *srl;
  *delay_code = *delay;
  return true;
}

// Step 1: the ping, the model and the levels the servo has; false (s->problem says why) stops
// its configuration.
bool ReadStartupState(Bus& bus, ServoStartup* s) {
  const int id = s->id;
  StatusOr<ServoReply> ping = bus.Ping(id);
  if (!ping.ok()) {
    s->problem = ping.status().message();
    return false;
  }
  s->answered = true;
  s->alarm_bits = ping->error_bits;
  // READ goes unanswered at status return level 0: then that is the level it has.
  bus.SetStatusReturnLevel(id, 2);
  StatusOr<ServoReply> head = bus.Read(id, kAddrModel, 3);
  if (head.ok()) {
    s->model_number = head->data[0] | (head->data[1] << 8);
    s->firmware_version = head->data[2];
    return ReadLevels(bus, id, &s->status_return_level_before, &s->return_delay_before,
                      &s->problem);
  }
  if (head.status().code() == StatusCode::kDeadlineExceeded) {
    s->status_return_level_before = 0;
    return true;
  }
  s->problem = head.status().message();
  return false;
}

// Step 2: writes the return delay, then the status return level if it differs.
bool WriteLevels(Bus& bus, const ArmServosOptions& options, ServoStartup* s) {
  const int id = s->id;
  bus.SetStatusReturnLevel(id, s->status_return_level_before);
  if (StatusOr<ServoReply> w = bus.Write1(id, kAddrReturnDelay, options.return_delay_code);
      !w.ok()) {
    s->problem = w.status().message();
    return false;
  }
  if (s->status_return_level_before != options.status_return_level) {
    // Whether the reply to this write follows the old or the new level is not documented:
    // expect none, and let the next transaction's input flush drop one that does come.
    bus.SetStatusReturnLevel(id, 0);
    if (StatusOr<ServoReply> w =
            bus.Write1(id, kAddrStatusReturnLevel, options.status_return_level);
        !w.ok()) {
      s->problem = w.status().message();
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  bus.SetStatusReturnLevel(id, options.status_return_level);
  return true;
}

// Step 3: reads the levels back (when the new status return level lets the servo answer).
bool VerifyLevels(Bus& bus, const ArmServosOptions& options, ServoStartup* s) {
  if (options.status_return_level < 1) {
    s->status_return_level_after = 0;
    s->return_delay_after = options.return_delay_code;  // written, not verifiable at level 0
    return true;
  }
  if (!ReadLevels(bus, s->id, &s->status_return_level_after, &s->return_delay_after, &s->problem)) {
    return false;
  }
  if (s->status_return_level_after != options.status_return_level ||
      s->return_delay_after != options.return_delay_code) {
    s->problem = StrFormat(
        "read back status return level %d and return delay %d; expected %d "
        "and %d",
        s->status_return_level_after, s->return_delay_after, options.status_return_level,
        options.return_delay_code);
  }
  return true;
}

// Step 4 (the gripper servo only): its Alarm Shutdown, written (EEPROM) and read back only when
// it differs.
bool WriteAlarmShutdown(Bus& bus, int alarm_shutdown, ServoStartup* s) {
  const auto read = [&](int* out) {
    StatusOr<int> r = bus.Read1(s->id, kAddrAlarmShutdown);
    if (!r.ok()) s->problem = r.status().message();
    *out = r.ok() ? *r : -1;
    return r.ok();
  };
  if (!read(&s->alarm_shutdown_before)) return false;
  s->alarm_shutdown_after = s->alarm_shutdown_before;
  if (s->alarm_shutdown_before == alarm_shutdown) return true;
  if (StatusOr<ServoReply> w = bus.Write1(s->id, kAddrAlarmShutdown, alarm_shutdown); !w.ok()) {
    s->problem = w.status().message();
    return false;
  }
  if (!read(&s->alarm_shutdown_after)) return false;
  if (s->alarm_shutdown_after != alarm_shutdown) {
    s->problem = StrFormat("read back alarm shutdown 0x%02x; expected 0x%02x",
                           s->alarm_shutdown_after, alarm_shutdown);
  }
  return true;
}

// One servo's startup: the three steps in order (the fourth for the gripper), then the model
// check.
ServoStartup ConfigureServo(Bus& bus, int id, bool gripper, const ArmServosOptions& options) {
  ServoStartup s;
  s.id = id;
  if (!ReadStartupState(bus, &s) || !WriteLevels(bus, options, &s) ||
      !VerifyLevels(bus, options, &s)) {
    return s;
  }
  // Register 18 can be read back only when the servo answers READ.
  if (gripper && options.gripper_alarm_shutdown >= 0 && options.status_return_level >= 1 &&
      !WriteAlarmShutdown(bus, options.gripper_alarm_shutdown, &s)) {
    return s;
  }
  if (s.problem.empty() && s.model_number != 0 && s.model_number != ax18a::kModelNumber) {
    s.problem =
        StrFormat("expected model number %d (AX-18A), got %d", ax18a::kModelNumber, s.model_number);
  }
  return s;
}

}  // namespace

bool StartupReport::all_ok() const {
  for (const ServoStartup& s : servos) {
    if (!s.problem.empty()) return false;
  }
  return true;
}

std::string StartupReport::ToString() const {
  std::string out;
  for (const ServoStartup& s : servos) {
    if (!s.answered) {
      out += StrFormat("servo %d: %s\n", s.id, s.problem.c_str());
      continue;
    }
    out += StrFormat(
        "servo %d: %s (model %d, firmware %d); return delay %d us -> %d us; status "
        "return level %d -> %d",
        s.id, s.model_number == ax18a::kModelNumber ? "AX-18A" : "not an AX-18A", s.model_number,
        s.firmware_version, 2 * s.return_delay_before, 2 * s.return_delay_after,
        s.status_return_level_before, s.status_return_level_after);
    if (s.alarm_shutdown_after >= 0) {
      out += StrFormat("; alarm shutdown 0x%02x -> 0x%02x", s.alarm_shutdown_before,
                       s.alarm_shutdown_after);
    }
    if (s.alarm_bits) out += "; alarms: " + DescribeErrorBits(s.alarm_bits);
    if (!s.problem.empty()) out += "; PROBLEM: " + s.problem;
    out += "\n";
  }
  return out;
}

ArmServos::ArmServos(Bus& bus, const ArmModel& model, ArmServosOptions options)
    : bus_(bus), model_(model), options_(options) {}

std::vector<int> ArmServos::ServoIds() const {
  std::vector<int> ids;
  for (const JointSpec& j : model_.joints) {
    for (const ServoSpec& s : j.servos) ids.push_back(s.id);
  }
  return ids;
}

StatusOr<StartupReport> ArmServos::Configure() {
  if (options_.return_delay_code < 0 || options_.return_delay_code > 254) {
    return InvalidArgumentError(
        StrFormat("return_delay_code: expected 0..254, got %d", options_.return_delay_code));
  }
  if (options_.status_return_level < 0 || options_.status_return_level > 2) {
    return InvalidArgumentError(
        StrFormat("status_return_level: expected 0..2, got %d", options_.status_return_level));
  }
  if (options_.gripper_alarm_shutdown > 127) {
    return InvalidArgumentError(
        StrFormat("gripper_alarm_shutdown: expected -1 (leave it) or 0..127, got %d",
                  options_.gripper_alarm_shutdown));
  }
  const int gripper_id = model_.joints[static_cast<std::size_t>(Joint::kGripper)].servos.front().id;
  StartupReport report;
  for (int id : ServoIds()) {
    report.servos.push_back(ConfigureServo(bus_, id, id == gripper_id, options_));
  }
  return report;
}

Status ArmServos::SetGoalJoints(const JointVector& q_rad) {
  StatusOr<std::vector<ServoGoal>> goals = JointsToServoGoals(model_, q_rad);
  if (!goals.ok()) return goals.status();
  std::vector<SyncWriteEntry> entries;
  entries.reserve(goals->size());
  for (const ServoGoal& g : *goals) {
    entries.push_back({static_cast<uint8_t>(g.id),
                       {static_cast<uint8_t>(g.ticks & 0xFF), static_cast<uint8_t>(g.ticks >> 8)}});
  }
  return bus_.SyncWrite(kAddrGoal, 2, entries);
}

Status ArmServos::SetGoalJointsAndSpeeds(const JointVector& q_rad,
                                         const std::array<int, kNumJoints>& moving_speed_units) {
  for (std::size_t j = 0; j < kNumJoints; ++j) {
    if (moving_speed_units[j] < 0 || moving_speed_units[j] > 1023) {
      return InvalidArgumentError(StrFormat("moving speed of %s: expected 0..1023 units, got %d",
                                            std::string(JointName(j)).c_str(),
                                            moving_speed_units[j]));
    }
  }
  StatusOr<std::vector<ServoGoal>> goals = JointsToServoGoals(model_, q_rad);
  if (!goals.ok()) return goals.status();
  // JointsToServoGoals lists servos in config order, joint by joint.
  std::vector<int> speed_of_servo;
  for (std::size_t j = 0; j < kNumJoints; ++j) {
    for (std::size_t k = 0; k < model_.joints[j].servos.size(); ++k) {
      speed_of_servo.push_back(moving_speed_units[j]);
    }
  }
  std::vector<SyncWriteEntry> entries;
  entries.reserve(goals->size());
  for (std::size_t i = 0; i < goals->size(); ++i) {
    const ServoGoal& g = (*goals)[i];
    const int v = speed_of_servo[i];
    entries.push_back({static_cast<uint8_t>(g.id),
                       {static_cast<uint8_t>(g.ticks & 0xFF), static_cast<uint8_t>(g.ticks >> 8),
                        static_cast<uint8_t>(v & 0xFF), static_cast<uint8_t>(v >> 8)}});
  }
  return bus_.SyncWrite(kAddrGoal, 4, entries);
}

Status ArmServos::SetMovingSpeed(int moving_speed) {
  if (Status s = ax18a::CheckValue(*ax18a::FindField("moving_speed"), moving_speed); !s.ok()) {
    return s;
  }
  std::vector<SyncWriteEntry> entries;
  for (int id : ServoIds()) {
    entries.push_back(
        {static_cast<uint8_t>(id),
         {static_cast<uint8_t>(moving_speed & 0xFF), static_cast<uint8_t>(moving_speed >> 8)}});
  }
  return bus_.SyncWrite(kAddrMovingSpeed, 2, entries);
}

Status ArmServos::SetTorqueEnabled(bool enabled) {
  if (enabled) {
    // An alarm shutdown (a condition named in register 18: overload, overheating) left the
    // torque limit at 0, and torque on would still be limp: back to its power-up value first,
    // the servo's Max Torque (EEPROM).
    std::vector<SyncWriteEntry> limits;
    for (int id : ServoIds()) {
      StatusOr<ServoReply> r = bus_.Read(id, kAddrMaxTorque, 2);
      if (!r.ok()) return r.status();
      limits.push_back({static_cast<uint8_t>(id), {r->data[0], r->data[1]}});
    }
    if (Status s = bus_.SyncWrite(kAddrTorqueLimit, 2, limits); !s.ok()) return s;
  }
  std::vector<SyncWriteEntry> entries;
  for (int id : ServoIds())
    entries.push_back({static_cast<uint8_t>(id), {enabled ? uint8_t{1} : uint8_t{0}}});
  return bus_.SyncWrite(kAddrTorqueEnable, 1, entries);
}

StatusOr<ArmFeedback> ArmServos::ReadFeedback() {
  ArmFeedback fb;
  for (std::size_t j = 0; j < kNumJoints; ++j) {
    const JointSpec& joint = model_.joints[j];
    double first_rad = 0;
    for (std::size_t k = 0; k < joint.servos.size(); ++k) {
      const ServoSpec& spec = joint.servos[k];
      StatusOr<ServoReply> r = bus_.Read(spec.id, kAddrPresent, 6);
      if (!r.ok()) return r.status();
      ServoFeedback s;
      s.id = spec.id;
      s.position_ticks = r->data[0] | (r->data[1] << 8);
      s.speed = ax18a::DecodeSigned(r->data[2] | (r->data[3] << 8));
      s.load = ax18a::DecodeSigned(r->data[4] | (r->data[5] << 8));
      s.alarm_bits = r->error_bits;
      const double rad = TicksToJoint(model_.servo, spec, s.position_ticks);
      if (k == 0) {
        first_rad = rad;
        fb.joints_rad[j] = rad;
      } else {
        fb.max_pair_mismatch_rad = std::max(fb.max_pair_mismatch_rad, std::abs(rad - first_rad));
      }
      fb.servos.push_back(s);
    }
  }
  return fb;
}

}  // namespace armplan::dynamixel
