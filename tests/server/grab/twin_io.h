// The grab's devices in lockstep with the MuJoCo twin, for tests and the grab campaign: servo I/O
// straight to the twin's control tables (TwinServoIo), one scan per call cast in the twin and
// converted like UrgDriver does (TwinScans, 25 ms of the clock each). The bus and the LIDAR
// driver between them are covered by the pty tests.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>
#include <numbers>
#include <vector>

#include "drivers/twin/twin.h"
#include "planner/model/servo_map.h"
#include "server/grab/clock.h"
#include "server/grab/scan_source.h"
#include "server/grab/servo_io.h"

namespace armplan::grab::testing {

class TwinServoIo final : public ServoIo {
 public:
  TwinServoIo(const ArmModel& model, twin::Twin& twin) : model_(model), twin_(twin) {
    for (const JointSpec& j : model_.joints) {
      for (const ServoSpec& s : j.servos) {
        dynamixel::PlantCommand c;
        c.torque_enabled = true;
        c.goal_position_ticks = static_cast<int>(std::lround(
            twin_.ServoState(s.id).ok() ? twin_.ServoState(s.id)->position_ticks : 512));
        commands_[s.id] = c;
        (void)twin_.SetServoCommand(s.id, c);
      }
    }
  }
  Status WriteGoals(const JointVector& goal_rad,
                    const std::array<int, kNumJoints>& speeds) override {
    for (std::size_t j = 0; j < kNumJoints; ++j) {
      for (const ServoSpec& s : model_.joints[j].servos) {
        dynamixel::PlantCommand& c = commands_[s.id];
        c.goal_position_ticks = static_cast<int>(
            std::clamp<long>(std::lround(JointToTicksExact(model_.servo, s, goal_rad[j])),
                             model_.servo.min_ticks, model_.servo.max_ticks));
        c.moving_speed = speeds[j];
        if (Status st = twin_.SetServoCommand(s.id, c); !st.ok()) return st;
      }
    }
    return OkStatus();
  }
  StatusOr<dynamixel::ArmFeedback> ReadFeedback() override {
    dynamixel::ArmFeedback fb;
    const double units_per_tick_s =
        model_.servo.rad_per_tick() * 60.0 / (2 * std::numbers::pi) / 0.111;
    for (std::size_t j = 0; j < kNumJoints; ++j) {
      double first = 0;
      for (std::size_t k = 0; k < model_.joints[j].servos.size(); ++k) {
        const ServoSpec& s = model_.joints[j].servos[k];
        StatusOr<dynamixel::PlantState> p = twin_.ServoState(s.id);
        if (!p.ok()) return p.status();
        dynamixel::ServoFeedback f;
        f.id = s.id;
        f.position_ticks = static_cast<int>(std::lround(p->position_ticks));
        f.speed = static_cast<int>(std::lround(p->speed_ticks_per_s * units_per_tick_s));
        f.load = static_cast<int>(std::lround(p->load_fraction * 1023));
        const double rad = TicksToJoint(model_.servo, s, f.position_ticks);
        if (k == 0) {
          first = rad;
          fb.joints_rad[j] = rad;
        } else {
          fb.max_pair_mismatch_rad = std::max(fb.max_pair_mismatch_rad, std::abs(rad - first));
        }
        fb.servos.push_back(f);
      }
    }
    return fb;
  }
  Status SetTorqueEnabled(bool enabled) override {
    for (auto& [id, c] : commands_) {
      c.torque_enabled = enabled;
      if (Status s = twin_.SetServoCommand(id, c); !s.ok()) return s;
    }
    return OkStatus();
  }

 private:
  const ArmModel& model_;
  twin::Twin& twin_;
  std::map<int, dynamixel::PlantCommand> commands_;
};

class TwinScans final : public ScanSource {
 public:
  TwinScans(twin::Twin& twin, Clock& clock) : twin_(twin), clock_(clock) {}
  StatusOr<perception::LaserScan> NextScan() override {
    clock_.SleepUntil(clock_.NowS() + 0.025);  // a scan takes 25 ms of the sensor's time
    std::vector<std::uint32_t> raw;
    twin_.CastScan(sensor_, &raw);
    perception::LaserScan scan;
    const double step = 2 * std::numbers::pi / sensor_.ares;
    scan.angle_increment_rad = step;
    scan.angle_min_rad = (sensor_.amin - sensor_.afrt) * step;
    scan.angle_max_rad = scan.angle_min_rad + (static_cast<double>(raw.size()) - 1) * step;
    scan.range_min_m = sensor_.dmin_mm / 1000.0;
    scan.range_max_m = sensor_.dmax_mm / 1000.0;
    scan.scan_time_s = 0.025;
    scan.ranges_m.resize(raw.size());
    for (std::size_t i = 0; i < raw.size(); ++i) {
      scan.ranges_m[i] = raw[i] < static_cast<std::uint32_t>(sensor_.dmin_mm)
                             ? std::numeric_limits<double>::quiet_NaN()
                             : raw[i] / 1000.0;
    }
    scan.stamp_s = clock_.NowS();
    return scan;
  }

 private:
  twin::Twin& twin_;
  Clock& clock_;
  hokuyo::SensorParameters sensor_;
};

}  // namespace armplan::grab::testing
