// Analytic IK against orocos KDL on the same chain and targets, the FK round-trip error, and
// ComputeIk through a real gRPC server on loopback against the same handler called in-process.
#include <benchmark/benchmark.h>
#include <grpcpp/grpcpp.h>

#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainiksolverpos_lma.hpp>
#include <atomic>
#include <random>
#include <thread>

#include "planner/kinematics/arm_kinematics.h"
#include "planner/model/arm_config.h"
#include "server/rpc/server.h"
#include "tests/perf/bench_metrics.h"
#include "tests/perf/kdl_chain.h"
#include "tests/perf/reference_model.h"

namespace armplan::bench {
namespace {

constexpr double kJawM = 0.05;

const ArmModel& Model() { return ReferenceModel(); }

struct Targets {
  std::vector<Eigen::Vector3d> points;      // three-vector targets
  std::vector<Eigen::Vector2d> level_xy;    // four-vector targets
  std::vector<ArmJoints> joints;            // the configurations that made them
};

// Reachable targets: FK of random configurations inside the joint limits (fixed seed).
Targets MakeTargets(int n) {
  const ArmModel& m = Model();
  const kinematics::ArmKinematics kin(m);
  const double d = m.GripperReachFromJawOpening(kJawM);
  std::mt19937_64 rng(42);
  auto uniform = [&](Joint j) {
    return std::uniform_real_distribution<>(m.joint(j).min_rad, m.joint(j).max_rad)(rng);
  };
  Targets t;
  while (static_cast<int>(t.points.size()) < n) {
    ArmJoints q = {uniform(Joint::kBaseYaw), uniform(Joint::kShoulder), uniform(Joint::kElbow), 0};
    t.points.push_back(kin.GripperCenter(q, d));
    t.joints.push_back(q);
    double q1 = uniform(Joint::kShoulder);
    while (M_PI / 2 - q1 < m.joint(Joint::kElbow).min_rad ||
           M_PI / 2 - q1 > m.joint(Joint::kElbow).max_rad) {
      q1 = uniform(Joint::kShoulder);  // the level pose needs the elbow inside its limits too
    }
    const ArmJoints level = {q[0], q1, M_PI / 2 - q1, 0};
    t.level_xy.push_back(kin.GripperCenter(level, d).head<2>());
  }
  return t;
}

void BM_AnalyticThreeVector(benchmark::State& state) {
  const kinematics::ArmKinematics kin(Model());
  const Targets t = MakeTargets(4096);
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(kin.SolveThreeVector(t.points[i++ & 4095], {.jaw_opening_m = kJawM}));
  }
}
BENCHMARK(BM_AnalyticThreeVector);

void BM_AnalyticFourVector(benchmark::State& state) {
  const kinematics::ArmKinematics kin(Model());
  const Targets t = MakeTargets(4096);
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(kin.SolveFourVector(t.level_xy[i++ & 4095], {.jaw_opening_m = kJawM}));
  }
}
BENCHMARK(BM_AnalyticFourVector);

void Figures() {
  const ArmModel& m = Model();
  const kinematics::ArmKinematics kin(m);
  const double d = m.GripperReachFromJawOpening(kJawM);
  const int n = Quick() ? 20000 : 200000;
  const Targets t = MakeTargets(n);
  constexpr int kBatch = 32;  // one sample = mean of 32 solves (a solve is ~100 ns)
  const int samples = n / kBatch;

  std::size_t sink = 0;
  const Distribution a3 = TimeEach(samples, [&](int i) {
    sink += kin.SolveThreeVector(t.points[i], {.jaw_opening_m = kJawM}).solutions().size();
  }, kBatch);
  const Distribution a4 = TimeEach(samples, [&](int i) {
    sink += kin.SolveFourVector(t.level_xy[i], {.jaw_opening_m = kJawM}).solutions().size();
  }, kBatch);

  // orocos KDL LMA, position only (weights 1,1,1,0,0,0), same chain, same targets, seeded at
  // the neutral pose.
  const KDL::Chain chain = MakeKdlChain(m, d);
  Eigen::Matrix<double, 6, 1> weights;
  weights << 1, 1, 1, 0, 0, 0;
  KDL::ChainIkSolverPos_LMA lma(chain, weights);
  KDL::ChainFkSolverPos_recursive kdl_fk(chain);
  KDL::JntArray seed(3), out(3);
  seed(0) = m.neutral_rad[0];
  seed(1) = m.neutral_rad[1];
  seed(2) = m.neutral_rad[2];
  const int kdl_n = Quick() ? 2000 : 10000;
  int kdl_solved = 0;
  double kdl_max_fk_mismatch_m = 0;
  const Distribution kdl = TimeEach(kdl_n, [&](int i) {
    const Eigen::Vector3d& p = t.points[i];
    if (lma.CartToJnt(seed, KDL::Frame(KDL::Vector(p.x(), p.y(), p.z())), out) >= 0) {
      KDL::Frame f;
      kdl_fk.JntToCart(out, f);
      if ((Eigen::Vector3d(f.p.x(), f.p.y(), f.p.z()) - p).norm() < 1e-5) ++kdl_solved;
    }
  });
  // The chain really is the same arm: KDL's FK of our configurations lands on our targets.
  for (int i = 0; i < 1000; ++i) {
    KDL::JntArray q(3);
    for (int k = 0; k < 3; ++k) q(k) = t.joints[i][k];
    KDL::Frame f;
    kdl_fk.JntToCart(q, f);
    kdl_max_fk_mismatch_m = std::max(
        kdl_max_fk_mismatch_m, (Eigen::Vector3d(f.p.x(), f.p.y(), f.p.z()) - t.points[i]).norm());
  }

  // Round trip: FK(IK(p)) over every target and every returned branch.
  double max_error_m = 0;
  for (int i = 0; i < n; ++i) {
    for (const kinematics::IkSolution& s :
         kin.SolveThreeVector(t.points[i], {.jaw_opening_m = kJawM}).solutions()) {
      max_error_m = std::max(max_error_m, (kin.GripperCenter(s.joints_rad, d) - t.points[i]).norm());
    }
    for (const kinematics::IkSolution& s :
         kin.SolveFourVector(t.level_xy[i], {.jaw_opening_m = kJawM}).solutions()) {
      max_error_m = std::max(max_error_m, (kin.GripperCenter(s.joints_rad, d) - s.gripper_center_m).norm());
    }
  }
  benchmark::DoNotOptimize(sink);

  Metric("ik.analytic3.median_ns", a3.median, "ns", "three-vector IK, one solve, all 4 branches");
  Metric("ik.analytic3.p99_ns", a3.p99, "ns", "three-vector IK, p99 of 32-solve means");
  Metric("ik.analytic4.median_ns", a4.median, "ns", "four-vector (level) IK, one solve, all branches");
  Metric("ik.kdl_lma.median_ns", kdl.median, "ns", "orocos KDL ChainIkSolverPos_LMA, position only, same chain and targets");
  Metric("ik.kdl_lma.solve_rate", double(kdl_solved) / kdl_n, "ratio", "KDL LMA solutions within 1e-5 m, from the neutral seed");
  Metric("ik.kdl_chain.fk_mismatch_m", kdl_max_fk_mismatch_m, "m", "KDL chain FK vs ours (proves it is the same arm)");
  Metric("ik.speedup_vs_kdl", kdl.median / a3.median, "ratio", "KDL LMA median / analytic three-vector median");
  Metric("ik.roundtrip.max_error_m", max_error_m, "m", "largest FK(IK(p)) position error over all targets and branches");
  Metric("ik.roundtrip.cases", 2.0 * n, "count", "targets in the round-trip check (both models)");

  // gRPC: a real server on a loopback port in this process, a sync client, and the same
  // handler called directly as the baseline.
  rpc::ServerOptions options;
  options.listen_address = "127.0.0.1:0";
  auto server = rpc::StartServer(m, options);
  if (!server.ok()) {
    std::fprintf(stderr, "%s\n", server.status().ToString().c_str());
    return;
  }
  // ARMPLAN_BENCH_SERVER=HOST:PORT measures an armplan-server in another process instead.
  const char* external = std::getenv("ARMPLAN_BENCH_SERVER");
  const std::string address =
      external ? external : "127.0.0.1:" + std::to_string((*server)->port());
  auto channel = grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  auto stub = v1::ArmPlanner::NewStub(channel);
  auto make_request = [&](int i) {
    v1::ComputeIkRequest req;
    req.mutable_target()->set_x_m(t.level_xy[i].x());
    req.mutable_target()->set_y_m(t.level_xy[i].y());
    req.set_jaw_opening_m(kJawM);
    return req;
  };
  for (int i = 0; i < 200; ++i) {  // warm-up: connection, allocator, thread pools
    v1::ComputeIkResponse res;
    grpc::ClientContext ctx;
    stub->ComputeIk(&ctx, make_request(i), &res);
  }
  const int calls = Quick() ? 2000 : 10000;
  int rpc_errors = 0;
  const Distribution rtt = TimeEach(calls, [&](int i) {
    v1::ComputeIkResponse res;
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    if (!stub->ComputeIk(&ctx, make_request(i), &res).ok()) ++rpc_errors;
  });
  rpc::ArmPlannerService direct(m);
  const Distribution inproc = TimeEach(calls, [&](int i) {
    v1::ComputeIkResponse res;
    benchmark::DoNotOptimize(direct.Ik(make_request(i), &res));
  });

  // Batch throughput: 10,000 targets a call, ticks omitted.
  constexpr int kBatchTargets = 10000;
  v1::ComputeIkBatchRequest batch;
  for (int i = 0; i < kBatchTargets; ++i) {
    v1::ComputeIkRequest* r = batch.add_requests();
    *r = make_request(i % n);
    r->set_omit_servo_ticks(true);
  }
  const int batch_calls = Quick() ? 10 : 50;
  const double t0 = NowSeconds();
  for (int c = 0; c < batch_calls; ++c) {
    v1::ComputeIkBatchResponse res;
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
    if (!stub->ComputeIkBatch(&ctx, batch, &res).ok() || res.responses_size() != kBatchTargets) {
      ++rpc_errors;
    }
  }
  const double batch_per_s = batch_calls * kBatchTargets / (NowSeconds() - t0);

  // Packed form: the same targets as flat arrays, one set of options.
  v1::ComputeIkPackedRequest packed;
  packed.mutable_options()->set_jaw_opening_m(kJawM);
  for (int i = 0; i < kBatchTargets; ++i) {
    packed.add_targets_m(t.level_xy[i % n].x());
    packed.add_targets_m(t.level_xy[i % n].y());
    packed.add_targets_m(0.0);
  }
  const double t1 = NowSeconds();
  for (int c = 0; c < batch_calls * 4; ++c) {
    v1::ComputeIkPackedResponse res;
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
    if (!stub->ComputeIkPacked(&ctx, packed, &res).ok() || res.status_size() != kBatchTargets) {
      ++rpc_errors;
    }
  }
  const double packed_per_s = batch_calls * 4 * kBatchTargets / (NowSeconds() - t1);
  // 64 concurrent clients, each with its own channel, a fixed number of calls each.
  constexpr int kClients = 64;
  const int calls_per_client = Quick() ? 50 : 200;
  std::atomic<int> concurrent_errors{0};
  const double t2 = NowSeconds();
  {
    std::vector<std::thread> clients;
    for (int k = 0; k < kClients; ++k) {
      clients.emplace_back([&, k] {
        grpc::ChannelArguments args;
        args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);  // a connection per client
        auto ch = grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args);
        auto client_stub = v1::ArmPlanner::NewStub(ch);
        for (int i = 0; i < calls_per_client; ++i) {
          v1::ComputeIkResponse res;
          grpc::ClientContext ctx;
          ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
          if (!client_stub->ComputeIk(&ctx, make_request((k * calls_per_client + i) % n), &res)
                   .ok()) {
            ++concurrent_errors;
          }
        }
      });
    }
    for (std::thread& c : clients) c.join();
  }
  const double concurrent_per_s = kClients * calls_per_client / (NowSeconds() - t2);
  (*server)->Shutdown();

  Metric("grpc.ik.p50_us", rtt.median / 1e3, "us", "ComputeIk round trip, loopback, sync client");
  Metric("grpc.ik.p99_us", rtt.p99 / 1e3, "us", "ComputeIk round trip p99");
  Metric("grpc.ik.inprocess_us", inproc.median / 1e3, "us", "same handler called in-process (baseline)");
  Metric("grpc.ik.overhead_ratio", rtt.median / inproc.median, "ratio", "round trip / in-process call");
  Metric("grpc.ik_batch.per_s", batch_per_s, "per_s", "IK per second through ComputeIkBatch (10k targets a call)");
  Metric("grpc.ik_packed.per_s", packed_per_s, "per_s", "IK per second through ComputeIkPacked (10k targets a call)");
  Metric("grpc.ik.concurrent64.per_s", concurrent_per_s, "per_s", "ComputeIk calls per second from 64 concurrent clients");
  Metric("grpc.ik.concurrent64.errors", concurrent_errors.load(), "count", "failed calls among the 64 concurrent clients");
  Metric("grpc.errors", rpc_errors, "count", "failed calls in the gRPC measurements");
}

}  // namespace
}  // namespace armplan::bench

int main(int argc, char** argv) { return armplan::bench::Main(argc, argv, armplan::bench::Figures); }
