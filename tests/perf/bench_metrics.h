// Shared plumbing for armplan's benchmark binaries (docs/PERFORMANCE.md, scripts/bench).
//
// A benchmark binary registers Google Benchmark cases as usual and records its headline figures
// with Metric(); bench::Main runs the cases and writes every figure as JSON to the path given by
// --metrics_out=FILE. scripts/bench merges the files into docs/benchmarks.json and the table in
// docs/BENCHMARKS.md.
//
//   static void BM_Solve(benchmark::State& s) { ... }
//   BENCHMARK(BM_Solve);
//   int main(int argc, char** argv) {
//     return armplan::bench::Main(argc, argv, [] {
//       auto t = armplan::bench::TimeEach(armplan::bench::Quick() ? 1e4 : 1e5, [](int i) {...});
//       armplan::bench::Metric("ik.analytic3.median_ns", t.median, "ns", "one solve");
//     });
//   }
#pragma once

#include <chrono>
#include <functional>
#include <string>
#include <vector>

namespace armplan::bench {

//! True when scripts/bench runs with --quick (fewer repetitions, same metrics).
bool Quick();

//! Records one figure. Units: "ns", "us", "s", "m", "mm", "Hz", "per_s", "ratio", "count", ...
void Metric(const std::string& name, double value, const std::string& unit,
            const std::string& description);

struct Distribution {
  double median = 0, p95 = 0, p99 = 0, max = 0, mean = 0;
  std::size_t count = 0;
};
//! Percentiles of samples (copied and sorted).
Distribution Summarize(std::vector<double> samples);

//! Times fn(i) for i in [0, n) one call at a time, in nanoseconds per call. For calls shorter
//! than a microsecond, pass batch > 1: each sample is then the mean over `batch` calls.
Distribution TimeEach(int n, const std::function<void(int)>& fn, int batch = 1);

//! Wall-clock helper.
inline double NowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

//! Runs the registered Google Benchmark cases, then `figures`, and writes the metrics file.
//! Understands --quick and --metrics_out=FILE in addition to Google Benchmark's flags.
int Main(int argc, char** argv, const std::function<void()>& figures);

}  // namespace armplan::bench
