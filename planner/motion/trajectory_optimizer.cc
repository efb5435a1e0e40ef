// The trajectory optimiser: knots and segment durations under SLSQP, the B-spline through the
// knots, its dense re-check and timing (formulation in docs/MOTION.md).
#include "planner/motion/trajectory_optimizer.h"

#include <nlopt.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>

#include "common/str_format.h"
#include "planner/motion/internal/joint_path.h"

namespace armplan::motion {
namespace {

using Clock = std::chrono::steady_clock;
constexpr int kJ = static_cast<int>(kNumArmJoints);
// Beyond this much clearance above the bound a sample's constraint cannot become active within
// one trust region step of a few centimetres at the arm, so its gradient is not computed [m].
constexpr double kFarClearanceM = 0.06;
constexpr double kGradientStepRad = 1e-5;
constexpr double kClearanceScale = 100.0;  // constraint in cm, near the others' O(1)
// Clearance samples per spline segment, and the margins they keep above the bound so that the
// spline between them passes the dense re-check [m]: 3 mm, and once more with 8 mm when the
// re-check fails and time is left (the first margin alone failed 7 of 44 property problems).
constexpr int kSamplesPerSegment = 4;
constexpr std::array<double, 2> kSampleMarginsM = {0.003, 0.008};
// Dense samples of the spline: about one per 0.01 rad, the time parameterisation's grid step.
constexpr double kDenseStepRad = 0.01;
// Share of the time budget kept for the dense re-check and timing of SLSQP's result.
constexpr double kRecheckShare = 0.15;
// The re-check's step, as a share of the workspace resolution: the planner's own checks every
// resolution keep the real arm clear (the padding covers what moves between them), but the
// optimised path is held to its clearance on the padded bodies themselves, which a 1 cm step
// let it graze between checks (-1 mm in the independent 2 mm re-check of one carry problem).
constexpr double kRecheckStepShare = 0.25;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// Uniform cubic B-spline basis at u in [0, 1].
std::array<double, 4> Basis(double u) {
  const double u2 = u * u, u3 = u2 * u;
  return {(1 - u) * (1 - u) * (1 - u) / 6, (3 * u3 - 6 * u2 + 4) / 6,
          (-3 * u3 + 3 * u2 + 3 * u + 1) / 6, u3 / 6};
}

// The problem: K knots (0 and K-1 fixed), x = interior knots (4 each), then K-1 durations.
struct Problem {
  const OptimizerInput* in = nullptr;
  const TrajectoryOptimizerOptions* opt = nullptr;
  int K = 0;
  ArmJoints start{}, goal{};
  int evaluations = 0;
  double margin_m = 0;  // clearance samples keep min_clearance_m + this
  // Clearance samples: spline segment s (control points s..s+3 of the tripled-end polygon) at u.
  std::vector<std::pair<int, double>> samples;

  int NumVars() const { return kJ * (K - 2) + (K - 1); }
  int TIndex(int j) const { return kJ * (K - 2) + j; }
  ArmJoints Knot(const double* x, int k) const {
    if (k <= 0) return start;
    if (k >= K - 1) return goal;
    ArmJoints q;
    for (int i = 0; i < kJ; ++i) q[i] = x[(k - 1) * kJ + i];
    return q;
  }
  // Control point c of the polygon with both ends tripled: knot index, or -1/-2 for start/goal.
  int ControlKnot(int c) const { return std::clamp(c - 2, 0, K - 1); }
  ArmJoints SplinePoint(const double* x, int seg, double u) const {
    const std::array<double, 4> b = Basis(u);
    ArmJoints q{};
    for (int m = 0; m < 4; ++m) {
      const ArmJoints c = Knot(x, ControlKnot(seg + m));
      for (int i = 0; i < kJ; ++i) q[i] += b[m] * c[i];
    }
    return q;
  }
  int NumSegments() const { return K + 1; }  // K + 4 control points
};

double Objective(unsigned n, const double* x, double* grad, void* data) {
  auto* p = static_cast<Problem*>(data);
  ++p->evaluations;
  if (grad) std::fill(grad, grad + n, 0.0);
  double f = 0;
  for (int j = 0; j < p->K - 1; ++j) {
    f += p->opt->duration_weight * x[p->TIndex(j)];
    if (grad) grad[p->TIndex(j)] = p->opt->duration_weight;
  }
  for (int k = 1; k < p->K - 1; ++k) {
    const ArmJoints a = p->Knot(x, k - 1), b = p->Knot(x, k), c = p->Knot(x, k + 1);
    for (int i = 0; i < kJ; ++i) {
      const double d2 = a[i] - 2 * b[i] + c[i];
      f += p->opt->smoothness_weight * d2 * d2;
      if (!grad) continue;
      const double g = 2 * p->opt->smoothness_weight * d2;
      if (k - 1 >= 1) grad[(k - 2) * kJ + i] += g;
      grad[(k - 1) * kJ + i] += -2 * g;
      if (k + 1 <= p->K - 2) grad[k * kJ + i] += g;
    }
  }
  return f;
}

// Adds d(value)/d(knot k, joint i) to a constraint row (fixed knots have no variables).
void AddKnotGrad(const Problem& p, double* row, int k, int i, double g) {
  if (k >= 1 && k <= p.K - 2) row[(k - 1) * kJ + i] += g;
}

// Velocity (per segment, per joint, both signs) and acceleration (per knot, per joint, both
// signs, rest at both ends), in seconds: |dq| / v_max - T <= 0 and
// |v_k - v_(k-1)| / a_max - (T_(k-1) + T_k) / 2 <= 0.
void Kinematics(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data) {
  auto* p = static_cast<Problem*>(data);
  const JointLimits& lim = p->in->limits;
  if (grad) std::fill(grad, grad + static_cast<std::size_t>(m) * n, 0.0);
  unsigned r = 0;
  const int K = p->K;
  for (int j = 0; j < K - 1; ++j) {
    const ArmJoints a = p->Knot(x, j), b = p->Knot(x, j + 1);
    for (int i = 0; i < kJ; ++i) {
      for (double s : {1.0, -1.0}) {
        result[r] = s * (b[i] - a[i]) / lim.max_velocity_rad_per_s[i] - x[p->TIndex(j)];
        if (grad) {
          double* row = grad + static_cast<std::size_t>(r) * n;
          AddKnotGrad(*p, row, j + 1, i, s / lim.max_velocity_rad_per_s[i]);
          AddKnotGrad(*p, row, j, i, -s / lim.max_velocity_rad_per_s[i]);
          row[p->TIndex(j)] = -1;
        }
        ++r;
      }
    }
  }
  for (int k = 0; k < K; ++k) {
    const bool has_in = k > 0, has_out = k < K - 1;
    const ArmJoints q = p->Knot(x, k);
    const ArmJoints qa = has_in ? p->Knot(x, k - 1) : q, qb = has_out ? p->Knot(x, k + 1) : q;
    const double t_in = has_in ? x[p->TIndex(k - 1)] : 0, t_out = has_out ? x[p->TIndex(k)] : 0;
    for (int i = 0; i < kJ; ++i) {
      const double v_in = has_in ? (q[i] - qa[i]) / t_in : 0;
      const double v_out = has_out ? (qb[i] - q[i]) / t_out : 0;
      const double a_max = lim.max_acceleration_rad_per_s2[i];
      for (double s : {1.0, -1.0}) {
        result[r] = s * (v_out - v_in) / a_max - 0.5 * (t_in + t_out);
        if (grad) {
          double* row = grad + static_cast<std::size_t>(r) * n;
          const double g = s / a_max;
          if (has_out) {
            AddKnotGrad(*p, row, k + 1, i, g / t_out);
            AddKnotGrad(*p, row, k, i, -g / t_out);
            row[p->TIndex(k)] = -g * v_out / t_out - 0.5;
          }
          if (has_in) {
            AddKnotGrad(*p, row, k, i, -g / t_in);
            AddKnotGrad(*p, row, k - 1, i, g / t_in);
            row[p->TIndex(k - 1)] = g * v_in / t_in - 0.5;
          }
        }
        ++r;
      }
    }
  }
}

// Clearance at the spline samples: (min_clearance - signed distance) * scale <= 0, gradients by
// forward differences in joint space chained through the B-spline basis.
void ClearanceConstraints(unsigned m, double* result, unsigned n, const double* x, double* grad,
                          void* data) {
  auto* p = static_cast<Problem*>(data);
  if (grad) std::fill(grad, grad + static_cast<std::size_t>(m) * n, 0.0);
  const collision::CollisionWorld& w = *p->in->world;
  const double c_min = p->opt->min_clearance_m + p->margin_m;
  for (unsigned r = 0; r < m; ++r) {
    const auto [seg, u] = p->samples[r];
    const ArmJoints q = p->SplinePoint(x, seg, u);
    const double d = w.SignedClearance(q).distance_m;
    result[r] = (c_min - d) * kClearanceScale;
    if (!grad || d > c_min + kFarClearanceM) continue;
    std::array<double, kNumArmJoints> dd{};
    for (int i = 0; i < kJ; ++i) {
      ArmJoints qh = q;
      qh[i] += kGradientStepRad;
      dd[i] = (w.SignedClearance(qh).distance_m - d) / kGradientStepRad;
    }
    const std::array<double, 4> b = Basis(u);
    double* row = grad + static_cast<std::size_t>(r) * n;
    for (int c = 0; c < 4; ++c) {
      for (int i = 0; i < kJ; ++i)
        AddKnotGrad(*p, row, p->ControlKnot(seg + c), i, -b[c] * dd[i] * kClearanceScale);
    }
  }
}

// K knots evenly spaced by joint-space arc length along the path (its end points included).
std::vector<ArmJoints> Resample(const std::vector<ArmJoints>& path, int K) {
  std::vector<double> s = {0};
  for (std::size_t w = 1; w < path.size(); ++w)
    s.push_back(s.back() + JointDistance(path[w - 1], path[w]));
  std::vector<ArmJoints> out;
  std::size_t w = 1;
  for (int k = 0; k < K; ++k) {
    const double target = s.back() * k / (K - 1);
    while (w + 1 < path.size() && s[w] < target) ++w;
    const double len = s[w] - s[w - 1];
    out.push_back(len > 0
                      ? Lerp(path[w - 1], path[w], std::clamp((target - s[w - 1]) / len, 0.0, 1.0))
                      : path[w]);
  }
  out.front() = path.front();
  out.back() = path.back();
  return out;
}

// Every checked state between a and b (a assumed checked) at the model's resolution.
bool DenseMotionValid(const collision::CollisionWorld& w,
                      const std::array<double, kNumArmJoints>& lever, double resolution_m,
                      const ArmJoints& a, const ArmJoints& b) {
  double move_m = 0;
  for (int i = 0; i < kJ; ++i) move_m += lever[i] * std::abs(b[i] - a[i]);
  const int steps = std::max(1, static_cast<int>(std::ceil(move_m / resolution_m)));
  for (int k = 1; k <= steps; ++k) {
    if (!w.IsValid(Lerp(a, b, static_cast<double>(k) / steps))) return false;
  }
  return true;
}

}  // namespace

const char* OptimizerOutcomeName(OptimizerOutcome outcome) {
  switch (outcome) {
    case OptimizerOutcome::kImproved:
      return "IMPROVED";
    case OptimizerOutcome::kSkipped:
      return "SKIPPED";
    case OptimizerOutcome::kEndpointClearance:
      return "ENDPOINT_CLEARANCE";
    case OptimizerOutcome::kSolverFailed:
      return "SOLVER_FAILED";
    case OptimizerOutcome::kTimedOut:
      return "TIMED_OUT";
    case OptimizerOutcome::kInCollision:
      return "IN_COLLISION";
    case OptimizerOutcome::kLimitViolation:
      return "LIMIT_VIOLATION";
    case OptimizerOutcome::kNotFaster:
      return "NOT_FASTER";
  }
  return "UNKNOWN";
}

ArmModel InflatedModel(const ArmModel& model, double clearance_m) {
  ArmModel m = model;
  const double h = 0.5 * clearance_m;
  CollisionGeometry& c = m.collision;
  for (LinkShape* l : {&c.upper_arm, &c.forearm, &c.palm}) l->padding_m += h;
  c.finger_padding_m += h;
  c.chassis.padding_m += h;
  c.lidar_housing.padding_m += h;
  c.ground_z_m += h;
  return m;
}

collision::Scene InflatedScene(const collision::Scene& scene, double clearance_m) {
  collision::Scene s = scene;
  const double h = 0.5 * clearance_m;
  for (collision::CylinderObstacle& c : s.cylinders) c.padding_m += h;
  for (collision::BoxObstacle& b : s.boxes) b.padding_m += h;
  if (s.attached) s.attached->padding_m += h;
  return s;
}

namespace {

OptimizedTrajectory Fail(OptimizerOutcome outcome, std::string message) {
  OptimizedTrajectory out;
  out.outcome = outcome;
  out.message = std::move(message);
  return out;
}

// Runs SLSQP from the resampled path; fills *x with the result. Returns the NLopt code.
nlopt_result Solve(Problem* p, const ArmModel& model, const std::vector<ArmJoints>& knots,
                   double budget_s, std::vector<double>* x) {
  const int n = p->NumVars();
  x->assign(n, 0);
  std::vector<double> lo(n), hi(n);
  const TrajectoryOptimizerOptions& opt = *p->opt;
  for (int k = 1; k < p->K - 1; ++k) {
    for (int i = 0; i < kJ; ++i) {
      const int v = (k - 1) * kJ + i;
      (*x)[v] = knots[k][i];
      lo[v] = std::max(model.joints[i].min_rad, knots[k][i] - opt.trust_region_rad);
      hi[v] = std::min(model.joints[i].max_rad, knots[k][i] + opt.trust_region_rad);
    }
  }
  // Durations start at the slowest joint's cruise time plus its speed-up time.
  for (int j = 0; j < p->K - 1; ++j) {
    double t = 1e-3;
    for (int i = 0; i < kJ; ++i) {
      const double dq = std::abs(knots[j + 1][i] - knots[j][i]);
      t = std::max(t, dq / p->in->limits.max_velocity_rad_per_s[i] +
                          std::sqrt(dq / p->in->limits.max_acceleration_rad_per_s2[i]));
    }
    (*x)[p->TIndex(j)] = t;
    lo[p->TIndex(j)] = 1e-3;
    hi[p->TIndex(j)] = 60;
  }
  nlopt_opt o = nlopt_create(NLOPT_LD_SLSQP, static_cast<unsigned>(n));
  nlopt_set_lower_bounds(o, lo.data());
  nlopt_set_upper_bounds(o, hi.data());
  nlopt_set_min_objective(o, Objective, p);
  const unsigned num_kin = static_cast<unsigned>(2 * kJ * (p->K - 1) + 2 * kJ * p->K);
  const std::vector<double> tol_kin(num_kin, 1e-6), tol_clear(p->samples.size(), 1e-6);
  nlopt_add_inequality_mconstraint(o, num_kin, Kinematics, p, tol_kin.data());
  nlopt_add_inequality_mconstraint(o, static_cast<unsigned>(p->samples.size()),
                                   ClearanceConstraints, p, tol_clear.data());
  nlopt_set_ftol_rel(o, 1e-3);
  nlopt_set_xtol_rel(o, 1e-5);
  nlopt_set_maxeval(o, 200);
  nlopt_set_maxtime(o, budget_s);
  double f = 0;
  const nlopt_result r = nlopt_optimize(o, x->data(), &f);
  nlopt_destroy(o);
  return r;
}

// The knots' B-spline, sampled about every kDenseStepRad (start and goal exact).
std::vector<ArmJoints> Densify(const Problem& p, const std::vector<double>& x) {
  std::vector<ArmJoints> out = {p.start};
  for (int seg = 0; seg < p.NumSegments(); ++seg) {
    const ArmJoints a = p.SplinePoint(x.data(), seg, 0), b = p.SplinePoint(x.data(), seg, 1);
    const int n = std::max(1, static_cast<int>(std::ceil(JointDistance(a, b) / kDenseStepRad)));
    for (int k = 1; k <= n; ++k) {
      const ArmJoints q = p.SplinePoint(x.data(), seg, static_cast<double>(k) / n);
      if (JointDistance(q, out.back()) > 1e-9) out.push_back(q);
    }
  }
  out.back() = p.goal;
  return out;
}

// The dense re-check of the optimised path: joint limits at every sample, every motion between
// samples at the model's resolution in the check world, then the timing against the sampled one.
OptimizedTrajectory Validate(const ArmModel& model, const OptimizerInput& in,
                             const TrajectoryOptimizerOptions& opt, std::vector<ArmJoints> dense,
                             OptimizedTrajectory out) {
  auto fail = [&](OptimizerOutcome o, std::string why) {
    out.outcome = o;
    out.message = std::move(why);
    return out;
  };
  for (std::size_t k = 0; k < dense.size(); ++k) {
    for (int i = 0; i < kJ; ++i) {
      if (!std::isfinite(dense[k][i]) || dense[k][i] < model.joints[i].min_rad - 1e-9 ||
          dense[k][i] > model.joints[i].max_rad + 1e-9) {
        return fail(OptimizerOutcome::kLimitViolation,
                    StrFormat("sample %zu: %s = %.4g rad outside [%.4g, %.4g] rad", k,
                              std::string(JointName(i)).c_str(), dense[k][i],
                              model.joints[i].min_rad, model.joints[i].max_rad));
      }
    }
  }
  const collision::CollisionWorld& check = *in.check_world;
  const std::array<double, kNumArmJoints> lever = check.JointLeverArms_m();
  for (std::size_t k = 1; k < dense.size(); ++k) {
    if (!DenseMotionValid(check, lever, kRecheckStepShare * model.collision.workspace_resolution_m,
                          dense[k - 1], dense[k])) {
      return fail(OptimizerOutcome::kInCollision,
                  StrFormat("the optimised path between samples %zu and %zu comes closer than "
                            "%.4g m to a body",
                            k - 1, k, opt.min_clearance_m));
    }
  }
  StatusOr<JointTrajectory> traj = TimeParameterize(dense, in.limits, opt.control_period_s);
  if (!traj.ok()) return fail(OptimizerOutcome::kLimitViolation, traj.status().message());
  if (traj->duration_s >= in.sampled_duration_s) {
    return fail(OptimizerOutcome::kNotFaster,
                StrFormat("optimised %.4g s against the sampled %.4g s", traj->duration_s,
                          in.sampled_duration_s));
  }
  out.outcome = OptimizerOutcome::kImproved;
  out.path_rad = std::move(dense);
  out.trajectory = std::move(*traj);
  return out;
}

}  // namespace

OptimizedTrajectory OptimizeTrajectory(const ArmModel& model, const OptimizerInput& in,
                                       const TrajectoryOptimizerOptions& opt) {
  const Clock::time_point t0 = Clock::now();
  if (in.path_rad.size() < 3) return Fail(OptimizerOutcome::kSkipped, "a straight line");
  const collision::CollisionWorld& w = *in.world;
  for (const ArmJoints* q : {&in.path_rad.front(), &in.path_rad.back()}) {
    const double d = w.Clearance(*q).distance_m;
    if (d < opt.min_clearance_m) {
      return Fail(OptimizerOutcome::kEndpointClearance,
                  StrFormat("%s %.4g m from the nearest body; expected at least %.4g m",
                            q == &in.path_rad.front() ? "start" : "goal", d, opt.min_clearance_m));
    }
  }
  double length = 0;
  for (std::size_t k = 1; k < in.path_rad.size(); ++k)
    length += JointDistance(in.path_rad[k - 1], in.path_rad[k]);
  Problem p;
  p.in = &in;
  p.opt = &opt;
  p.K = std::clamp(static_cast<int>(std::ceil(length / opt.knot_spacing_rad)) + 1, opt.min_knots,
                   opt.max_knots);
  p.start = in.path_rad.front();
  p.goal = in.path_rad.back();
  // Clearance samples along every spline segment; the first segment's start is the (checked)
  // start.
  for (int seg = 0; seg < p.NumSegments(); ++seg) {
    for (int k = 0; k < kSamplesPerSegment; ++k) {
      if (seg > 0 || k > 0) p.samples.push_back({seg, static_cast<double>(k) / kSamplesPerSegment});
    }
  }
  OptimizedTrajectory out;
  const std::vector<ArmJoints> knots = Resample(in.path_rad, p.K);
  for (double margin : kSampleMarginsM) {
    p.margin_m = margin;
    // SLSQP gets the budget less a reserve for the dense re-check of what it returns.
    const double left_s = opt.time_budget_s * (1 - kRecheckShare) - Seconds(t0, Clock::now());
    if (left_s <= 0) {
      if (out.outcome == OptimizerOutcome::kInCollision) return out;  // the first try's verdict
      return Fail(OptimizerOutcome::kTimedOut,
                  StrFormat("no time left of the %.4g s budget", opt.time_budget_s));
    }
    std::vector<double> x;
    const nlopt_result r = Solve(&p, model, knots, left_s, &x);
    out = OptimizedTrajectory{};
    out.solve_s = Seconds(t0, Clock::now());
    out.evaluations = p.evaluations;
    // At the time limit, or when SLSQP stops on an error (round-off, a singular subproblem),
    // its point is the best it found, possibly infeasible: the dense re-check decides, as for a converged
    // one, and the outcome says why when it does not pass.
    const bool stopped = r == NLOPT_MAXTIME_REACHED || r < 0;
    if (r == NLOPT_INVALID_ARGS || r == NLOPT_OUT_OF_MEMORY) {
      out.outcome = OptimizerOutcome::kSolverFailed;
      out.message = StrFormat("SLSQP stopped with NLopt code %d after %d evaluations",
                              static_cast<int>(r), p.evaluations);
      return out;
    }
    out = Validate(model, in, opt, Densify(p, x), std::move(out));
    if (out.outcome == OptimizerOutcome::kImproved || !stopped) {
      if (out.outcome != OptimizerOutcome::kInCollision) return out;
      continue;
    }
    const std::string why = OptimizerOutcomeName(out.outcome) + std::string(": ") + out.message;
    if (r == NLOPT_MAXTIME_REACHED) {
      out.outcome = OptimizerOutcome::kTimedOut;
      out.message = StrFormat("SLSQP ran out of its %.4g s budget after %d evaluations; its "
                              "point then: %s",
                              opt.time_budget_s, p.evaluations, why.c_str());
    } else {
      out.outcome = OptimizerOutcome::kSolverFailed;
      out.message = StrFormat("SLSQP stopped with NLopt code %d after %d evaluations; its "
                              "point then: %s",
                              static_cast<int>(r), p.evaluations, why.c_str());
    }
    return out;
  }
  return out;
}

}  // namespace armplan::motion
