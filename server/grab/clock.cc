// Real and manual clocks for the executor.
#include "server/grab/clock.h"

#include <chrono>
#include <thread>

namespace armplan::grab {

double SteadyClock::NowS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void SteadyClock::SleepUntil(double t_s) {
  const auto deadline = std::chrono::steady_clock::time_point(
      std::chrono::duration_cast<std::chrono::steady_clock::duration>(
          std::chrono::duration<double>(t_s)));
  std::this_thread::sleep_until(deadline);
}

void ManualClock::SleepUntil(double t_s) {
  const double now = now_s_.load();
  if (t_s <= now) return;
  if (on_advance_) on_advance_(now, t_s);
  now_s_.store(t_s);
}

}  // namespace armplan::grab
