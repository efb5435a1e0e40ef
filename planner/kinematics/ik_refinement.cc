// IkRefiner: analytic candidates, then NLopt LD_SLSQP in two phases from a fixed list of starts
// (the problems: ik_problem.cc; the search: ik_search.cc).
//
// Phase "reach": minimise |e|^2 (e = gripper centre - target; horizontal only for kColumn) with
// the joint limits as bounds and the tilt and height window as inequality constraints. It stops
// at |e| <= tol / 2 (stopval); if no start gets there, its minimum is the distance to the closest
// configuration the constraints allow (the approximate answer and the UNREACHABLE distance).
// Phase "prefer" (only for an objective): minimise the objective subject to |e|^2 <= tol^2 and
// the same constraints, from every feasible candidate; the best one wins.
// The wrist roll never moves the gripper centre, so the search runs over yaw, shoulder, elbow.
#include "planner/kinematics/ik_refinement.h"

#include <chrono>
#include <cmath>
#include <string>

#include "common/str_format.h"
#include "planner/kinematics/internal/ik_problem.h"

namespace armplan::kinematics {
namespace {

// Fills *out and returns true when the request is malformed (INVALID_INPUT) or asks for a wrist
// roll beyond its limits (JOINT_LIMITS); one check after another, the first failure wins.
bool RejectRequest(const IkRequest& req, const ArmModel& model, IkSolveResult* out) {
  auto invalid = [&](const char* field, const char* expected, double value) {
    out->failure = IkFailure::kInvalidInput;
    out->invalid_field = field;
    out->invalid_expected = expected;
    out->invalid_value = value;
    return true;
  };
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(req.target_m[i])) {
      return invalid("target_m", "finite coordinates in m", req.target_m[i]);
    }
  }
  if (!std::isfinite(req.position_tolerance_m) || req.position_tolerance_m <= 0) {
    return invalid("position_tolerance_m", "a finite tolerance > 0 m", req.position_tolerance_m);
  }
  if (std::isnan(req.max_tilt_rad) || req.max_tilt_rad < 0) {
    return invalid("max_tilt_rad", "an angle >= 0 rad (infinity: no bound)", req.max_tilt_rad);
  }
  if (std::isnan(req.min_height_m) || std::isnan(req.max_height_m) ||
      req.min_height_m > req.max_height_m) {
    return invalid("min_height_m", "a height window with min_height_m <= max_height_m",
                   req.min_height_m);
  }
  if (!std::isfinite(req.time_cap_s) || req.time_cap_s <= 0) {
    return invalid("time_cap_s", "a finite cap > 0 s", req.time_cap_s);
  }
  if (req.max_evaluations <= 0) {
    return invalid("max_evaluations", "a budget > 0", req.max_evaluations);
  }
  if (!std::isfinite(req.max_deviation_m) || req.max_deviation_m < 0) {
    return invalid("max_deviation_m", "a finite deviation >= 0 m", req.max_deviation_m);
  }
  if (!std::isfinite(req.wrist_roll_rad)) {
    return invalid("wrist_roll_rad", "a finite angle in rad", req.wrist_roll_rad);
  }
  const auto jaw_range = model.JawOpeningRange();
  if (!(req.jaw_opening_m >= jaw_range[0] - 1e-12 && req.jaw_opening_m <= jaw_range[1] + 1e-12)) {
    out->valid_min = jaw_range[0];
    out->valid_max = jaw_range[1];
    return invalid("jaw_opening_m", "a jaw opening", req.jaw_opening_m);
  }
  if (req.seed_rad) {
    for (double v : *req.seed_rad) {
      if (!std::isfinite(v)) return invalid("seed_rad", "finite joint angles in rad", v);
    }
  }
  const JointSpec& roll_spec = model.joint(Joint::kWristRoll);
  if (req.wrist_roll_rad < roll_spec.min_rad || req.wrist_roll_rad > roll_spec.max_rad) {
    out->failure = IkFailure::kJointLimits;
    out->limiting_joint = Joint::kWristRoll;
    out->invalid_value = req.wrist_roll_rad;
    out->limit_rad = req.wrist_roll_rad < roll_spec.min_rad ? roll_spec.min_rad : roll_spec.max_rad;
    return true;
  }
  return false;
}

}  // namespace

const char* IkObjectiveName(IkObjective objective) {
  switch (objective) {
    case IkObjective::kNone:
      return "NONE";
    case IkObjective::kNearestSeed:
      return "NEAREST_SEED";
    case IkObjective::kMaxLimitMargin:
      return "MAX_LIMIT_MARGIN";
    case IkObjective::kLeastTilt:
      return "LEAST_TILT";
  }
  return "UNKNOWN";
}

const char* IkPathName(IkPath path) {
  switch (path) {
    case IkPath::kNone:
      return "NONE";
    case IkPath::kAnalytic:
      return "ANALYTIC";
    case IkPath::kRefined:
      return "REFINED";
    case IkPath::kApproximate:
      return "APPROXIMATE";
  }
  return "UNKNOWN";
}

const char* IkFailureName(IkFailure failure) {
  switch (failure) {
    case IkFailure::kNone:
      return "NONE";
    case IkFailure::kInvalidInput:
      return "INVALID_INPUT";
    case IkFailure::kUnreachable:
      return "UNREACHABLE";
    case IkFailure::kJointLimits:
      return "JOINT_LIMITS";
    case IkFailure::kTimeout:
      return "TIMEOUT";
  }
  return "UNKNOWN";
}

std::string IkSolveResult::Message() const {
  const std::string where =
      has_joints
          ? StrFormat(" (closest configuration %.4f m away, tilt %.4f rad)", distance_m, tilt_rad)
          : std::string(" (no configuration within the constraints found)");
  switch (failure) {
    case IkFailure::kNone:
      if (path == IkPath::kApproximate) {
        return StrFormat(
            "approximate: closest reachable configuration is %.4f m from the target, "
            "tilt %.4f rad",
            distance_m, tilt_rad);
      }
      return std::string(IkPathName(path)) +
             StrFormat(": position error %.3g m, tilt %.4f rad, %d evaluations", position_error_m,
                       tilt_rad, iterations);
    case IkFailure::kInvalidInput:
      return std::string(invalid_field) + ": expected " + invalid_expected +
             (valid_min < valid_max ? StrFormat(" in [%.4f, %.4f] m", valid_min, valid_max)
                                    : std::string()) +
             StrFormat(", got %g", invalid_value);
    case IkFailure::kUnreachable:
      if (!has_joints) {
        return "target unreachable: no configuration meets the tilt/height constraints";
      }
      return StrFormat(
          "target unreachable: the closest configuration within the joint limits and the "
          "request's tilt/height constraints is %.4f m away (its tilt %.4f rad)",
          distance_m, tilt_rad);
    case IkFailure::kJointLimits:
      if (!has_joints) {
        return std::string(JointName(limiting_joint)) +
               StrFormat(": requested %.4f rad is beyond its limit %.4f rad", invalid_value,
                         limit_rad);
      }
      return std::string(JointName(limiting_joint)) +
             StrFormat(
                 " at its limit %.4f rad keeps the gripper centre %.4f m from the target (tilt "
                 "%.4f rad there)",
                 limit_rad, distance_m, tilt_rad);
    case IkFailure::kTimeout:
      return StrFormat("no solution within the cap after %d evaluations in %.1f us", iterations,
                       time_s * 1e6) +
             where;
  }
  return "unknown";
}

IkRefiner::IkRefiner(const ArmModel& model)
    : kin_(model), problem_(std::make_unique<Problem>(kin_)) {}

IkRefiner::~IkRefiner() = default;

IkSolveResult IkRefiner::SolveIk(const IkRequest& request) { return Run(request, true); }
IkSolveResult IkRefiner::Refine(const IkRequest& request) { return Run(request, false); }

IkSolveResult IkRefiner::Run(const IkRequest& req, bool use_analytic) {
  using Clock = Problem::Clock;
  const Clock::time_point t0 = Clock::now();
  IkSolveResult out;
  if (!RejectRequest(req, kin_.model(), &out)) {
    Problem& p = *problem_;
    p.SetUp(req, t0);
    if (!p.SolveAnalytic(req, use_analytic, &out) && !p.RefineFromStarts(req, &out)) {
      p.ClassifyFailure(req, &out);
    }
  }
  out.time_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return out;
}

}  // namespace armplan::kinematics
