// armplan.v1.ArmPlanner, the service. Its rooms: request_checks.h (what a field expects),
// conversions.h (proto <-> domain), status_mapping.h (domain outcome -> gRPC code), and one file
// of handlers per RPC family (kinematics_rpcs.cc, perception_rpcs.cc, motion_rpcs.cc,
// grab_rpcs.cc, sim_rpcs.cc). Uses gRPC's callback API: handlers run on gRPC's own threads without
// a hand-off, which is what keeps a ComputeIk round trip in tens of microseconds.
#pragma once

#include <atomic>
#include <limits>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "armplan/v1/arm_planner.grpc.pb.h"
#include "drivers/hokuyo/urg_driver.h"
#include "planner/kinematics/arm_kinematics.h"
#include "planner/kinematics/ik_refinement.h"
#include "planner/model/arm_model.h"
#include "planner/motion/motion_planner.h"
#include "planner/perception/target_detector.h"
#include "server/grab/grab_controller.h"
#include "server/rpc/limits.h"
#include "server/sim_control.h"
#include "server/view/arm_publisher.h"
#include "server/view/channels.h"
#include "server/view/hub.h"
#include "server/view/messages.h"

namespace grpc {
class HealthCheckServiceInterface;
}
namespace armplan::grab {
class GrabController;
}
namespace armplan::record {
class FlightRecorder;  // server/record/flight_recorder.h
}

namespace armplan::rpc {

struct MotionDevices;  // server/rpc/grab_rpcs.cc: servo bus, executor, grab controller
struct MotionOptions;  // server/rpc/grab_rpcs.h

class ArmPlannerService final : public v1::ArmPlanner::CallbackService {
 public:
  //! limits: scene, scan and planning-time bounds, and the caps on calls in flight (each long
  //! call holds a gRPC thread). Expects limits.Validate() to be OK.
  explicit ArmPlannerService(const ArmModel& model, const ServiceLimits& limits = {});

  const ServiceLimits& limits() const { return limits_; }
  //! The cap on server-streaming calls open at once (limits().max_streams): a streaming handler
  //! holds a Slot from Acquire() for the stream's life and finishes with its status when full.
  ConcurrencyLimit& stream_limit() const { return streams_; }

  ~ArmPlannerService() override;
  //! The live LIDAR that DetectTargets uses when a request carries no scan.
  void AttachLidar(std::unique_ptr<hokuyo::UrgDriver> lidar);
  //! The servo bus behind Grab, Place, Stop, Home and WatchState (grab_rpcs.cc); after
  //! AttachLidar, so the grab sees the live scan. UNAVAILABLE when the port does not open.
  Status AttachServos(const MotionOptions& options);
  //! Sim mode: the simulator behind the devices, for GetSimTruth and InjectSimFault
  //! (sim_rpcs.cc).
  void AttachSim(std::shared_ptr<SimControl> sim) { sim_ = std::move(sim); }
  //! The telemetry hub and its standard channels: feedback, scans, detections, plans, grab
  //! events and (sim, after AttachSim) the truth, its objects drawn with sim_shapes, are
  //! published there (view_rpcs.cc). Before AttachServos; StartView after it.
  void AttachView(std::shared_ptr<view::Hub> hub, const view::ArmChannels& channels,
                  std::vector<view::SimObjectShape> sim_shapes = {});
  //! Starts the view's threads: its encoder and the idle polls of servos, LIDAR and twin.
  void StartView();
  //! Health follows the devices from here on: NOT_SERVING while a servo does not answer.
  void MonitorHealth(grpc::HealthCheckServiceInterface* health);
  //! The flight recorder the Record RPC starts and stops (record_rpcs.cc).
  void AttachRecorder(std::shared_ptr<record::FlightRecorder> recorder) {
    recorder_ = std::move(recorder);
  }

  // Grab RPCs (grab_rpcs.cc).
  grpc::ServerWriteReactor<v1::GrabEvent>* Grab(grpc::CallbackServerContext* ctx,
                                                const v1::GrabRequest* request) override;
  grpc::ServerUnaryReactor* Place(grpc::CallbackServerContext* ctx, const v1::PlaceRequest* request,
                                  v1::PlaceResponse* response) override;
  grpc::ServerUnaryReactor* Stop(grpc::CallbackServerContext* ctx, const v1::StopRequest* request,
                                 v1::StopResponse* response) override;
  grpc::ServerUnaryReactor* Home(grpc::CallbackServerContext* ctx, const v1::HomeRequest* request,
                                 v1::HomeResponse* response) override;
  grpc::ServerWriteReactor<v1::ArmState>* WatchState(grpc::CallbackServerContext* ctx,
                                                     const v1::WatchStateRequest* request) override;
  // Grip RPCs (grip_rpcs.cc).
  grpc::ServerWriteReactor<v1::GripEvent>* Grip(grpc::CallbackServerContext* ctx,
                                                const v1::GripRequest* request) override;
  grpc::ServerUnaryReactor* SuggestGripThreshold(
      grpc::CallbackServerContext* ctx, const v1::SuggestGripThresholdRequest* request,
      v1::SuggestGripThresholdResponse* response) override;
  // Move RPCs (move_rpcs.cc).
  grpc::ServerWriteReactor<v1::MoveEvent>* MoveToJoints(
      grpc::CallbackServerContext* ctx, const v1::MoveToJointsRequest* request) override;
  grpc::ServerWriteReactor<v1::MoveEvent>* MoveToPoint(
      grpc::CallbackServerContext* ctx, const v1::MoveToPointRequest* request) override;
  grpc::ServerWriteReactor<v1::MoveEvent>* ExecuteTrajectory(
      grpc::CallbackServerContext* ctx, const v1::ExecuteTrajectoryRequest* request) override;
  // Self-calibration (calibrate_auto_rpc.cc).
  grpc::ServerWriteReactor<v1::CalibrateAutoEvent>* CalibrateAuto(
      grpc::CallbackServerContext* ctx, const v1::CalibrateAutoRequest* request) override;
  // Sim-only RPCs (sim_rpcs.cc).
  grpc::ServerUnaryReactor* GetSimTruth(grpc::CallbackServerContext* ctx,
                                        const v1::GetSimTruthRequest* request,
                                        v1::SimTruth* response) override;
  grpc::ServerUnaryReactor* InjectSimFault(grpc::CallbackServerContext* ctx,
                                           const v1::InjectSimFaultRequest* request,
                                           v1::InjectSimFaultResponse* response) override;
  // Flight recorder (record_rpcs.cc).
  grpc::ServerUnaryReactor* Record(grpc::CallbackServerContext* ctx,
                                   const v1::RecordRequest* request,
                                   v1::RecordResponse* response) override;

  // Robot description (description_rpcs.cc).
  grpc::ServerUnaryReactor* GetRobotDescription(grpc::CallbackServerContext* ctx,
                                                const v1::GetRobotDescriptionRequest* request,
                                                v1::RobotDescription* response) override;
  // The telemetry stream's counters (view_rpcs.cc).
  grpc::ServerUnaryReactor* GetViewStats(grpc::CallbackServerContext* ctx,
                                         const v1::GetViewStatsRequest* request,
                                         v1::ViewStats* response) override;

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
  grpc::ServerUnaryReactor* PlanMotion(grpc::CallbackServerContext* ctx,
                                       const v1::MotionPlanRequest* request,
                                       v1::MotionPlanResponse* response) override;
  grpc::ServerUnaryReactor* CheckState(grpc::CallbackServerContext* ctx,
                                       const v1::CheckStateRequest* request,
                                       v1::CheckStateResponse* response) override;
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
  Status Fit(const v1::CalibrateRequest& request, v1::CalibrateResponse* response) const;
  Status Detect(const v1::DetectTargetsRequest& request, v1::DetectTargetsResponse* response) const;
  //! With servos: marks the segments of a live scan that are the arm itself at its present
  //! joint angles (verdict "arm"), as the grab does (grab_rpcs.cc).
  void MarkArmInLiveScan(perception::Detection* detection) const;

  //! time_budget_s: what is left of the caller's deadline.
  Status Plan(const v1::MotionPlanRequest& request, v1::MotionPlanResponse* response,
              double time_budget_s = std::numeric_limits<double>::infinity()) const;
  Status Check(const v1::CheckStateRequest& request, v1::CheckStateResponse* response) const;

  static constexpr int kMaxBatchSize = 100000;
  static constexpr int kMaxPackedTargets = 100000;

 private:
  // A request's options, checked and resolved once (jaw opening, model, height window).
  struct IkOptions {
    bool three_vector = false;
    double jaw_opening_m = 0;
    kinematics::ThreeVectorOptions three;
    kinematics::FourVectorOptions four;
  };
  Status PrepareIk(const v1::ComputeIkRequest& request, int batch_index, IkOptions* out) const;
  // The opening a request asks for (jaw_opening_m, or target_width_m + jaw_margin_m), checked.
  StatusOr<double> RequestedJawOpening(const v1::ComputeIkRequest& request,
                                       const std::string& field_prefix) const;
  kinematics::IkResult SolveIk(const IkOptions& options, double x_m, double y_m, double z_m) const;
  // Joints and (unless omitted) servo ticks of one solution.
  void FillSolution(const ArmJoints& q, double jaw_opening_m, double reach_m, bool omit_servo_ticks,
                    v1::IkSolution* out) const;
  // Refines when the analytic answer does not meet the request; fills the response.
  Status Refine(const v1::ComputeIkRequest& request, const IkOptions& options,
                const kinematics::IkResult& analytic, double time_budget_s,
                v1::ComputeIkResponse* response) const;
  kinematics::IkRequest RefinementRequest(const v1::ComputeIkRequest& request,
                                          const IkOptions& options, double time_budget_s) const;
  Status CheckRefinementOptions(const v1::IkRefinementOptions& options, int batch_index) const;
  // The grab controller behind the motion RPCs; null without servos (grab_rpcs.cc).
  grab::GrabController* Controller() const;
  // One scan from the live LIDAR: FAILED_PRECONDITION without one, UNAVAILABLE when it fails.
  StatusOr<perception::LaserScan> LiveScan() const;

  // IkRefiner and MotionPlanner hold solver state and are single-threaded: each call borrows
  // one from a pool, which grows to the number of concurrent calls.
  template <typename T>
  class Pool {  // instantiated in arm_planner_service.cc
   public:
    using Factory = StatusOr<std::unique_ptr<T>> (*)(const ArmModel&);
    Pool(const ArmModel& model, Factory factory) : model_(model), factory_(factory) {}
    StatusOr<std::unique_ptr<T>> Acquire();
    void Release(std::unique_ptr<T> item);

   private:
    const ArmModel& model_;
    Factory factory_;
    std::mutex mutex_;
    std::vector<std::unique_ptr<T>> free_;
  };

  ArmModel model_;
  kinematics::ArmKinematics kinematics_;
  double default_jaw_opening_m_;
  v1::ArmModel model_message_;
  mutable Pool<kinematics::IkRefiner> refiners_{
      model_, [](const ArmModel& m) -> StatusOr<std::unique_ptr<kinematics::IkRefiner>> {
        return std::make_unique<kinematics::IkRefiner>(m);
      }};
  mutable Pool<motion::MotionPlanner> planners_{model_, &motion::MotionPlanner::Create};
  perception::TargetDetector detector_{model_};
  const ServiceLimits limits_;
  mutable ConcurrencyLimit plans_{"PlanMotion calls", limits_.max_concurrent_plans};
  mutable ConcurrencyLimit streams_{"streaming calls", limits_.max_streams};
  mutable std::mutex lidar_mutex_;  // one transaction on the sensor at a time
  std::unique_ptr<hokuyo::UrgDriver> lidar_;
  // shared_ptr: its deleter is bound where MotionDevices is complete (grab_rpcs.cc).
  std::shared_ptr<MotionDevices> motion_;  // null without --servo-port
  std::shared_ptr<SimControl> sim_;        // null unless --sim
  std::shared_ptr<record::FlightRecorder> recorder_;  // the Record RPC's
  std::shared_ptr<view::Hub> hub_;  // null: no telemetry
  // Last: destroyed first. Shared with the grab controller's observer (view_rpcs.cc).
  std::shared_ptr<view::ArmPublisher> publisher_;  // null: no telemetry
};

}  // namespace armplan::rpc
