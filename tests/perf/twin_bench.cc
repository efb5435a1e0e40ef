// MuJoCo twin speed (PERFORMANCE.md: twin.realtime_factor >= 10): simulated seconds per wall
// second in lockstep with what the emulators ask of it - 7 servos commanded and read at a
// 100 Hz bus cycle (the Plant interface calls), a 1081-ray scan at 40 Hz - over the default
// scene while the arm sweeps.
//
//   build/tests/perf/armplan_bench_twin [--quick] [--metrics_out=FILE]
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>

#include "drivers/twin/twin.h"
#include "planner/model/arm_config.h"
#include "tests/perf/bench_metrics.h"

namespace {

using armplan::twin::Twin;

struct Setup {
  armplan::ArmModel model;
  armplan::hokuyo::SceneFile scene;
};

Setup Load() {
  auto model = armplan::LoadArmModel(ARMPLAN_SOURCE_DIR "/config/crustcrawler_ax18a.yaml");
  auto scene = armplan::hokuyo::LoadSceneFile(ARMPLAN_SOURCE_DIR "/config/scenes/default.yaml");
  if (!model.ok() || !scene.ok()) {
    std::fprintf(stderr, "cannot load the reference config or scene\n");
    std::exit(1);
  }
  return {*model, *scene};
}

struct Figures {
  double realtime_factor = 0;
  double physics_only_factor = 0;
  armplan::bench::Distribution scan_us;
};

// Runs sim_s simulated seconds; with_devices adds the bus cycle and the scans.
double Run(const Setup& s, double sim_s, bool with_devices, std::vector<double>* scan_ns) {
  auto twin = Twin::Create(s.model, s.scene);
  if (!twin.ok()) {
    std::fprintf(stderr, "%s\n", twin.status().ToString().c_str());
    std::exit(1);
  }
  const armplan::hokuyo::SensorParameters sensor;
  std::vector<std::uint32_t> readings;
  const std::vector<int> ids = (*twin)->ServoIds();
  constexpr double kBusPeriodS = 0.01, kScanPeriodS = 0.025;
  double next_scan_s = 0;
  const double start = armplan::bench::NowSeconds();
  for (double t = kBusPeriodS; t <= sim_s + 1e-9; t += kBusPeriodS) {
    // The base and shoulder sweep +-0.5 rad at 0.5 Hz (goal ticks as the driver would send).
    armplan::JointVector q = s.model.neutral_rad;
    q[0] = 0.5 * std::sin(2 * M_PI * 0.5 * t);
    q[1] = 0.3 * std::sin(2 * M_PI * 0.5 * t);
    auto goals = armplan::JointsToServoGoals(s.model, q);
    if (with_devices && goals.ok()) {
      for (const armplan::ServoGoal& g : *goals) {
        armplan::dynamixel::PlantCommand c;
        c.goal_position_ticks = g.ticks;
        c.torque_enabled = true;
        (void)(*twin)->SetServoCommand(g.id, c);
      }
      for (int id : ids) benchmark::DoNotOptimize((*twin)->ServoState(id));
    } else if (goals.ok()) {
      (void)(*twin)->CommandJoints(q, 0, 1023);
    }
    (*twin)->AdvanceTo(t);
    if (with_devices && t >= next_scan_s) {
      const double t0 = armplan::bench::NowSeconds();
      (*twin)->CastScan(sensor, &readings);
      scan_ns->push_back((armplan::bench::NowSeconds() - t0) * 1e9);
      next_scan_s += kScanPeriodS;
    }
  }
  return sim_s / (armplan::bench::NowSeconds() - start);
}

void BM_Scan(benchmark::State& state) {
  static const Setup s = Load();
  auto twin = Twin::Create(s.model, s.scene);
  const armplan::hokuyo::SensorParameters sensor;
  std::vector<std::uint32_t> readings;
  for (auto _ : state) (*twin)->CastScan(sensor, &readings);
}
BENCHMARK(BM_Scan)->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) {
  return armplan::bench::Main(argc, argv, [] {
    const Setup s = Load();
    const double sim_s = armplan::bench::Quick() ? 5.0 : 20.0;
    std::vector<double> scan_ns, unused;
    const double factor = Run(s, sim_s, true, &scan_ns);
    const double physics = Run(s, sim_s, false, &unused);
    const armplan::bench::Distribution scan = armplan::bench::Summarize(scan_ns);
    using armplan::bench::Metric;
    Metric("twin.realtime_factor", factor, "ratio",
           "simulated s per wall s: 7 servos at a 100 Hz bus cycle, 1081 rays at 40 Hz");
    Metric("twin.physics_realtime_factor", physics, "ratio",
           "the same without the bus cycle and the scans");
    Metric("twin.scan_median_us", scan.median / 1e3, "us", "one 1081-ray scan, median");
    Metric("twin.scan_p99_us", scan.p99 / 1e3, "us", "one 1081-ray scan, p99");
  });
}
