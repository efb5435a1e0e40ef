// IkRefiner: analytic candidates, then NLopt LD_SLSQP in two phases from a fixed list of starts.
//
// Phase "reach": minimise |e|^2 (e = gripper centre - target; horizontal only for kColumn) with
// the joint limits as bounds and the tilt and height window as inequality constraints. It stops
// at |e| <= tol / 2 (stopval); if no start gets there, its minimum is the distance to the closest
// configuration the constraints allow (the approximate answer and the UNREACHABLE distance).
// Phase "prefer" (only for an objective): minimise the objective subject to |e|^2 <= tol^2 and
// the same constraints, from every feasible candidate; the best one wins.
// The wrist roll never moves the gripper centre, so the search runs over yaw, shoulder, elbow.
#include "planner/kinematics/ik_refinement.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlopt.hpp>
#include <numbers>
#include <vector>

#include "common/str_format.h"
#include "planner/model/servo_map.h"

namespace armplan {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kPi = std::numbers::pi;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kNumVars = 3;               // base yaw, shoulder, elbow
constexpr double kActiveBoundRad = 1e-7;  // a joint this close to a limit counts as on it
constexpr int kMaxStarts = 20;            // 8 analytic branches + seed + 8 restarts + neutral

// Deterministic restart postures (shoulder, elbow) [rad]: elbow-up forward, stretched, folded
// and elbow-down, tried at the target's heading (front) and opposite it (back).
constexpr std::array<std::array<double, 2>, 4> kRestartPostures = {
    {{0.6, 0.9}, {1.2, -0.6}, {-0.4, 2.0}, {0.2, 0.2}}};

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

// One solve's data and the two NLopt problems, built once per IkRefiner.
struct IkRefiner::Problem {
  explicit Problem(const ArmKinematics& k)
      : kin(k), reach(nlopt::LD_SLSQP, kNumVars), prefer(nlopt::LD_SLSQP, kNumVars) {
    const ArmModel& m = k.model();
    std::vector<double> lb(kNumVars), ub(kNumVars);
    for (int i = 0; i < kNumVars; ++i) {
      lb[i] = m.joints[i].min_rad;
      ub[i] = m.joints[i].max_rad;
      mid[i] = 0.5 * (lb[i] + ub[i]);
      half[i] = 0.5 * (ub[i] - lb[i]);
    }
    lower = {lb[0], lb[1], lb[2]};
    upper = {ub[0], ub[1], ub[2]};
    a_r = m.geometry.shoulder_offset_m * std::cos(m.geometry.shoulder_elevation_rad);
    a_z = m.geometry.shoulder_offset_m * std::sin(m.geometry.shoulder_elevation_rad);
    for (nlopt::opt* o : {&reach, &prefer}) {
      o->set_lower_bounds(lb);
      o->set_upper_bounds(ub);
      // Inactive constraints return -1 (see the callbacks), so one fixed set serves every request.
      o->add_inequality_constraint(&TiltUpper, this, 1e-12);
      o->add_inequality_constraint(&TiltLower, this, 1e-12);
      o->add_inequality_constraint(&HeightUpper, this, 1e-12);
      o->add_inequality_constraint(&HeightLower, this, 1e-12);
      o->set_xtol_abs(1e-12);
      o->set_ftol_abs(0);
      o->set_ftol_rel(0);
    }
    reach.set_min_objective(&ReachObjective, this);
    prefer.set_min_objective(&PreferObjective, this);
    prefer.add_inequality_constraint(&ErrorBound, this, 1e-9);
    prefer.set_ftol_abs(1e-14);
    x.resize(kNumVars);
  }

  // --- per-solve setup ---
  const ArmKinematics& kin;
  nlopt::opt reach, prefer;
  nlopt::opt* active = nullptr;
  std::vector<double> x;
  std::array<double, kNumVars> lower{}, upper{}, mid{}, half{};
  double a_r = 0, a_z = 0;

  Eigen::Vector3d target = Eigen::Vector3d::Zero();
  bool column = false;
  double d_m = 0, roll = 0, tol = 0, max_tilt = kInf, z_min = -kInf, z_max = kInf;
  IkObjective objective = IkObjective::kNone;
  bool allow_back = true;
  ArmJoints seed{};
  Clock::time_point deadline;
  int evaluations = 0, max_evaluations = 0, starts = 0;
  bool cut_short = false;

  // Best point of the reach phase that meets the tilt and height constraints.
  std::array<double, kNumVars> best_reach{};
  double best_reach_err_sq = kInf;
  // Best point of the prefer phase that meets every constraint.
  std::array<double, kNumVars> best_prefer{};
  double best_prefer_value = kInf;

  // --- cached kinematics at the last evaluated x ---
  std::array<double, kNumVars> cached{kInf, kInf, kInf};
  Eigen::Vector3d g = Eigen::Vector3d::Zero(), e = Eigen::Vector3d::Zero();
  Eigen::Matrix<double, 3, 4> jac;
  double tilt = 0;
  double ahead_m = 0;  // gripper centre along the arm's heading; < 0 reaches over the back

  ArmJoints Joints(const double* v) const { return {v[0], v[1], v[2], roll}; }

  void Evaluate(const double* v) {
    if (v[0] == cached[0] && v[1] == cached[1] && v[2] == cached[2]) return;
    cached = {v[0], v[1], v[2]};
    const ArmJoints q = Joints(v);
    g = kin.GripperCenter(q, d_m);
    jac = kin.PositionJacobian(q, d_m);
    e = g - target;
    if (column) e.z() = 0;
    tilt = ArmKinematics::GripperTilt(q);
    ahead_m = g.x() * std::cos(v[0]) + g.y() * std::sin(v[0]);
  }

  bool WithinBounds(const double* v) const {
    for (int i = 0; i < kNumVars; ++i) {
      if (!(v[i] >= lower[i] && v[i] <= upper[i])) return false;
    }
    return true;
  }
  // Tilt and height window (the constraints other than the position).
  bool SideConstraintsMet() const {
    return std::abs(tilt) <= max_tilt && g.z() >= z_min && g.z() <= z_max &&
           (allow_back || ahead_m >= 0);
  }

  double ObjectiveValue(const double* v, double* grad) const {
    double f = 0;
    for (int i = 0; i < kNumVars; ++i) {
      if (grad) grad[i] = 0;
    }
    switch (objective) {
      case IkObjective::kNone:
        break;
      case IkObjective::kNearestSeed:
        for (int i = 0; i < kNumVars; ++i) {
          const double dq = v[i] - seed[i];
          f += dq * dq;
          if (grad) grad[i] = 2 * dq;
        }
        break;
      case IkObjective::kMaxLimitMargin:
        for (int i = 0; i < kNumVars; ++i) {
          const double u = (v[i] - mid[i]) / half[i];
          f += u * u;
          if (grad) grad[i] = 2 * u / half[i];
        }
        break;
      case IkObjective::kLeastTilt: {
        const double t = ArmKinematics::GripperTilt(Joints(v));
        f = t * t;
        if (grad) grad[1] = grad[2] = -2 * t;  // tilt = pi/2 - shoulder - elbow
        break;
      }
    }
    return f;
  }

  // Counts an evaluation and stops the active optimisation once the cap or budget is spent.
  void Tick() {
    ++evaluations;
    if (evaluations >= max_evaluations || Clock::now() >= deadline) {
      cut_short = true;
      active->force_stop();
    }
  }

  static double ReachObjective(unsigned, const double* v, double* grad, void* data) {
    Problem& p = *static_cast<Problem*>(data);
    p.Tick();
    p.Evaluate(v);
    const double f = p.e.squaredNorm();
    if (grad) {
      const Eigen::Vector3d gr = 2 * p.jac.leftCols<3>().transpose() * p.e;
      for (int i = 0; i < kNumVars; ++i) grad[i] = gr[i];
    }
    if (f < p.best_reach_err_sq && p.WithinBounds(v) && p.SideConstraintsMet()) {
      p.best_reach_err_sq = f;
      p.best_reach = {v[0], v[1], v[2]};
    }
    return f;
  }

  static double PreferObjective(unsigned, const double* v, double* grad, void* data) {
    Problem& p = *static_cast<Problem*>(data);
    p.Tick();
    p.Evaluate(v);
    const double f = p.ObjectiveValue(v, grad);
    if (f < p.best_prefer_value && p.WithinBounds(v) && p.SideConstraintsMet() &&
        p.e.norm() <= p.tol) {
      p.best_prefer_value = f;
      p.best_prefer = {v[0], v[1], v[2]};
    }
    return f;
  }

  // |e|^2 / tol^2 - 1 <= 0, scaled so that SLSQP sees numbers of order one.
  static double ErrorBound(unsigned, const double* v, double* grad, void* data) {
    Problem& p = *static_cast<Problem*>(data);
    p.Evaluate(v);
    const double s = 1 / (p.tol * p.tol);
    if (grad) {
      const Eigen::Vector3d gr = 2 * s * p.jac.leftCols<3>().transpose() * p.e;
      for (int i = 0; i < kNumVars; ++i) grad[i] = gr[i];
    }
    return s * p.e.squaredNorm() - 1;
  }

  static double TiltUpper(unsigned, const double* v, double* grad, void* data) {
    return TiltSide(v, grad, *static_cast<Problem*>(data), 1);
  }
  static double TiltLower(unsigned, const double* v, double* grad, void* data) {
    return TiltSide(v, grad, *static_cast<Problem*>(data), -1);
  }
  static double TiltSide(const double* v, double* grad, Problem& p, double sign) {
    if (grad) grad[0] = grad[1] = grad[2] = 0;
    if (!std::isfinite(p.max_tilt)) return -1;
    p.Evaluate(v);
    if (grad) grad[1] = grad[2] = -sign;  // d tilt / d shoulder = d tilt / d elbow = -1
    return sign * p.tilt - p.max_tilt;
  }
  static double HeightUpper(unsigned, const double* v, double* grad, void* data) {
    return HeightSide(v, grad, *static_cast<Problem*>(data), 1);
  }
  static double HeightLower(unsigned, const double* v, double* grad, void* data) {
    return HeightSide(v, grad, *static_cast<Problem*>(data), -1);
  }
  static double HeightSide(const double* v, double* grad, Problem& p, double sign) {
    if (grad) grad[0] = grad[1] = grad[2] = 0;
    const double bound = sign > 0 ? p.z_max : p.z_min;
    if (!std::isfinite(bound)) return -1;
    p.Evaluate(v);
    if (grad) {
      for (int i = 0; i < kNumVars; ++i) grad[i] = sign * p.jac(2, i);
    }
    return sign * (p.g.z() - bound);
  }

  // Runs one optimisation from start; the callbacks record what it found.
  void Optimise(nlopt::opt& o, const std::array<double, kNumVars>& start, double stopval) {
    const double remaining_s = std::chrono::duration<double>(deadline - Clock::now()).count();
    if (remaining_s <= 0 || evaluations >= max_evaluations) {
      cut_short = true;
      return;
    }
    for (int i = 0; i < kNumVars; ++i) x[i] = std::clamp(start[i], lower[i], upper[i]);
    ++starts;
    active = &o;
    o.set_maxtime(remaining_s);
    o.set_maxeval(max_evaluations - evaluations);
    o.set_stopval(stopval);
    double f = 0;
    try {
      const nlopt::result r = o.optimize(x, f);
      if (r == nlopt::MAXTIME_REACHED || r == nlopt::MAXEVAL_REACHED) cut_short = true;
    } catch (const std::exception&) {
      // Forced stop (cap), round-off limit or an SLSQP failure: the bests recorded in the
      // callbacks are what this start produced.
    }
    active = nullptr;
  }

  IkBranch BranchOf(const ArmJoints& q) const {
    const Eigen::Vector3d c = kin.GripperCenter(q, d_m);
    const double r = c.x() * std::cos(q[0]) + c.y() * std::sin(q[0]);
    const double er = b() * std::sin(q[1]), ez = b() * std::cos(q[1]);  // E - S
    const double gr = r - a_r, gz = c.z() - a_z;                        // G - S
    const bool elbow_up = gr * ez - gz * er > 0;  // E on the counter-clockwise side of S->G
    // Front: the gripper centre lies ahead of the yaw axis along the arm's heading.
    const bool front = r >= 0;
    return static_cast<IkBranch>((front ? 0 : 2) + (elbow_up ? 0 : 1));
  }
  double b() const { return kin.model().geometry.upper_arm_m; }
};

IkRefiner::IkRefiner(const ArmModel& model)
    : kin_(model), problem_(std::make_unique<Problem>(kin_)) {}

IkRefiner::~IkRefiner() = default;

IkSolveResult IkRefiner::SolveIk(const IkRequest& request) { return Run(request, true); }
IkSolveResult IkRefiner::Refine(const IkRequest& request) { return Run(request, false); }

IkSolveResult IkRefiner::Run(const IkRequest& req, bool use_analytic) {
  const Clock::time_point t0 = Clock::now();
  IkSolveResult out;
  const ArmModel& model = kin_.model();
  auto finish_time = [&] { out.time_s = std::chrono::duration<double>(Clock::now() - t0).count(); };
  auto invalid = [&](const char* field, const char* expected, double value) {
    out.failure = IkFailure::kInvalidInput;
    out.invalid_field = field;
    out.invalid_expected = expected;
    out.invalid_value = value;
    finish_time();
    return out;
  };

  // --- validate at the API edge ---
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
    out.valid_min = jaw_range[0];
    out.valid_max = jaw_range[1];
    return invalid("jaw_opening_m", "a jaw opening", req.jaw_opening_m);
  }
  if (req.seed_rad) {
    for (double v : *req.seed_rad) {
      if (!std::isfinite(v)) return invalid("seed_rad", "finite joint angles in rad", v);
    }
  }
  const JointSpec& roll_spec = model.joint(Joint::kWristRoll);
  if (req.wrist_roll_rad < roll_spec.min_rad || req.wrist_roll_rad > roll_spec.max_rad) {
    out.failure = IkFailure::kJointLimits;
    out.limiting_joint = Joint::kWristRoll;
    out.invalid_value = req.wrist_roll_rad;
    out.limit_rad = req.wrist_roll_rad < roll_spec.min_rad ? roll_spec.min_rad : roll_spec.max_rad;
    finish_time();
    return out;
  }

  // --- set up the problem ---
  Problem& p = *problem_;
  p.target = req.target_m;
  p.column = req.kind == IkTargetKind::kColumn;
  p.d_m = model.GripperReachFromJawOpening(req.jaw_opening_m);
  p.roll = req.wrist_roll_rad;
  p.tol = req.position_tolerance_m;
  p.max_tilt = req.max_tilt_rad >= kPi ? kInf : req.max_tilt_rad;
  p.z_min = req.min_height_m;
  p.z_max = req.max_height_m;
  p.objective = req.objective;
  p.allow_back = req.allow_back;
  const ArmJoints neutral = {model.neutral_rad[0], model.neutral_rad[1], model.neutral_rad[2],
                             req.wrist_roll_rad};
  p.seed = req.seed_rad.value_or(neutral);
  p.deadline = t0 + std::chrono::duration_cast<Clock::duration>(
                        std::chrono::duration<double>(req.time_cap_s));
  p.evaluations = 0;
  p.starts = 0;
  p.max_evaluations = req.max_evaluations;
  p.cut_short = false;
  p.best_reach_err_sq = kInf;
  p.best_prefer_value = kInf;
  p.cached = {kInf, kInf, kInf};

  // Evaluates a candidate (clamped into the limits) against every constraint.
  struct Candidate {
    std::array<double, kNumVars> q{};
    double err = kInf, value = kInf;
    bool feasible = false;
  };
  auto assess = [&](const std::array<double, kNumVars>& q_in) {
    Candidate c;
    for (int i = 0; i < kNumVars; ++i) c.q[i] = std::clamp(q_in[i], p.lower[i], p.upper[i]);
    p.Evaluate(c.q.data());
    c.err = p.e.norm();
    c.value = p.ObjectiveValue(c.q.data(), nullptr);
    c.feasible = c.err <= p.tol && p.SideConstraintsMet();
    return c;
  };
  // Best of the 8 floor/ceil tick combinations of yaw, shoulder and elbow (first servo of each
  // joint defines the angle it holds, as QuantizeJoints); the wrist roll rounds to nearest.
  auto quantize = [&](const std::array<double, kNumVars>& q, IkSolveResult* r) {
    std::array<std::array<double, 2>, kNumVars> options{};
    for (int i = 0; i < kNumVars; ++i) {
      const ServoSpec& servo = model.joints[i].servos.front();
      const double exact = JointToTicksExact(model.servo, servo, q[i]);
      options[i] = {TicksToJoint(model.servo, servo, static_cast<int>(std::floor(exact))),
                    TicksToJoint(model.servo, servo, static_cast<int>(std::ceil(exact)))};
    }
    const ServoSpec& roll_servo = model.joints[3].servos.front();
    const double roll_exact = JointToTicksExact(model.servo, roll_servo, p.roll);
    double roll_q =
        TicksToJoint(model.servo, roll_servo, static_cast<int>(std::lround(roll_exact)));
    if (roll_q < model.joints[3].min_rad || roll_q > model.joints[3].max_rad) {
      // Nearest tick is past the limit: the tick on the other side of the exact value is inside.
      const double other =
          std::lround(roll_exact) > roll_exact ? std::floor(roll_exact) : std::ceil(roll_exact);
      roll_q = TicksToJoint(model.servo, roll_servo, static_cast<int>(other));
    }
    r->has_tick_joints = false;
    for (int combo = 0; combo < 8; ++combo) {
      const std::array<double, kNumVars> t = {options[0][combo & 1], options[1][(combo >> 1) & 1],
                                              options[2][(combo >> 2) & 1]};
      if (!p.WithinBounds(t.data())) continue;
      p.Evaluate(t.data());
      if (!p.SideConstraintsMet()) continue;
      const double err = p.e.norm();
      if (!r->has_tick_joints || err < r->tick_position_error_m) {
        r->has_tick_joints = true;
        r->tick_position_error_m = err;
        r->tick_joints_rad = {t[0], t[1], t[2], roll_q};
      }
    }
  };
  auto fill = [&](const std::array<double, kNumVars>& q, IkPath path) {
    out.joints_rad = p.Joints(q.data());
    out.has_joints = true;
    out.path = path;
    p.Evaluate(q.data());
    out.gripper_center_m = p.g;
    out.position_error_m = p.e.norm();
    out.tilt_rad = p.tilt;
    out.objective_value = p.ObjectiveValue(q.data(), nullptr);
    out.branch = p.BranchOf(out.joints_rad);
    out.iterations = p.evaluations;
    out.starts = p.starts;
    out.cut_short = p.cut_short;
    if (req.quantize_to_ticks) quantize(q, &out);
  };

  std::array<std::array<double, kNumVars>, kMaxStarts> starts{};
  int num_starts = 0;
  auto add_start = [&](double yaw, double q1, double q2) {
    if (num_starts < kMaxStarts) starts[num_starts++] = {yaw, q1, q2};
  };

  // --- the analytic path: both models' branches as candidates and as seeds ---
  IkStatus three_vector_status = IkStatus::kSolved;
  {
    const double hint_z = p.column
                              ? std::clamp(req.target_m.z(), req.min_height_m, req.max_height_m)
                              : req.target_m.z();
    const Eigen::Vector3d p3(req.target_m.x(), req.target_m.y(),
                             std::isfinite(hint_z) ? hint_z : 0.0);
    const IkResult three = kin_.SolveThreeVector(p3, {.jaw_opening_m = req.jaw_opening_m,
                                                      .wrist_roll_rad = req.wrist_roll_rad,
                                                      .allow_back = req.allow_back});
    three_vector_status = three.status();
    if (use_analytic) {
      const IkResult four =
          kin_.SolveFourVector(req.target_m.head<2>(), {.jaw_opening_m = req.jaw_opening_m,
                                                        .wrist_roll_rad = req.wrist_roll_rad,
                                                        .allow_back = req.allow_back,
                                                        .min_height_m = req.min_height_m,
                                                        .max_height_m = req.max_height_m});
      Candidate best;
      IkBranch best_branch = IkBranch::kFrontElbowUp;
      for (const IkResult* r : {&four, &three}) {  // level gripper first
        for (const IkSolution& s : r->solutions()) {
          const Candidate c = assess({s.joints_rad[0], s.joints_rad[1], s.joints_rad[2]});
          add_start(c.q[0], c.q[1], c.q[2]);
          if (c.feasible && (!best.feasible || c.value < best.value)) {
            best = c;
            best_branch = s.branch;
            if (req.objective == IkObjective::kNone) break;
          }
        }
        if (best.feasible && req.objective == IkObjective::kNone) break;
      }
      if (best.feasible && req.objective == IkObjective::kNone) {
        fill(best.q, IkPath::kAnalytic);
        out.branch = best_branch;
        finish_time();
        return out;
      }
      if (best.feasible) {
        // An objective: polish it within the tolerances from every feasible analytic branch.
        Candidate answer = best;
        for (int i = 0; i < num_starts; ++i) {
          if (!assess(starts[i]).feasible) continue;
          p.best_prefer_value = kInf;
          p.Optimise(p.prefer, starts[i], -kInf);
          if (p.best_prefer_value < answer.value - 1e-12) {
            answer = assess(p.best_prefer);
            answer.value = p.best_prefer_value;
          }
          if (p.cut_short) break;
        }
        const bool moved = answer.q != best.q;
        fill(answer.q, moved ? IkPath::kRefined : IkPath::kAnalytic);
        if (!moved) out.branch = best_branch;
        finish_time();
        return out;
      }
    }
  }

  // --- refinement from deterministic starts ---
  const double heading = std::atan2(req.target_m.y(), req.target_m.x());
  if (req.seed_rad) add_start((*req.seed_rad)[0], (*req.seed_rad)[1], (*req.seed_rad)[2]);
  for (const auto& posture : kRestartPostures) {
    add_start(heading, posture[0], posture[1]);
    if (req.allow_back) {
      add_start(std::remainder(heading + kPi, 2 * kPi), -posture[0], -posture[1]);
    }
  }
  add_start(neutral[0], neutral[1], neutral[2]);

  const double reach_stop = 0.25 * p.tol * p.tol;  // |e| <= tol / 2 leaves room for phase 2
  Candidate answer;
  std::array<double, kNumVars> closest{};  // over all starts, for APPROXIMATE and failures
  double closest_err_sq = kInf;
  for (int i = 0; i < num_starts && !p.cut_short; ++i) {
    p.best_reach_err_sq = kInf;
    p.Optimise(p.reach, starts[i], reach_stop);
    if (p.best_reach_err_sq < closest_err_sq) {
      closest_err_sq = p.best_reach_err_sq;
      closest = p.best_reach;
    }
    if (p.best_reach_err_sq > p.tol * p.tol) continue;
    Candidate c = assess(p.best_reach);
    if (!c.feasible) continue;
    if (req.objective != IkObjective::kNone) {
      p.best_prefer_value = kInf;
      p.Optimise(p.prefer, c.q, -kInf);
      if (p.best_prefer_value < c.value) {
        c = assess(p.best_prefer);
      }
    }
    if (!answer.feasible || c.value < answer.value) answer = c;
    if (req.objective == IkObjective::kNone) break;
  }
  if (answer.feasible) {
    fill(answer.q, IkPath::kRefined);
    finish_time();
    return out;
  }

  // --- no configuration meets the tolerance: classify ---
  out.iterations = p.evaluations;
  out.starts = p.starts;
  out.cut_short = p.cut_short;
  const bool have_best = std::isfinite(closest_err_sq);
  if (have_best) {
    fill(closest, IkPath::kNone);
    out.distance_m = out.position_error_m;
  }
  if (p.cut_short) {
    out.failure = IkFailure::kTimeout;
  } else if (have_best && req.allow_approximate && out.distance_m <= req.max_deviation_m) {
    out.path = IkPath::kApproximate;
  } else {
    out.failure = IkFailure::kUnreachable;
    // JOINT_LIMITS when the target lies inside the unconstrained reach and a joint sits on a
    // limit that the error pushes against (moving it outward would bring the arm closer).
    const bool geometrically_reachable =
        three_vector_status != IkStatus::kTooFar && three_vector_status != IkStatus::kTooClose;
    if (have_best && geometrically_reachable) {
      p.Evaluate(closest.data());
      const Eigen::Vector3d grad = 2 * p.jac.leftCols<3>().transpose() * p.e;
      double strongest = 0;
      for (int i = 0; i < kNumVars; ++i) {
        const double q = closest[i];
        const bool at_lower = q <= p.lower[i] + kActiveBoundRad && grad[i] > 0;
        const bool at_upper = q >= p.upper[i] - kActiveBoundRad && grad[i] < 0;
        if ((at_lower || at_upper) && std::abs(grad[i]) > strongest) {
          strongest = std::abs(grad[i]);
          out.failure = IkFailure::kJointLimits;
          out.limiting_joint = static_cast<Joint>(i);
          out.limit_rad = at_lower ? p.lower[i] : p.upper[i];
        }
      }
    }
  }
  finish_time();
  return out;
}

}  // namespace armplan
