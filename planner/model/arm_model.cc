// Gripper geometry and validation of an ArmModel.
#include "planner/model/arm_model.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <set>
#include <sstream>

#include "common/str_format.h"

namespace armplan {
namespace {

bool PositiveFinite(double v) { return std::isfinite(v) && v > 0; }

// "key: expected <expected>, got <got>".
Status Expected(const std::string& key, const std::string& expected, double got) {
  return InvalidArgumentError(key + ": expected " + expected + ", got " + StrFormat("%.6g", got));
}

Status ValidateCollision(const CollisionGeometry& c) {
  if (!c.configured) return OkStatus();
  auto bad = [](const std::string& key, const std::string& expected, double got) {
    return Expected("collision." + key, expected, got);
  };
  auto padding_ok = [](double p) { return std::isfinite(p) && p >= 0 && p <= 0.1; };
  const std::pair<const char*, const LinkShape*> links[] = {{"links.upper_arm", &c.upper_arm},
                                                             {"links.forearm", &c.forearm}};
  for (const auto& [key, link] : links) {
    if (!PositiveFinite(link->radius_m) || link->radius_m > 0.2) {
      return bad(std::string(key) + ".radius_m", "a radius in (0, 0.2] m", link->radius_m);
    }
    if (!padding_ok(link->padding_m)) {
      return bad(std::string(key) + ".padding_m", "a padding in [0, 0.1] m", link->padding_m);
    }
  }
  if (!padding_ok(c.palm_padding_m)) {
    return bad("links.palm_padding_m", "a padding in [0, 0.1] m", c.palm_padding_m);
  }
  if (!padding_ok(c.finger_padding_m)) {
    return bad("links.finger_padding_m", "a padding in [0, 0.1] m", c.finger_padding_m);
  }
  if (!std::isfinite(c.ground_z_m) || c.ground_z_m >= 0 || c.ground_z_m < -5) {
    return bad("ground_z_m", "a height in [-5, 0) m below the arm base", c.ground_z_m);
  }
  const std::pair<const char*, const AlignedBoxSpec*> boxes[] = {
      {"chassis", &c.chassis}, {"lidar_housing", &c.lidar_housing}};
  for (const auto& [key, b] : boxes) {
    const double lo[] = {b->x_min_m, b->y_min_m, b->z_min_m};
    const double hi[] = {b->x_max_m, b->y_max_m, b->z_max_m};
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(lo[k]) || !std::isfinite(hi[k]) || lo[k] >= hi[k]) {
        return InvalidArgumentError("collision." + std::string(key) +
                                    ": expected finite min < max "
                                    "on every axis, got " +
                                    StrFormat("%.6g", lo[k]) + " and " + StrFormat("%.6g", hi[k]) +
                                    " on axis " + "xyz"[k]);
      }
    }
    if (!padding_ok(b->padding_m)) {
      return bad(std::string(key) + ".padding_m", "a padding in [0, 0.1] m", b->padding_m);
    }
  }
  if (!PositiveFinite(c.workspace_resolution_m) || c.workspace_resolution_m > 0.1) {
    return bad("workspace_resolution_m", "a distance in (0, 0.1] m", c.workspace_resolution_m);
  }
  return OkStatus();
}

// Link lengths, the pivot offset and the shoulder elevation.
Status ValidateGeometry(const ArmGeometry& g) {
  const std::pair<const char*, double> lengths[] = {
      {"geometry.shoulder_offset_m", g.shoulder_offset_m},
      {"geometry.upper_arm_m", g.upper_arm_m},
      {"geometry.forearm_m", g.forearm_m},
      {"geometry.gripper.palm_reach_m", g.gripper.palm_reach_m},
      {"geometry.gripper.finger_length_m", g.gripper.finger_length_m},
      {"geometry.gripper.finger_width_m", g.gripper.finger_width_m},
      {"geometry.gripper.paddle_depth_m", g.gripper.paddle_depth_m},
      {"geometry.gripper.palm_half_width_m", g.gripper.palm_half_width_m},
      {"geometry.gripper.palm_half_depth_m", g.gripper.palm_half_depth_m},
  };
  for (const auto& [key, value] : lengths) {
    if (!PositiveFinite(value) || value > 10.0) {
      return Expected(key, "a length in metres in (0, 10]", value);
    }
  }
  if (!std::isfinite(g.gripper.pivot_offset_m) || g.gripper.pivot_offset_m < 0 ||
      g.gripper.pivot_offset_m > 1.0) {
    return Expected("geometry.gripper.pivot_offset_m", "a length in metres in [0, 1]",
                    g.gripper.pivot_offset_m);
  }
  const double tip = g.gripper.finger_tip_beyond_center_m;
  if (!std::isfinite(tip) || tip < 0 || tip > 0.2) {
    return Expected("geometry.gripper.finger_tip_beyond_center_m", "a length in [0, 0.2] m", tip);
  }
  const double half_pi = std::numbers::pi / 2;
  if (!std::isfinite(g.shoulder_elevation_rad) || std::abs(g.shoulder_elevation_rad) > half_pi) {
    return Expected("geometry.shoulder_elevation_rad", "an angle in [-pi/2, pi/2] rad",
                    g.shoulder_elevation_rad);
  }
  return OkStatus();
}

Status ValidateServoModel(const ServoModel& s) {
  if (s.model_name.empty())
    return InvalidArgumentError("servo.model: expected a model name, got \"\"");
  if (s.min_ticks < 0 || s.max_ticks <= s.min_ticks || s.max_ticks > 65535) {
    return InvalidArgumentError(
        "servo.min_ticks/max_ticks: expected 0 <= min < max <= 65535, got " +
        std::to_string(s.min_ticks) + " and " + std::to_string(s.max_ticks));
  }
  if (s.center_ticks <= s.min_ticks || s.center_ticks >= s.max_ticks) {
    return InvalidArgumentError(
        "servo.center_ticks: expected a value strictly between " + std::to_string(s.min_ticks) +
        " and " + std::to_string(s.max_ticks) + ", got " + std::to_string(s.center_ticks));
  }
  if (!PositiveFinite(s.range_rad) || s.range_rad > 2 * std::numbers::pi) {
    return Expected("servo.range_rad", "an angle in (0, 2 pi] rad", s.range_rad);
  }
  return OkStatus();
}

// One joint's limits, rates and servos (IDs unique across the arm: *ids collects them).
Status ValidateJoint(std::string_view name, const JointSpec& j, const ServoModel& s,
                     std::set<int>* ids) {
  const std::string key = "joints." + std::string(name);
  if (!std::isfinite(j.min_rad) || !std::isfinite(j.max_rad) || j.min_rad >= j.max_rad) {
    return InvalidArgumentError(key + ": expected finite min_rad < max_rad, got min_rad " +
                                StrFormat("%.6g", j.min_rad) + " and max_rad " +
                                StrFormat("%.6g", j.max_rad));
  }
  if (!PositiveFinite(j.max_velocity_rad_per_s)) {
    return Expected(key + ".max_velocity_rad_per_s", "a positive velocity in rad/s",
                    j.max_velocity_rad_per_s);
  }
  if (!PositiveFinite(j.max_acceleration_rad_per_s2)) {
    return Expected(key + ".max_acceleration_rad_per_s2", "a positive acceleration in rad/s^2",
                    j.max_acceleration_rad_per_s2);
  }
  if (j.servos.empty() || j.servos.size() > 2) {
    return InvalidArgumentError(key + ".servos: expected one servo or a mirrored pair, got " +
                                std::to_string(j.servos.size()) + " servos");
  }
  for (std::size_t k = 0; k < j.servos.size(); ++k) {
    const ServoSpec& sv = j.servos[k];
    const std::string skey = key + ".servos[" + std::to_string(k) + "]";
    if (sv.id < 0 || sv.id > 253) {
      return InvalidArgumentError(skey + ".id: expected a Dynamixel ID in 0..253, got " +
                                  std::to_string(sv.id));
    }
    if (!ids->insert(sv.id).second) {
      return InvalidArgumentError(skey + ".id: expected a unique ID, got " + std::to_string(sv.id) +
                                  " which another servo already uses");
    }
    if (sv.direction != 1 && sv.direction != -1) {
      return InvalidArgumentError(skey + ".direction: expected 1 or -1, got " +
                                  std::to_string(sv.direction));
    }
    // Both joint limits must map to ticks the servo can reach.
    for (double limit : {j.min_rad, j.max_rad}) {
      const double ticks =
          s.center_ticks + sv.direction * limit / s.rad_per_tick() + sv.zero_offset_ticks;
      if (ticks < s.min_ticks - 0.5 || ticks > s.max_ticks + 0.5) {
        return InvalidArgumentError(skey + ": joint limit " + StrFormat("%.6g", limit) +
                                    " rad maps to " + StrFormat("%.6g", ticks) +
                                    " ticks; expected ticks in [" + std::to_string(s.min_ticks) +
                                    ", " + std::to_string(s.max_ticks) +
                                    "] (narrow the joint limits or fix zero_offset_ticks)");
      }
    }
  }
  if (j.servos.size() == 2 && j.servos[0].direction == j.servos[1].direction) {
    return InvalidArgumentError(key + ".servos: a mirrored pair needs opposite directions, got " +
                                std::to_string(j.servos[0].direction) + " for both");
  }
  return OkStatus();
}

}  // namespace

std::string_view JointName(Joint joint) {
  switch (joint) {
    case Joint::kBaseYaw: return "base_yaw";
    case Joint::kShoulder: return "shoulder";
    case Joint::kElbow: return "elbow";
    case Joint::kWristRoll: return "wrist_roll";
    case Joint::kGripper: return "gripper";
  }
  return "unknown";
}

GripperBodies GripperBodiesOf(const GripperGeometry& g) {
  GripperBodies b;
  b.palm.center_m = {0, 0, 0.5 * g.palm_reach_m};
  b.palm.half_m = {g.palm_half_width_m, g.palm_half_depth_m, 0.5 * g.palm_reach_m};
  b.finger_reach_m = g.finger_length_m + g.finger_tip_beyond_center_m;
  b.finger.center_m = {0, 0, 0.5 * b.finger_reach_m};
  b.finger.half_m = {0.5 * g.finger_width_m, 0.5 * g.paddle_depth_m, 0.5 * b.finger_reach_m};
  return b;
}

double MaxLevelGraspRadius(const ArmModel& model, double jaw_clearance_m) {
  const std::array<double, 2> range = model.JawOpeningRange();
  const GripperGeometry& g = model.geometry.gripper;
  auto fits = [&](double r) {
    const double jaw = 2 * r + jaw_clearance_m;
    if (jaw < range[0] || jaw > range[1]) return false;
    const double forward = model.GripperReachFromJawOpening(jaw) - g.palm_reach_m;  // L cos phi
    return forward - r >= model.collision.palm_padding_m;
  };
  // The palm's clearance shrinks as r grows (phi opens), and so does the jaw's room: fits is
  // true up to the answer and false beyond. The smallest radius fits when the jaws' narrowest
  // opening leaves room for the clearance.
  double lo = std::max(0.0, 0.5 * (range[0] - jaw_clearance_m)), hi = 0.5 * range[1];
  if (!fits(lo)) return 0;
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (fits(mid) ? lo : hi) = mid;
  }
  return lo;
}

double ArmModel::JawOpeningFromGripperAngle(double gripper_rad) const {
  const GripperGeometry& g = geometry.gripper;
  return 2.0 * (g.pivot_offset_m + g.finger_length_m * std::sin(gripper_rad));
}

double ArmModel::GripperAngleFromJawOpening(double jaw_opening_m) const {
  const GripperGeometry& g = geometry.gripper;
  const double s = (0.5 * jaw_opening_m - g.pivot_offset_m) / g.finger_length_m;
  return std::asin(std::clamp(s, -1.0, 1.0));
}

double ArmModel::GripperReachFromGripperAngle(double gripper_rad) const {
  const GripperGeometry& g = geometry.gripper;
  return g.palm_reach_m + g.finger_length_m * std::cos(gripper_rad);
}

double ArmModel::GripperReachFromJawOpening(double jaw_opening_m) const {
  // Seed Fig. 6: the finger centre moves on a circle of radius L about its pivot, so its forward
  // reach beyond the pivot line is sqrt(L^2 - (w/2 - e)^2).
  const GripperGeometry& g = geometry.gripper;
  const double lateral = 0.5 * jaw_opening_m - g.pivot_offset_m;
  const double forward_sq = g.finger_length_m * g.finger_length_m - lateral * lateral;
  return g.palm_reach_m + std::sqrt(std::max(0.0, forward_sq));
}

std::array<double, 2> ArmModel::JawOpeningRange() const {
  const JointSpec& j = joint(Joint::kGripper);
  return {JawOpeningFromGripperAngle(j.min_rad), JawOpeningFromGripperAngle(j.max_rad)};
}

Status ArmModel::Validate() const {
  RETURN_IF_ERROR(ValidateGeometry(geometry));
  RETURN_IF_ERROR(ValidateServoModel(servo));
  std::set<int> ids;
  for (std::size_t i = 0; i < kNumJoints; ++i) {
    RETURN_IF_ERROR(ValidateJoint(JointName(i), joints[i], servo, &ids));
    const JointSpec& j = joints[i];
    if (neutral_rad[i] < j.min_rad || neutral_rad[i] > j.max_rad || !std::isfinite(neutral_rad[i])) {
      return InvalidArgumentError("neutral_rad." + std::string(JointName(i)) +
                                  ": expected a value in [" + StrFormat("%.6g", j.min_rad) + ", " +
                                  StrFormat("%.6g", j.max_rad) + "] rad, got " +
                                  StrFormat("%.6g", neutral_rad[i]));
    }
  }
  const double half_pi = std::numbers::pi / 2;
  const JointSpec& grip = joint(Joint::kGripper);
  if (grip.min_rad <= -half_pi || grip.max_rad >= half_pi) {
    return InvalidArgumentError(
        "joints.gripper: expected limits inside (-pi/2, pi/2) rad so that the jaw opening grows "
        "monotonically with the angle, got [" +
        StrFormat("%.6g", grip.min_rad) + ", " + StrFormat("%.6g", grip.max_rad) + "]");
  }
  if (JawOpeningFromGripperAngle(grip.min_rad) < 0) {
    return InvalidArgumentError("joints.gripper.min_rad: fingers cross at " +
                                StrFormat("%.6g", grip.min_rad) + " rad (jaw opening " +
                                StrFormat("%.6g", JawOpeningFromGripperAngle(grip.min_rad)) +
                                " m); expected an opening >= 0");
  }
  const MountTransform& m = lidar_mount;
  for (double v : {m.x_m, m.y_m, m.z_m, m.yaw_rad}) {
    if (!std::isfinite(v)) return Expected("lidar_mount", "finite numbers", v);
  }
  return ValidateCollision(collision);
}

}  // namespace armplan
