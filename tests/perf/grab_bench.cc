// Control-loop figures of the executor and the grab state machine (docs/GRAB.md): the time one
// control cycle takes on the baud-timed bus emulator (its headroom within the 20 ms period), how
// long Stop takes to take effect over a real pty, and how much faster than real time a whole
// grab runs in lockstep on a ManualClock.
//
//   build/tests/perf/armplan_bench_grab [--quick] [--metrics_out=FILE]
#include <benchmark/benchmark.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <thread>
#include <cstdlib>
#include <memory>
#include <vector>

#include "drivers/dynamixel/arm_servos.h"
#include "drivers/dynamixel/emulator.h"
#include "planner/model/arm_config.h"
#include "planner/motion/time_parameterization.h"
#include "server/grab/executor.h"
#include "server/grab/grab_controller.h"
#include "tests/perf/bench_metrics.h"
#include "tests/server/grab/lockstep_arm.h"

namespace {

using namespace armplan;

ArmModel Model() {
  StatusOr<ArmModel> m = LoadArmModel(ARMPLAN_SOURCE_DIR "/config/crustcrawler_ax18a.yaml");
  if (!m.ok()) {
    std::fprintf(stderr, "%s\n", m.status().ToString().c_str());
    std::exit(1);
  }
  return *m;
}

template <typename T>
T Must(StatusOr<T> v) {
  if (!v.ok()) {
    std::fprintf(stderr, "%s\n", v.status().ToString().c_str());
    std::exit(1);
  }
  return std::move(*v);
}

struct Rig {
  std::unique_ptr<dynamixel::Emulator> emulator;
  std::unique_ptr<dynamixel::Bus> bus;
  std::unique_ptr<dynamixel::ArmServos> servos;
  std::unique_ptr<grab::ArmServosIo> io;
};

Rig StartRig(const ArmModel& model, bool baud_timing) {
  Rig r;
  dynamixel::EmulatorOptions eo;
  eo.baud_timing = baud_timing;
  eo.return_delay_code = 0;
  r.emulator = Must(dynamixel::Emulator::Start(eo));
  r.bus = std::make_unique<dynamixel::Bus>(
      Must(serial::Port::Open(r.emulator->slave_path(), 1'000'000)),
      dynamixel::BusOptions{.latency_allowance_s = 0.02});
  r.servos = std::make_unique<dynamixel::ArmServos>(*r.bus, model);
  r.io = std::make_unique<grab::ArmServosIo>(*r.servos);
  if (!r.io->SetTorqueEnabled(true).ok()) std::exit(1);
  return r;
}

void BM_LimitCheckAndSegments(benchmark::State& state) {
  static const ArmModel model = Model();
  const motion::JointTrajectory t = Must(motion::TimeParameterize(
      {{0, 0, 0, 0}, {1.0, 0.5, 1.0, 0.5}}, motion::LimitsFromModel(model, 0.5, 0.5), 0.02));
  for (auto _ : state) benchmark::DoNotOptimize(motion::ToServoSegments(t));
}
BENCHMARK(BM_LimitCheckAndSegments);

}  // namespace

int main(int argc, char** argv) {
  return bench::Main(argc, argv, [] {
    using bench::Metric;
    const ArmModel model = Model();

    // One executor cycle's bus work: the 4-byte goal+speed SYNC_WRITE and 7 six-byte READs.
    {
      Rig rig = StartRig(model, /*baud_timing=*/true);
      const int n = bench::Quick() ? 300 : 2000;
      std::array<int, kNumJoints> speeds{100, 100, 100, 100, 100};
      const bench::Distribution d = bench::TimeEach(n, [&](int i) {
        const double a = 0.2 * std::sin(0.01 * i);
        if (!rig.io->WriteGoals({a, a, a, a, 0.3}, speeds).ok() || !rig.io->ReadFeedback().ok()) {
          std::fprintf(stderr, "cycle %d failed\n", i);
        }
      });
      Metric("grab.cycle_io_median_us", d.median / 1e3, "us",
             "executor cycle bus work: SYNC_WRITE goals+speeds + 7 READs of 6 bytes, baud-timed "
             "emulator at 1 Mbps, return delay 0");
      Metric("grab.cycle_io_p99_us", d.p99 / 1e3, "us", "same, p99");
      Metric("grab.cycle_headroom", 0.02 / (d.p99 / 1e9), "ratio",
             "20 ms control period / p99 cycle bus work");
    }

    // Stop latency over the pty with the real clock: RequestStop to Execute's return.
    {
      Rig rig = StartRig(model, /*baud_timing=*/false);
      grab::SteadyClock clock;
      grab::TrajectoryExecutor exec(model, *rig.io, clock, {});
      std::vector<double> latencies_s;
      const int trials = bench::Quick() ? 5 : 20;
      for (int k = 0; k < trials; ++k) {
        exec.ClearStop();
        const dynamixel::ArmFeedback fb = Must(rig.io->ReadFeedback());
        const ArmJoints from{fb.joints_rad[0], fb.joints_rad[1], fb.joints_rad[2], fb.joints_rad[3]};
        const ArmJoints to{k % 2 ? 0.0 : 0.8, 0.3, 0.6, 0.0};
        const motion::JointTrajectory t = Must(
            motion::TimeParameterize({from, to}, motion::LimitsFromModel(model, 0.3, 0.3), 0.02));
        // Stop from another thread at an arbitrary moment of the motion, as the Stop RPC does.
        std::atomic<double> requested_s{0};
        std::thread stopper([&] {
          std::this_thread::sleep_for(std::chrono::milliseconds(100 + 13 * k));
          requested_s = clock.NowS();
          exec.RequestStop(grab::StopMode::kHoldPosition);
        });
        const grab::ExecutionResult r = exec.Execute(t, 0.3);
        stopper.join();
        if (r.code != grab::ExecutionCode::kStopped) {
          std::fprintf(stderr, "stop trial %d: %s\n", k, grab::ExecutionCodeName(r.code));
          continue;
        }
        latencies_s.push_back(clock.NowS() - requested_s);
      }
      const bench::Distribution d = bench::Summarize(latencies_s);
      Metric("grab.stop_latency_median_ms", d.median * 1e3, "ms",
             "RequestStop (another thread, arbitrary moment) to Execute's return with the hold "
             "written, real clock, pty");
      Metric("grab.stop_latency_max_ms", d.max * 1e3, "ms",
             "same, max over " + std::to_string(trials) + " stops (control period 20 ms)");
    }

    // A whole grab in lockstep: simulated seconds per wall second.
    {
      grab::ManualClock clock;
      grab::testing::LockstepArm arm(model, clock);
      perception::PlanarScene scene;
      scene.cylinders.push_back({0.35, 0.05, 0.015});
      scene.walls.push_back({2.0, -3.0, 2.0, 3.0});
      // The ray-cast scene has no physics: once the grab leaves RELEASE the cylinder stands at
      // the place point (0.2, -0.1) m, LIDAR frame (0.30, -0.10), for the looks that decide
      // SUCCEEDED; back where it was for the next grab.
      perception::PlanarScene placed_scene;
      placed_scene.cylinders.push_back({0.30, -0.10, 0.015});
      placed_scene.walls = scene.walls;
      grab::testing::CastScanSource at_target(scene, clock), at_place(placed_scene, clock);
      bool placed = false;  // the grab's own thread reads and writes it
      struct Switching final : grab::ScanSource {
        grab::ScanSource *before, *after;
        const bool* placed;
        StatusOr<perception::LaserScan> NextScan() override {
          return *placed ? after->NextScan() : before->NextScan();
        }
      } scans;
      scans.before = &at_target;
      scans.after = &at_place;
      scans.placed = &placed;
      auto controller = Must(grab::GrabController::Create(model, arm, &scans, clock, {}));
      controller->SetLogger([](const std::string&) {});
      const double contact = JointToTicksExact(model.servo, model.joint(Joint::kGripper).servos.front(),
                                               model.GripperAngleFromJawOpening(0.03));
      arm.plant(7).SetExternalTorque(
          [=](double ticks) { return ticks < contact ? std::min(1.0, 0.05 * (contact - ticks)) : 0.0; });
      const int grabs = bench::Quick() ? 5 : 20;
      int succeeded = 0;
      const double sim0 = clock.NowS(), wall0 = bench::NowSeconds();
      for (int i = 0; i < grabs; ++i) {
        if (!controller->Home({}).ok()) std::exit(1);
        placed = false;
        auto r = controller->Grab(grab::GrabRequest::Nearest(Eigen::Vector3d(0.2, -0.1, 0)),
                                  [&](const grab::GrabEvent& e) {
                                    if (e.condition == "released") placed = true;
                                  });
        succeeded += r.ok() && r->outcome == grab::GrabOutcome::kSucceeded;
      }
      const double sim_s = clock.NowS() - sim0, wall_s = bench::NowSeconds() - wall0;
      Metric("grab.lockstep_realtime_factor", sim_s / wall_s, "ratio",
             "simulated / wall seconds, Home + grab + place on a ManualClock with simulated "
             "servos (planning included)");
      Metric("grab.lockstep_grab_wall_ms", wall_s / grabs * 1e3, "ms", "wall time per Home + grab");
      Metric("grab.lockstep_grab_sim_s", sim_s / grabs, "s", "simulated time per Home + grab");
      Metric("grab.lockstep_success_rate", static_cast<double>(succeeded) / grabs, "ratio",
             std::to_string(grabs) + " grabs of a 30 mm cylinder at (0.25, 0.05) m");
    }
  });
}
