// Hard planning problems (issue 19, docs/MOTION.md "Hard scenes"): the families of
// tests/planner/motion/hard_scenes.h, our planner at a 100 ms budget against, in the same run,
// the fair baseline (OMPL RRTConnect, one SimpleSetup reused, armplan's collision world as the
// validity checker at the planner's resolution, OMPL's PathSimplifier), the naive baseline of
// plan_bench.cc, and RRT* given 1 s as the path-quality reference. Every returned trajectory is
// re-checked densely by the independent point-sampled model (tests/planner/motion/
// reference_geometry.h). With ARMPLAN_PLAN_PATHS_OUT=FILE one solved problem per family (scene,
// paths, gripper traces) is written as JSON for the plots (scripts/bench_docs.py).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "common/str_format.h"
#include "planner/motion/motion_planner.h"
#include "tests/perf/bench_metrics.h"
#include "tests/perf/plan_baselines.h"
#include "tests/perf/reference_model.h"
#include "tests/planner/motion/hard_scenes.h"
#include "tests/planner/motion/ompl_reference.h"
#include "tests/planner/motion/reference_geometry.h"

namespace armplan {
namespace {

constexpr double kFairBudgetS = 1.0;     // the fair baseline gets 10x our budget
constexpr double kRrtStarBudgetS = 1.0;  // the path-quality reference
constexpr double kOracleBudgetS = 2.0;   // solvability check of the generator

double ThreadCpuUs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e6 + ts.tv_nsec * 1e-3;
}
double WallUs() { return bench::NowSeconds() * 1e6; }

double PathLength(const std::vector<ArmJoints>& p) {
  double len = 0;
  for (std::size_t k = 1; k < p.size(); ++k) {
    double d = 0;
    for (std::size_t i = 0; i < kNumArmJoints; ++i)
      d += (p[k][i] - p[k - 1][i]) * (p[k][i] - p[k - 1][i]);
    len += std::sqrt(d);
  }
  return len;
}

// Smallest margin (distance - radius) of the real, unpadded arm by the independent model along
// a trajectory, every 2 mm of arm motion between samples [m]; < 0 is a collision. (Padding is
// what lets the planner check every 1 cm; the unpadded arm is what must not touch.)
// Margins above 5 cm are reported as 5 cm (far shapes are skipped).
double DenseMargin(const motion::PlanRequest& req, const std::vector<ArmJoints>& samples,
                   const std::array<double, kNumArmJoints>& lever_m, bool padded = false) {
  const testing::ReferenceGeometry ref(bench::ReferenceModel(), req.scene, req.jaw_opening_m,
                                       padded);
  constexpr double kSkipM = 0.05, kStepM = 0.002;
  double m = kSkipM;
  for (std::size_t j = 0; j < samples.size(); ++j) {
    if (j == 0) {
      m = std::min(m, ref.Margin(samples[0], kSkipM));
      continue;
    }
    const ArmJoints& a = samples[j - 1];
    const ArmJoints& b = samples[j];
    double move = 0;
    for (std::size_t i = 0; i < kNumArmJoints; ++i) move += lever_m[i] * std::abs(b[i] - a[i]);
    const int n = std::max(1, static_cast<int>(std::ceil(move / kStepM)));
    for (int s = 1; s <= n; ++s) {
      ArmJoints q;
      for (std::size_t i = 0; i < kNumArmJoints; ++i) q[i] = a[i] + (b[i] - a[i]) * s / n;
      m = std::min(m, ref.Margin(q, kSkipM));
    }
  }
  return m;
}

std::vector<ArmJoints> Samples(const motion::JointTrajectory& t) {
  std::vector<ArmJoints> out;
  for (const motion::TrajectoryPoint& p : t.points) out.push_back(p.positions_rad);
  return out;
}

// What one family collects.
struct FamilyRun {
  int n = 0, solved = 0, straight_failed = 0;
  std::vector<double> us, cpu_us, search_us, simplify_us, fair_us, fair_solve_us, ours_vs_fair_us,
      naive_us, ours_vs_naive_us, duration_s, fair_duration_s, rrtstar_ratio, rrtstar_length_ratio,
      length_rad;
  int fair_solved = 0, fair_n = 0, naive_solved = 0;
  double min_margin_m = std::numeric_limits<double>::infinity();
  // The same problems with the trajectory optimiser (PlanRequest::optimize).
  int opt_solved = 0, opt_ran = 0, opt_fallback = 0;
  std::vector<double> opt_us, opt_vs_sampled, opt_vs_sampled_improved, opt_rrtstar_ratio;
  double opt_clearance_m = std::numeric_limits<double>::infinity();      // optimised ones
  double opt_clearance_all_m = std::numeric_limits<double>::infinity();  // every returned
  std::map<std::string, int> outcomes;
};

double Median(const std::vector<double>& v) { return bench::Summarize(v).median; }
double Ratio(double num, double den) { return den > 0 ? num / den : 0; }

// The JSON of one problem for the plots: obstacles, and gripper-centre traces of the straight
// line, our trajectory and RRT*'s path (every point [x, y, z] in the arm base frame [m]).
std::string Traces(const motion::PlanRequest& req, const std::vector<ArmJoints>& qs) {
  const ArmModel& model = bench::ReferenceModel();
  const kinematics::ArmKinematics kin(model);
  const double reach = model.GripperReachFromJawOpening(req.jaw_opening_m);
  std::string s = "[";
  for (std::size_t k = 0; k < qs.size(); ++k) {
    const Eigen::Vector3d p = kin.GripperCenter(qs[k], reach);
    s += StrFormat("%s[%.4f, %.4f, %.4f]", k ? ", " : "", p.x(), p.y(), p.z());
  }
  return s + "]";
}

std::vector<ArmJoints> Line(const ArmJoints& a, const ArmJoints& b, int n) {
  std::vector<ArmJoints> out;
  for (int k = 0; k <= n; ++k) {
    ArmJoints q;
    for (std::size_t i = 0; i < kNumArmJoints; ++i) q[i] = a[i] + (b[i] - a[i]) * k / n;
    out.push_back(q);
  }
  return out;
}

std::string PathsJson(const std::string& family, const motion::PlanRequest& req,
                      const std::map<std::string, std::vector<ArmJoints>>& paths) {
  std::string s = "{\"family\": \"" + family + "\", \"cylinders\": [";
  for (std::size_t k = 0; k < req.scene.cylinders.size(); ++k) {
    const collision::CylinderObstacle& c = req.scene.cylinders[k];
    s += StrFormat("%s[%.4f, %.4f, %.4f, %.4f, %.4f]", k ? ", " : "", c.x_m, c.y_m, c.z_min_m,
                   c.z_max_m, c.radius_m + c.padding_m);
  }
  s += "], \"boxes\": [";
  for (std::size_t k = 0; k < req.scene.boxes.size(); ++k) {
    const collision::BoxObstacle& b = req.scene.boxes[k];
    s += StrFormat("%s[%.4f, %.4f, %.4f, %.4f, %.4f, %.4f, %.4f]", k ? ", " : "", b.center_m.x(),
                   b.center_m.y(), b.center_m.z(), b.size_m.x(), b.size_m.y(), b.size_m.z(),
                   b.yaw_rad);
  }
  s += "], \"vehicle\": [";
  const CollisionGeometry& c = bench::ReferenceModel().collision;
  bool first_box = true;
  for (const AlignedBoxSpec* b : {&c.chassis, &c.lidar_housing}) {
    s += StrFormat("%s[%.4f, %.4f, %.4f, %.4f, %.4f, %.4f]", first_box ? "" : ", ", b->x_min_m,
                   b->x_max_m, b->y_min_m, b->y_max_m, b->z_min_m, b->z_max_m);
    first_box = false;
  }
  s += StrFormat("], \"held\": %s, \"traces\": {", req.scene.attached ? "true" : "false");
  bool first = true;
  for (const auto& [name, qs] : paths) {
    s += (first ? "\"" : ", \"") + name + "\": " + Traces(req, qs);
    first = false;
  }
  return s + "}}";
}

// One problem: ours, the fair baseline, and (when asked) the naive baseline and RRT*.
void RunProblem(motion::MotionPlanner& planner, testing::OmplReference& ref,
                const testing::HardProblem& p, bool naive, bool rrtstar, FamilyRun* f,
                std::string* paths_json) {
  const motion::PlanRequest& req = p.request;
  const motion::JointLimits limits = motion::LimitsFromModel(bench::ReferenceModel(), 1, 1);
  ++f->n;
  f->straight_failed += !p.straight_line_valid;
  // The sampler alone (time to the first valid trajectory), then with the optimiser.
  motion::PlanRequest sampled_req = req;
  sampled_req.optimize = false;
  const double cpu0 = ThreadCpuUs(), t0 = WallUs();
  const motion::PlanResult r = planner.Plan(sampled_req);
  const double us = WallUs() - t0, cpu_us = ThreadCpuUs() - cpu0;
  const bool ok = r.code == motion::PlanCode::kSuccess;
  f->us.push_back(us);
  f->cpu_us.push_back(cpu_us);
  if (ok) {
    ++f->solved;
    f->duration_s.push_back(r.trajectory.duration_s);
    f->length_rad.push_back(r.stats.path_length_rad);
    f->search_us.push_back(r.stats.planning_s * 1e6);
    f->simplify_us.push_back(r.stats.simplify_s * 1e6);
    f->min_margin_m = std::min(f->min_margin_m, DenseMargin(req, Samples(r.trajectory),
                                                            planner.world().JointLeverArms_m()));
  } else {
    std::fprintf(stderr, "plan_bench: hard %s: %s: %s\n", p.family.c_str(),
                 motion::PlanCodeName(r.code), r.message.c_str());
  }
  motion::PlanRequest opt_req = req;
  opt_req.optimize = true;
  const double to0 = WallUs();
  const motion::PlanResult o = planner.Plan(opt_req);
  f->opt_us.push_back(WallUs() - to0);
  const bool opt_ok = o.code == motion::PlanCode::kSuccess;
  if (opt_ok) {
    ++f->opt_solved;
    if (!o.stats.direct_connection) {  // the optimiser skips straight lines
      ++f->opt_ran;
      f->opt_fallback += !o.stats.optimized;
      const std::string& why = o.stats.optimizer_outcome;
      ++f->outcomes[why.substr(0, why.find(':'))];
    }
    if (o.stats.sampled_duration_s > 0) {
      const double ratio = o.trajectory.duration_s / o.stats.sampled_duration_s;
      f->opt_vs_sampled.push_back(ratio);
      if (o.stats.optimized) f->opt_vs_sampled_improved.push_back(ratio);
    }
    const double m = DenseMargin(req, Samples(o.trajectory), planner.world().JointLeverArms_m(),
                                 /*padded=*/true);
    f->opt_clearance_all_m = std::min(f->opt_clearance_all_m, m);
    if (o.stats.optimized) f->opt_clearance_m = std::min(f->opt_clearance_m, m);
  }
  // The fair baseline: time to its first valid trajectory (solve, simplify, parameterise).
  testing::OmplReference::Query q{.start_rad = req.start_rad,
                                  .goal_rad = req.goal.joints_rad,
                                  .scene = req.scene,
                                  .jaw_opening_m = req.jaw_opening_m,
                                  .algorithm = testing::OmplReference::Algorithm::kRrtConnect,
                                  .budget_s = kFairBudgetS,
                                  .simplify = true,
                                  .seed = *req.seed};
  const double tf0 = WallUs();
  const testing::OmplReference::Outcome fair = ref.Solve(q);
  StatusOr<motion::JointTrajectory> fair_traj = InternalError("unsolved");
  if (fair.solved)
    fair_traj = motion::TimeParameterize(fair.path_rad, limits, req.control_period_s);
  const double fair_us = WallUs() - tf0;
  ++f->fair_n;
  if (fair_traj.ok()) {
    ++f->fair_solved;
    f->fair_us.push_back(fair_us);
    f->fair_solve_us.push_back(fair.solve_s * 1e6);
    f->fair_duration_s.push_back(fair_traj->duration_s);
    if (ok) f->ours_vs_fair_us.push_back(us);
  }
  if (naive) {
    const BaselineOutcome b = RunBaseline(planner, req, {req.goal.joints_rad});
    f->naive_solved += b.solved;
    if (b.solved && ok) {
      f->naive_us.push_back(b.total_us);
      f->ours_vs_naive_us.push_back(us);
    }
  }
  std::vector<ArmJoints> star_path;
  if (rrtstar) {
    q.algorithm = testing::OmplReference::Algorithm::kRrtStar;
    q.budget_s = kRrtStarBudgetS;
    const testing::OmplReference::Outcome star = ref.Solve(q);
    if (star.solved) {
      star_path = star.path_rad;
      StatusOr<motion::JointTrajectory> t =
          motion::TimeParameterize(star.path_rad, limits, req.control_period_s);
      if (t.ok() && opt_ok) f->opt_rrtstar_ratio.push_back(o.trajectory.duration_s / t->duration_s);
      if (t.ok() && std::getenv("ARMPLAN_PLAN_VERBOSE")) {
        std::fprintf(stderr, "plan_bench: hard %s: RRT* 1 s: %.3f s, %.3f rad (ours %.3f rad)\n",
                     p.family.c_str(), t->duration_s, PathLength(star.path_rad),
                     r.stats.path_length_rad);
      }
      if (t.ok() && ok) {
        f->rrtstar_ratio.push_back(r.trajectory.duration_s / t->duration_s);
        f->rrtstar_length_ratio.push_back(r.stats.path_length_rad / PathLength(star.path_rad));
      }
    }
  }
  if (std::getenv("ARMPLAN_PLAN_VERBOSE")) {
    std::fprintf(stderr,
                 "plan_bench: hard %s: ours %.0f us (search %.0f, simplify %.0f, timing %.0f), "
                 "fair %.0f us (solve %.0f); sampled %.3f s, returned %.3f s (%s, %.1f ms)\n",
                 p.family.c_str(), us, r.stats.planning_s * 1e6, r.stats.simplify_s * 1e6,
                 r.stats.parameterize_s * 1e6,
                 fair_us, fair.solve_s * 1e6, o.stats.sampled_duration_s, o.trajectory.duration_s,
                 o.stats.optimizer_outcome.c_str(), o.stats.optimize_s * 1e3);
  }
  // The plot shows the first problem whose line collides, or a later one the optimiser improved.
  const bool replace =
      paths_json &&
      (paths_json->empty() ||
       (o.stats.optimized && paths_json->find("\"optimized\": []") != std::string::npos));
  if (replace && ok && !p.straight_line_valid) {
    *paths_json = PathsJson(
        p.family, req,
        {{"straight", Line(req.start_rad, req.goal.joints_rad, 60)},
         {"ours", Samples(r.trajectory)},
         {"optimized", o.stats.optimized ? Samples(o.trajectory) : std::vector<ArmJoints>{}},
         {"rrtstar", star_path}});
  }
}

void Report(const std::string& prefix, const std::string& what, const FamilyRun& f) {
  const bench::Distribution d = bench::Summarize(f.us);
  const std::string n = std::to_string(f.n) + " problems";
  bench::Metric(prefix + "success_rate", Ratio(f.solved, f.n), "ratio",
                what + ": SUCCESS within the 100 ms budget, " + n);
  bench::Metric(prefix + "median_us", d.median, "us", what + ": one Plan() call, wall");
  bench::Metric(prefix + "p99_us", d.p99, "us", what + ": one Plan() call, wall");
  bench::Metric(prefix + "cpu_median_us", Median(f.cpu_us), "us",
                what + ": thread CPU time of the same calls");
  bench::Metric(prefix + "search.median_us", Median(f.search_us), "us",
                what + ": our IK, direct try and RRTConnect search alone");
  bench::Metric(prefix + "simplify.median_us", Median(f.simplify_us), "us",
                what + ": our shortcutting, vertex reduction and smoothing");
  bench::Metric(prefix + "straight_line_failure_fraction", Ratio(f.straight_failed, f.n), "ratio",
                what + ": problems whose straight joint-space line collides");
  bench::Metric(prefix + "speedup_vs_fair_baseline",
                Ratio(Median(f.fair_us), Median(f.ours_vs_fair_us)), "ratio",
                what + ": fair baseline median over ours, time to a valid trajectory, " +
                    std::to_string(f.ours_vs_fair_us.size()) + " problems both solved");
  bench::Metric(prefix + "fair_baseline.median_us", Median(f.fair_us), "us",
                what +
                    ": OMPL RRTConnect, one SimpleSetup, armplan's checker and resolution, "
                    "PathSimplifier, same time parameterisation");
  bench::Metric(prefix + "fair_baseline.solve_median_us", Median(f.fair_solve_us), "us",
                what + ": the fair baseline's RRTConnect search alone (no simplification)");
  bench::Metric(prefix + "fair_baseline.success_rate", Ratio(f.fair_solved, f.fair_n), "ratio",
                what + ": fair baseline solved within 1 s");
  bench::Metric(prefix + "duration_vs_fair_baseline.median",
                Ratio(Median(f.duration_s), Median(f.fair_duration_s)), "ratio",
                what + ": our trajectory duration median over the fair baseline's");
  if (!f.rrtstar_ratio.empty()) {
    bench::Metric(prefix + "duration_vs_rrtstar.median", Median(f.rrtstar_ratio), "ratio",
                  what + ": our (sampled, smoothed) trajectory duration over RRT* (1 s)'s, " +
                      std::to_string(f.rrtstar_ratio.size()) + " problems");
    bench::Metric(prefix + "length_vs_rrtstar.median", Median(f.rrtstar_length_ratio), "ratio",
                  what + ": our joint-space path length over RRT* (1 s)'s, same problems");
  }
  bench::Metric(prefix + "duration_s.median", Median(f.duration_s), "s",
                what + ": trajectory duration, same limits");
  bench::Metric(prefix + "min_margin_m", f.min_margin_m, "m",
                what +
                    ": smallest clearance of the real (unpadded) arm over every returned "
                    "trajectory, independent model every 2 mm (capped at 0.05 m)");
}

void ReportOptimized(const std::string& prefix, const std::string& what, const FamilyRun& f,
                     double requested_m) {
  bench::Metric(prefix + "duration_vs_sampled.median", Median(f.opt_vs_sampled), "ratio",
                what +
                    ": returned trajectory's duration over the sampled (shortcut, smoothed) "
                    "path's, same limits; a fallback counts as 1 (" +
                    std::to_string(f.opt_vs_sampled.size()) + " plans)");
  bench::Metric(prefix + "duration_vs_sampled.improved_median", Median(f.opt_vs_sampled_improved),
                "ratio", what + ": the same over the plans the optimiser improved only");
  bench::Metric(prefix + "fallback_fraction", Ratio(f.opt_fallback, f.opt_ran), "ratio",
                what + ": sampled path returned (optimiser failed, timed out or not faster), of " +
                    std::to_string(f.opt_ran) + " sampled plans");
  bench::Metric(prefix + "success_rate", Ratio(f.opt_solved, static_cast<int>(f.opt_us.size())),
                "ratio", what + ": SUCCESS with the optimiser on, 100 ms budget");
  bench::Metric(prefix + "median_us", Median(f.opt_us), "us",
                what + ": one Plan() call with the optimiser, wall");
  bench::Metric(prefix + "p99_us", bench::Summarize(f.opt_us).p99, "us",
                what + ": one Plan() call with the optimiser, wall");
  if (!f.opt_rrtstar_ratio.empty()) {
    bench::Metric(prefix + "duration_vs_rrtstar", Median(f.opt_rrtstar_ratio), "ratio",
                  what + ": returned trajectory's duration over RRT* (1 s)'s, median of " +
                      std::to_string(f.opt_rrtstar_ratio.size()) + " problems");
  }
  bench::Metric(prefix + "min_clearance_m", f.opt_clearance_m, "m",
                what +
                    ": smallest padded clearance of every optimised trajectory, independent "
                    "model every 2 mm (capped at 0.05 m); requested " +
                    StrFormat("%.3g m", requested_m));
  bench::Metric(prefix + "min_clearance_all_returned_m", f.opt_clearance_all_m, "m",
                what +
                    ": the same over every returned trajectory (fallbacks are not held to "
                    "the requested clearance)");
}

FamilyRun Merge(const std::vector<FamilyRun>& runs) {
  FamilyRun all;
  auto add = [](std::vector<double>& to, const std::vector<double>& from) {
    to.insert(to.end(), from.begin(), from.end());
  };
  for (const FamilyRun& f : runs) {
    all.n += f.n;
    all.solved += f.solved;
    all.straight_failed += f.straight_failed;
    all.fair_solved += f.fair_solved;
    all.fair_n += f.fair_n;
    all.naive_solved += f.naive_solved;
    all.min_margin_m = std::min(all.min_margin_m, f.min_margin_m);
    all.opt_solved += f.opt_solved;
    all.opt_ran += f.opt_ran;
    all.opt_fallback += f.opt_fallback;
    all.opt_clearance_m = std::min(all.opt_clearance_m, f.opt_clearance_m);
    all.opt_clearance_all_m = std::min(all.opt_clearance_all_m, f.opt_clearance_all_m);
    for (const auto& [k, v] : f.outcomes) all.outcomes[k] += v;
    for (auto m :
         {&FamilyRun::us, &FamilyRun::cpu_us, &FamilyRun::fair_us, &FamilyRun::fair_solve_us,
          &FamilyRun::ours_vs_fair_us, &FamilyRun::naive_us, &FamilyRun::ours_vs_naive_us,
          &FamilyRun::duration_s, &FamilyRun::fair_duration_s, &FamilyRun::rrtstar_ratio,
          &FamilyRun::rrtstar_length_ratio, &FamilyRun::length_rad, &FamilyRun::opt_us,
          &FamilyRun::opt_vs_sampled, &FamilyRun::opt_vs_sampled_improved,
          &FamilyRun::opt_rrtstar_ratio, &FamilyRun::search_us, &FamilyRun::simplify_us})
      add(all.*m, f.*m);
  }
  return all;
}

}  // namespace

// ARMPLAN_PLAN_PROFILE=FAMILY[:ROUNDS]: the family's problems only, then our planner alone on
// them ROUNDS times (sampled, then with the optimiser), for `perf record -p` once "profiling"
// is printed; nothing is reported to the JSON.
void ProfileFamily(const std::string& spec) {
  const std::size_t colon = spec.find(':');
  const std::string family = spec.substr(0, colon);
  const int rounds = colon == std::string::npos ? 20 : std::atoi(spec.c_str() + colon + 1);
  std::unique_ptr<motion::MotionPlanner> planner =
      motion::MotionPlanner::Create(bench::ReferenceModel()).value();
  std::unique_ptr<testing::OmplReference> ref =
      testing::OmplReference::Create(bench::ReferenceModel()).value();
  testing::HardSceneGenerator gen(ref.get(), 2026, {.oracle_budget_s = kOracleBudgetS});
  std::vector<testing::HardProblem> problems;
  for (const std::string& f : testing::HardFamilies()) {
    for (int k = 0; k < (bench::Quick() ? 12 : 30); ++k) {
      testing::HardProblem p = gen.Make(f);
      if (f == family) problems.push_back(std::move(p));
    }
    if (f == family) break;
  }
  std::fprintf(stderr, "plan_bench: profiling %s, %zu problems x %d rounds\n", family.c_str(),
               problems.size(), rounds);
  for (bool optimize : {false, true}) {
    std::vector<double> us, search, simplify, timing, opt, checks;
    std::map<std::string, int> outcomes;
    for (int r = 0; r < rounds; ++r) {
      for (const testing::HardProblem& p : problems) {
        motion::PlanRequest req = p.request;
        req.optimize = optimize;
        const double t0 = WallUs();
        const motion::PlanResult res = planner->Plan(req);
        us.push_back(WallUs() - t0);
        search.push_back(res.stats.planning_s * 1e6);
        simplify.push_back(res.stats.simplify_s * 1e6);
        timing.push_back(res.stats.parameterize_s * 1e6);
        opt.push_back(res.stats.optimize_s * 1e6);
        checks.push_back(static_cast<double>(res.stats.collision_checks));
        if (optimize && r == 0) {
          const std::string& why = res.stats.optimizer_outcome;
          ++outcomes[why.substr(0, why.find(':'))];
        }
      }
    }
    std::fprintf(stderr,
                 "plan_bench: profile %s optimize=%d: median %.0f us (search %.0f, simplify %.0f, "
                 "timing %.0f, optimise %.0f), %.0f checks\n",
                 family.c_str(), optimize, Median(us), Median(search), Median(simplify),
                 Median(timing), Median(opt), Median(checks));
    for (const auto& [why, n] : outcomes) std::fprintf(stderr, "  %s: %d\n", why.c_str(), n);
  }
}

void HardFigures() {
  if (const char* spec = std::getenv("ARMPLAN_PLAN_PROFILE")) {
    ProfileFamily(spec);
    return;
  }
  std::unique_ptr<motion::MotionPlanner> planner =
      motion::MotionPlanner::Create(bench::ReferenceModel()).value();
  std::unique_ptr<testing::OmplReference> ref =
      testing::OmplReference::Create(bench::ReferenceModel()).value();
  const int per_family = bench::Quick() ? 12 : 30;
  const int rrtstar_every = bench::Quick() ? 6 : 5, naive_every = 3;
  testing::HardSceneGenerator gen(ref.get(), 2026, {.oracle_budget_s = kOracleBudgetS});
  const char* paths_out = std::getenv("ARMPLAN_PLAN_PATHS_OUT");
  std::vector<std::string> paths;
  std::vector<FamilyRun> runs;
  const double t0 = bench::NowSeconds();
  for (const std::string& family : testing::HardFamilies()) {
    FamilyRun f;
    std::string json;
    for (int k = 0; k < per_family; ++k) {
      const testing::HardProblem p = gen.Make(family);
      // The naive baseline's mesh checker has no held object: it is left out of `carry`.
      const bool naive = family != "carry" && k % naive_every == 0;
      RunProblem(*planner, *ref, p, naive, k % rrtstar_every == 0, &f, paths_out ? &json : nullptr);
    }
    const testing::HardSceneCounts& c = gen.counts().at(family);
    std::fprintf(stderr,
                 "plan_bench: hard %s: %d kept of %d candidates (%d invalid start/goal, %d not "
                 "solved by RRT* in %.1f s); straight line fails on %d\n",
                 family.c_str(), c.kept, c.candidates, c.invalid_start_or_goal, c.oracle_failed,
                 kOracleBudgetS, f.straight_failed);
    if (!json.empty()) paths.push_back(json);
    Report("plan.hard." + family + ".", family, f);
    ReportOptimized("plan.optimized." + family + ".", family, f,
                    motion::PlanRequest{}.min_clearance_m);
    runs.push_back(std::move(f));
  }
  const FamilyRun all = Merge(runs);
  Report("plan.hard.", "4 hard families", all);
  ReportOptimized("plan.optimized.", "4 hard families", all, motion::PlanRequest{}.min_clearance_m);
  for (const auto& [why, count] : all.outcomes)
    std::fprintf(stderr, "plan_bench: optimiser outcome %s: %d\n", why.c_str(), count);
  bench::Metric("plan.hard.naive_baseline.speedup",
                Ratio(Median(all.naive_us), Median(all.ours_vs_naive_us)), "ratio",
                "OMPL-defaults baseline (new SimpleSetup, mesh checker) median over ours, " +
                    std::to_string(all.naive_us.size()) + " problems (forest, gap, shelf)");
  bench::Metric("plan.hard.bench_s", bench::NowSeconds() - t0, "s",
                "wall time of the hard-scene part, generation and oracle included");
  if (all.straight_failed < 0.8 * all.n) {
    std::fprintf(stderr, "plan_bench: hard families: straight line fails on only %d of %d\n",
                 all.straight_failed, all.n);
  }
  if (paths_out) {
    std::ofstream out(paths_out);
    out << "[\n";
    for (std::size_t k = 0; k < paths.size(); ++k) out << (k ? ",\n" : "") << paths[k];
    out << "\n]\n";
  }
}

}  // namespace armplan
