// Test rig: the real GrabController in lockstep with the MuJoCo twin (as the grab campaign,
// tests/perf/grab_campaign.cc, runs it): servo I/O straight to the twin's control tables, scans
// cast in the twin, a ManualClock whose advance steps the twin. Judged by the twin's truth.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "drivers/twin/twin.h"
#include "planner/model/servo_map.h"
#include "server/grab/clock.h"
#include "server/grab/grab_controller.h"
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
        c.goal_position_ticks = static_cast<int>(std::clamp<long>(
            std::lround(JointToTicksExact(model_.servo, s, goal_rad[j])), model_.servo.min_ticks,
            model_.servo.max_ticks));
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

//! One grab of the nearest cylinder in a twin scene, to place_m; then the twin's truth.
struct TwinGrab {
  StatusOr<GrabResult> result = Status(StatusCode::kInternal, "not run");
  std::vector<twin::ObjectState> objects;  //!< After a second of rest.
  std::vector<twin::TwinEvent> events;
  std::vector<GrabEvent> grab_events;
  double grip_s = -1, released_s = -1;  //!< Simulated time GRIP began, RELEASE ended.
  //! The events on object `name` (pushed, tipped, or an arm collision naming it), as text.
  std::string EventsOn(const std::string& name) const {
    std::string out;
    for (const twin::TwinEvent& e : events) {
      if (e.object == name || (e.kind == twin::EventKind::kCollision &&
                               e.detail.find(name) != std::string::npos)) {
        char t[32];
        std::snprintf(t, sizeof t, "t=%.2f ", e.time_s);
        out += std::string(" [") + t + twin::EventKindName(e.kind) + " " + e.object + " " +
               e.detail + "]";
      }
    }
    return out;
  }
};

inline TwinGrab RunTwinGrab(const ArmModel& model, const hokuyo::SceneFile& scene,
                            const Eigen::Vector2d& place_m, const GrabOptions& options = {}) {
  TwinGrab out;
  auto created = twin::Twin::Create(model, scene, {});
  if (!created.ok()) {
    out.result = created.status();
    return out;
  }
  twin::Twin& tw = **created;
  ManualClock clock(0);
  clock.SetOnAdvance([&](double, double to_s) { tw.AdvanceTo(to_s); });
  TwinServoIo io(model, tw);
  TwinScans scans(tw, clock);
  auto controller = GrabController::Create(model, io, &scans, clock, options);
  if (!controller.ok()) {
    out.result = controller.status();
    return out;
  }
  auto home = (*controller)->Home({});
  if (!home.ok() || home->outcome != GrabOutcome::kSucceeded) {
    out.result = home.ok() ? InternalError("home: " + home->message) : home.status();
    return out;
  }
  out.result = (*controller)->Grab(
      GrabRequest::Nearest(Eigen::Vector3d(place_m.x(), place_m.y(), 0)),
      [&](const GrabEvent& e) {
        out.grab_events.push_back(e);
        if (e.state == GrabState::kGrip && out.grip_s < 0) out.grip_s = e.time_s;
        if (e.previous == GrabState::kRelease && out.released_s < 0) out.released_s = e.time_s;
      });
  tw.Step(1.0);  // let it come to rest
  out.objects = tw.Objects();
  out.events = tw.DrainEvents();
  return out;
}

}  // namespace armplan::grab::testing
