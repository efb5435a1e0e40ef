// Perception benchmark: time per 1081-ray scan (ours and the seed's), and centre accuracy on the
// target set of docs/PERFORMANCE.md (sigma 10 mm, r 20-60 mm at 0.15-0.5 m), seeded; and issue 15's
// noisy scenes (thin to wide cylinders within reach, sigma 10 mm with a range bias), one scan
// against the tracker's fused estimate.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "planner/model/arm_config.h"
#include "planner/perception/target_detector.h"
#include "planner/perception/target_tracker.h"
#include "tests/perf/bench_metrics.h"
#include "tests/perf/reference_model.h"
#include "tests/planner/perception/synthetic_scan.h"

namespace {

using armplan::perception::DetectionMethod;
using armplan::perception::LaserScan;
using armplan::perception::PlanarScene;
using armplan::perception::TargetDetector;
namespace synth = armplan::perception::testing;

const armplan::ArmModel& Model() { return armplan::bench::ReferenceModel(); }

armplan::perception::DetectorOptions Options() {
  armplan::perception::DetectorOptions o;
  o.seed_min_range_m = 0.05;  // the seed's gate wide enough for every test cylinder
  o.seed_max_range_m = 0.7;
  return o;
}

// A working scene: one random target cylinder, a second cylinder, a box and a wall behind.
std::vector<LaserScan> WorkingScans(int count, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<LaserScan> scans;
  for (int i = 0; i < count; ++i) {
    PlanarScene scene;
    scene.cylinders.push_back(synth::RandomCylinder(rng));
    scene.cylinders.push_back({0.6, -0.4, 0.05});
    scene.boxes.push_back({0.9, 0.6, 0.3, 0.2, 0.3});
    scene.walls.push_back({2.0, -3.0, 2.0, 3.0});
    scene.walls.push_back({-1.0, 1.5, 2.0, 1.5});
    scans.push_back(synth::SyntheticScan(scene, {}, rng));
  }
  return scans;
}

void BM_DetectFit(benchmark::State& state) {
  const TargetDetector detector(Model(), Options());
  const std::vector<LaserScan> scans = WorkingScans(64, 1);
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(detector.DetectFit(scans[i++ % scans.size()]));
}
BENCHMARK(BM_DetectFit);

void BM_DetectSeed(benchmark::State& state) {
  const TargetDetector detector(Model(), Options());
  const std::vector<LaserScan> scans = WorkingScans(64, 1);
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(detector.DetectSeed(scans[i++ % scans.size()]));
}
BENCHMARK(BM_DetectSeed);

// Issue 15's scenes: sigma = 10 mm with a per-scene range bias within +-10 mm, a cylinder of
// radius 10-30 mm 0.15-0.35 m from the yaw axis at a bearing within +-60 deg, a back wall.
// Single scan (the first) against the fused estimate over kFuseScans scans (40 Hz), chosen as
// the grab chooses (ChooseFusedTarget, seen in at least half). Judged on the targets whose truth
// is graspable; found = the chosen target within radius + 10 mm of the truth.
void NoisyFigures() {
  namespace bench = armplan::bench;
  namespace perception = armplan::perception;
  constexpr int kFuseScans = 8;
  const TargetDetector detector(Model());
  perception::DetectorOptions old_rule;
  old_rule.flat_face_chi2_1 = -std::numeric_limits<double>::infinity();
  const TargetDetector old_detector(Model(), old_rule);
  std::mt19937_64 rng(15);
  std::uniform_real_distribution<double> radius(0.010, 0.030), reach(0.15, 0.35),
      bearing(-std::numbers::pi / 3, std::numbers::pi / 3), bias(-0.01, 0.01);
  const int n = bench::Quick() ? 300 : 3000;
  int cases = 0, found_single = 0, found_old = 0, found_fused = 0, covered = 0;
  std::vector<double> err_single_mm, err_fused_mm, sigma_fused_mm, sigma_single_mm;
  err_single_mm.reserve(static_cast<std::size_t>(n));
  err_fused_mm.reserve(static_cast<std::size_t>(n));
  sigma_fused_mm.reserve(static_cast<std::size_t>(n));
  sigma_single_mm.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const double r = radius(rng), d = reach(rng), a = bearing(rng);
    const Eigen::Vector2d truth_arm(d * std::cos(a), d * std::sin(a));
    perception::Target probe;
    probe.shape = perception::TargetShape::kCircle;
    if (!detector.Rejudge(probe, truth_arm, r).graspable()) continue;  // out of reach
    ++cases;
    const Eigen::Vector2d truth = detector.ArmToSensor(truth_arm);
    PlanarScene scene;
    scene.cylinders.push_back({truth.x(), truth.y(), r});
    scene.walls.push_back({2.0, -3.0, 2.0, 3.0});
    synth::SyntheticScanOptions o;
    o.sigma_m = 0.01;
    o.bias_m = bias(rng);
    perception::TrackerOptions tracking;
    tracking.fuse_window_scans = kFuseScans;
    perception::TargetTracker tracker(tracking, detector.lidar_xy_m());
    for (int k = 0; k < kFuseScans; ++k) {
      const LaserScan scan = synth::SyntheticScan(scene, o, rng);
      const auto det = detector.DetectFit(scan);
      if (!det.ok()) continue;
      tracker.Update(*det, 0.025 * k);
      if (k > 0) continue;
      if (const auto* c = det->chosen(); c && (c->center_arm_m - truth_arm).norm() < r + 0.01) {
        ++found_single;
        err_single_mm.push_back(1e3 * (c->center_arm_m - truth_arm).norm());
        sigma_single_mm.push_back(1e3 * c->center_sigma_m);
      }
      const auto old_det = old_detector.DetectFit(scan);
      if (old_det.ok() && old_det->chosen() &&
          (old_det->chosen()->center_arm_m - truth_arm).norm() < r + 0.01) {
        ++found_old;
      }
    }
    const perception::FusedChoice f =
        perception::ChooseFusedTarget(tracker, detector, (kFuseScans + 1) / 2);
    if (f.track != nullptr && (f.target.center_arm_m - truth_arm).norm() < r + 0.01) {
      ++found_fused;
      const Eigen::Vector2d e = f.target.center_arm_m - truth_arm;
      err_fused_mm.push_back(1e3 * e.norm());
      sigma_fused_mm.push_back(1e3 * f.track->fused_sigma_m);
      // Within the 2-sigma ellipse (chi^2_2 at 0.865 is 4.0).
      covered += e.dot(f.track->fused_covariance_m2.inverse() * e) <= 4.0;
    }
  }
  const auto es = bench::Summarize(err_single_mm), ef = bench::Summarize(err_fused_mm);
  const double c = std::max(cases, 1);
  bench::Metric("perception.noisy.cases", cases, "count",
                "graspable cylinders r 10-30 mm at 0.15-0.35 m, sigma 10 mm, bias +-10 mm");
  bench::Metric("perception.noisy.detect_rate", found_single / c, "ratio",
                "one scan: the chosen target is the cylinder");
  bench::Metric("perception.noisy.f_test_alone.detect_rate", found_old / c, "ratio",
                "one scan, the circle-vs-line F test alone (before issue 15)");
  bench::Metric("perception.noisy.centre_error_mm.median", es.median, "mm", "one scan");
  bench::Metric("perception.noisy.centre_error_mm.p95", es.p95, "mm", "one scan");
  bench::Metric("perception.noisy.centre_sigma_mm.median", bench::Summarize(sigma_single_mm).median,
                "mm", "one scan, the detector's 1-sigma (no bias term)");
  bench::Metric("perception.fused.detect_rate", found_fused / c, "ratio",
                "8 scans fused by the tracker, chosen as the grab chooses");
  bench::Metric("perception.fused.centre_error_mm.median", ef.median, "mm", "8 scans fused");
  bench::Metric("perception.fused.centre_error_mm.p95", ef.p95, "mm", "8 scans fused");
  bench::Metric("perception.fused.centre_sigma_mm.median", bench::Summarize(sigma_fused_mm).median,
                "mm", "the fused 1-sigma (largest axis), range bias included");
  bench::Metric("perception.fused.within_2sigma_rate",
                static_cast<double>(covered) / std::max(found_fused, 1), "ratio",
                "fused errors inside the 2-sigma ellipse (0.865 if the covariance is right)");
}

void Figures() {
  namespace bench = armplan::bench;
  const TargetDetector detector(Model(), Options());
  const int n_time = bench::Quick() ? 2000 : 20000;
  const std::vector<LaserScan> scans = WorkingScans(256, 7);
  const auto fit = bench::TimeEach(n_time, [&](int i) {
    benchmark::DoNotOptimize(detector.DetectFit(scans[static_cast<std::size_t>(i) % scans.size()]));
  });
  const auto seed = bench::TimeEach(n_time, [&](int i) {
    benchmark::DoNotOptimize(
        detector.DetectSeed(scans[static_cast<std::size_t>(i) % scans.size()]));
  });
  bench::Metric("perception.scan.median_us", fit.median / 1e3, "us",
                "ours (segment + circle/line fits + verdicts), one 1081-ray scan, 5 objects");
  bench::Metric("perception.scan.p99_us", fit.p99 / 1e3, "us", "ours, p99 over the same scans");
  bench::Metric("perception.seed.scan.median_us", seed.median / 1e3, "us",
                "the seed's method (§3.3) on the same scans");
  bench::Metric("perception.scan.ratio_vs_seed", fit.median / seed.median, "ratio",
                "our median time / the seed's");

  // Accuracy: one cylinder per scan, as the acceptance test.
  std::mt19937_64 rng(20261213);
  const int n_acc = bench::Quick() ? 500 : 5000;
  double sum2_fit = 0, sum2_seed = 0, bias_seed = 0;
  int found_fit = 0, circles = 0;
  for (int i = 0; i < n_acc; ++i) {
    PlanarScene scene;
    const auto cyl = synth::RandomCylinder(rng);
    scene.cylinders.push_back(cyl);
    const Eigen::Vector2d truth(cyl.center_x_m, cyl.center_y_m);
    const LaserScan scan = synth::SyntheticScan(scene, {}, rng);
    const auto f = detector.DetectFit(scan);
    const auto s = detector.DetectSeed(scan);
    if (!f.ok() || !s.ok() || f->targets.empty() || s->targets.empty()) continue;
    const armplan::perception::Target* best = nullptr;
    for (const auto& t : f->targets) {
      if (!best || (t.center_sensor_m - truth).norm() < (best->center_sensor_m - truth).norm()) {
        best = &t;
      }
    }
    ++found_fit;
    circles += best->shape == armplan::perception::TargetShape::kCircle;
    sum2_fit += (best->center_sensor_m - truth).squaredNorm();
    const Eigen::Vector2d es = s->targets[0].center_sensor_m - truth;
    sum2_seed += es.squaredNorm();
    bias_seed += es.dot(truth.normalized());
  }
  bench::Metric("perception.center_rms_mm", 1e3 * std::sqrt(sum2_fit / found_fit), "mm",
                "ours, centre error RMS, sigma 10 mm, r 20-60 mm at 0.15-0.5 m");
  bench::Metric("perception.seed.center_rms_mm", 1e3 * std::sqrt(sum2_seed / found_fit), "mm",
                "the seed's method, same scans");
  bench::Metric("perception.seed.bias_mm", 1e3 * bias_seed / found_fit, "mm",
                "the seed's mean centre error along the line of sight (negative = short)");
  bench::Metric("perception.circle_rate", static_cast<double>(circles) / found_fit, "ratio",
                "share of the target cylinders classified as circles");
  bench::Metric("perception.cases", found_fit, "count", "accuracy cases");
  NoisyFigures();
}

}  // namespace

int main(int argc, char** argv) { return armplan::bench::Main(argc, argv, Figures); }
