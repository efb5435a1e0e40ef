// The grip's load threshold from tuning runs (`armctl grip tune`): closes on air must never reach
// it, closes on the object must. Midway between the two distributions, with the margin to each.
//
//   StatusOr<GripThresholdSuggestion> s = SuggestGripThreshold({180, 205, 190}, {420, 455, 431});
//   if (s->separated) ... s->load_threshold (313), s->air_margin (108), s->object_margin (107)
//
// docs/GRAB.md "Tuning the grip" says how the runs are measured.
#pragma once

#include <string>
#include <vector>

#include "common/status.h"

namespace armplan::grab {

//! count, min, median, max of a set of loads (0.1 % of stall torque units).
struct LoadDistribution {
  int count = 0;
  int min = 0;
  double median = 0;
  int max = 0;
};
LoadDistribution Summarize(std::vector<int> loads);

struct GripThresholdSuggestion {
  //! The object's smallest load is above the air's largest: a threshold between them exists.
  bool separated = false;
  //! air.max < load_threshold <= object.min (the grip trips at load >= threshold); 0 when not
  //! separated.
  int load_threshold = 0;
  int air_margin = 0;     //!< load_threshold - air.max: how far above the air's worst it sits.
  int object_margin = 0;  //!< object.min - load_threshold: how far below the object's least.
  double air_margin_fraction = 0;     //!< air_margin / load_threshold.
  double object_margin_fraction = 0;  //!< object_margin / load_threshold.
  LoadDistribution air;
  LoadDistribution object;
  std::string message;  //!< The suggestion, or the overlap with its numbers.
};

//! air_peak_loads: per close on air, its largest load toward closed; object_contact_loads: per
//! close on the object, the load at contact. INVALID_ARGUMENT for an empty set or a load outside
//! [0, 1023]; overlapping sets are not an error: separated = false, the message says by how much.
StatusOr<GripThresholdSuggestion> SuggestGripThreshold(
    const std::vector<int>& air_peak_loads, const std::vector<int>& object_contact_loads);

}  // namespace armplan::grab
