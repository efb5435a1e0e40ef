// Metric collection and the shared main() of the benchmark binaries.
#include "tests/perf/bench_metrics.h"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <sstream>

namespace armplan::bench {
namespace {

struct Entry {
  double value;
  std::string unit, description;
};

bool g_quick = false;
std::map<std::string, Entry>& Entries() {
  static std::map<std::string, Entry> entries;
  return entries;
}

std::string JsonString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

std::string JsonNumber(double v) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream s;
  s << std::setprecision(6) << v;
  return s.str();
}

}  // namespace

bool Quick() { return g_quick; }

void Metric(const std::string& name, double value, const std::string& unit,
            const std::string& description) {
  Entries()[name] = {value, unit, description};
  std::cout << std::left << std::setw(34) << name << " " << std::setw(12) << JsonNumber(value)
            << " " << std::setw(6) << unit << "  " << description << "\n";
}

Distribution Summarize(std::vector<double> samples) {
  Distribution d;
  d.count = samples.size();
  if (samples.empty()) return d;
  std::sort(samples.begin(), samples.end());
  auto at = [&](double q) {
    const std::size_t i = static_cast<std::size_t>(std::ceil(q * samples.size())) - 1;
    return samples[std::min(i, samples.size() - 1)];
  };
  d.median = at(0.5);
  d.p95 = at(0.95);
  d.p99 = at(0.99);
  d.max = samples.back();
  double sum = 0;
  for (double v : samples) sum += v;
  d.mean = sum / samples.size();
  return d;
}

Distribution TimeEach(int n, const std::function<void(int)>& fn, int batch) {
  std::vector<double> ns;
  ns.reserve(n);
  for (int i = 0; i < n; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < batch; ++k) fn(i * batch + k);
    const auto t1 = std::chrono::steady_clock::now();
    ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / batch);
  }
  return Summarize(std::move(ns));
}

int Main(int argc, char** argv, const std::function<void()>& figures) {
  std::string metrics_out;
  std::vector<char*> rest;
  for (int i = 0; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0) {
      g_quick = true;
    } else if (std::strncmp(argv[i], "--metrics_out=", 14) == 0) {
      metrics_out = argv[i] + 14;
    } else {
      rest.push_back(argv[i]);
    }
  }
  int rest_argc = static_cast<int>(rest.size());
  benchmark::Initialize(&rest_argc, rest.data());
  if (benchmark::ReportUnrecognizedArguments(rest_argc, rest.data())) return 2;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  std::cout << "\n";
  figures();
  if (!metrics_out.empty()) {
    std::ofstream out(metrics_out);
    out << "{\n";
    bool first = true;
    for (const auto& [name, e] : Entries()) {
      out << (first ? "" : ",\n") << "  " << JsonString(name) << ": {\"value\": "
          << JsonNumber(e.value) << ", \"unit\": " << JsonString(e.unit)
          << ", \"description\": " << JsonString(e.description) << "}";
      first = false;
    }
    out << "\n}\n";
    if (!out) {
      std::cerr << "cannot write " << metrics_out << "\n";
      return 1;
    }
  }
  return 0;
}

}  // namespace armplan::bench
