// ArmPlanner: construction, the devices behind it, and the solver pools. The handlers live by
// family: kinematics_rpcs.cc, perception_rpcs.cc, motion_rpcs.cc, grab_rpcs.cc, sim_rpcs.cc.
#include "server/rpc/arm_planner_service.h"

#include "server/rpc/conversions.h"

namespace armplan::rpc {

ArmPlannerService::ArmPlannerService(const ArmModel& model, const ServiceLimits& limits)
    : model_(model),
      kinematics_(model_),
      default_jaw_opening_m_(
          model_.JawOpeningFromGripperAngle(model_.neutral_rad[static_cast<int>(Joint::kGripper)])),
      model_message_(ModelToProto(model_, kinematics_)),
      limits_(limits) {}

void ArmPlannerService::AttachLidar(std::unique_ptr<hokuyo::UrgDriver> lidar) {
  std::lock_guard<std::mutex> lock(lidar_mutex_);
  lidar_ = std::move(lidar);
}

template <typename T>
StatusOr<std::unique_ptr<T>> ArmPlannerService::Pool<T>::Acquire() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!free_.empty()) {
      std::unique_ptr<T> item = std::move(free_.back());
      free_.pop_back();
      return item;
    }
  }
  return factory_(model_);
}

template <typename T>
void ArmPlannerService::Pool<T>::Release(std::unique_ptr<T> item) {
  std::lock_guard<std::mutex> lock(mutex_);
  free_.push_back(std::move(item));
}

template class ArmPlannerService::Pool<kinematics::IkRefiner>;
template class ArmPlannerService::Pool<motion::MotionPlanner>;

}  // namespace armplan::rpc
