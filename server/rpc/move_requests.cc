// The move RPCs' requests, read and checked (move_requests.h).
#include "server/rpc/move_requests.h"

#include <numbers>
#include <optional>
#include <string>

#include "common/str_format.h"
#include "server/rpc/request_checks.h"

namespace armplan::rpc {
namespace {

StatusOr<std::optional<double>> ReadJaw(const ArmModel& model, bool has, double jaw_m) {
  if (!has) return std::optional<double>();
  RETURN_IF_ERROR(CheckJawOpening(model, "jaw_opening_m", jaw_m));
  return std::optional<double>(jaw_m);
}

StatusOr<motion::JointTrajectory> ReadTrajectory(const v1::JointTrajectory& in) {
  if (in.points_size() > kMaxTrajectoryPoints) {
    return FieldError("trajectory.points", StrFormat("at most %d points", kMaxTrajectoryPoints),
                      std::to_string(in.points_size()));
  }
  motion::JointTrajectory t;
  t.duration_s = in.duration_s();
  t.points.reserve(static_cast<std::size_t>(in.points_size()));
  for (int k = 0; k < in.points_size(); ++k) {
    const v1::TrajectoryPoint& p = in.points(k);
    motion::TrajectoryPoint q;
    q.time_from_start_s = p.time_from_start_s();
    const std::string field = StrFormat("trajectory.points[%d]", k);
    ASSIGN_OR_RETURN(q.positions_rad, ReadJoints(p.positions_rad(), field + ".positions_rad"));
    // Velocities may be left out (zero); the checks use the positions' differences too.
    if (p.velocities_rad_per_s_size() != 0) {
      ASSIGN_OR_RETURN(q.velocities_rad_per_s,
                       ReadJoints(p.velocities_rad_per_s(), field + ".velocities_rad_per_s"));
    }
    t.points.push_back(q);
  }
  if (!t.points.empty() && !(t.duration_s >= t.points.back().time_from_start_s)) {
    t.duration_s = t.points.back().time_from_start_s;
  }
  return t;
}

}  // namespace

StatusOr<grab::MoveToJointsRequest> ReadMoveToJoints(const ArmModel& model,
                                                     const v1::MoveToJointsRequest& req,
                                                     int max_objects) {
  grab::MoveToJointsRequest r;
  ASSIGN_OR_RETURN(r.joints_rad, ReadJoints(req.joints_rad(), "joints_rad"));
  ASSIGN_OR_RETURN(r.jaw_opening_m, ReadJaw(model, req.has_jaw_opening_m(), req.jaw_opening_m()));
  ASSIGN_OR_RETURN(r.scene, ReadScene(req.scene(), max_objects));
  return r;
}

StatusOr<grab::MoveToPointRequest> ReadMoveToPoint(const ArmModel& model,
                                                   const v1::MoveToPointRequest& req,
                                                   int max_objects) {
        grab::MoveToPointRequest r;
        if (!req.has_target()) return FieldError("target", "a point", "none");
        ASSIGN_OR_RETURN(r.target_m, ReadPoint(req.target(), "target"));
        if (req.has_max_tilt_rad()) {
          RETURN_IF_ERROR(
              CheckInRange("max_tilt_rad", req.max_tilt_rad(), 0, std::numbers::pi / 2, "rad"));
          r.max_tilt_rad = req.max_tilt_rad();
        }
        ASSIGN_OR_RETURN(r.jaw_opening_m,
                         ReadJaw(model, req.has_jaw_opening_m(), req.jaw_opening_m()));
        if (req.has_wrist_roll_rad()) {
          RETURN_IF_ERROR(CheckFinite("wrist_roll_rad", req.wrist_roll_rad()));
          r.wrist_roll_rad = req.wrist_roll_rad();
        }
        r.allow_back = req.allow_back();
        ASSIGN_OR_RETURN(r.scene, ReadScene(req.scene(), max_objects));
  return r;
}

StatusOr<grab::ExecuteTrajectoryRequest> ReadExecuteTrajectory(
    const ArmModel& model, const v1::ExecuteTrajectoryRequest& req, int max_objects) {
  grab::ExecuteTrajectoryRequest r;
  ASSIGN_OR_RETURN(r.trajectory, ReadTrajectory(req.trajectory()));
  ASSIGN_OR_RETURN(r.jaw_opening_m, ReadJaw(model, req.has_jaw_opening_m(), req.jaw_opening_m()));
  ASSIGN_OR_RETURN(r.scene, ReadScene(req.scene(), max_objects));
  return r;
}

}  // namespace armplan::rpc
