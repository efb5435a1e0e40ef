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
  grpc::ServerUnaryReactor* ComputeIkPacked(grpc::CallbackServerContext* ctx,
                                            const v1::ComputeIkPackedRequest* request,
                                            v1::ComputeIkPackedResponse* response) override;

  //! The handlers' logic without gRPC transport, for tests and the in-process benchmark
  //! baseline. batch_index >= 0 names the item in error messages ("requests[3].target.x_m").
  Status Fk(const v1::ComputeFkRequest& request, v1::ComputeFkResponse* response) const;
  Status Ik(const v1::ComputeIkRequest& request, v1::ComputeIkResponse* response,
            int batch_index = -1) const;
  Status IkPacked(const v1::ComputeIkPackedRequest& request,
                  v1::ComputeIkPackedResponse* response) const;

  static constexpr int kMaxBatchSize = 100000;
  static constexpr int kMaxPackedTargets = 100000;
  //! Largest request the server accepts (a full packed request is 2.4 MB) [bytes].
  static constexpr int kMaxRequestBytes = 16 << 20;

 private:
  // A request's options, checked and resolved once (jaw opening, model, height window).
  struct IkOptions {
    bool three_vector = false;
    double jaw_opening_m = 0;
    ThreeVectorOptions three;
    FourVectorOptions four;
  };
  Status PrepareIk(const v1::ComputeIkRequest& request, int batch_index, IkOptions* out) const;
  IkResult SolveIk(const IkOptions& options, double x_m, double y_m, double z_m) const;

  ArmModel model_;
  ArmKinematics kinematics_;
  double default_jaw_opening_m_;
  v1::ArmModel model_message_;
};

}  // namespace armplan::rpc
