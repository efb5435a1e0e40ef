// The NLopt refinement on the cases it exists for (issue 19), part of armplan_bench_refine:
// an exact height within a tilt tolerance (the level four-vector model cannot hit it, the
// three-vector one ignores the tilt), each objective, and the approximate mode for targets
// beyond reach. Through SolveIk (analytic first, refinement when no branch meets the request),
// on targets made by FK from random configurations (fixed seed).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "planner/kinematics/ik_refinement.h"
#include "tests/perf/bench_metrics.h"

namespace armplan {
namespace {

constexpr double kJawM = 0.05, kTolM = 1e-5, kMaxTiltRad = 0.1;

struct Tally {
  int n = 0, ok = 0;
  std::vector<double> us, extra;
};

// SolveIk (the product path) and Refine (analytic seeds disabled) on the same request.
struct Both {
  Tally full, refine;
};

void Report(const std::string& name, const std::string& what, const Tally& t) {
  const std::string prefix = "ik.refine.constrained." + name;
  bench::Metric(prefix + ".solve_rate", t.n ? static_cast<double>(t.ok) / t.n : 0, "ratio",
                what + " (" + std::to_string(t.n) + " targets)");
  bench::Metric(prefix + ".median_us", bench::Summarize(t.us).median, "us", what + ", one solve");
  bench::Metric(prefix + ".p99_us", bench::Summarize(t.us).p99, "us", what + ", one solve");
}

void Report(const std::string& name, const std::string& what, const Both& b) {
  Report(name, what + "; SolveIk", b.full);
  Report(name + ".refine_only", what + "; Refine (analytic seeds disabled)", b.refine);
}

template <typename Ok>
void Run(kinematics::IkRefiner& refiner, const kinematics::IkRequest& req, Ok ok, Both* b) {
  for (int path = 0; path < 2; ++path) {
    const kinematics::IkSolveResult r = path == 0 ? refiner.SolveIk(req) : refiner.Refine(req);
    Tally& t = path == 0 ? b->full : b->refine;
    ++t.n;
    t.us.push_back(r.time_s * 1e6);
    t.ok += ok(r);
  }
}

}  // namespace

void ConstrainedRefineFigures(const ArmModel& model) {
  kinematics::IkRefiner refiner(model);
  const kinematics::ArmKinematics& kin = refiner.kinematics();
  const double d = model.GripperReachFromJawOpening(kJawM);
  const int n = bench::Quick() ? 500 : 2000;
  std::mt19937_64 rng(20261219);
  auto uniform = [&](double lo, double hi) {
    return std::uniform_real_distribution<>(lo, hi)(rng);
  };
  auto random_q = [&] {
    ArmJoints q;
    for (std::size_t j = 0; j < kNumArmJoints; ++j)
      q[j] = 0.9 * uniform(model.joints[j].min_rad, model.joints[j].max_rad);
    return q;
  };

  // Exact height, gripper within 0.1 rad of level: targets of configurations tilted < 0.08 rad.
  Both tilt;
  for (int i = 0; i < n; ++i) {
    ArmJoints q = random_q();
    while (std::abs(kinematics::ArmKinematics::GripperTilt(q)) > 0.08) q = random_q();
    Run(
        refiner,
        {.target_m = kin.GripperCenter(q, d),
         .jaw_opening_m = kJawM,
         .wrist_roll_rad = q[3],
         .max_tilt_rad = kMaxTiltRad},
        [](const kinematics::IkSolveResult& r) {
          return r.ok() && r.position_error_m <= kTolM &&
                 std::abs(r.tilt_rad) <= kMaxTiltRad + 1e-9;
        },
        &tilt);
  }
  Report("height_tilt", "exact point, |tilt| <= 0.1 rad, from configurations tilted < 0.08 rad",
         tilt);

  // Each objective on reachable targets; the seed is the true configuration moved 0.2 rad.
  const std::pair<kinematics::IkObjective, const char*> objectives[] = {
      {kinematics::IkObjective::kNearestSeed, "nearest_seed"},
      {kinematics::IkObjective::kMaxLimitMargin, "max_limit_margin"},
      {kinematics::IkObjective::kLeastTilt, "least_tilt"}};
  for (const auto& [objective, name] : objectives) {
    Both t;
    for (int i = 0; i < n; ++i) {
      const ArmJoints q = random_q();
      ArmJoints seed = q;
      for (std::size_t j = 0; j < 3; ++j)
        seed[j] =
            std::clamp(q[j] + uniform(-0.2, 0.2), model.joints[j].min_rad, model.joints[j].max_rad);
      Run(
          refiner,
          {.target_m = kin.GripperCenter(q, d),
           .jaw_opening_m = kJawM,
           .wrist_roll_rad = q[3],
           .objective = objective,
           .seed_rad = seed},
          [](const kinematics::IkSolveResult& r) { return r.ok() && r.position_error_m <= kTolM; },
          &t);
    }
    Report(name,
           std::string("objective ") + kinematics::IkObjectiveName(objective) +
               ", reachable targets, position tolerance 1e-5 m",
           t);
  }

  // Beyond reach by 5-30 mm from the shoulder: the closest configuration within 5 cm.
  Both approx;
  std::vector<double> excess_m;
  std::map<std::string, int> failures;
  for (int i = 0; i < n; ++i) {
    const double yaw = uniform(-1.2, 1.2), elevation = uniform(-0.4, 0.6),
                 extra = uniform(0.005, 0.03);
    const Eigen::Vector3d shoulder = kin.Frames({yaw, 0, 0, 0}, d).upper_arm.translation();
    const Eigen::Vector3d dir(std::cos(elevation) * std::cos(yaw),
                              std::cos(elevation) * std::sin(yaw), std::sin(elevation));
    const Eigen::Vector3d target = shoulder + (kin.MaxReachFromShoulder(d) + extra) * dir;
    Run(
        refiner,
        {.target_m = target,
         .jaw_opening_m = kJawM,
         .allow_approximate = true,
         .max_deviation_m = 0.05},
        [&](const kinematics::IkSolveResult& r) {
          const bool ok = r.path == kinematics::IkPath::kApproximate && r.distance_m <= 0.05;
          if (ok) excess_m.push_back(r.distance_m - extra);
          if (!ok) ++failures[kinematics::IkFailureName(r.failure)];
          return ok;
        },
        &approx);
  }
  for (const auto& [why, count] : failures)
    std::fprintf(stderr, "refine_bench: approximate: %d x %s\n", count, why.c_str());
  Report("approximate", "allow_approximate, targets 5-30 mm beyond reach, max deviation 5 cm",
         approx);
  bench::Metric("ik.refine.constrained.approximate.excess_median_mm",
                1e3 * bench::Summarize(excess_m).median, "mm",
                "approximate answers (both paths): distance to the target minus its distance "
                "beyond the reach sphere (0 = the closest point possible)");
}

}  // namespace armplan
