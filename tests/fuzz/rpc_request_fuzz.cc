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

#include "planner/collision/collision_world.h"
#include "planner/model/arm_config.h"
#include "planner/motion/trajectory_checks.h"
#include "server/rpc/arm_planner_service.h"
#include "server/rpc/conversions.h"
#include "server/rpc/move_requests.h"

namespace {

using armplan::Status;
using armplan::rpc::ArmPlannerService;
namespace v1 = armplan::v1;

// Calls are cheap to refuse but may be expensive to serve: cap each served call's time the way
// a client's deadline would [s].
constexpr double kCallBudget_s = 0.005;

const armplan::ArmModel& Model() {
  static const armplan::ArmModel* model = [] {
    auto m = armplan::LoadArmModel(std::string(ARMPLAN_SOURCE_DIR) +
                                   "/config/crustcrawler_ax18a.yaml");
    if (!m.ok()) std::abort();
    return new armplan::ArmModel(*m);
  }();
  return *model;
}

// The moves need servos to run; what they do before anything moves is fuzzed: the request's
// reading, and for a trajectory the checks against the neutral pose in the request's scene.
Status CheckMove(const v1::ExecuteTrajectoryRequest& q, v1::MoveEvent* r) {
  const armplan::ArmModel& model = Model();
  ASSIGN_OR_RETURN(armplan::grab::ExecuteTrajectoryRequest m,
                   armplan::rpc::ReadExecuteTrajectory(model, q, 16));
  static armplan::StatusOr<armplan::collision::CollisionWorld> world =
      armplan::collision::CollisionWorld::Create(model);
  if (!world.ok()) std::abort();
  RETURN_IF_ERROR(world->SetScene(m.scene, m.jaw_opening_m.value_or(0.05)));
  const armplan::ArmJoints neutral{model.neutral_rad[0], model.neutral_rad[1],
                                   model.neutral_rad[2], model.neutral_rad[3]};
  const armplan::motion::TrajectoryCheck c =
      armplan::motion::CheckTrajectory(model, &*world, neutral, m.trajectory);
  if (!c.ok()) return armplan::FailedPreconditionError(c.message);
  armplan::rpc::TrajectoryToProto(m.trajectory, r->mutable_trajectory());
  return armplan::OkStatus();
}

ArmPlannerService* Service() {
  static ArmPlannerService* service = [] {
    const armplan::ArmModel* model = &Model();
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
  if (rpc == "MoveToJoints") {
    return Run<v1::MoveToJointsRequest, v1::MoveEvent>(data, size, [](auto&, auto& q, auto*) {
      return armplan::rpc::ReadMoveToJoints(Model(), q, 16).status();
    });
  }
  if (rpc == "MoveToPoint") {
    return Run<v1::MoveToPointRequest, v1::MoveEvent>(data, size, [](auto&, auto& q, auto*) {
      return armplan::rpc::ReadMoveToPoint(Model(), q, 16).status();
    });
  }
  if (rpc == "ExecuteTrajectory") {
    return Run<v1::ExecuteTrajectoryRequest, v1::MoveEvent>(
        data, size, [](auto&, auto& q, auto* r) { return CheckMove(q, r); });
  }
  std::abort();  // an RPC name CMake set but this file does not know
}
