// GetRobotDescription: the arm's URDF (planner/model/urdf.h) and the joint names it shares
// with the API's joint vectors.
#include "planner/model/urdf.h"
#include "server/rpc/arm_planner_service.h"
#include "server/rpc/internal/reactors.h"

namespace armplan::rpc {

grpc::ServerUnaryReactor* ArmPlannerService::GetRobotDescription(
    grpc::CallbackServerContext* ctx, const v1::GetRobotDescriptionRequest*,
    v1::RobotDescription* response) {
  return internal::Answer(ctx, [&] {
    // A few kilobytes of text from the loaded model: cheap enough to build per call.
    response->set_urdf(ArmModelToUrdf(model_));
    for (std::string_view name : UrdfJointNames()) response->add_joint_names(std::string(name));
    return OkStatus();
  });
}

}  // namespace armplan::rpc
