// IkRefiner::Problem, shared by the refinement files: one solve's data, the two NLopt problems
// (built once per IkRefiner) and the steps of a solve.
//   ik_refinement.cc  the public names and messages, request checks, IkRefiner::Run in order
//   ik_problem.cc     the NLopt problems: objectives, constraints, one optimisation; answers
//   ik_search.cc      analytic candidates, refinement from deterministic starts, failure kinds
#pragma once

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <nlopt.hpp>
#include <vector>

#include "planner/kinematics/ik_refinement.h"

namespace armplan::kinematics {

struct IkRefiner::Problem {
  using Clock = std::chrono::steady_clock;
  static constexpr int kNumVars = 3;     // base yaw, shoulder, elbow
  static constexpr int kMaxStarts = 20;  // 8 analytic branches + seed + 8 restarts + neutral
  static constexpr double kInf = std::numeric_limits<double>::infinity();
  using Vars = std::array<double, kNumVars>;

  // A candidate (clamped into the limits) and how it meets every constraint.
  struct Candidate {
    Vars q{};
    double err = kInf, value = kInf;
    bool feasible = false;
  };

  explicit Problem(const ArmKinematics& k);

  // --- per-solve setup ---
  const ArmKinematics& kin;
  nlopt::opt reach, prefer;
  nlopt::opt* active = nullptr;
  std::vector<double> x;
  Vars lower{}, upper{}, mid{}, half{};
  double a_r = 0, a_z = 0;

  Eigen::Vector3d target = Eigen::Vector3d::Zero();
  bool column = false;
  double d_m = 0, roll = 0, tol = 0, max_tilt = kInf, z_min = -kInf, z_max = kInf;
  IkObjective objective = IkObjective::kNone;
  bool allow_back = true;
  ArmJoints seed{};
  ArmJoints neutral{};
  Clock::time_point deadline;
  int evaluations = 0, max_evaluations = 0, starts = 0;
  bool cut_short = false;

  // Best point of the reach phase that meets the tilt and height constraints.
  Vars best_reach{};
  double best_reach_err_sq = kInf;
  // Best point of the prefer phase that meets every constraint.
  Vars best_prefer{};
  double best_prefer_value = kInf;

  // Starts of the refinement, in the order they run.
  std::array<Vars, kMaxStarts> start_list{};
  int num_starts = 0;
  // Closest point over all reach runs, for APPROXIMATE and the failures.
  Vars closest{};
  double closest_err_sq = kInf;
  IkStatus three_vector_status = IkStatus::kSolved;

  // --- cached kinematics at the last evaluated x ---
  Vars cached{kInf, kInf, kInf};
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

  // Evaluates q_in clamped into the limits against every constraint.
  Candidate Assess(const Vars& q_in) {
    Candidate c;
    for (int i = 0; i < kNumVars; ++i) c.q[i] = std::clamp(q_in[i], lower[i], upper[i]);
    Evaluate(c.q.data());
    c.err = e.norm();
    c.value = ObjectiveValue(c.q.data(), nullptr);
    c.feasible = c.err <= tol && SideConstraintsMet();
    return c;
  }

  void AddStart(double yaw, double q1, double q2) {
    if (num_starts < kMaxStarts) start_list[num_starts++] = {yaw, q1, q2};
  }

  // ik_problem.cc: the NLopt callbacks (objectives and constraints) and one optimisation.
  static double ReachObjective(unsigned, const double* v, double* grad, void* data);
  static double PreferObjective(unsigned, const double* v, double* grad, void* data);
  static double ErrorBound(unsigned, const double* v, double* grad, void* data);
  static double TiltUpper(unsigned, const double* v, double* grad, void* data);
  static double TiltLower(unsigned, const double* v, double* grad, void* data);
  static double TiltSide(const double* v, double* grad, Problem& p, double sign);
  static double HeightUpper(unsigned, const double* v, double* grad, void* data);
  static double HeightLower(unsigned, const double* v, double* grad, void* data);
  static double HeightSide(const double* v, double* grad, Problem& p, double sign);
  void Optimise(nlopt::opt& o, const Vars& start, double stopval);
  IkBranch BranchOf(const ArmJoints& q) const;
  double b() const { return kin.model().geometry.upper_arm_m; }
  // Writes the answer q (and its tick-quantised neighbour when the request asks) into *out.
  void Fill(const IkRequest& req, const Vars& q, IkPath path, IkSolveResult* out);
  void QuantizeToTicks(const Vars& q, IkSolveResult* r);

  // ik_search.cc: the steps of a solve, each true when it produced the answer in *out.
  void SetUp(const IkRequest& req, Clock::time_point t0);
  bool SolveAnalytic(const IkRequest& req, bool use_analytic, IkSolveResult* out);
  bool RefineFromStarts(const IkRequest& req, IkSolveResult* out);
  void ClassifyFailure(const IkRequest& req, IkSolveResult* out);
};

}  // namespace armplan::kinematics
