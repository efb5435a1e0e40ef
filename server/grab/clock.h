// The time base of the executor and the grab state machine: the real steady clock on hardware,
// a manual clock in tests and in lockstep with the twin (SleepUntil advances it).
//
//   SteadyClock clock;
//   const double t0_s = clock.NowS();
//   clock.SleepUntil(t0_s + 0.02);   // one control period
#pragma once

#include <atomic>
#include <functional>

namespace armplan::grab {

class Clock {
 public:
  virtual ~Clock() = default;
  //! Monotonic time [s]; the origin is the clock's own.
  virtual double NowS() = 0;
  //! Returns once NowS() >= t_s (at once when it already is).
  virtual void SleepUntil(double t_s) = 0;
};

//! std::chrono::steady_clock.
class SteadyClock final : public Clock {
 public:
  double NowS() override;
  void SleepUntil(double t_s) override;
};

//! Time moves only when someone sleeps: SleepUntil jumps to its deadline, after calling the
//! optional on_advance hook (a lockstep simulator steps its world there). Thread-safe.
class ManualClock final : public Clock {
 public:
  explicit ManualClock(double start_s = 0) : now_s_(start_s) {}
  double NowS() override { return now_s_.load(); }
  void SleepUntil(double t_s) override;
  //! Called with (from_s, to_s) before the clock jumps.
  void SetOnAdvance(std::function<void(double, double)> hook) { on_advance_ = std::move(hook); }

 private:
  std::atomic<double> now_s_;
  std::function<void(double, double)> on_advance_;
};

}  // namespace armplan::grab
