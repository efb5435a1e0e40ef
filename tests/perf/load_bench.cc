// Load and soak: an armplan-server in its own process (loopback, port 0, --sim for the servos
// behind WatchState), 64 concurrent clients each with its own connection, a fixed mix of
// ComputeIk / PlanMotion / DetectTargets calls and WatchState streams, a fixed number of calls
// (or, with --soak-minutes M, as many as fit in M minutes), and the server's RSS from
// /proc/PID/status over the run.
//
//   build/tests/perf/armplan_bench_load [--quick] [--soak-minutes 10] [--rss-log rss.csv]
//                                       [--metrics_out=FILE]
//
// Metrics: load.errors (target 0), load.ik.p99_us, load.watch.p99_us (a stream opened, 3 states
// at 50 Hz, cancelled), load.rss_growth_fraction (target <= 0.05: RSS at the end against RSS
// after the warm-up pass, when pools and arenas have grown).
// A call kind is one entry in Kinds().
#include <grpcpp/grpcpp.h>
#include <signal.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <mutex>
#include <numeric>
#include <string>
#include <thread>
#include <vector>

#include "armplan/v1/arm_planner.grpc.pb.h"
#include "tests/perf/bench_metrics.h"
#include "tests/perf/server_process.h"

namespace {

namespace v1 = armplan::v1;
using armplan::bench::Metric;
using armplan::bench::NowSeconds;

constexpr int kClients = 64;
constexpr double kWatchRateHz = 50;  // WatchState's rate_hz
constexpr int kWatchStates = 3;      // ArmState messages read before cancelling

// One kind of call: its name, its share of a client's calls (out of the sum of weights), and
// the call itself (true when it succeeded). Each runs with its own deadline.
struct Kind {
  std::string name;
  int weight;
  std::function<bool(v1::ArmPlanner::Stub&, int i)> call;
};

std::chrono::system_clock::time_point Deadline(double s) {
  return std::chrono::system_clock::now() +
         std::chrono::microseconds(static_cast<long>(s * 1e6));
}

v1::LaserScan SyntheticScan() {
  // Two posts 0.3 m and 0.5 m ahead of the sensor on a wall at 2 m: what DetectTargets sees.
  v1::LaserScan scan;
  const int rays = 1081;
  const double increment = 4.71238898 / (rays - 1);
  scan.set_angle_min_rad(-2.35619449);
  scan.set_angle_increment_rad(increment);
  scan.set_range_min_m(0.023);
  scan.set_range_max_m(30.0);
  for (int i = 0; i < rays; ++i) {
    const double a = scan.angle_min_rad() + i * increment;
    double r = 2.0;
    for (const auto& [cx, cy] : {std::pair{0.3, 0.05}, std::pair{0.5, -0.1}}) {
      const double radius = 0.03;
      const double b = cx * std::cos(a) + cy * std::sin(a);
      const double c = cx * cx + cy * cy - radius * radius;
      const double disc = b * b - c;
      if (disc >= 0 && b - std::sqrt(disc) > 0) r = std::min(r, b - std::sqrt(disc));
    }
    scan.add_ranges_m(static_cast<float>(r));
  }
  return scan;
}

std::vector<Kind> Kinds() {
  static const v1::LaserScan scan = SyntheticScan();
  std::vector<Kind> kinds;
  kinds.push_back({"ik", 16, [](v1::ArmPlanner::Stub& arm, int i) {
                     v1::ComputeIkRequest req;
                     req.mutable_target()->set_x_m(0.15 + 0.0015 * (i % 100));  // all reachable
                     req.mutable_target()->set_y_m(-0.1 + 0.002 * (i % 97));
                     req.mutable_target()->set_z_m(0.05);
                     v1::ComputeIkResponse res;
                     grpc::ClientContext ctx;
                     ctx.set_deadline(Deadline(10));
                     return arm.ComputeIk(&ctx, req, &res).ok();
                   }});
  kinds.push_back({"plan", 1, [](v1::ArmPlanner::Stub& arm, int i) {
                     v1::MotionPlanRequest req;
                     for (double q : {0.0, 0.0, 1.5707963, 0.0}) req.add_start_joints_rad(q);
                     auto* goal = req.mutable_goal()->mutable_joints();
                     for (double q : {-1.0 + 0.01 * (i % 50), 0.5, 0.8, 0.0}) goal->add_joints_rad(q);
                     v1::CylinderObstacle* post = req.mutable_scene()->add_cylinders();
                     post->set_name("post");
                     post->set_x_m(0.25);
                     post->set_z_min_m(-0.13);
                     post->set_z_max_m(0.5);
                     post->set_radius_m(0.03);
                     req.set_time_budget_s(1.0);
                     req.set_seed(static_cast<std::uint32_t>(i) + 1);
                     v1::MotionPlanResponse res;
                     grpc::ClientContext ctx;
                     ctx.set_deadline(Deadline(30));
                     return arm.PlanMotion(&ctx, req, &res).ok() &&
                            res.code() == v1::PLAN_CODE_SUCCESS;
                   }});
  kinds.push_back({"detect", 3, [](v1::ArmPlanner::Stub& arm, int) {
                     v1::DetectTargetsRequest req;
                     *req.mutable_scan() = scan;
                     v1::DetectTargetsResponse res;
                     grpc::ClientContext ctx;
                     ctx.set_deadline(Deadline(10));
                     return arm.DetectTargets(&ctx, req, &res).ok();
                   }});
  // A watcher's visit: a WatchState stream at kWatchRateHz, kWatchStates states read, then our
  // own cancel. Finish then says CANCELLED, which is the expected end; anything else (a refusal
  // at the stream cap, a deadline, fewer states than asked for) is an error.
  kinds.push_back({"watch", 2, [](v1::ArmPlanner::Stub& arm, int) {
                     v1::WatchStateRequest req;
                     req.set_rate_hz(kWatchRateHz);
                     grpc::ClientContext ctx;
                     ctx.set_deadline(Deadline(10));
                     std::unique_ptr<grpc::ClientReader<v1::ArmState>> reader =
                         arm.WatchState(&ctx, req);
                     v1::ArmState state;
                     int states = 0;
                     while (states < kWatchStates && reader->Read(&state)) ++states;
                     // Only a stream still open is ours to cancel: one the server ended (a
                     // refusal) keeps the status it ended with.
                     if (states == kWatchStates) ctx.TryCancel();
                     const grpc::Status status = reader->Finish();
                     const bool ended = status.ok() || status.error_code() == grpc::CANCELLED;
                     if (states != kWatchStates || !ended) {
                       std::fprintf(stderr,
                                    "armplan_bench_load: watch: expected %d states and CANCELLED, "
                                    "got %d states and status %d (%s)\n",
                                    kWatchStates, states, static_cast<int>(status.error_code()),
                                    status.error_message().c_str());
                       return false;
                     }
                     return true;
                   }});
  return kinds;
}

// The server's flags. Plans are part of the mix from all clients at once: lift the default cap
// of 2 so that a refusal (RESOURCE_EXHAUSTED) is not counted as a load error. Likewise streams
// (default cap 8), twice over: every client may be inside a WatchState at once, and the server
// counts a cancelled stream until its writer thread has ended, a few ms after the client's Finish
// returned; a client that opens its next watch at once (two are adjacent in the schedule) has
// two counted meanwhile. With 64 the run saw ~80 refusals out of ~810 watches. --sim: WatchState
// reads the servos, here the twin's emulated ones.
const std::vector<std::string> kServerFlags = {"--max-concurrent-plans", "64", "--max-streams",
                                               "128", "--sim"};

struct Results {
  std::mutex mutex;
  std::vector<std::vector<double>> latency_us;  // per kind
  std::vector<long> kind_errors;                // per kind
  std::atomic<long> errors{0}, calls{0};
};

// One connection per client, kept for the warm-up and the run: RSS is compared with the same
// 64 connections open (their buffers are a few MB that closing them would give back). Each is
// connected before the first call (within 10 s, gRPC retrying a failed attempt meanwhile): 64
// connects at once to a server that has just begun to listen once saw some fail at the first
// try (UNAVAILABLE, and the channel's reconnect backoff failed the calls behind them).
// *unconnected counts those still not connected at the deadline.
std::vector<std::unique_ptr<v1::ArmPlanner::Stub>> Connect(const std::string& address,
                                                           long* unconnected) {
  std::vector<std::unique_ptr<v1::ArmPlanner::Stub>> arms;
  std::vector<std::shared_ptr<grpc::Channel>> channels;
  for (int c = 0; c < kClients; ++c) {
    grpc::ChannelArguments args;
    args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);  // a connection per client
    channels.push_back(grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args));
    arms.push_back(v1::ArmPlanner::NewStub(channels.back()));
  }
  *unconnected = 0;
  for (const auto& channel : channels) {
    if (!channel->WaitForConnected(Deadline(10))) ++*unconnected;
  }
  return arms;
}

// Each client on its connection, kinds in a fixed interleaving by weight, until `calls` done
// or `until_s` (steady clock) passes.
void RunClients(const std::vector<std::unique_ptr<v1::ArmPlanner::Stub>>& arms,
                const std::vector<Kind>& kinds, int calls, double until_s, Results* results) {
  std::vector<int> schedule;
  for (std::size_t k = 0; k < kinds.size(); ++k) {
    for (int w = 0; w < kinds[k].weight; ++w) schedule.push_back(static_cast<int>(k));
  }
  std::vector<std::thread> clients;
  clients.reserve(kClients);
  for (int c = 0; c < kClients; ++c) {
    clients.emplace_back([&, c] {
      v1::ArmPlanner::Stub* arm = arms[static_cast<std::size_t>(c)].get();
      std::vector<std::vector<double>> mine(kinds.size());
      std::vector<long> kind_errors(kinds.size(), 0);
      long errors = 0;
      int i = 0;
      for (; i < calls && NowSeconds() < until_s; ++i) {
        const int k = schedule[static_cast<std::size_t>(c + i) % schedule.size()];
        const double t0 = NowSeconds();
        if (!kinds[static_cast<std::size_t>(k)].call(*arm, c * 100003 + i)) {
          ++errors;
          ++kind_errors[static_cast<std::size_t>(k)];
        }
        mine[static_cast<std::size_t>(k)].push_back((NowSeconds() - t0) * 1e6);
      }
      results->errors += errors;
      results->calls += i;
      std::lock_guard<std::mutex> lock(results->mutex);
      for (std::size_t k = 0; k < kinds.size(); ++k) {
        results->kind_errors[k] += kind_errors[k];
        auto& all = results->latency_us[k];
        all.insert(all.end(), mine[k].begin(), mine[k].end());
      }
    });
  }
  for (auto& t : clients) t.join();
}

double g_soak_minutes = 0;
std::string g_rss_log;  // --rss-log FILE: the 1 Hz RSS samples as CSV

void LoadFigures() {
  armplan::bench::ServerProcess server;
  if (!server.Start(kServerFlags)) {
    std::fprintf(stderr, "armplan_bench_load: could not start %s\n", ARMPLAN_SERVER_BIN);
    Metric("load.errors", 1, "count", "could not start the server");
    return;
  }
  const std::vector<Kind> kinds = Kinds();
  const bool quick = armplan::bench::Quick();
  const double forever = std::numeric_limits<double>::infinity();

  // Warm-up: every client through the whole schedule a few times (a soak: for its first minute,
  // until thread pools and allocator arenas have grown); then the RSS baseline.
  long unconnected = 0;
  auto arms = Connect(server.address, &unconnected);
  Results warm;
  warm.latency_us.resize(kinds.size());
  warm.kind_errors.resize(kinds.size());
  if (g_soak_minutes > 0) {
    RunClients(arms, kinds, std::numeric_limits<int>::max(), NowSeconds() + 60, &warm);
  } else {
    RunClients(arms, kinds, 40, forever, &warm);
  }
  const double rss_start_mb = server.RssMb();

  // The measured run, sampling RSS once a second on the side.
  Results run;
  run.latency_us.resize(kinds.size());
  run.kind_errors.resize(kinds.size());
  std::atomic<bool> done{false};
  double rss_max_mb = rss_start_mb;
  std::vector<std::pair<double, double>> rss_samples;  // (s since the run started, MB)
  const double t0 = NowSeconds();
  std::thread sampler([&] {
    while (!done) {
      const double mb = server.RssMb();
      rss_max_mb = std::max(rss_max_mb, mb);
      rss_samples.emplace_back(NowSeconds() - t0, mb);
      for (int i = 0; i < 10 && !done; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });
  const int calls = g_soak_minutes > 0 ? std::numeric_limits<int>::max() : (quick ? 100 : 400);
  const double until_s = g_soak_minutes > 0 ? NowSeconds() + 60 * g_soak_minutes : forever;
  RunClients(arms, kinds, calls, until_s, &run);
  const double elapsed_s = NowSeconds() - t0;
  done = true;
  sampler.join();
  const double rss_end_mb = server.RssMb();  // the connections are still open
  arms.clear();
  server.Stop();

  const std::string span = g_soak_minutes > 0
                               ? "soak of " + std::to_string(g_soak_minutes) + " min"
                               : std::to_string(calls) + " calls per client";
  Metric("load.errors", static_cast<double>(run.errors + warm.errors + unconnected), "count",
         "failed calls (warm-up and run) and connections not made within 10 s, 64 clients, " +
             span + " (target 0)");
  Metric("load.calls", static_cast<double>(run.calls), "count", "calls in the measured run");
  Metric("load.calls_per_s", run.calls / elapsed_s, "per_s",
         "all kinds, 64 clients, ik:plan:detect:watch = 16:1:3:2");
  // What the weights come to in the clients' time (a watch lasts at least 40 ms, a ComputeIk
  // a few ms): the share of kind k, and so the number of its calls open on average.
  double all_us = 0;
  for (const auto& l : run.latency_us) all_us = std::accumulate(l.begin(), l.end(), all_us);
  for (std::size_t k = 0; k < kinds.size(); ++k) {
    const auto d = armplan::bench::Summarize(run.latency_us[k]);
    const double kind_us =
        std::accumulate(run.latency_us[k].begin(), run.latency_us[k].end(), 0.0);
    Metric("load." + kinds[k].name + ".time_fraction", all_us > 0 ? kind_us / all_us : 0, "ratio",
           "share of the clients' time in " + kinds[k].name + " calls (x 64: open on average)");
    Metric("load." + kinds[k].name + ".p50_us", d.median, "us",
           kinds[k].name + " round trip under load, median");
    Metric("load." + kinds[k].name + ".p99_us", d.p99, "us",
           kinds[k].name + " round trip under load, p99");
    Metric("load." + kinds[k].name + ".errors",
           static_cast<double>(run.kind_errors[k] + warm.kind_errors[k]), "count",
           kinds[k].name + " calls that failed");
  }
  Metric("load.server_rss_mb", rss_end_mb, "MB", "server RSS at the end of the run");
  Metric("load.rss_growth_fraction", (rss_end_mb - rss_start_mb) / rss_start_mb, "ratio",
         "server RSS at the end / after the warm-up - 1, 64 connections open both times, " + span +
             " (target <= 0.05)");
  Metric("load.rss_peak_growth_fraction", (rss_max_mb - rss_start_mb) / rss_start_mb, "ratio",
         "largest RSS sampled (1 Hz) / after warm-up - 1");
  // Where the growth happens: RSS at the end against the sample half-way in (a leak keeps
  // growing through the second half; allocator arenas and thread stacks level off).
  auto rss_at = [&](double t_s) {
    for (const auto& [t, mb] : rss_samples) {
      if (t >= t_s) return mb;
    }
    return rss_end_mb;
  };
  if (g_soak_minutes > 0) {
    Metric("load.rss_growth_second_half_fraction",
           (rss_end_mb - rss_at(elapsed_s / 2)) / rss_at(elapsed_s / 2), "ratio",
           "server RSS end / RSS half-way through the soak - 1");
  }
  if (!g_rss_log.empty()) {
    std::ofstream log(g_rss_log);
    log << "t_s,rss_mb\n";
    for (const auto& [t, mb] : rss_samples) log << t << "," << mb << "\n";
  }
}

}  // namespace

int main(int argc, char** argv) {
  // --soak-minutes M is ours; the rest goes to bench::Main.
  std::vector<char*> rest;
  for (int i = 0; i < argc; ++i) {
    if (std::strcmp(argv[i], "--soak-minutes") == 0 && i + 1 < argc) {
      g_soak_minutes = std::atof(argv[++i]);
      if (!(g_soak_minutes > 0 && g_soak_minutes <= 24 * 60)) {
        std::fprintf(stderr, "--soak-minutes: expected (0, 1440], got %s\n", argv[i]);
        return 2;
      }
    } else if (std::strcmp(argv[i], "--rss-log") == 0 && i + 1 < argc) {
      g_rss_log = argv[++i];
    } else {
      rest.push_back(argv[i]);
    }
  }
  signal(SIGPIPE, SIG_IGN);
  return armplan::bench::Main(static_cast<int>(rest.size()), rest.data(), LoadFigures);
}
