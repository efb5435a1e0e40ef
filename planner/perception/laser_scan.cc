// LaserScan validation and ray classification.
#include "planner/perception/laser_scan.h"

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

#include "common/str_format.h"

namespace armplan::perception {
namespace {

}  // namespace

std::string_view RayStatusName(RayStatus status) {
  switch (status) {
    case RayStatus::kValid:
      return "valid";
    case RayStatus::kNoObject:
      return "no_object";
    case RayStatus::kTooNear:
      return "too_near";
    case RayStatus::kMeasurementError:
      return "measurement_error";
    case RayStatus::kOutOfRangeNear:
      return "out_of_range_near";
    case RayStatus::kOtherError:
      return "other_error";
    case RayStatus::kBelowRangeMin:
      return "below_range_min";
    case RayStatus::kAboveRangeMax:
      return "above_range_max";
    case RayStatus::kNotANumber:
      return "not_a_number";
  }
  return "unknown";
}

Status ValidateLaserScan(const LaserScan& scan) {
  const std::size_t n = scan.ranges_m.size();
  if (n == 0) return InvalidArgumentError("scan.ranges_m: expected at least 1 ray, got 0");
  if (!std::isfinite(scan.angle_min_rad)) {
    return InvalidArgumentError("scan.angle_min_rad: expected a finite angle, got " +
                                StrFormat("%.6g", scan.angle_min_rad));
  }
  if (!std::isfinite(scan.angle_increment_rad) || scan.angle_increment_rad <= 0) {
    return InvalidArgumentError("scan.angle_increment_rad: expected a finite value > 0, got " +
                                StrFormat("%.6g", scan.angle_increment_rad));
  }
  if (!std::isfinite(scan.range_min_m) || !std::isfinite(scan.range_max_m) ||
      scan.range_min_m < 0 || scan.range_max_m <= scan.range_min_m) {
    return InvalidArgumentError("scan range limits: expected 0 <= range_min_m < range_max_m, got " +
                                StrFormat("%.6g", scan.range_min_m) + " and " +
                                StrFormat("%.6g", scan.range_max_m));
  }
  const double span_rad = static_cast<double>(n - 1) * scan.angle_increment_rad;
  if (span_rad > 2 * std::numbers::pi + 0.5 * scan.angle_increment_rad) {
    return InvalidArgumentError("scan: expected rays spanning <= 2 pi, got " + std::to_string(n) +
                                " rays x " + StrFormat("%.6g", scan.angle_increment_rad) +
                                " rad = " + StrFormat("%.6g", span_rad) + " rad");
  }
  if (!std::isnan(scan.angle_max_rad)) {
    const double expected_rays =
        (scan.angle_max_rad - scan.angle_min_rad) / scan.angle_increment_rad + 1;
    if (!std::isfinite(expected_rays) || std::abs(expected_rays - static_cast<double>(n)) > 0.5) {
      return InvalidArgumentError(
          "scan.ranges_m: expected " + StrFormat("%.6g", std::round(expected_rays)) +
          " rays for angle_min_rad " + StrFormat("%.6g", scan.angle_min_rad) + ", angle_max_rad " +
          StrFormat("%.6g", scan.angle_max_rad) + ", angle_increment_rad " +
          StrFormat("%.6g", scan.angle_increment_rad) + ", got " + std::to_string(n));
    }
  }
  if (!scan.ray_status.empty() && scan.ray_status.size() != n) {
    return InvalidArgumentError("scan.ray_status: expected 0 or " + std::to_string(n) +
                                " entries, got " + std::to_string(scan.ray_status.size()));
  }
  std::size_t valid = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = scan.ranges_m[i];
    if (r < 0) {
      return InvalidArgumentError("scan.ranges_m[" + std::to_string(i) +
                                  "]: expected >= 0 m or NaN, got " + StrFormat("%.6g", r));
    }
    const bool marked_valid = !scan.ray_status.empty() && scan.ray_status[i] == RayStatus::kValid;
    if (std::isnan(r) && marked_valid) {
      return InvalidArgumentError("scan.ranges_m[" + std::to_string(i) +
                                  "]: expected a range for a ray marked valid, got NaN");
    }
    if (ClassifyRay(scan, i) == RayStatus::kValid) ++valid;
  }
  if (valid == 0) {
    return InvalidArgumentError(
        "scan: expected at least 1 valid ray within [" + StrFormat("%.6g", scan.range_min_m) +
        ", " + StrFormat("%.6g", scan.range_max_m) + "] m, got 0 of " + std::to_string(n));
  }
  return OkStatus();
}

}  // namespace armplan::perception
