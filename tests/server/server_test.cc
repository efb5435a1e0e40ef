// Limits, token checks, and a real in-process server called from many client threads at once
// (the ThreadSanitizer job runs this: ctest -L concurrency).
#include <gtest/gtest.h>
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <atomic>
#include <thread>
#include <vector>

#include "server/rpc/auth.h"
#include "server/rpc/limits.h"
#include "server/rpc/server.h"
#include "tests/planner/test_model.h"

namespace armplan::rpc {
namespace {

// Debian's gRPC, protobuf and abseil are not built with ThreadSanitizer, so TSan cannot see the
// synchronisation inside them and reports every request handed from a transport thread to a
// handler (about a thousand reports per run, all inside gRPC's call path). Under TSan the
// through-gRPC tests are skipped; ServiceCoreFromManyThreads covers the service's own shared
// state (pools, limits, detector) without the transport.
#if defined(__SANITIZE_THREAD__)
constexpr bool kThreadSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
constexpr bool kThreadSanitizer = true;
#else
constexpr bool kThreadSanitizer = false;
#endif
#else
constexpr bool kThreadSanitizer = false;
#endif

constexpr const char* kToken = "0123456789abcdef-test-token";

TEST(ConcurrencyLimit, GrantsUpToMaxAndNamesTheCapWhenFull) {
  ConcurrencyLimit limit("WatchState streams", 2);
  StatusOr<ConcurrencyLimit::Slot> a = limit.Acquire();
  StatusOr<ConcurrencyLimit::Slot> b = limit.Acquire();
  ASSERT_TRUE(a.ok() && b.ok());
  StatusOr<ConcurrencyLimit::Slot> c = limit.Acquire();
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.status().code(), StatusCode::kResourceExhausted);
  EXPECT_NE(c.status().message().find("expected at most 2 WatchState streams at once"),
            std::string::npos)
      << c.status().message();
  EXPECT_EQ(limit.in_use(), 2);
  a->Release();
  a->Release();  // idempotent: frees one place only
  EXPECT_EQ(limit.in_use(), 1);
  ConcurrencyLimit::Slot moved = std::move(*b);
  EXPECT_EQ(limit.in_use(), 1);
  EXPECT_TRUE(limit.Acquire().ok());  // the temporary frees its place at once
  EXPECT_EQ(limit.in_use(), 1);
}

TEST(ConcurrencyLimit, NeverGrantsMoreThanMaxUnderContention) {
  ConcurrencyLimit limit("calls", 3);
  std::atomic<int> holding{0}, most{0}, refused{0};
  std::vector<std::thread> threads;
  threads.reserve(8);
  for (int t = 0; t < 8; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < 2000; ++i) {
        StatusOr<ConcurrencyLimit::Slot> slot = limit.Acquire();
        if (!slot.ok()) {
          ++refused;
          continue;
        }
        const int now = ++holding;
        int seen = most.load();
        while (now > seen && !most.compare_exchange_weak(seen, now)) {
        }
        --holding;
      }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_LE(most.load(), 3);
  EXPECT_GE(most.load(), 1);
  EXPECT_EQ(limit.in_use(), 0);
}

TEST(ServiceLimits, ValidateNamesTheBadBound) {
  EXPECT_TRUE(ServiceLimits{}.Validate().ok());
  ServiceLimits l;
  l.max_streams = 0;
  EXPECT_EQ(l.Validate().message(), "max_streams: expected 1..10000, got 0");
  l = {};
  l.max_planning_time_s = -1;
  EXPECT_EQ(l.Validate().message(), "max_planning_time_s: expected (0, 3600] s, got -1");
}

TEST(Auth, PolicyIsByMethodNameWithStopAlwaysAllowed) {
  EXPECT_TRUE(MethodNeedsToken("/armplan.v1.ArmPlanner/ComputeIk"));
  EXPECT_TRUE(MethodNeedsToken("/armplan.v1.ArmPlanner/Grab"));
  EXPECT_TRUE(MethodNeedsToken("/armplan.v1.ArmPlanner/StopAll"));
  EXPECT_FALSE(MethodNeedsToken("/armplan.v1.ArmPlanner/Stop"));
  EXPECT_FALSE(MethodNeedsToken("/grpc.health.v1.Health/Check"));
  EXPECT_FALSE(MethodNeedsToken("/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo"));
  EXPECT_FALSE(MethodNeedsToken(""));
}

TEST(Auth, ConstantTimeEqualsComparesWholeStrings) {
  EXPECT_TRUE(ConstantTimeEquals("abc", "abc"));
  EXPECT_TRUE(ConstantTimeEquals("", ""));
  EXPECT_FALSE(ConstantTimeEquals("abc", "abd"));
  EXPECT_FALSE(ConstantTimeEquals("abc", "ab"));
  EXPECT_FALSE(ConstantTimeEquals("ab", "abc"));
  EXPECT_FALSE(ConstantTimeEquals(std::string("a\0b", 3), "a"));
}

TEST(Auth, ValidateTokenNeverQuotesTheToken) {
  EXPECT_TRUE(ValidateToken(kToken, "test").ok());
  const Status short_token = ValidateToken("Zq7xW", "test");
  EXPECT_EQ(short_token.message(), "test: expected a token of 16..4096 characters, got 5");
  const Status spaced = ValidateToken("Zq7xW with a space inside", "test");
  EXPECT_FALSE(spaced.ok());
  EXPECT_EQ(spaced.message().find("Zq7xW"), std::string::npos);
}

TEST(Server, NonLoopbackBindNeedsTlsOrAToken) {
  ServerOptions o;
  for (const char* address : {"127.0.0.1:50051", "localhost:0", "[::1]:50051", "127.3.4.5:1"}) {
    o.listen_address = address;
    EXPECT_TRUE(CheckListenPolicy(o).ok()) << address;
  }
  for (const char* address : {"0.0.0.0:50051", "192.168.1.5:50051", "[::]:50051", "robot:1"}) {
    o = {};
    o.listen_address = address;
    const Status refused = CheckListenPolicy(o);
    EXPECT_EQ(refused.code(), StatusCode::kFailedPrecondition) << address;
    EXPECT_NE(refused.message().find("or TLS or a bearer token"), std::string::npos);
    o.auth_token = kToken;
    EXPECT_TRUE(CheckListenPolicy(o).ok()) << address;
    o.auth_token.clear();
    o.tls_cert_path = "server.pem";
    o.tls_key_path = "server.key";
    EXPECT_TRUE(CheckListenPolicy(o).ok()) << address;
  }
}

// The handlers' cores from many threads on one service, as gRPC's callback threads call them:
// the refiner and planner pools, the plan cap, the detector and the model are shared.
TEST(Server, ServiceCoreFromManyThreads) {
  const ArmModel model = armplan::testing::ReferenceModel();
  ServiceLimits limits;
  limits.max_concurrent_plans = 3;
  ArmPlannerService service(model, limits);
  v1::LaserScan scan;
  scan.set_angle_min_rad(-1.0);
  scan.set_angle_increment_rad(0.01);
  scan.set_range_min_m(0.02);
  scan.set_range_max_m(30);
  for (int i = 0; i < 200; ++i) scan.add_ranges_m(i > 90 && i < 110 ? 0.4f : 2.0f);
  std::atomic<int> failures{0}, plans_ok{0}, plans_refused{0};
  std::vector<std::thread> threads;
  threads.reserve(6);
  for (int t = 0; t < 6; ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < 30; ++i) {
        v1::ComputeIkRequest ik;
        ik.mutable_target()->set_x_m(0.15 + 0.004 * i);
        ik.mutable_target()->set_z_m(0.3);  // not level-reachable: refinement runs
        ik.mutable_refinement()->set_exact_height(true);
        v1::ComputeIkResponse ik_res;
        if (!service.Ik(ik, &ik_res, -1, 0.01).ok()) ++failures;
        v1::DetectTargetsRequest detect;
        *detect.mutable_scan() = scan;
        v1::DetectTargetsResponse detect_res;
        if (!service.Detect(detect, &detect_res).ok()) ++failures;
        v1::MotionPlanRequest plan;
        for (double q : {0.0, 0.0, 1.5707963, 0.0}) plan.add_start_joints_rad(q);
        for (double q : {-1.0 + 0.05 * t, 0.5, 0.8, 0.0}) {
          plan.mutable_goal()->mutable_joints()->add_joints_rad(q);
        }
        // The direct connection takes ~0.1 ms (Release); the budget only bounds a hang. A tight
        // one (it was 0.05 s) times out when this thread is descheduled on a loaded machine
        // (TSan, 6 threads on 2 cores), and a TIMED_OUT plan counts as a failure below.
        plan.set_time_budget_s(10.0);
        v1::MotionPlanResponse plan_res;
        const Status p = service.Plan(plan, &plan_res);
        if (p.ok() && plan_res.code() == v1::PLAN_CODE_SUCCESS) {
          ++plans_ok;
        } else if (p.code() == StatusCode::kResourceExhausted) {
          ++plans_refused;
        } else {
          ++failures;
        }
      }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(failures.load(), 0);
  EXPECT_EQ(plans_ok.load() + plans_refused.load(), 180);
  EXPECT_GT(plans_ok.load(), 0);
}

// ComputeIk through a real channel with the given token ("" none).
grpc::Status CallIk(v1::ArmPlanner::Stub& stub, const std::string& token,
                    v1::ComputeIkResponse* response) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  if (!token.empty()) ctx.AddMetadata("authorization", "Bearer " + token);
  v1::ComputeIkRequest request;
  request.mutable_target()->set_x_m(0.25);
  request.mutable_target()->set_z_m(0.05);
  return stub.ComputeIk(&ctx, request, response);
}

TEST(Server, ManyClientThreadsWithRightAndWrongTokens) {
  if (kThreadSanitizer) GTEST_SKIP() << "gRPC is not TSan-instrumented here";
  const ArmModel model = armplan::testing::ReferenceModel();
  ServerOptions options;
  options.listen_address = "127.0.0.1:0";
  options.auth_token = kToken;
  StatusOr<std::unique_ptr<RunningServer>> server = StartServer(model, options);
  ASSERT_TRUE(server.ok()) << server.status().ToString();
  auto channel = grpc::CreateChannel("127.0.0.1:" + std::to_string((*server)->port()),
                                     grpc::InsecureChannelCredentials());
  std::atomic<int> served{0}, refused{0}, unexpected{0};
  std::vector<std::thread> threads;
  threads.reserve(8);
  for (int t = 0; t < 8; ++t) {
    threads.emplace_back([&, t] {
      v1::ArmPlanner::Stub stub(channel);
      for (int i = 0; i < 50; ++i) {
        const int kind = (t + i) % 3;  // right token, wrong token, none
        const std::string token = kind == 0 ? kToken : kind == 1 ? "0123456789abcdef-wrong" : "";
        v1::ComputeIkResponse response;
        const grpc::Status s = CallIk(stub, token, &response);
        if (kind == 0 && s.ok() && response.solutions_size() > 0) {
          ++served;
        } else if (kind != 0 && s.error_code() == grpc::StatusCode::UNAUTHENTICATED &&
                   response.solutions_size() == 0) {
          ++refused;
        } else {
          ++unexpected;
        }
      }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(unexpected.load(), 0);
  EXPECT_GT(served.load(), 100);
  EXPECT_GT(refused.load(), 200);
  (*server)->Shutdown();
}

TEST(Server, PlanCapRefusesBeyondTheLimitUnderConcurrentCalls) {
  if (kThreadSanitizer) GTEST_SKIP() << "gRPC is not TSan-instrumented here";
  const ArmModel model = armplan::testing::ReferenceModel();
  ServerOptions options;
  options.listen_address = "127.0.0.1:0";
  options.limits.max_concurrent_plans = 1;
  StatusOr<std::unique_ptr<RunningServer>> server = StartServer(model, options);
  ASSERT_TRUE(server.ok()) << server.status().ToString();
  auto channel = grpc::CreateChannel("127.0.0.1:" + std::to_string((*server)->port()),
                                     grpc::InsecureChannelCredentials());
  std::atomic<int> ok{0}, exhausted{0}, other{0};
  std::vector<std::thread> threads;
  threads.reserve(4);
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&] {
      v1::ArmPlanner::Stub stub(channel);
      for (int i = 0; i < 5; ++i) {
        grpc::ClientContext ctx;
        ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
        v1::MotionPlanRequest request;
        for (double q : {0.0, 0.0, 1.5707963, 0.0}) request.add_start_joints_rad(q);
        for (double q : {-1.0, 0.5, 0.8, 0.0}) request.mutable_goal()->mutable_joints()->add_joints_rad(q);
        request.set_time_budget_s(0.2);
        v1::MotionPlanResponse response;
        const grpc::Status s = stub.PlanMotion(&ctx, request, &response);
        if (s.ok()) {
          ++ok;
        } else if (s.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED &&
                   s.error_message().find("at most 1 PlanMotion calls") != std::string::npos) {
          ++exhausted;
        } else {
          ++other;
        }
      }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(other.load(), 0);
  EXPECT_GE(ok.load(), 1);
  EXPECT_EQ(ok.load() + exhausted.load(), 20);
  (*server)->Shutdown();
}

}  // namespace
}  // namespace armplan::rpc
