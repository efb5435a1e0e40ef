// armplan.v1.ArmPlanner: request validation, the calls into planner/, and status mapping.
// Uses gRPC's callback API: handlers run on gRPC's own threads without a hand-off, which is
// what keeps a ComputeIk round trip in tens of microseconds.
#pragma once

#include <memory>

#include "armplan/v1/arm_planner.grpc.pb.h"
#include "planner/kinematics/arm_kinematics.h"
#include "planner/model/arm_model.h"

namespace armplan::rpc {

class ArmPlannerService final : public v1::ArmPlanner::CallbackService {
 public:
  explicit ArmPlannerService(const ArmModel& model);

  grpc::ServerUnaryReactor* GetArmModel(grpc::CallbackServerContext* ctx,
                                        const v1::GetArmModelRequest* request,
                                        v1::ArmModel* response) override;
  grpc::ServerUnaryReactor* ComputeFk(grpc::CallbackServerContext* ctx,
                                      const v1::ComputeFkRequest* request,
                                      v1::ComputeFkResponse* response) override;
  grpc::ServerUnaryReactor* ComputeIk(grpc::CallbackServerContext* ctx,
                                      const v1::ComputeIkRequest* request,
                                      v1::ComputeIkResponse* response) override;
  grpc::ServerUnaryReactor* ComputeIkBatch(grpc::CallbackServerContext* ctx,
                                           const v1::ComputeIkBatchRequest* request,
                                           v1::ComputeIkBatchResponse* response) override;

  //! The handlers' logic without gRPC transport, for tests and the in-process benchmark
  //! baseline. batch_index >= 0 names the item in error messages ("requests[3].target.x_m").
  Status Fk(const v1::ComputeFkRequest& request, v1::ComputeFkResponse* response) const;
  Status Ik(const v1::ComputeIkRequest& request, v1::ComputeIkResponse* response,
            int batch_index = -1) const;

  static constexpr int kMaxBatchSize = 100000;

 private:
  ArmModel model_;
  ArmKinematics kinematics_;
  double default_jaw_opening_m_;
  v1::ArmModel model_message_;
};

}  // namespace armplan::rpc
