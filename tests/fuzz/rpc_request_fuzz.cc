// libFuzzer targets for each RPC's request validation: bytes -> ParseFromArray -> the handler's
// core (ArmPlannerService::Fk, Ik, ...) without a network or a ServerContext. One source, one
// binary per RPC: ARMPLAN_FUZZ_RPC names it (CMake sets it).
//
//   build-fuzz/tests/fuzz/armplan_fuzz_rpc_ComputeIk -max_total_time=60 corpus_dir seed_dir
//
// Checks beyond ASan/UBSan's no-crash: a refused request always says why (a non-empty message),
// and a served one answers with a message that serializes and parses back.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <string>

#include "planner/model/arm_config.h"
#include "server/rpc/arm_planner_service.h"

namespace {

using armplan::Status;
using armplan::rpc::ArmPlannerService;
namespace v1 = armplan::v1;

// Calls are cheap to refuse but may be expensive to serve: cap each served call's time the way
// a client's deadline would [s].
constexpr double kCallBudget_s = 0.005;

ArmPlannerService* Service() {
  static ArmPlannerService* service = [] {
    auto model = armplan::LoadArmModel(std::string(ARMPLAN_SOURCE_DIR) +
                                       "/config/crustcrawler_ax18a.yaml");
    if (!model.ok()) std::abort();
    armplan::rpc::ServiceLimits limits;
    // Keep what one input can make the planner and detector do within reach of a fuzzing run.
    limits.max_scene_objects = 16;
    limits.max_scan_rays = 4096;
    limits.max_planning_time_s = kCallBudget_s;
    return new ArmPlannerService(*model, limits);
  }();
  return service;
}

template <typename Request, typename Response, typename Call>
int Run(const uint8_t* data, std::size_t size, Call call) {
  Request request;
  if (!request.ParseFromArray(data, static_cast<int>(size))) return 0;
  Response response;
  const Status s = call(*Service(), request, &response);
  if (!s.ok()) {
    if (s.message().empty()) std::abort();
    return 0;
  }
  std::string bytes;
  if (!response.SerializeToString(&bytes)) std::abort();
  Response back;
  if (!back.ParseFromString(bytes)) std::abort();
  return 0;
}

#define ARMPLAN_STRINGIFY2(x) #x
#define ARMPLAN_STRINGIFY(x) ARMPLAN_STRINGIFY2(x)

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  const std::string rpc = ARMPLAN_STRINGIFY(ARMPLAN_FUZZ_RPC);
  if (rpc == "ComputeFk") {
    return Run<v1::ComputeFkRequest, v1::ComputeFkResponse>(
        data, size, [](auto& s, auto& q, auto* r) { return s.Fk(q, r); });
  }
  if (rpc == "ComputeIk") {
    return Run<v1::ComputeIkRequest, v1::ComputeIkResponse>(
        data, size, [](auto& s, auto& q, auto* r) { return s.Ik(q, r, -1, kCallBudget_s); });
  }
  if (rpc == "ComputeIkBatch") {
    // The handler's loop: each item through Ik with its index.
    return Run<v1::ComputeIkBatchRequest, v1::ComputeIkBatchResponse>(
        data, size, [](auto& s, auto& q, auto* r) -> Status {
          if (q.requests_size() > 64) return armplan::InvalidArgumentError("fuzz: too many");
          for (int i = 0; i < q.requests_size(); ++i) {
            if (Status st = s.Ik(q.requests(i), r->add_responses(), i, kCallBudget_s); !st.ok()) {
              return st;
            }
          }
          return armplan::OkStatus();
        });
  }
  if (rpc == "ComputeIkPacked") {
    return Run<v1::ComputeIkPackedRequest, v1::ComputeIkPackedResponse>(
        data, size, [](auto& s, auto& q, auto* r) { return s.IkPacked(q, r); });
  }
  if (rpc == "Calibrate") {
    return Run<v1::CalibrateRequest, v1::CalibrateResponse>(
        data, size, [](auto& s, auto& q, auto* r) { return s.Fit(q, r); });
  }
  if (rpc == "DetectTargets") {
    return Run<v1::DetectTargetsRequest, v1::DetectTargetsResponse>(
        data, size, [](auto& s, auto& q, auto* r) { return s.Detect(q, r); });
  }
  if (rpc == "PlanMotion") {
    return Run<v1::MotionPlanRequest, v1::MotionPlanResponse>(
        data, size, [](auto& s, auto& q, auto* r) { return s.Plan(q, r, kCallBudget_s); });
  }
  if (rpc == "CheckState") {
    return Run<v1::CheckStateRequest, v1::CheckStateResponse>(
        data, size, [](auto& s, auto& q, auto* r) { return s.Check(q, r); });
  }
  std::abort();  // an RPC name CMake set but this file does not know
}
