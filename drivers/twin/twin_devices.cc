// Adapters from the twin to the device emulators, and its real-time runner.
#include "drivers/twin/twin_devices.h"

#include <chrono>
#include <cmath>

namespace armplan::twin {
namespace {
double WallS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

dynamixel::PlantState TwinServoPlant::Step(const dynamixel::PlantCommand& command, double) {
  OnCommand(command);
  return State();
}

dynamixel::PlantState TwinServoPlant::State() const {
  StatusOr<dynamixel::PlantState> s = twin_->ServoState(id_);
  return s.ok() ? *s : dynamixel::PlantState{};
}

void TwinServoPlant::OnCommand(const dynamixel::PlantCommand& command) {
  // An ID the twin lacks keeps the emulator's default state; nothing else to do with it.
  (void)twin_->SetServoCommand(id_, command);
}

void TwinRangeSource::Measure(double, const hokuyo::SensorParameters& sensor,
                              std::vector<std::uint32_t>* readings) {
  twin_->CastScan(sensor, readings);
}

TwinRunner::TwinRunner(std::shared_ptr<Twin> twin, RunnerOptions options)
    : twin_(std::move(twin)), options_(options) {
  start_wall_s_ = WallS();
  start_sim_s_ = twin_->time_s();
  thread_ = std::thread([this] { Run(); });
}

TwinRunner::~TwinRunner() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

double TwinRunner::achieved_speed_factor() const {
  const double wall = WallS() - start_wall_s_;
  return wall > 0 ? (twin_->time_s() - start_sim_s_) / wall : 0;
}

void TwinRunner::Run() {
  while (!stop_) {
    const double now_sim = twin_->time_s();
    double target = now_sim + options_.chunk_s;
    if (options_.speed_factor > 0) {
      const double due = start_sim_s_ + (WallS() - start_wall_s_) * options_.speed_factor;
      if (due < target) {
        // Ahead of the clock: sleep until the next chunk is due (1 ms at most, to stay
        // responsive to stop).
        const double wait_s = std::min((target - due) / options_.speed_factor, 0.001);
        std::this_thread::sleep_for(std::chrono::duration<double>(wait_s));
        continue;
      }
      target = std::min(due, now_sim + 10 * options_.chunk_s);
    }
    // Each chunk takes the twin's lock once, then lets the emulators in.
    twin_->AdvanceTo(target);
    if (options_.speed_factor <= 0) std::this_thread::yield();
  }
}

}  // namespace armplan::twin
