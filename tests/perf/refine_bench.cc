// TRAC-IK-style benchmark of the NLopt refinement (issue 3): random configurations inside the
// joint limits -> FK -> solve, with the analytic path disabled, with the full path, and with
// orocos KDL ChainIkSolverPos_NR_JL on the same targets in the same run; and the calibration's
// residual on held-out samples of a perturbed arm; the constrained cases are in
// refine_constrained_bench.cc.
//
//   build/tests/perf/armplan_bench_refine [--quick] [--metrics_out=FILE]
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainiksolverpos_nr_jl.hpp>
#include <kdl/chainiksolvervel_pinv.hpp>
#include <random>
#include <vector>

#include "planner/calibration/calibration.h"
#include "planner/kinematics/ik_refinement.h"
#include "planner/model/arm_config.h"
#include "tests/perf/bench_metrics.h"
#include "tests/perf/kdl_chain.h"
#include "tests/perf/reference_model.h"

namespace armplan {
namespace {

constexpr double kJawOpeningM = 0.05;
constexpr double kToleranceM = 1e-5;  // TRAC-IK's default epsilon, for every solver here

const ArmModel& LoadModel() { return bench::ReferenceModel(); }

struct Case {
  ArmJoints q{};
  Eigen::Vector3d target_m = Eigen::Vector3d::Zero();
};

std::vector<Case> MakeCases(const ArmModel& m, int n) {
  const kinematics::ArmKinematics kin(m);
  const double d = m.GripperReachFromJawOpening(kJawOpeningM);
  std::mt19937_64 rng(20261213);
  std::vector<Case> cases(n);
  for (Case& c : cases) {
    for (std::size_t j = 0; j < kNumArmJoints; ++j) {
      c.q[j] = std::uniform_real_distribution<>(m.joints[j].min_rad, m.joints[j].max_rad)(rng);
    }
    c.target_m = kin.GripperCenter(c.q, d);
  }
  return cases;
}

double Us(double s) { return s * 1e6; }

// The q-quantile of samples (bench::Distribution stops at p95/p99).
double Percentile(std::vector<double> samples, double q) {
  if (samples.empty()) return 0;
  std::sort(samples.begin(), samples.end());
  const auto i = static_cast<std::size_t>(std::ceil(q * samples.size())) - 1;
  return samples[std::min(i, samples.size() - 1)];
}

void BM_RefineOne(benchmark::State& state) {
  static const ArmModel& model = LoadModel();
  static kinematics::IkRefiner refiner(model);
  static const std::vector<Case> cases = MakeCases(model, 1000);
  std::size_t i = 0;
  for (auto _ : state) {
    const Case& c = cases[i++ % cases.size()];
    benchmark::DoNotOptimize(refiner.Refine({.target_m = c.target_m, .wrist_roll_rad = c.q[3]}));
  }
}
BENCHMARK(BM_RefineOne);

void CalibrationFigures();
}  // namespace
void ConstrainedRefineFigures(const ArmModel& model);  // refine_constrained_bench.cc
namespace {

void Figures() {
  const ArmModel model = LoadModel();
  kinematics::IkRefiner refiner(model);
  const int n = bench::Quick() ? 2000 : 10000;
  const std::vector<Case> cases = MakeCases(model, n);
  const std::string set = std::to_string(n) + " random configurations inside the joint limits";

  // --- refinement alone (analytic seeds disabled) ---
  std::vector<double> refine_us, refine_us_per_eval, evaluations;
  int refine_ok = 0, refine_timeouts = 0;
  for (const Case& c : cases) {
    const kinematics::IkSolveResult r =
        refiner.Refine({.target_m = c.target_m, .wrist_roll_rad = c.q[3]});
    refine_us.push_back(Us(r.time_s));
    evaluations.push_back(r.iterations);
    if (r.iterations > 0) refine_us_per_eval.push_back(Us(r.time_s) / r.iterations);
    refine_ok += r.ok() && r.position_error_m <= kToleranceM;
    refine_timeouts += r.failure == kinematics::IkFailure::kTimeout;
  }
  const bench::Distribution rd = bench::Summarize(refine_us);
  bench::Metric("ik.refine.solve_rate", 100.0 * refine_ok / n, "%",
                "NLopt SLSQP, analytic path disabled, 1 ms cap, tol 1e-5 m; " + set);
  bench::Metric("ik.refine.timeouts", refine_timeouts, "count",
                "refinement failures that were the 1 ms wall-time cap (a preempted process "
                "on a shared machine lands here)");
  bench::Metric("ik.refine.evaluations_median", bench::Summarize(evaluations).median, "count",
                "objective evaluations per solve, all starts");
  bench::Metric("ik.refine.median_us", rd.median, "us", "refinement alone, one solve");
  bench::Metric("ik.refine.p95_us", rd.p95, "us", "refinement alone, one solve");
  bench::Metric("ik.refine.p99_us", rd.p99, "us", "refinement alone, one solve");
  bench::Metric("ik.refine.max_us", rd.max, "us", "refinement alone, one solve");
  bench::Metric("ik.refine.mean_us", rd.mean, "us", "refinement alone, including failures");

  // --- the cap: a 20 us cap on the same targets; how far past it does a solve return? ---
  const double cap_s = 20e-6;
  std::vector<double> overrun_us;
  for (const Case& c : cases) {
    const kinematics::IkSolveResult r =
        refiner.Refine({.target_m = c.target_m, .wrist_roll_rad = c.q[3], .time_cap_s = cap_s});
    if (r.cut_short) overrun_us.push_back(Us(r.time_s - cap_s));
  }
  const bench::Distribution od = bench::Summarize(overrun_us);
  const bench::Distribution ed = bench::Summarize(refine_us_per_eval);
  const std::string cut = std::to_string(od.count) + " solves cut short by a 20 us cap";
  bench::Metric("ik.refine.cap20us_overrun_median_us", od.median, "us",
                "time past the cap when it cut the search, median of " + cut);
  bench::Metric("ik.refine.cap20us_overrun_p90_us", Percentile(overrun_us, 0.9), "us",
                "time past the cap, p90 of " + cut);
  bench::Metric("ik.refine.cap20us_overrun_max_us", od.max, "us",
                "time past the cap, worst of " + cut + " (a preemption shows here)");
  bench::Metric("ik.refine.iteration_p99_us", ed.p99, "us",
                "one SLSQP evaluation incl. its QP step, p99 (the allowed overrun)");

  // --- the full path: analytic first, refinement as fallback ---
  std::vector<double> full_us;
  int full_ok = 0, full_analytic = 0;
  for (const Case& c : cases) {
    const kinematics::IkSolveResult r =
        refiner.SolveIk({.target_m = c.target_m, .wrist_roll_rad = c.q[3]});
    full_us.push_back(Us(r.time_s));
    full_ok += r.ok() && r.position_error_m <= kToleranceM;
    full_analytic += r.path == kinematics::IkPath::kAnalytic;
  }
  const bench::Distribution fd = bench::Summarize(full_us);
  bench::Metric("ik.full.solve_rate", 100.0 * full_ok / n, "%",
                "SolveIk (analytic, then refinement); " + std::to_string(full_analytic) +
                    " answered analytically; " + set);
  bench::Metric("ik.full.median_us", fd.median, "us", "SolveIk, one solve");
  bench::Metric("ik.full.p99_us", fd.p99, "us", "SolveIk, one solve");

  // --- orocos KDL ChainIkSolverPos_NR_JL on the same targets ---
  const double d = model.GripperReachFromJawOpening(kJawOpeningM);
  const KDL::Chain chain = bench::MakeKdlChain(model, d);
  KDL::JntArray q_min(3), q_max(3), seed(3), q_out(3), q_true(3);
  for (unsigned j = 0; j < 3; ++j) {
    q_min(j) = model.joints[j].min_rad;
    q_max(j) = model.joints[j].max_rad;
    seed(j) = model.neutral_rad[j];  // the refinement's last restart is the neutral pose too
  }
  KDL::ChainFkSolverPos_recursive fk(chain);
  KDL::ChainIkSolverVel_pinv ik_vel(chain);
  KDL::ChainIkSolverPos_NR_JL ik(chain, q_min, q_max, fk, ik_vel, 100, kToleranceM);
  std::vector<double> kdl_us;
  int kdl_ok = 0;
  double chain_mismatch_m = 0;
  for (const Case& c : cases) {
    for (unsigned j = 0; j < 3; ++j) q_true(j) = c.q[j];
    // TRAC-IK style: the target is the chain's full FK frame (a 3-joint chain cannot match an
    // arbitrary orientation, but it matches its own).
    KDL::Frame target;
    fk.JntToCart(q_true, target);
    chain_mismatch_m =
        std::max(chain_mismatch_m,
                 (Eigen::Vector3d(target.p.x(), target.p.y(), target.p.z()) - c.target_m).norm());
    const double t0 = bench::NowSeconds();
    const int rc = ik.CartToJnt(seed, target, q_out);
    kdl_us.push_back(Us(bench::NowSeconds() - t0));
    KDL::Frame reached;
    fk.JntToCart(q_out, reached);
    const bool within = [&] {
      for (unsigned j = 0; j < 3; ++j) {
        if (q_out(j) < q_min(j) || q_out(j) > q_max(j)) return false;
      }
      return true;
    }();
    kdl_ok += rc >= 0 && within && (reached.p - target.p).Norm() <= kToleranceM;
  }
  if (chain_mismatch_m > 1e-12) {
    std::fprintf(stderr, "KDL chain disagrees with ArmKinematics by %g m\n", chain_mismatch_m);
    std::exit(1);
  }
  const bench::Distribution kd = bench::Summarize(kdl_us);
  bench::Metric("ik.kdl_nrjl.solve_rate", 100.0 * kdl_ok / n, "%",
                "KDL ChainIkSolverPos_NR_JL (pinv, 100 iterations, eps 1e-5), seed = neutral, "
                "target = full FK frame of the 3-joint chain; same targets");
  bench::Metric("ik.kdl_nrjl.median_us", kd.median, "us", "KDL NR_JL, one solve");
  bench::Metric("ik.kdl_nrjl.p99_us", kd.p99, "us", "KDL NR_JL, one solve");
  bench::Metric("ik.refine_vs_kdl_nrjl.median_ratio", kd.median / rd.median, "ratio",
                "KDL NR_JL median / refinement median, same run");

  ConstrainedRefineFigures(model);
  CalibrationFigures();
}

// Samples of an arm that differs from the config by millimetres and centimetre-radians, as
// tests/planner/calibration_test.cc: 0.5 mm noise in the base frame, 2 mm on LIDAR centres.
std::vector<calibration::CalibrationSample> PerturbedArmSamples(
    const ArmModel& nominal, const ArmModel& truth, const std::array<double, 3>& offset_rad,
    int n_base, int n_lidar, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  auto uniform = [&](double lo, double hi) {
    return std::uniform_real_distribution<>(lo, hi)(rng);
  };
  const auto jaw = nominal.JawOpeningRange();
  std::vector<calibration::CalibrationSample> out;
  for (int i = 0; i < n_base + n_lidar; ++i) {
    calibration::CalibrationSample s;
    for (int j = 0; j < 4; ++j) {
      s.joints_rad[j] = 0.8 * uniform(nominal.joints[j].min_rad, nominal.joints[j].max_rad);
    }
    s.jaw_opening_m = uniform(jaw[0], jaw[1]);
    s.frame = i < n_base ? calibration::SampleFrame::kArmBase : calibration::SampleFrame::kLidar;
    calibration::CalibrationSample physical = s;
    for (int j = 0; j < 3; ++j) physical.joints_rad[j] += offset_rad[j];
    s.observed_m = calibration::PredictObservation(truth, physical);
    std::normal_distribution<> noise(0, i < n_base ? 0.5e-3 : 2e-3);
    s.observed_m.x() += noise(rng);
    s.observed_m.y() += noise(rng);
    if (i < n_base) s.observed_m.z() += noise(rng);
    out.push_back(s);
  }
  return out;
}

void CalibrationFigures() {
  const ArmModel nominal = LoadModel();
  ArmModel truth = nominal;
  truth.geometry.shoulder_offset_m += 0.004;
  truth.geometry.shoulder_elevation_rad -= 0.03;
  truth.geometry.upper_arm_m -= 0.005;
  truth.geometry.forearm_m += 0.003;
  truth.lidar_mount.x_m += 0.012;
  truth.lidar_mount.y_m -= 0.009;
  truth.lidar_mount.yaw_rad += 0.025;
  const std::array<double, 3> offset_rad = {0.02, -0.035, 0.018};
  const std::vector<calibration::CalibrationSample> train =
      PerturbedArmSamples(nominal, truth, offset_rad, 40, 30, 1);
  const std::vector<calibration::CalibrationSample> test =
      PerturbedArmSamples(nominal, truth, offset_rad, 200, 0, 2);
  const double t0 = bench::NowSeconds();
  const StatusOr<calibration::CalibrationReport> rep = Calibrate(nominal, train);
  const double fit_s = bench::NowSeconds() - t0;
  if (!rep.ok()) {
    std::fprintf(stderr, "calibration failed: %s\n", rep.status().ToString().c_str());
    std::exit(1);
  }
  // Held-out base-frame samples, commanded through the calibrated config's ticks.
  auto rms = [&](const ArmModel& m) {
    const double rpt = nominal.servo.rad_per_tick();
    double ssr = 0;
    for (const calibration::CalibrationSample& s : test) {
      calibration::CalibrationSample commanded = s;
      for (int j = 0; j < 3; ++j) {
        const ServoSpec& a = nominal.joints[j].servos[0];
        const ServoSpec& b = m.joints[j].servos[0];
        commanded.joints_rad[j] += -a.direction * (b.zero_offset_ticks - a.zero_offset_ticks) * rpt;
      }
      ssr += (calibration::PredictObservation(m, commanded) - s.observed_m).squaredNorm();
    }
    return std::sqrt(ssr / (3.0 * test.size()));
  };
  bench::Metric("calib.residual_rms_m", rms(rep->model), "m",
                "per-axis residual RMS on 200 held-out base-frame samples (0.5 mm noise), "
                "calibrated config with offsets rounded to ticks; fit on 40 base + 30 LIDAR");
  bench::Metric("calib.residual_rms_nominal_m", rms(nominal), "m",
                "the same held-out samples with the uncalibrated config");
  bench::Metric("calib.fit_rms_m", rep->rms_after_m, "m",
                "residual RMS of the fit itself (base 0.5 mm and LIDAR 2 mm noise mixed)");
  bench::Metric("calib.condition_number", rep->condition_number, "ratio",
                "column-normalised Jacobian at the optimum, 10 parameters");
  bench::Metric("calib.fit_ms", fit_s * 1e3, "ms", "one Calibrate() call, 70 samples");
}

}  // namespace
}  // namespace armplan

int main(int argc, char** argv) { return armplan::bench::Main(argc, argv, armplan::Figures); }
