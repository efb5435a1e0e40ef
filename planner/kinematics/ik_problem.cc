// The two NLopt LD_SLSQP problems of IkRefiner ("reach" and "prefer", see ik_refinement.cc):
// their objectives and constraints with analytic gradients, one optimisation from a start, and
// writing an answer (with its whole-tick neighbour) into the result.
#include "planner/kinematics/internal/ik_problem.h"

#include <algorithm>
#include <cmath>
#include <exception>

#include "planner/model/servo_map.h"

namespace armplan::kinematics {

IkRefiner::Problem::Problem(const ArmKinematics& k)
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

double IkRefiner::Problem::ReachObjective(unsigned, const double* v, double* grad, void* data) {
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

double IkRefiner::Problem::PreferObjective(unsigned, const double* v, double* grad, void* data) {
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
double IkRefiner::Problem::ErrorBound(unsigned, const double* v, double* grad, void* data) {
  Problem& p = *static_cast<Problem*>(data);
  p.Evaluate(v);
  const double s = 1 / (p.tol * p.tol);
  if (grad) {
    const Eigen::Vector3d gr = 2 * s * p.jac.leftCols<3>().transpose() * p.e;
    for (int i = 0; i < kNumVars; ++i) grad[i] = gr[i];
  }
  return s * p.e.squaredNorm() - 1;
}

double IkRefiner::Problem::TiltUpper(unsigned, const double* v, double* grad, void* data) {
  return TiltSide(v, grad, *static_cast<Problem*>(data), 1);
}
double IkRefiner::Problem::TiltLower(unsigned, const double* v, double* grad, void* data) {
  return TiltSide(v, grad, *static_cast<Problem*>(data), -1);
}
double IkRefiner::Problem::TiltSide(const double* v, double* grad, Problem& p, double sign) {
  if (grad) grad[0] = grad[1] = grad[2] = 0;
  if (!std::isfinite(p.max_tilt)) return -1;
  p.Evaluate(v);
  if (grad) grad[1] = grad[2] = -sign;  // d tilt / d shoulder = d tilt / d elbow = -1
  return sign * p.tilt - p.max_tilt;
}
double IkRefiner::Problem::HeightUpper(unsigned, const double* v, double* grad, void* data) {
  return HeightSide(v, grad, *static_cast<Problem*>(data), 1);
}
double IkRefiner::Problem::HeightLower(unsigned, const double* v, double* grad, void* data) {
  return HeightSide(v, grad, *static_cast<Problem*>(data), -1);
}
double IkRefiner::Problem::HeightSide(const double* v, double* grad, Problem& p, double sign) {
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
void IkRefiner::Problem::Optimise(nlopt::opt& o, const Vars& start, double stopval) {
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

IkBranch IkRefiner::Problem::BranchOf(const ArmJoints& q) const {
  const Eigen::Vector3d c = kin.GripperCenter(q, d_m);
  const double r = c.x() * std::cos(q[0]) + c.y() * std::sin(q[0]);
  const double er = b() * std::sin(q[1]), ez = b() * std::cos(q[1]);  // E - S
  const double gr = r - a_r, gz = c.z() - a_z;                        // G - S
  const bool elbow_up = gr * ez - gz * er > 0;  // E on the counter-clockwise side of S->G
  // Front: the gripper centre lies ahead of the yaw axis along the arm's heading.
  const bool front = r >= 0;
  return static_cast<IkBranch>((front ? 0 : 2) + (elbow_up ? 0 : 1));
}

void IkRefiner::Problem::Fill(const IkRequest& req, const Vars& q, IkPath path,
                              IkSolveResult* out) {
  out->joints_rad = Joints(q.data());
  out->has_joints = true;
  out->path = path;
  Evaluate(q.data());
  out->gripper_center_m = g;
  out->position_error_m = e.norm();
  out->tilt_rad = tilt;
  out->objective_value = ObjectiveValue(q.data(), nullptr);
  out->branch = BranchOf(out->joints_rad);
  out->iterations = evaluations;
  out->starts = starts;
  out->cut_short = cut_short;
  if (req.quantize_to_ticks) QuantizeToTicks(q, out);
}

// Best of the 8 floor/ceil tick combinations of yaw, shoulder and elbow (first servo of each
// joint defines the angle it holds, as QuantizeJoints); the wrist roll rounds to nearest.
void IkRefiner::Problem::QuantizeToTicks(const Vars& q, IkSolveResult* r) {
  const ArmModel& model = kin.model();
  std::array<std::array<double, 2>, kNumVars> options{};
  for (int i = 0; i < kNumVars; ++i) {
    const ServoSpec& servo = model.joints[i].servos.front();
    const double exact = JointToTicksExact(model.servo, servo, q[i]);
    options[i] = {TicksToJoint(model.servo, servo, static_cast<int>(std::floor(exact))),
                  TicksToJoint(model.servo, servo, static_cast<int>(std::ceil(exact)))};
  }
  const ServoSpec& roll_servo = model.joints[3].servos.front();
  const double roll_exact = JointToTicksExact(model.servo, roll_servo, roll);
  double roll_q = TicksToJoint(model.servo, roll_servo, static_cast<int>(std::lround(roll_exact)));
  if (roll_q < model.joints[3].min_rad || roll_q > model.joints[3].max_rad) {
    // Nearest tick is past the limit: the tick on the other side of the exact value is inside.
    const double other =
        std::lround(roll_exact) > roll_exact ? std::floor(roll_exact) : std::ceil(roll_exact);
    roll_q = TicksToJoint(model.servo, roll_servo, static_cast<int>(other));
  }
  r->has_tick_joints = false;
  for (int combo = 0; combo < 8; ++combo) {
    const Vars t = {options[0][combo & 1], options[1][(combo >> 1) & 1],
                    options[2][(combo >> 2) & 1]};
    if (!WithinBounds(t.data())) continue;
    Evaluate(t.data());
    if (!SideConstraintsMet()) continue;
    const double err = e.norm();
    if (!r->has_tick_joints || err < r->tick_position_error_m) {
      r->has_tick_joints = true;
      r->tick_position_error_m = err;
      r->tick_joints_rad = {t[0], t[1], t[2], roll_q};
    }
  }
}

}  // namespace armplan::kinematics
