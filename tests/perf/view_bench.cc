// What the live view costs the control loop (docs/VIEW.md): the executor's cycle of bus work
// (goals + speeds SYNC_WRITE, feedback READs on the baud-timed emulator) plus the feedback hook,
// paced at the 20 ms control period, with the stream on (the ArmPublisher encodes /tf and
// /joint_states for every cycle and a 1081-ray /scan at 10 Hz; the Foxglove server sends them to
// 4 WebSocket clients subscribed to every channel) and off (no hook), in alternating blocks of
// the same run. The figure is the relative change of the median cycle.
//
//   build/tests/perf/armplan_bench_view [--quick] [--metrics_out=FILE]
#include <benchmark/benchmark.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include "drivers/dynamixel/arm_servos.h"
#include "drivers/dynamixel/emulator.h"
#include "planner/model/arm_config.h"
#include "server/grab/servo_io.h"
#include "server/view/arm_publisher.h"
#include "server/view/channels.h"
#include "server/view/foxglove_server.h"
#include "server/view/messages.h"
#include "tests/perf/bench_metrics.h"
#include "tests/server/view/raw_ws_client.h"

namespace {

using namespace armplan;

template <typename T>
T Must(StatusOr<T> v) {
  if (!v.ok()) {
    std::fprintf(stderr, "%s\n", v.status().ToString().c_str());
    std::exit(1);
  }
  return std::move(*v);
}

// A client that subscribes to every advertised channel and reads (and drops) every frame.
struct ReadingClient {
  std::unique_ptr<view::wstest::RawClient> socket;
  std::thread reader;
  std::atomic<std::uint64_t> frames{0};

  explicit ReadingClient(int port) : socket(std::make_unique<view::wstest::RawClient>(port)) {
    if (socket->Upgrade("/", "").find(" 101 ") == std::string::npos) std::exit(1);
    int op;
    std::string payload;
    socket->ReadFrame(&op, &payload);  // serverInfo
    socket->ReadFrame(&op, &payload);  // advertise
    nlohmann::json subs = nlohmann::json::array();
    for (const auto& c : nlohmann::json::parse(payload)["channels"]) {
      subs.push_back({{"id", c["id"]}, {"channelId", c["id"]}});
    }
    socket->SendText(nlohmann::json{{"op", "subscribe"}, {"subscriptions", subs}}.dump());
    reader = std::thread([this] {
      int o;
      std::string p;
      while (socket->ReadFrame(&o, &p)) ++frames;
    });
  }
};

void BM_FrameTransformsJson(benchmark::State& state) {
  static const ArmModel model =
      Must(LoadArmModel(ARMPLAN_SOURCE_DIR "/config/crustcrawler_ax18a.yaml"));
  static const kinematics::ArmKinematics kin(model);
  const JointVector q = model.neutral_rad;
  for (auto _ : state)
    benchmark::DoNotOptimize(view::FrameTransformsJson(view::ArmFrames(kin, q), 1));
}
BENCHMARK(BM_FrameTransformsJson);

}  // namespace

int main(int argc, char** argv) {
  return bench::Main(argc, argv, [] {
    using bench::Metric;
    const ArmModel model = Must(LoadArmModel(ARMPLAN_SOURCE_DIR "/config/crustcrawler_ax18a.yaml"));
    dynamixel::EmulatorOptions eo;
    eo.baud_timing = true;
    eo.return_delay_code = 0;
    auto emulator = Must(dynamixel::Emulator::Start(eo));
    dynamixel::Bus bus(Must(serial::Port::Open(emulator->slave_path(), 1'000'000)),
                       dynamixel::BusOptions{.latency_allowance_s = 0.02});
    dynamixel::ArmServos servos(bus, model);
    grab::ArmServosIo io(servos);
    if (!io.SetTorqueEnabled(true).ok()) std::exit(1);

    auto hub = std::make_shared<view::Hub>();
    view::ArmChannels channels = Must(view::AddArmChannels(*hub, /*sim=*/false));
    auto publisher = std::make_shared<view::ArmPublisher>(hub, channels, model);
    publisher->Start();
    auto fox = Must(view::FoxgloveServer::Start(hub, {.listen_address = "127.0.0.1:0"}));
    constexpr int kClients = 4;
    std::vector<std::unique_ptr<ReadingClient>> clients;
    for (int i = 0; i < kClients; ++i)
      clients.push_back(std::make_unique<ReadingClient>(fox->port()));
    while (!hub->Wanted(channels.joint_states) || fox->Clients().size() < kClients) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }

    // A full scan's worth of JSON at 10 Hz while the stream is on.
    perception::LaserScan scan;
    scan.angle_min_rad = -0.75 * M_PI;
    scan.angle_increment_rad = 1.5 * M_PI / 1080;
    scan.range_min_m = 0.023;
    scan.range_max_m = 30;
    for (int i = 0; i < 1081; ++i) scan.ranges_m.push_back(1.0 + 0.5 * std::sin(0.01 * i));
    std::atomic<bool> stream_on{false}, quit{false};
    std::thread scanner([&] {
      while (!quit) {
        if (stream_on) publisher->ObserveScan(scan);
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
    });

    const grab::GrabObserver hook = publisher->Observer();
    const int blocks = bench::Quick() ? 6 : 20, cycles_per_block = 50;  // 2 or 20 s per condition
    std::vector<double> with_ns, without_ns;
    auto next = std::chrono::steady_clock::now();
    for (int b = 0; b < 2 * blocks; ++b) {
      const bool on = b % 2 == 0;
      stream_on = on;
      for (int i = 0; i < cycles_per_block; ++i) {
        next += std::chrono::milliseconds(20);
        std::this_thread::sleep_until(next);
        const double phase = 0.02 * (b * cycles_per_block + i);
        const JointVector goal = {0.3 * std::sin(phase), 0.2, 0.4, 0.0, 0.2};
        const auto t0 = std::chrono::steady_clock::now();
        if (!io.WriteGoals(goal, {100, 100, 100, 100, 100}).ok()) std::exit(1);
        StatusOr<dynamixel::ArmFeedback> fb = io.ReadFeedback();
        if (!fb.ok()) std::exit(1);
        if (on) hook.feedback(*fb);
        const double ns =
            std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
        (on ? with_ns : without_ns).push_back(ns);
      }
    }
    quit = true;
    scanner.join();
    // Let the clients take what is still queued, then count.
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    std::uint64_t frames = 0, dropped = fox->total_dropped() + publisher->dropped();
    for (auto& c : clients) frames += c->frames;

    const bench::Distribution on = bench::Summarize(with_ns), off = bench::Summarize(without_ns);
    Metric("view.control_cycle_overhead_fraction", (on.median - off.median) / off.median, "ratio",
           "median control cycle (bus work + feedback hook, 20 ms period, baud-timed emulator) "
           "with the stream to 4 Foxglove clients over without, same run, alternating blocks; "
           "target <= 0.02");
    Metric("view.control_cycle_with_stream_median_us", on.median / 1e3, "us",
           "median cycle with /tf, /joint_states every cycle and /scan at 10 Hz to 4 clients");
    Metric("view.control_cycle_without_stream_median_us", off.median / 1e3, "us",
           "median cycle without the stream (same run)");
    Metric("view.control_cycle_with_stream_p99_us", on.p99 / 1e3, "us", "same, p99, stream on");
    Metric("view.control_cycle_without_stream_p99_us", off.p99 / 1e3, "us",
           "same, p99, stream off");
    Metric("view.frames_delivered", static_cast<double>(frames), "count",
           "Message Data frames the 4 clients read");
    Metric("view.messages_dropped", static_cast<double>(dropped), "count",
           "messages dropped (hub queues and the publisher's backlog) during the run");
    fox->Stop();  // closes every connection: the readers' recv returns
    for (auto& c : clients) c->reader.join();
    publisher->Stop();
  });
}
