// Servo bus control cycle on the baud-timed emulator (PERFORMANCE.md: >= 80 % of the 1 Mbps wire
// limit): SYNC_WRITE of 7 goal positions, then a READ of each servo's present position.
//
//   build/tests/perf/armplan_bench_dxl [--quick] [--metrics_out=FILE]
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include "drivers/dynamixel/bus.h"
#include "drivers/dynamixel/emulator.h"
#include "drivers/dynamixel/protocol1.h"
#include "tests/perf/bench_metrics.h"

namespace {

using namespace armplan::dynamixel;

constexpr int kServos = 7;
constexpr double kWireBps = 1'000'000;
constexpr double kBitsPerByte = 10;

struct CycleFigures {
  double cycle_hz = 0;
  double bytes_per_cycle = 0;
  armplan::bench::Distribution cycle_us;
  long retries = 0;
  int failed_cycles = 0;
};

// Runs `cycles` control cycles against an emulator with the given return delay register.
CycleFigures RunCycles(int return_delay_code, int cycles) {
  EmulatorOptions eo;
  eo.baud_timing = true;
  eo.baud_bps = static_cast<int>(kWireBps);
  eo.return_delay_code = return_delay_code;
  auto emu = Emulator::Start(eo);
  if (!emu.ok()) {
    std::fprintf(stderr, "emulator: %s\n", emu.status().message().c_str());
    std::exit(1);
  }
  auto port = armplan::serial::Port::Open((*emu)->slave_path(), static_cast<int>(kWireBps));
  if (!port.ok()) {
    std::fprintf(stderr, "port: %s\n", port.status().message().c_str());
    std::exit(1);
  }
  // A shared machine can stall the emulator thread for milliseconds; a wide allowance makes such
  // a stall a slow cycle (counted in the figures) rather than a retry storm.
  BusOptions bo;
  bo.latency_allowance_s = 0.02;
  Bus bus(std::move(*port), bo);
  int failed = 0;
  std::vector<SyncWriteEntry> entries(kServos);
  auto cycle = [&](int i) {
    for (int s = 0; s < kServos; ++s) {
      const int goal = 512 + static_cast<int>(200 * std::sin(0.01 * i + s));
      entries[s] = {static_cast<uint8_t>(s + 1),
                    {static_cast<uint8_t>(goal & 0xFF), static_cast<uint8_t>(goal >> 8)}};
    }
    bool ok = bus.SyncWrite(30, 2, entries).ok();
    for (int s = 1; s <= kServos; ++s) {
      auto r = bus.Read(s, 36, 2);
      if (!r.ok()) {
        std::fprintf(stderr, "cycle %d: %s\n", i, r.status().message().c_str());
        ok = false;
      }
    }
    failed += ok ? 0 : 1;
  };
  for (int i = 0; i < 20; ++i) cycle(i);  // warm up
  failed = 0;
  const BusStats before = bus.stats();
  const double t0 = armplan::bench::NowSeconds();
  CycleFigures f;
  f.cycle_us = armplan::bench::TimeEach(cycles, cycle);
  const double elapsed_s = armplan::bench::NowSeconds() - t0;
  const BusStats after = bus.stats();
  f.cycle_hz = cycles / elapsed_s;
  f.bytes_per_cycle =
      static_cast<double>((after.bytes_written - before.bytes_written) +
                          (after.bytes_read - before.bytes_read)) /
      cycles;
  f.retries = after.retries - before.retries;
  f.failed_cycles = failed;
  for (double* v : {&f.cycle_us.median, &f.cycle_us.p95, &f.cycle_us.p99, &f.cycle_us.max}) *v /= 1e3;
  return f;
}

void BM_EncodeSyncWriteSevenGoals(benchmark::State& state) {
  std::vector<SyncWriteEntry> entries;
  for (uint8_t id = 1; id <= kServos; ++id) entries.push_back({id, {0x00, 0x02}});
  for (auto _ : state) benchmark::DoNotOptimize(EncodeSyncWrite(30, 2, entries));
}
BENCHMARK(BM_EncodeSyncWriteSevenGoals);

void BM_ParseStatusPacket(benchmark::State& state) {
  const std::vector<uint8_t> status = EncodeStatus(3, 0, std::vector<uint8_t>{0x00, 0x02});
  PacketParser parser;
  for (auto _ : state) {
    parser.Feed(status);
    benchmark::DoNotOptimize(parser.Next());
  }
}
BENCHMARK(BM_ParseStatusPacket);

}  // namespace

int main(int argc, char** argv) {
  return armplan::bench::Main(argc, argv, [] {
    const int cycles = armplan::bench::Quick() ? 300 : 3000;
    const CycleFigures fast = RunCycles(0, cycles);
    const CycleFigures slow = RunCycles(250, cycles / 3);
    // PROTOCOLS.md: 29 B sync write + 7 x (8 B READ + 8 B status) = 141 B per clean cycle.
    std::vector<SyncWriteEntry> seven;
    for (uint8_t id = 1; id <= kServos; ++id) seven.push_back({id, {0x00, 0x02}});
    const uint8_t read_params[2] = {36, 2};
    const double clean_bytes =
        static_cast<double>(EncodeSyncWrite(30, 2, seven).size() +
                            kServos * (EncodeInstruction(1, Instruction::kRead, read_params).size() +
                                       PacketSize(2)));
    const double wire_s = clean_bytes * kBitsPerByte / kWireBps;
    const double wire_limit_hz = 1.0 / wire_s;
    const double wire_limit_default_hz = 1.0 / (wire_s + kServos * 500e-6);
    using armplan::bench::Metric;
    Metric("dxl.cycle_hz", fast.cycle_hz, "Hz",
           "sync write 7 goals + read 7 positions, baud-timed emulator, return delay 0");
    Metric("dxl.wire_limit_hz", wire_limit_hz, "Hz",
           "same cycle's bytes at 1 Mbps, 10 bits/byte, no gaps");
    Metric("dxl.wire_fraction", fast.cycle_hz / wire_limit_hz, "ratio",
           "cycle_hz / wire_limit_hz (target >= 0.8)");
    Metric("dxl.wire_fraction_median", wire_s * 1e6 / fast.cycle_us.median, "ratio",
           "wire time / median cycle time (less sensitive to a shared machine's stalls)");
    Metric("dxl.bytes_per_cycle", fast.bytes_per_cycle, "count",
           "bytes on the wire per cycle, measured (" + std::to_string(static_cast<int>(clean_bytes)) +
               " when no retry)");
    Metric("dxl.cycle_median_us", fast.cycle_us.median, "us", "one cycle, median");
    Metric("dxl.cycle_p99_us", fast.cycle_us.p99, "us", "one cycle, p99");
    Metric("dxl.cycle_max_us", fast.cycle_us.max, "us", "one cycle, max");
    Metric("dxl.cycle_retries", static_cast<double>(fast.retries), "count",
           "bus retries during the measured cycles (" + std::to_string(cycles) + " cycles)");
    Metric("dxl.cycle_failures", static_cast<double>(fast.failed_cycles), "count",
           "cycles with a transaction that failed after all retries");
    Metric("dxl.cycle_hz_default_delay", slow.cycle_hz, "Hz",
           "same cycle at the factory 500 us return delay (the vendor SDK's default setup)");
    Metric("dxl.wire_limit_hz_default_delay", wire_limit_default_hz, "Hz",
           "wire limit with 7 x 500 us return delay");
    Metric("dxl.speedup_vs_default_delay", fast.cycle_hz / slow.cycle_hz, "ratio",
           "cycle_hz / cycle_hz_default_delay, same run");
  });
}
