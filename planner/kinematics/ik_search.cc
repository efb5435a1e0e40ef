// The search of one IkRefiner solve, in order: the analytic three- and four-vector branches
// (answers when one meets the request, else seeds), refinement from deterministic starts, and
// when nothing meets the tolerance, which failure it is.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "planner/kinematics/internal/ik_problem.h"

namespace armplan::kinematics {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kActiveBoundRad = 1e-7;  // a joint this close to a limit counts as on it

// Deterministic restart postures (shoulder, elbow) [rad]: elbow-up forward, stretched, folded
// and elbow-down, tried at the target's heading (front) and opposite it (back).
constexpr std::array<std::array<double, 2>, 4> kRestartPostures = {
    {{0.6, 0.9}, {1.2, -0.6}, {-0.4, 2.0}, {0.2, 0.2}}};

}  // namespace

void IkRefiner::Problem::SetUp(const IkRequest& req, Clock::time_point t0) {
  const ArmModel& model = kin.model();
  target = req.target_m;
  column = req.kind == IkTargetKind::kColumn;
  d_m = model.GripperReachFromJawOpening(req.jaw_opening_m);
  roll = req.wrist_roll_rad;
  tol = req.position_tolerance_m;
  max_tilt = req.max_tilt_rad >= kPi ? kInf : req.max_tilt_rad;
  z_min = req.min_height_m;
  z_max = req.max_height_m;
  objective = req.objective;
  allow_back = req.allow_back;
  neutral = {model.neutral_rad[0], model.neutral_rad[1], model.neutral_rad[2], req.wrist_roll_rad};
  seed = req.seed_rad.value_or(neutral);
  deadline = t0 + std::chrono::duration_cast<Clock::duration>(
                      std::chrono::duration<double>(req.time_cap_s));
  evaluations = 0;
  starts = 0;
  max_evaluations = req.max_evaluations;
  cut_short = false;
  best_reach_err_sq = kInf;
  best_prefer_value = kInf;
  cached = {kInf, kInf, kInf};
  num_starts = 0;
  closest = {};
  closest_err_sq = kInf;
}

// Both models' branches as candidates and as seeds. The three-vector solve always runs: its
// status tells UNREACHABLE from JOINT_LIMITS later.
bool IkRefiner::Problem::SolveAnalytic(const IkRequest& req, bool use_analytic,
                                       IkSolveResult* out) {
  const double hint_z =
      column ? std::clamp(req.target_m.z(), req.min_height_m, req.max_height_m) : req.target_m.z();
  const Eigen::Vector3d p3(req.target_m.x(), req.target_m.y(),
                           std::isfinite(hint_z) ? hint_z : 0.0);
  const IkResult three = kin.SolveThreeVector(p3, {.jaw_opening_m = req.jaw_opening_m,
                                                   .wrist_roll_rad = req.wrist_roll_rad,
                                                   .allow_back = req.allow_back});
  three_vector_status = three.status();
  if (!use_analytic) return false;
  const IkResult four =
      kin.SolveFourVector(req.target_m.head<2>(), {.jaw_opening_m = req.jaw_opening_m,
                                                   .wrist_roll_rad = req.wrist_roll_rad,
                                                   .allow_back = req.allow_back,
                                                   .min_height_m = req.min_height_m,
                                                   .max_height_m = req.max_height_m});
  Candidate best;
  IkBranch best_branch = IkBranch::kFrontElbowUp;
  for (const IkResult* r : {&four, &three}) {  // level gripper first
    for (const IkSolution& s : r->solutions()) {
      const Candidate c = Assess({s.joints_rad[0], s.joints_rad[1], s.joints_rad[2]});
      AddStart(c.q[0], c.q[1], c.q[2]);
      if (c.feasible && (!best.feasible || c.value < best.value)) {
        best = c;
        best_branch = s.branch;
        if (req.objective == IkObjective::kNone) break;
      }
    }
    if (best.feasible && req.objective == IkObjective::kNone) break;
  }
  if (!best.feasible) return false;
  if (req.objective == IkObjective::kNone) {
    Fill(req, best.q, IkPath::kAnalytic, out);
    out->branch = best_branch;
    return true;
  }
  // An objective: polish it within the tolerances from every feasible analytic branch.
  Candidate answer = best;
  for (int i = 0; i < num_starts; ++i) {
    if (!Assess(start_list[i]).feasible) continue;
    best_prefer_value = kInf;
    Optimise(prefer, start_list[i], -kInf);
    if (best_prefer_value < answer.value - 1e-12) {
      answer = Assess(best_prefer);
      answer.value = best_prefer_value;
    }
    if (cut_short) break;
  }
  const bool moved = answer.q != best.q;
  Fill(req, answer.q, moved ? IkPath::kRefined : IkPath::kAnalytic, out);
  if (!moved) out->branch = best_branch;
  return true;
}

// The reach phase from the seed, the restart postures and the neutral pose (after the analytic
// seeds); the prefer phase from each start that reaches, when there is an objective.
bool IkRefiner::Problem::RefineFromStarts(const IkRequest& req, IkSolveResult* out) {
  const double heading = std::atan2(req.target_m.y(), req.target_m.x());
  if (req.seed_rad) AddStart((*req.seed_rad)[0], (*req.seed_rad)[1], (*req.seed_rad)[2]);
  for (const auto& posture : kRestartPostures) {
    AddStart(heading, posture[0], posture[1]);
    if (req.allow_back) {
      AddStart(std::remainder(heading + kPi, 2 * kPi), -posture[0], -posture[1]);
    }
  }
  AddStart(neutral[0], neutral[1], neutral[2]);

  const double reach_stop = 0.25 * tol * tol;  // |e| <= tol / 2 leaves room for phase 2
  Candidate answer;
  for (int i = 0; i < num_starts && !cut_short; ++i) {
    best_reach_err_sq = kInf;
    Optimise(reach, start_list[i], reach_stop);
    if (best_reach_err_sq < closest_err_sq) {
      closest_err_sq = best_reach_err_sq;
      closest = best_reach;
    }
    if (best_reach_err_sq > tol * tol) continue;
    Candidate c = Assess(best_reach);
    if (!c.feasible) continue;
    if (req.objective != IkObjective::kNone) {
      best_prefer_value = kInf;
      Optimise(prefer, c.q, -kInf);
      if (best_prefer_value < c.value) {
        c = Assess(best_prefer);
      }
    }
    if (!answer.feasible || c.value < answer.value) answer = c;
    if (req.objective == IkObjective::kNone) break;
  }
  if (!answer.feasible) return false;
  Fill(req, answer.q, IkPath::kRefined, out);
  return true;
}

// No configuration meets the tolerance: TIMEOUT, APPROXIMATE, JOINT_LIMITS or UNREACHABLE.
void IkRefiner::Problem::ClassifyFailure(const IkRequest& req, IkSolveResult* out) {
  out->iterations = evaluations;
  out->starts = starts;
  out->cut_short = cut_short;
  const bool have_best = std::isfinite(closest_err_sq);
  if (have_best) {
    Fill(req, closest, IkPath::kNone, out);
    out->distance_m = out->position_error_m;
  }
  if (cut_short) {
    out->failure = IkFailure::kTimeout;
  } else if (have_best && req.allow_approximate && out->distance_m <= req.max_deviation_m) {
    out->path = IkPath::kApproximate;
  } else {
    out->failure = IkFailure::kUnreachable;
    // JOINT_LIMITS when the target lies inside the unconstrained reach and a joint sits on a
    // limit that the error pushes against (moving it outward would bring the arm closer).
    const bool geometrically_reachable =
        three_vector_status != IkStatus::kTooFar && three_vector_status != IkStatus::kTooClose;
    if (have_best && geometrically_reachable) {
      Evaluate(closest.data());
      const Eigen::Vector3d grad = 2 * jac.leftCols<3>().transpose() * e;
      double strongest = 0;
      for (int i = 0; i < kNumVars; ++i) {
        const double q = closest[i];
        const bool at_lower = q <= lower[i] + kActiveBoundRad && grad[i] > 0;
        const bool at_upper = q >= upper[i] - kActiveBoundRad && grad[i] < 0;
        if ((at_lower || at_upper) && std::abs(grad[i]) > strongest) {
          strongest = std::abs(grad[i]);
          out->failure = IkFailure::kJointLimits;
          out->limiting_joint = static_cast<Joint>(i);
          out->limit_rad = at_lower ? lower[i] : upper[i];
        }
      }
    }
  }
}

}  // namespace armplan::kinematics
