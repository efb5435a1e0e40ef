// Test rig for lockstep runs: the arm's seven servos as dynamixel::FirstOrderPlant objects behind
// ServoIo, stepped by a ManualClock (the way the twin's campaign will step MuJoCo), and scans
// ray-cast from a PlanarScene at the clock's time. Deterministic and faster than real time.
#pragma once

#include <cmath>
#include <map>
#include <mutex>
#include <numbers>
#include <random>

#include "drivers/dynamixel/emulator.h"
#include "planner/model/servo_map.h"
#include "planner/perception/planar_scene.h"
#include "server/grab/clock.h"
#include "server/grab/scan_source.h"
#include "server/grab/servo_io.h"
#include "tests/planner/perception/synthetic_scan.h"

namespace armplan::grab::testing {

class LockstepArm final : public ServoIo {
 public:
  LockstepArm(const ArmModel& model, ManualClock& clock) : model_(model) {
    for (const JointSpec& j : model.joints) {
      for (const ServoSpec& s : j.servos) servos_[s.id] = {s, dynamixel::FirstOrderPlant(512), {}};
    }
    clock.SetOnAdvance([this](double from_s, double to_s) { Advance(to_s - from_s); });
  }

  Status WriteGoals(const JointVector& goal_rad,
                    const std::array<int, kNumJoints>& speeds) override {
    StatusOr<std::vector<ServoGoal>> goals = JointsToServoGoals(model_, goal_rad);
    if (!goals.ok()) return goals.status();
    std::lock_guard<std::mutex> lock(mutex_);
    for (const ServoGoal& g : *goals) {
      Servo& s = servos_.at(g.id);
      s.command.goal_position_ticks = g.ticks;
      s.command.moving_speed = speeds[JointOf(g.id)];
    }
    ++writes_;
    return OkStatus();
  }
  StatusOr<dynamixel::ArmFeedback> ReadFeedback() override {
    std::lock_guard<std::mutex> lock(mutex_);
    dynamixel::ArmFeedback fb;
    for (std::size_t j = 0; j < kNumJoints; ++j) {
      for (std::size_t k = 0; k < model_.joints[j].servos.size(); ++k) {
        const ServoSpec& spec = model_.joints[j].servos[k];
        if (spec.id == silent_id_) {
          return DeadlineExceededError("READ to servo " + std::to_string(spec.id) +
                                       " failed after 3 attempts: no reply");
        }
        const dynamixel::PlantState st = servos_.at(spec.id).plant.State();
        dynamixel::ServoFeedback f;
        f.id = spec.id;
        f.position_ticks = static_cast<int>(std::lround(st.position_ticks));
        f.load = static_cast<int>(std::lround(st.load_fraction * 1023));
        if (k == 0) fb.joints_rad[j] = TicksToJoint(model_.servo, spec, f.position_ticks);
        fb.servos.push_back(f);
      }
    }
    return fb;
  }
  Status SetTorqueEnabled(bool enabled) override {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto& [id, s] : servos_) s.command.torque_enabled = enabled;
    return OkStatus();
  }

  void Silence(int id) {
    std::lock_guard<std::mutex> lock(mutex_);
    silent_id_ = id;
  }
  dynamixel::FirstOrderPlant& plant(int id) { return servos_.at(id).plant; }
  int writes() {
    std::lock_guard<std::mutex> lock(mutex_);
    return writes_;
  }
  double simulated_s() {
    std::lock_guard<std::mutex> lock(mutex_);
    return simulated_s_;
  }

 private:
  struct Servo {
    ServoSpec spec;
    dynamixel::FirstOrderPlant plant;
    dynamixel::PlantCommand command;
  };
  std::size_t JointOf(int id) const {
    for (std::size_t j = 0; j < kNumJoints; ++j) {
      for (const ServoSpec& s : model_.joints[j].servos) {
        if (s.id == id) return j;
      }
    }
    return 0;
  }
  void Advance(double dt_s) {
    std::lock_guard<std::mutex> lock(mutex_);
    // 1 ms steps: well below the plants' 20 ms time constant.
    for (double left = dt_s; left > 1e-12; left -= 1e-3) {
      const double h = std::min(1e-3, left);
      for (auto& [id, s] : servos_) s.plant.Step(s.command, h);
      simulated_s_ += h;
    }
  }

  const ArmModel& model_;
  std::mutex mutex_;
  std::map<int, Servo> servos_;
  int writes_ = 0;
  int silent_id_ = -1;
  double simulated_s_ = 0;
};

//! UTM-30LX-shaped scans (1081 rays over 270 degrees) ray-cast from a scene in the LIDAR frame.
class CastScanSource final : public ScanSource {
 public:
  CastScanSource(perception::PlanarScene scene, Clock& clock)
      : scene_(std::move(scene)), clock_(clock) {}
  StatusOr<perception::LaserScan> NextScan() override {
    perception::LaserScan scan = perception::testing::SyntheticScan(scene_, {.sigma_m = 0}, rng_);
    scan.stamp_s = clock_.NowS();
    return scan;
  }

 private:
  perception::PlanarScene scene_;
  Clock& clock_;
  std::mt19937_64 rng_{1};  // unused at sigma 0
};

}  // namespace armplan::grab::testing
