// Request checks at the API edge: each refusal is INVALID_ARGUMENT with "field: expected X, got
// Y", where field is the proto field's path ("requests[3].target.x_m").
//
//   RETURN_IF_ERROR(CheckFinite("goal.wrist_roll_rad", g.wrist_roll_rad()));
//   ASSIGN_OR_RETURN(ArmJoints q, ReadJoints(req.joints_rad(), "joints_rad"));
#pragma once

#include <Eigen/Core>
#include <string>
#include <string_view>

#include "armplan/v1/arm_planner.pb.h"
#include "common/status.h"
#include "planner/collision/collision_world.h"
#include "planner/model/arm_model.h"

namespace armplan::rpc {

//! INVALID_ARGUMENT "field: expected <expected>, got <got>".
Status FieldError(std::string_view field, std::string_view expected, std::string_view got);
//! "%g" of a value, for the "got" of FieldError.
std::string Got(double value);

//! "requests[i]." for item i of a batch, "" outside one (batch_index < 0).
std::string BatchPrefix(int batch_index);

//! value must be finite.
Status CheckFinite(std::string_view field, double value);
//! value must lie in [min, max] (and be finite); unit is printed after the bounds ("m", "s").
Status CheckInRange(std::string_view field, double value, double min, double max,
                    std::string_view unit);
//! A jaw opening within the model's range; note is appended to the "got" ("target width +
//! margin").
Status CheckJawOpening(const ArmModel& model, std::string_view field, double jaw_m,
                       std::string_view note = "");

//! Exactly 4 finite joint angles (base_yaw, shoulder, elbow, wrist_roll).
StatusOr<ArmJoints> ReadJoints(const google::protobuf::RepeatedField<double>& in,
                               std::string_view field);
//! A point with finite coordinates.
StatusOr<Eigen::Vector3d> ReadPoint(const v1::Point3& p, std::string_view field);

//! Cylinders, boxes and the held object, at most max_objects cylinders and boxes each.
StatusOr<collision::Scene> ReadScene(const v1::Scene& in, int max_objects);

}  // namespace armplan::rpc
