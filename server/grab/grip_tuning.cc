// Grip threshold suggestion: the two load distributions of the tuning runs and the midpoint.
#include "server/grab/grip_tuning.h"

#include <algorithm>

#include "common/str_format.h"

namespace armplan::grab {
namespace {

constexpr int kMaxLoad = 1023;  // AX-18A present load magnitude (10 bits)

Status CheckLoads(const std::vector<int>& loads, const char* name) {
  if (loads.empty())
    return InvalidArgumentError(StrFormat("%s: expected at least one run, got none", name));
  for (std::size_t i = 0; i < loads.size(); ++i) {
    if (loads[i] < 0 || loads[i] > kMaxLoad) {
      return InvalidArgumentError(
          StrFormat("%s[%zu]: expected a load in [0, %d], got %d", name, i, kMaxLoad, loads[i]));
    }
  }
  return OkStatus();
}

}  // namespace

LoadDistribution Summarize(std::vector<int> loads) {
  LoadDistribution d;
  if (loads.empty()) return d;
  std::sort(loads.begin(), loads.end());
  const std::size_t n = loads.size();
  d.count = static_cast<int>(n);
  d.min = loads.front();
  d.max = loads.back();
  d.median = n % 2 == 1 ? loads[n / 2] : 0.5 * (loads[n / 2 - 1] + loads[n / 2]);
  return d;
}

StatusOr<GripThresholdSuggestion> SuggestGripThreshold(
    const std::vector<int>& air_peak_loads, const std::vector<int>& object_contact_loads) {
  RETURN_IF_ERROR(CheckLoads(air_peak_loads, "air_peak_loads"));
  RETURN_IF_ERROR(CheckLoads(object_contact_loads, "object_contact_loads"));
  GripThresholdSuggestion s;
  s.air = Summarize(air_peak_loads);
  s.object = Summarize(object_contact_loads);
  if (s.object.min <= s.air.max) {
    const int air_above = static_cast<int>(std::count_if(
        air_peak_loads.begin(), air_peak_loads.end(), [&](int v) { return v >= s.object.min; }));
    const int object_below =
        static_cast<int>(std::count_if(object_contact_loads.begin(), object_contact_loads.end(),
                                       [&](int v) { return v <= s.air.max; }));
    s.message = StrFormat(
        "no threshold: the distributions overlap by %d: closes on air peaked up to %d, the "
        "object's contact loads start at %d (%d of %d air runs at or above %d, %d of %d object "
        "runs at or below %d); expected the object's min above the air's max",
        s.air.max - s.object.min, s.air.max, s.object.min, air_above, s.air.count, s.object.min,
        object_below, s.object.count, s.air.max);
    return s;
  }
  s.separated = true;
  // Rounded up: a gap of one still gives air.max < threshold <= object.min.
  s.load_threshold = std::max(1, s.air.max + (s.object.min - s.air.max + 1) / 2);
  s.air_margin = s.load_threshold - s.air.max;
  s.object_margin = s.object.min - s.load_threshold;
  s.air_margin_fraction = static_cast<double>(s.air_margin) / s.load_threshold;
  s.object_margin_fraction = static_cast<double>(s.object_margin) / s.load_threshold;
  s.message = StrFormat(
      "threshold %d: %d (%.0f %%) above the largest load on air (%d), %d (%.0f %%) below the "
      "smallest load at contact on the object (%d)",
      s.load_threshold, s.air_margin, 100 * s.air_margin_fraction, s.air.max, s.object_margin,
      100 * s.object_margin_fraction, s.object.min);
  return s;
}

}  // namespace armplan::grab
