// Perception benchmark: time per 1081-ray scan (ours and the seed's), and centre accuracy on the
// target set of docs/PERFORMANCE.md (sigma 10 mm, r 20-60 mm at 0.15-0.5 m), seeded.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "planner/model/arm_config.h"
#include "planner/perception/target_detector.h"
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
}

}  // namespace

int main(int argc, char** argv) { return armplan::bench::Main(argc, argv, Figures); }
