// LaserScan: one planar LIDAR scan in the sensor frame (sensor_msgs/LaserScan's fields, SI units),
// with a reason per invalid ray. The Hokuyo driver produces it; perception and the RPC consume it.
//
//   LaserScan scan = ...;                       // ranges_m[i] is NaN where the ray has no range
//   if (Status s = ValidateLaserScan(scan); !s.ok()) return s;   // INVALID_ARGUMENT + message
//   double a = RayAngle(scan, i);               // angle_min_rad + i * angle_increment_rad
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <string_view>
#include <vector>

#include "common/status.h"

namespace armplan::perception {

//! Why a ray has no range. The first values are the UTM-30LX's error codes (PROTOCOLS.md).
enum class RayStatus : std::uint8_t {
  kValid = 0,
  kNoObject = 1,          //!< Sensor code 1: no object in range (no echo).
  kTooNear = 2,           //!< Sensor code 2: object too near.
  kMeasurementError = 3,  //!< Sensor code 3: measurement error / interference.
  kOutOfRangeNear = 4,    //!< Sensor code 4: out of range near the end.
  kOtherError = 5,        //!< Sensor code 5 or any other code below DMIN.
  kBelowRangeMin = 6,     //!< A finite range below range_min_m.
  kAboveRangeMax = 7,     //!< A finite range above range_max_m (or +inf).
  kNotANumber = 8,        //!< NaN without a sensor reason (e.g. a JSON scan).
};
std::string_view RayStatusName(RayStatus status);

//! Angles are CCW about the sensor's +z from its +x (REP-103). Ray i points at
//! angle_min_rad + i * angle_increment_rad.
struct LaserScan {
  double angle_min_rad = 0;  //!< Angle of the first ray [rad].
  //! Angle of the last ray [rad]; NaN means "derive it from the ray count".
  double angle_max_rad = std::numeric_limits<double>::quiet_NaN();
  double angle_increment_rad = 0;  //!< Angle between rays [rad], > 0.
  double time_increment_s = 0;     //!< Time between rays [s].
  double scan_time_s = 0;          //!< Time between scans [s].
  double range_min_m = 0;          //!< Shortest valid range [m].
  double range_max_m = 0;          //!< Longest valid range [m].
  std::vector<double> ranges_m;    //!< One per ray [m]; NaN where there is no range.
  //! Empty, or one per ray: why a ray is invalid (kValid where ranges_m holds a range).
  std::vector<RayStatus> ray_status;
  double stamp_s = 0;  //!< Host steady-clock time of the first ray [s]; 0 unknown.
  std::uint32_t sensor_timestamp_ms = 0;  //!< The sensor's own clock at the scan [ms].
};

//! Angle of ray i [rad].
inline double RayAngle(const LaserScan& scan, std::size_t i) {
  return scan.angle_min_rad + static_cast<double>(i) * scan.angle_increment_rad;
}

//! The reason ray i is invalid, or kValid: ray_status when given, else from the range limits.
inline RayStatus ClassifyRay(const LaserScan& scan, std::size_t i) {
  if (!scan.ray_status.empty() && scan.ray_status[i] != RayStatus::kValid) {
    return scan.ray_status[i];
  }
  const double r = scan.ranges_m[i];
  if (r != r) return RayStatus::kNotANumber;  // NaN; <cmath> stays out of this header
  if (r < scan.range_min_m) return RayStatus::kBelowRangeMin;
  if (r > scan.range_max_m) return RayStatus::kAboveRangeMax;
  return RayStatus::kValid;
}
inline bool RayValid(const LaserScan& scan, std::size_t i) {
  return ClassifyRay(scan, i) == RayStatus::kValid;
}

//! INVALID_ARGUMENT, with "expected X, got Y", for: no rays; non-finite or non-positive
//! increment; range limits not 0 <= min < max; angle_max_rad inconsistent with the ray count;
//! a span over 2 pi; ray_status of the wrong length; a negative range (-inf included); a NaN
//! where ray_status says kValid; no valid ray at all. A NaN or out-of-limits range alone is an
//! invalid ray, not an error.
Status ValidateLaserScan(const LaserScan& scan);

}  // namespace armplan::perception
