// armplan.v1.ArmPlanner: request validation, the calls into planner/, and status mapping.
// Uses gRPC's callback API: handlers run on gRPC's own threads without a hand-off, which is
// what keeps a ComputeIk round trip in tens of microseconds.
#pragma once

#include <limits>
#include <memory>
#include <mutex>
#include <vector>

#include "armplan/v1/arm_planner.grpc.pb.h"
#include "planner/kinematics/arm_kinematics.h"
#include "planner/kinematics/ik_refinement.h"
#include "planner/model/arm_model.h"
#include "planner/perception/target_detector.h"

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
  grpc::ServerUnaryReactor* Calibrate(grpc::CallbackServerContext* ctx,
                                      const v1::CalibrateRequest* request,
                                      v1::CalibrateResponse* response) override;
  grpc::ServerUnaryReactor* DetectTargets(grpc::CallbackServerContext* ctx,
                                          const v1::DetectTargetsRequest* request,
                                          v1::DetectTargetsResponse* response) override;
  grpc::ServerUnaryReactor* ComputeIkPacked(grpc::CallbackServerContext* ctx,
                                            const v1::ComputeIkPackedRequest* request,
                                            v1::ComputeIkPackedResponse* response) override;

  //! The handlers' logic without gRPC transport, for tests and the in-process benchmark
  //! baseline. batch_index >= 0 names the item in error messages ("requests[3].target.x_m").
  Status Fk(const v1::ComputeFkRequest& request, v1::ComputeFkResponse* response) const;
  //! time_budget_s caps refinement (the rest of the caller's deadline).
  Status Ik(const v1::ComputeIkRequest& request, v1::ComputeIkResponse* response,
            int batch_index = -1,
            double time_budget_s = std::numeric_limits<double>::infinity()) const;
  Status IkPacked(const v1::ComputeIkPackedRequest& request,
                  v1::ComputeIkPackedResponse* response) const;
  Status Calibrate(const v1::CalibrateRequest& request, v1::CalibrateResponse* response) const;
  Status Detect(const v1::DetectTargetsRequest& request, v1::DetectTargetsResponse* response) const;

  static constexpr int kMaxScanRays = 100000;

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
  // Refines when the analytic answer does not meet the request; fills the response.
  Status Refine(const v1::ComputeIkRequest& request, const IkOptions& options,
                const IkResult& analytic, double time_budget_s,
                v1::ComputeIkResponse* response) const;
  Status CheckRefinementOptions(const v1::IkRefinementOptions& options, int batch_index) const;

  // IkRefiner holds NLopt state and is single-threaded: calls borrow one from this pool.
  class RefinerPool {
   public:
    explicit RefinerPool(const ArmModel& model) : model_(model) {}
    std::unique_ptr<IkRefiner> Acquire();
    void Release(std::unique_ptr<IkRefiner> refiner);

   private:
    const ArmModel& model_;
    std::mutex mutex_;
    std::vector<std::unique_ptr<IkRefiner>> free_;
  };

  ArmModel model_;
  ArmKinematics kinematics_;
  double default_jaw_opening_m_;
  v1::ArmModel model_message_;
  mutable RefinerPool refiners_{model_};
  perception::TargetDetector detector_{model_};
};

}  // namespace armplan::rpc
