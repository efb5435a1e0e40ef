// The gripper on its own (the Grip RPC, `armctl grip open|close|tune`): what to do, the samples
// it streams and how it ended. GrabController::OperateGripper runs it, the arm held where it is.
//
//   GripRequest close;  // GripAction::kClose, the configured threshold
//   GripResult r = *controller->OperateGripper(close, [](const GripSample& s) { ... });
//   if (r.outcome == GripOutcome::kHolding) ... r.gripper_rad
#pragma once

#include <functional>
#include <optional>
#include <string>

namespace armplan::grab {

enum class GripAction {
  kOpen,     //!< To an opening (default: the neutral pose's gripper angle).
  kClose,    //!< Toward the closed limit until the load passes the threshold (seed §3.1).
  kMeasure,  //!< Toward the closed limit without a threshold, until the limit or a stall.
};

enum class GripOutcome {
  kHolding,      //!< kClose: the load passed the threshold; holding the squeeze past the contact.
  kClosedOnAir,  //!< kClose, kMeasure: at the closed limit without passing the threshold.
  kOpened,       //!< kOpen: at the requested angle.
  kContact,      //!< kMeasure: the jaws stalled short of the limit; holding where they stopped.
  kStopped,      //!< Stop: holding (or limp) where it was.
  kFaulted,      //!< A device fault, or the gripper did not get there in time: FAULT.
};
//! "HOLDING", "CLOSED_ON_AIR", ...
const char* GripOutcomeName(GripOutcome outcome);

struct GripRequest {
  GripAction action = GripAction::kClose;
  int load_threshold = 0;                  //!< kClose: 1..1023; 0 uses the configured one.
  std::optional<double> open_gripper_rad;  //!< kOpen: the goal [rad]; empty: neutral's.
};

//! One control cycle's read-back of the gripper servo.
struct GripSample {
  double time_s = 0;         //!< Since the Grip started (controller clock) [s].
  double gripper_rad = 0;    //!< Finger angle [rad].
  int load = 0;              //!< Signed present load as the servo reports it (0.1 % units).
  int load_toward_goal = 0;  //!< The same, positive when the motor pushes toward the goal.
};
using GripSampleSink = std::function<void(const GripSample&)>;

struct GripResult {
  GripOutcome outcome = GripOutcome::kOpened;
  std::string message;       //!< What happened, with the numbers.
  double gripper_rad = 0;    //!< Where the jaws stopped [rad].
  int load_toward_goal = 0;  //!< At the end (kContact: the load at contact).
  int peak_load = 0;         //!< Largest load toward the goal over the motion.
  int load_threshold = 0;    //!< kClose: the threshold used.
  double hold_rad = 0;       //!< The gripper goal held afterwards [rad].
};

}  // namespace armplan::grab
