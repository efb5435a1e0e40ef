// What the service may ask of a simulated robot: its ground truth and fault injection
// (GetSimTruth, InjectSimFault). An interface, so that the service links no simulator: main
// wires the MuJoCo twin in behind it (server/sim/twin_sim_control.h, ARMPLAN_WITH_TWIN), and a
// server on real devices has none.
//
//   std::shared_ptr<SimControl> sim = MakeTwinSimControl(world);   // armplan-server --sim
//   SimTruth t = sim->Truth(/*events_after=*/cursor);  cursor = t.last_seq;
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "common/status.h"
#include "planner/model/arm_model.h"

namespace armplan::rpc {

//! One scene object's ground truth in the arm base frame.
struct SimObjectTruth {
  std::string name;  //!< cylinder<i>, box<i>, wall<i> in scene order.
  bool is_static = false;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  //!< Centre of mass [m].
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
  double tilt_rad = 0;  //!< Angle of the object's axis from vertical [rad].
  double speed_m_per_s = 0;
  bool grasped = false;
  bool tipped = false;
};

//! One event of the simulator's log ("tipped", "pushed", "grasped", ...).
struct SimEventRecord {
  std::uint64_t seq = 0;  //!< Place in the log: 1, 2, ...
  double time_s = 0;      //!< Simulated time [s].
  std::string kind;
  std::string object;
  std::string detail;
};

struct SimTruth {
  double time_s = 0;  //!< Simulated time [s].
  JointVector joints_rad{};
  std::vector<SimObjectTruth> objects;
  std::vector<SimEventRecord> events;  //!< seq > the cursor asked for, oldest first.
  std::uint64_t last_seq = 0;          //!< Pass as the next cursor.
  std::uint64_t unsafe_commands = 0;   //!< Servo goals outside the joint limits so far.
};

enum class SimFaultKind {
  kServoDisconnect,        //!< The servo falls silent (cable pulled).
  kServoReconnect,         //!< It answers again.
  kServoDropReplies,       //!< Its next `count` replies vanish.
  kServoCorruptChecksums,  //!< Its next `count` replies have a wrong checksum.
  kServoAlarm,             //!< Its status packets carry `alarm_bits` from now on (0 clears).
  kLidarDisconnect,        //!< The LIDAR falls silent (USB pulled).
  kLidarReconnect,         //!< It answers again, as after a power cycle.
  kLidarGarble,            //!< Its next `count` replies arrive garbled.
};

struct SimFault {
  SimFaultKind kind = SimFaultKind::kServoDisconnect;
  int servo_id = 0;    //!< The servo kinds only.
  int count = 1;       //!< The drop, corrupt and garble kinds.
  int alarm_bits = 0;  //!< kServoAlarm: 0x01 input voltage, 0x04 overheating, 0x20 overload.
};

class SimControl {
 public:
  virtual ~SimControl() = default;
  //! Ground truth now and the events after the cursor.
  virtual SimTruth Truth(std::uint64_t events_after) = 0;
  //! NOT_FOUND for an unknown servo, INVALID_ARGUMENT for a bad count or alarm byte.
  virtual Status InjectFault(const SimFault& fault) = 0;
};

}  // namespace armplan::rpc
