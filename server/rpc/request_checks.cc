// Request checks: the one way the service says what a field expected and what it got.
#include "server/rpc/request_checks.h"

#include <cmath>

#include "common/str_format.h"

namespace armplan::rpc {

Status FieldError(std::string_view field, std::string_view expected, std::string_view got) {
  std::string m(field);
  m += ": expected ";
  m += expected;
  m += ", got ";
  m += got;
  return InvalidArgumentError(std::move(m));
}

std::string Got(double value) { return StrFormat("%g", value); }

std::string BatchPrefix(int batch_index) {
  return batch_index < 0 ? std::string() : "requests[" + std::to_string(batch_index) + "].";
}

Status CheckFinite(std::string_view field, double value) {
  if (std::isfinite(value)) return OkStatus();
  return FieldError(field, "a finite number", Got(value));
}

Status CheckInRange(std::string_view field, double value, double min, double max,
                    std::string_view unit) {
  if (value >= min && value <= max) return OkStatus();  // false for NaN
  return FieldError(
      field,
      StrFormat("a value in [%g, %g] %.*s", min, max, static_cast<int>(unit.size()), unit.data()),
      Got(value) + " " + std::string(unit));
}

Status CheckJawOpening(const ArmModel& model, std::string_view field, double jaw_m,
                       std::string_view note) {
  const auto range = model.JawOpeningRange();
  if (jaw_m >= range[0] && jaw_m <= range[1]) return OkStatus();
  std::string got = Got(jaw_m) + " m";
  if (!note.empty()) got += " (" + std::string(note) + ")";
  return FieldError(field, StrFormat("an opening in [%.4f, %.4f] m", range[0], range[1]), got);
}

StatusOr<ArmJoints> ReadJoints(const google::protobuf::RepeatedField<double>& in,
                               std::string_view field) {
  if (in.size() != static_cast<int>(kNumArmJoints)) {
    return FieldError(field, "4 values (base_yaw, shoulder, elbow, wrist_roll)",
                      std::to_string(in.size()));
  }
  ArmJoints q;
  for (int i = 0; i < in.size(); ++i) {
    RETURN_IF_ERROR(CheckFinite(std::string(field) + "[" + std::to_string(i) + "] (" +
                                    std::string(JointName(static_cast<std::size_t>(i))) + ")",
                                in[i]));
    q[static_cast<std::size_t>(i)] = in[i];
  }
  return q;
}

StatusOr<Eigen::Vector3d> ReadPoint(const v1::Point3& p, std::string_view field) {
  const Eigen::Vector3d v(p.x_m(), p.y_m(), p.z_m());
  if (!v.allFinite()) {
    return FieldError(field, "finite x_m, y_m, z_m",
                      StrFormat("(%g, %g, %g)", v.x(), v.y(), v.z()));
  }
  return v;
}

namespace {

StatusOr<collision::CylinderObstacle> ReadCylinder(const v1::CylinderObstacle& c, int i) {
  const std::string f = "scene.cylinders[" + std::to_string(i) + "]";
  for (double v : {c.x_m(), c.y_m(), c.z_min_m(), c.z_max_m(), c.radius_m(), c.padding_m()}) {
    RETURN_IF_ERROR(CheckFinite(f, v));
  }
  if (c.radius_m() <= 0 || c.padding_m() < 0 || c.z_min_m() >= c.z_max_m()) {
    return FieldError(f, "radius_m > 0, padding_m >= 0 and z_min_m < z_max_m",
                      StrFormat("radius %g m, padding %g m, z [%g, %g] m", c.radius_m(),
                                c.padding_m(), c.z_min_m(), c.z_max_m()));
  }
  return collision::CylinderObstacle{c.name().empty() ? StrFormat("c%d", i) : c.name(),
                                     c.x_m(),
                                     c.y_m(),
                                     c.z_min_m(),
                                     c.z_max_m(),
                                     c.radius_m(),
                                     c.padding_m()};
}

StatusOr<collision::BoxObstacle> ReadBox(const v1::BoxObstacle& b, int i) {
  const std::string f = "scene.boxes[" + std::to_string(i) + "]";
  for (double v : {b.center().x_m(), b.center().y_m(), b.center().z_m(), b.size_x_m(), b.size_y_m(),
                   b.size_z_m(), b.yaw_rad(), b.padding_m()}) {
    RETURN_IF_ERROR(CheckFinite(f, v));
  }
  if (b.size_x_m() <= 0 || b.size_y_m() <= 0 || b.size_z_m() <= 0 || b.padding_m() < 0) {
    return FieldError(f, "positive sizes and padding_m >= 0",
                      StrFormat("sizes (%g, %g, %g) m, padding %g m", b.size_x_m(), b.size_y_m(),
                                b.size_z_m(), b.padding_m()));
  }
  collision::BoxObstacle box;
  box.name = b.name().empty() ? StrFormat("b%d", i) : b.name();
  box.center_m = {b.center().x_m(), b.center().y_m(), b.center().z_m()};
  box.size_m = {b.size_x_m(), b.size_y_m(), b.size_z_m()};
  box.yaw_rad = b.yaw_rad();
  box.padding_m = b.padding_m();
  return box;
}

}  // namespace

StatusOr<collision::Scene> ReadScene(const v1::Scene& in, int max_objects) {
  if (in.cylinders_size() > max_objects || in.boxes_size() > max_objects) {
    return FieldError(
        "scene", "at most " + std::to_string(max_objects) + " cylinders and boxes each",
        std::to_string(in.cylinders_size()) + " and " + std::to_string(in.boxes_size()));
  }
  collision::Scene out;
  for (int i = 0; i < in.cylinders_size(); ++i) {
    ASSIGN_OR_RETURN(collision::CylinderObstacle c, ReadCylinder(in.cylinders(i), i));
    out.cylinders.push_back(std::move(c));
  }
  for (int i = 0; i < in.boxes_size(); ++i) {
    ASSIGN_OR_RETURN(collision::BoxObstacle b, ReadBox(in.boxes(i), i));
    out.boxes.push_back(std::move(b));
  }
  if (in.has_held_object()) {
    const v1::HeldObject& h = in.held_object();
    if (!(h.radius_m() > 0 && h.height_m() > 0 && h.padding_m() >= 0) ||
        !std::isfinite(h.radius_m() + h.height_m() + h.padding_m())) {
      return FieldError("scene.held_object", "radius_m > 0, height_m > 0, padding_m >= 0",
                        StrFormat("radius %g m, height %g m, padding %g m", h.radius_m(),
                                  h.height_m(), h.padding_m()));
    }
    out.attached = collision::AttachedCylinder{h.radius_m(), h.height_m(), h.padding_m()};
  }
  return out;
}

}  // namespace armplan::rpc
