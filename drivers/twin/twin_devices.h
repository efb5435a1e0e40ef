// The twin behind the two device emulators: a Dynamixel Plant per servo, a LIDAR RangeSource,
// and a runner thread that steps the physics in real time (or k times faster).
//
//   auto twin = std::shared_ptr<Twin>(std::move(*Twin::Create(model, scene)));
//   bus->SetPlant(2, std::make_unique<TwinServoPlant>(twin, 2));
//   hokuyo::Emulator::Start({...}, std::make_unique<TwinRangeSource>(twin));
//   TwinRunner runner(twin, {.speed_factor = 1.0});   // steps until destroyed
#pragma once

#include <atomic>
#include <memory>
#include <thread>

#include "drivers/dynamixel/emulator.h"
#include "drivers/hokuyo/emulator.h"
#include "drivers/twin/twin.h"

namespace armplan::twin {

//! One servo of the twin as the Dynamixel emulator's plant. The physics runs on the twin's own
//! clock (a TwinRunner, or a lockstep caller), so Step() passes the command on and reports the
//! twin's state; it does not advance time itself.
class TwinServoPlant : public dynamixel::Plant {
 public:
  TwinServoPlant(std::shared_ptr<Twin> twin, int id) : twin_(std::move(twin)), id_(id) {}
  dynamixel::PlantState Step(const dynamixel::PlantCommand& command, double dt_s) override;
  dynamixel::PlantState State() const override;
  void OnCommand(const dynamixel::PlantCommand& command) override;

 private:
  std::shared_ptr<Twin> twin_;
  int id_;
};

//! The twin's LIDAR as the Hokuyo emulator's range source: 1081 rays cast in the world at the
//! LIDAR pose, with the scene's noise model, at the emulator's scan rate (40 Hz).
class TwinRangeSource : public hokuyo::RangeSource {
 public:
  explicit TwinRangeSource(std::shared_ptr<Twin> twin) : twin_(std::move(twin)) {}
  void Measure(double scan_start_s, const hokuyo::SensorParameters& sensor,
               std::vector<std::uint32_t>* readings) override;

 private:
  std::shared_ptr<Twin> twin_;
};

struct RunnerOptions {
  //! Simulated seconds per wall-clock second: 1 = real time; k > 1 = k times faster; 0 = as
  //! fast as the machine steps.
  double speed_factor = 1.0;
  double chunk_s = 0.002;  //!< Simulated time stepped per lock of the twin [s].
};

//! Steps a twin on a thread until destroyed.
class TwinRunner {
 public:
  TwinRunner(std::shared_ptr<Twin> twin, RunnerOptions options);
  ~TwinRunner();
  TwinRunner(const TwinRunner&) = delete;
  TwinRunner& operator=(const TwinRunner&) = delete;
  //! Simulated seconds per wall second over the run so far.
  double achieved_speed_factor() const;

 private:
  void Run();
  std::shared_ptr<Twin> twin_;
  RunnerOptions options_;
  std::atomic<bool> stop_{false};
  double start_wall_s_ = 0, start_sim_s_ = 0;
  std::thread thread_;
};

}  // namespace armplan::twin
