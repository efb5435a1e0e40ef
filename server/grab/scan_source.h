// Where the grab state machine gets its LIDAR scans: the Hokuyo driver on hardware (and on the
// twin's pty), anything else in tests.
//
//   UrgScanSource scans(driver, driver_mutex);
//   StatusOr<perception::LaserScan> scan = scans.NextScan();
#pragma once

#include <mutex>

#include "common/status.h"
#include "drivers/hokuyo/urg_driver.h"
#include "planner/perception/laser_scan.h"

namespace armplan::grab {

class ScanSource {
 public:
  virtual ~ScanSource() = default;
  //! A scan taken now (not an old one).
  virtual StatusOr<perception::LaserScan> NextScan() = 0;
};

//! One GD scan per call from a UrgDriver shared with other users under `mutex`.
class UrgScanSource final : public ScanSource {
 public:
  UrgScanSource(hokuyo::UrgDriver& driver, std::mutex& mutex) : driver_(driver), mutex_(mutex) {}
  StatusOr<perception::LaserScan> NextScan() override {
    std::lock_guard<std::mutex> lock(mutex_);
    return driver_.GrabScan();
  }

 private:
  hokuyo::UrgDriver& driver_;
  std::mutex& mutex_;
};

}  // namespace armplan::grab
